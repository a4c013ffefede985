"""``quality`` of the template data: clipping, salvage, assumed units, the SNR of every position
and section with the reasons bands are unreliable, repeatability and exclusions.

Pure builders from the catalog entries (``RecordingInfo``) and the section analyses
(``SectionAnalysis.to_dict()``), like :mod:`dropkit.report._data`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from dropkit.dsp._quality import REASON_CLIPPED, REASON_NOISE_SHORT, REASON_SNR_LOW
from dropkit.dsp._window import DEFAULT_NOISE_GUARD_S
from dropkit.report._data import clean


def _runs(nominal: Sequence[float], bands: Sequence[float]) -> str:
    """Bands ``nominal`` among all ``bands`` written as runs: ``"1–2 Hz, 50 Hz"``."""
    runs: list[list[float]] = []
    chosen = set(nominal)
    prev = False
    for f in bands:
        on = f in chosen
        if on and prev:
            runs[-1][1] = f
        elif on:
            runs.append([f, f])
        prev = on
    return ", ".join(f"{a:g}–{b:g} Hz" if a != b else f"{a:g} Hz" for a, b in runs)


def _held(pre_trigger_s: float | None, noise_duration_s: float | None) -> str:
    """`` (0.20 s per drop; 0.73 s of noise with the quiet tail)`` or less, as known."""
    parts = []
    if pre_trigger_s is not None:
        parts.append(f"{math.floor(pre_trigger_s * 100 + 1e-9) / 100:.2f} s per drop")
    if noise_duration_s is not None and (pre_trigger_s is None
                                         or noise_duration_s > pre_trigger_s + 0.005):
        parts.append(f"{noise_duration_s:.2f} s of noise with the quiet tail")
    return f" ({'; '.join(parts)})" if parts else ""


#: the reason of an unreliable band whose SNR the noise stretch cannot estimate
UNRESOLVED = "noise not resolved"


def snr_reasons(bands: Sequence[Mapping[str, Any]], pa: Mapping[str, Any], *,
                pre_trigger_s: float | None,
                noise_duration_s: float | None = None) -> dict[str, Any]:
    """Why the bands of one position and section are unreliable, from its analysis dict.

    The analysis gives a reason code per band (:mod:`dropkit.dsp._quality`): the channel clipped,
    the SNR lower bound is below the threshold, or the noise record is too short to bound the
    band's noise — then ``required_pre_trigger_s`` is the pre-trigger per drop (record time
    before the onset, guard included) that would; the longest over those bands is the one to
    record. It is compared with the same quantity the drops had, ``pre_trigger_s``;
    ``noise_duration_s`` (pre-trigger plus quiet tail per drop, s) is named beside it, as the
    tail's noise counts too.
    """
    n = len(bands)
    thr = float(pa.get("snr_threshold_db", 10.0))
    nominal = [float(b["nominal_hz"]) for b in bands]
    reliable = list(pa.get("reliable") or [True] * n)
    codes = pa.get("reliability_reason") or [None] * n
    per_band = pa.get("required_pre_trigger_s") or [None] * n
    words = {REASON_NOISE_SHORT: UNRESOLVED, REASON_CLIPPED: "clipped channel",
             REASON_SNR_LOW: f"SNR below {thr:g} dB"}
    why: list[str | None] = []
    for ok, code in zip(reliable, codes, strict=True):
        if ok:
            why.append(None)
        elif pa.get("clipped"):
            why.append(words[REASON_CLIPPED])
        else:
            why.append(words.get(code, words[REASON_SNR_LOW]))
    unresolved = [i for i, w in enumerate(why) if w == UNRESOLVED]
    known = [float(per_band[i]) for i in unresolved if per_band[i] is not None]
    need = max(known) if known else None
    parts = []
    for reason in dict.fromkeys(w for w in why if w is not None):
        where = _runs([f for f, w in zip(nominal, why, strict=True) if w == reason], nominal)
        if reason == UNRESOLVED:
            text = (f"the pre-trigger{_held(pre_trigger_s, noise_duration_s)} is too short to "
                    "bound the noise of these bands")
            if need is not None and (pre_trigger_s is None or need > pre_trigger_s):
                # rounded up: the stated need never reads as less than what resolves them
                need_up = math.ceil(need * 100 - 1e-9) / 100
                text += f" (a pre-trigger ≥ {need_up:.2f} s per drop would resolve them)"
        else:
            text = reason
        parts.append(f"{where}: {text}")
    return {"unresolved_nominal_hz": [nominal[i] for i in unresolved],
            "pre_trigger_needed_s": need, "reason": "; ".join(parts)}


def quality(
    recordings: Sequence[Any],
    sections: Sequence[Mapping[str, Any]],
    *,
    positions: Sequence[str],
    fmax_hz: float,
    exclusion_reasons: Mapping[str, str] | None = None,
    noise_duration_s: Mapping[str, Mapping[str, float]] | None = None,
) -> dict[str, Any]:
    """``quality``: clipping, salvage and assumed units from the catalog (``RecordingInfo``),
    SNR (with the reasons bands are unreliable), repeatability and exclusions from the section
    analyses (``SectionAnalysis`` dicts). ``noise_duration_s``: per section, ``pre_trigger_s``
    (mean pre-trigger per drop, guard included) and ``noise_s`` (the shortest pre-trigger plus
    quiet tail of its drops), s (:func:`noise_durations`)."""
    by_id = {r.id: r for r in recordings}
    clipped = [
        {"section": r.section, "drop": r.drop, "recording": r.id, "channel": ch.name,
         "position": ch.position, "n_clipped": int(ch.n_clipped)}
        for r in recordings for ch in r.channels if ch.clipped
    ]
    unit_assumed = [
        {"section": r.section, "drop": r.drop, "recording": r.id, "channel": ch.name,
         "position": ch.position, "unit_in": ch.unit_in}
        for r in recordings for ch in r.channels if "unit_assumed" in ch.flags
    ]
    salvaged = [{"section": r.section, "drop": r.drop, "recording": r.id, "source": r.source}
                for r in recordings if r.salvaged or "salvaged" in r.flags]
    snr, rep, excluded = [], [], []
    snr_thr, rep_thr = 10.0, 3.0
    for s in sections:
        inside = [float(b["centre_hz"]) <= fmax_hz for b in s["bands"]]
        bands = [b for b, keep in zip(s["bands"], inside, strict=True) if keep]
        for p in positions:
            pa = s["positions"].get(p)
            if pa is None:
                continue
            snr_thr = float(pa.get("snr_threshold_db", snr_thr))
            cut = {k: [v for v, keep in zip(pa[k], inside, strict=True) if keep]
                   for k in ("snr_db", "reliable", "reliability_reason", "required_pre_trigger_s")
                   if isinstance(pa.get(k), list) and len(pa[k]) == len(inside)}
            vals = [v for v in cut.get("snr_db", []) if v is not None]
            bad = [b["nominal_hz"] for b, ok in zip(bands, cut["reliable"], strict=True)
                   if not ok]
            held = (noise_duration_s or {}).get(s["section"]) or {}
            why = snr_reasons(bands, {**pa, **cut}, pre_trigger_s=held.get("pre_trigger_s"),
                              noise_duration_s=held.get("noise_s"))
            snr.append({"position": p, "section": s["section"],
                        "min_snr_db": min(vals) if vals else None,
                        "unreliable_nominal_hz": bad, **why})
        first = next((s["positions"][p] for p in positions if p in s["positions"]), None)
        if first is not None:
            r = first["repeatability"]
            rep_thr = float(r.get("threshold_db", rep_thr))
            for rid, dev in r["deviation_db"].items():
                info = by_id.get(rid)
                rep.append({"section": s["section"], "drop": None if info is None else info.drop,
                            "recording": rid, "deviation_db": dev,
                            "flagged": rid in r["flagged"]})
        for rid in s.get("excluded", []):
            info = by_id.get(rid)
            reason = (exclusion_reasons or {}).get(rid, "excluded on request")
            excluded.append({"section": s["section"], "drop": None if info is None else info.drop,
                             "recording": rid, "reason": reason})
    return clean({
        "clipped": clipped, "salvaged": salvaged, "excluded": excluded,
        "unit_assumed": unit_assumed,
        "snr_threshold_db": snr_thr, "snr": snr,
        "repeatability_threshold_db": rep_thr, "repeatability": rep,
    })


def noise_durations(*sections: Any) -> dict[str, dict[str, float]]:
    """Per section, the noise record its drops had, s: ``pre_trigger_s``, the mean over drops of
    the record time before the onset (noise stretch plus the guard), the quantity
    ``required_pre_trigger_s`` of :func:`dropkit.dsp._quality.snr_bound` is stated in; and
    ``noise_s``, the shortest pre-trigger plus quiet tail of its drops and positions."""
    out = {}
    for sec in sections:
        pre = [min(lv.duration_s for lv in r.noise_levels.values()) for r in sec.recordings
               if r.noise_levels]
        ts = [b.noise_duration_s for r in sec.recordings for b in r.snr.values()]
        held = {}
        if pre:
            held["pre_trigger_s"] = float(np.mean(pre)) + DEFAULT_NOISE_GUARD_S
        if ts:
            held["noise_s"] = float(min(ts))
        if held:
            out[sec.section] = held
    return out
