"""The results: the four figures (time history, PSD, levels, insertion loss), the Table 2 peaks,
the one-third-octave levels and the measured and predicted insertion loss."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from dropkit import dsp
from dropkit.plot import _figures as fg
from dropkit.report import _criteria as crit
from dropkit.report import _data as rd
from dropkit.report._prediction import Prediction
from dropkit.report._section import Section
from dropkit.report.context import ReportContext
from dropkit.report.schema import B, N, S, arr, d, nul, obj

#: time-history plot: from 5 ms before to 60 ms after the first impact onset
TIME_PRE_S, TIME_POST_S = 0.005, 0.060
#: Welch segment for the PSD comparison plots (resolution 1/segment = 5 Hz)
PSD_SEGMENT_S = 0.2

PEAK = obj("First acceleration peak of the first and second impact (mean over drops).",
           first_m_s2=d(nul(N), "m/s²"), second_m_s2=d(nul(N), "m/s²"),
           ratio=d(nul(N), "first / second"))

#: the JSON schema of ``data["results"]``
SCHEMA = obj(
    "Results.",
    figures=obj(
        "Figures (SVG, text as paths); each null when the input lacks the data.",
        **{k: nul({"type": "object", "description": f"{k}: {{file, caption}}",
                   "properties": {"file": S, "caption": S},
                   "required": ["file", "caption"]})
           for k in ("time", "psd", "levels", "il")},
    ),
    peaks=arr(obj("Table 2 style peaks of one position.", position=S, reference=PEAK,
                  treated=PEAK), ""),
    levels=obj("One-third-octave levels.", kind=S,
               nominal_hz=arr(N, "nominal band frequencies, Hz"),
               rows=arr(obj("One position and section.", position=S, section=S,
                            level_db=arr(nul(N), "dB re 1e-6 m/s², per band"),
                            reliable=arr(B, "per band, in this section")), "")),
    predicted_source=d(S, "where the prediction comes from"),
    il=obj(
        "Insertion loss 0–fmax: measured values exactly as `dropkit il --json`.",
        fmax_hz=N, interval_label=S,
        valid_range=obj(
            "Where a drop-test IL holds (DIN SPEC 45673-3): a relative comparison.",
            reliable_hz=arr(N, "[low, high], reliable (shaded in the IL figure), Hz"),
            at_most_hz=arr(N, "[low, high], the widest range, Hz"),
            statement=d(S, "the sentence the first page, summary and IL section print"),
        ),
        bands=arr(obj("One band.", nominal_hz=N, centre_hz=N, lower_hz=N, upper_hz=N),
                  "bands with centre ≤ fmax"),
        positions=arr(obj(
            "One position, arrays aligned with bands.",
            position=S, il_db=arr(nul(N), ""), low_db=arr(nul(N), ""),
            high_db=arr(nul(N), ""), reliable=arr(B, ""),
            predicted_db=arr(nul(N), ""), difference_db=arr(nul(N), "measured − predicted"),
        ), ""),
    ),
)


def _first_onset(section: Any, rec_id: str) -> float | None:
    for r in section.recordings:
        if r.id == rec_id and r.impacts.impacts:
            return float(r.impacts.impacts[0].onset_s)
    return None


def measured_figures(
    store: Any, ref: Any, trt: Any, *, il: Mapping[str, Any], pred: Prediction,
    positions: Sequence[str], fmax_hz: float, interval_label: str,
    labels: Mapping[str, str] | None = None, study_band: Any = None,
) -> tuple[dict[str, bytes], dict[str, Any]]:
    """The four result figures (SVG) and their ``results.figures`` entries; ``labels`` names the
    sections in legends (the manifest's labels; the section name otherwise); ``study_band``
    (:class:`dropkit.studies.band.PredictedBand`) adds a Monte Carlo band to the IL figure."""
    labels = dict(labels or {})
    time_traces: dict[str, dict[str, fg.Trace]] = {p: {} for p in positions}
    psd: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = {p: {} for p in positions}
    for sec in (ref, trt):
        win = sec.window
        sums: dict[str, np.ndarray] = {}
        freq = None
        for k, ra in enumerate(sec.recordings):
            onset = _first_onset(sec, ra.id)
            if onset is None:
                continue
            rec = store.load(ra.id)
            ev = dsp.event_window(rec, onset_s=onset, pre_s=win.pre_s, length_s=win.length_s)
            for p in positions:
                x = ev.signal(p)
                sp = dsp.welch_psd(x, fs_hz=ev.fs_hz, segment_s=min(PSD_SEGMENT_S,
                                                                    win.length_s / 2))
                freq = np.asarray(sp.freq_hz)
                sums[p] = sums.get(p, 0.0) + np.asarray(sp.values)
                if k == 0:
                    i0 = int(round((win.pre_s - TIME_PRE_S) * ev.fs_hz))
                    i1 = int(round((win.pre_s + TIME_POST_S) * ev.fs_hz))
                    seg = x[max(i0, 0):i1]
                    t = np.arange(seg.size) / ev.fs_hz - TIME_PRE_S
                    time_traces[p][sec.section] = fg.Trace(t, seg)
        n = max(1, sum(1 for ra in sec.recordings if _first_onset(sec, ra.id) is not None))
        for p in positions:
            if p in sums:
                psd[p][sec.section] = (freq, sums[p] / n)
    r, t = ref.section, trt.section
    lab = {"reference_label": labels.get(r, r), "treated_label": labels.get(t, t)}
    figs = {
        "time.svg": fg.time_history_figure(
            [fg.TimePanel(p, time_traces[p].get(r), time_traces[p].get(t)) for p in positions],
            **lab),
    }
    psd_panels = [fg.PsdPanel(p, psd[p][r][0], psd[p][r][1], psd[p][t][1]) for p in positions
                  if r in psd[p] and t in psd[p]]
    if psd_panels:
        figs["psd.svg"] = fg.psd_figure(psd_panels, **lab)
    mask = rd.band_mask(il, fmax_hz=fmax_hz)
    bands = [b for b, keep in zip(il["bands"], mask, strict=True) if keep]
    fc = np.array([b["centre_hz"] for b in bands], dtype=float)

    def arr(v: Sequence[Any]) -> np.ndarray:
        return np.array([np.nan if x is None else x for x, keep in zip(v, mask, strict=True)
                         if keep], dtype=float)

    def ok(sec: Any, p: str) -> np.ndarray:
        return np.array([bool(x) for x, keep in zip(sec.positions[p].reliable, mask,
                                                     strict=True) if keep])

    figs["levels.svg"] = fg.levels_figure(
        [fg.LevelsPanel(p, fc, arr(il["positions"][p]["reference_level_db"]),
                        arr(il["positions"][p]["treated_level_db"]),
                        lower_hz=np.array([b["lower_hz"] for b in bands]),
                        upper_hz=np.array([b["upper_hz"] for b in bands]),
                        reliable=ok(ref, p) & ok(trt, p)) for p in positions], **lab)
    panels = []
    for p in positions:
        m = il["positions"][p]
        pr = None
        if p in pred.il["positions"]:
            pr = crit.align_bands(il, pred.il, p)[mask]
        panels.append(fg.IlPanel(
            p, fc, np.array([b["lower_hz"] for b in bands]),
            np.array([b["upper_hz"] for b in bands]),
            arr(m["il_db"]), arr(m["low_db"]), arr(m["high_db"]),
            np.array([x for x, keep in zip(m["reliable"], mask, strict=True) if keep]), pr))
    bands_mc = None
    if study_band is not None:
        nominal = np.array([b["nominal_hz"] for b in bands], dtype=float)
        bands_mc = {p: study_band.on_bands(p, nominal) for p in positions
                    if p in study_band.positions}
    figs["il.svg"] = fg.il_figure(panels, fmax_hz=fmax_hz, interval_label=interval_label,
                                  predicted_bands=bands_mc,
                                  band_label=study_band.label if study_band else "")
    entries = {
        "time": {"file": "figures/time.svg", "caption": (
            f"First impact of the first drop per position: {lab['reference_label']} "
            f"(reference, {r}) and {lab['treated_label']} (treated, {t}); "
            "acceleration in m/s², DC removed.")},
        "psd": {"file": "figures/psd.svg", "caption": (
            f"Power spectral density of the event window (Welch, {PSD_SEGMENT_S:g} s Hann "
            "segments, mean over drops), cf. Hou et al. Figures 13–15.")} if psd_panels else None,
        "levels": {"file": "figures/levels.svg", "caption": (
            "One-third-octave energy levels per position, dB re 1 µm/s² (section means). Grey "
            "bands: unreliable in either section (Section 5.2).")},
        "il": {"file": "figures/il.svg", "caption": (
            f"Insertion loss measured ({interval_label}, shaded) and predicted, 0–{fmax_hz:g} Hz. "
            "Grey bands: unreliable (Section 5.2). Pale background: 20–100 Hz, where DIN SPEC "
            "45673-3 treats a drop-test insertion loss (a relative comparison of the two "
            "sections) as reliable; dotted lines at 10 and 200 Hz bound the range it allows at "
            "most, over which the comparison with the model is judged; outside it the "
            "comparison is informative only (Section 7).")},
    }
    return figs, entries


def build(ctx: ReportContext) -> dict[str, Any]:
    """Draw the figures into ``ctx.figures`` (timed as ``figures``) and tabulate the results."""
    req = ctx.request
    t0 = time.perf_counter()
    ctx.on_step("drawing the figures")
    study_band = None
    if req.study:
        from dropkit.studies.band import predicted_band, study_kind

        if study_kind(req.store, req.study) != "sensitivity":  # drawn by its own section
            study_band = predicted_band(req.store, req.study)
    ref, trt = ctx.reference, ctx.treated
    labels = {n: ctx.label(n) for n in (ref.section, trt.section)}
    figs, entries = measured_figures(ctx.store, ref, trt, il=ctx.il, pred=ctx.prediction,
                                     positions=ctx.positions, fmax_hz=req.fmax_hz,
                                     interval_label=ctx.interval_label, labels=labels,
                                     study_band=study_band)
    ctx.figures.update(figs)
    ctx.timings_s["figures"] = time.perf_counter() - t0
    ref_d, trt_d = ctx.reference_dict, ctx.treated_dict
    return {
        "figures": entries,
        "peaks": rd.peaks(ref_d, trt_d, positions=ctx.positions),
        "levels": rd.levels(ctx.il, positions=ctx.positions, fmax_hz=req.fmax_hz,
                            reference=ref.section, treated=trt.section,
                            sections={ref.section: ref_d, trt.section: trt_d}),
        "predicted_source": ctx.prediction.source,
        "il": ctx.il_results,
    }


SECTION = Section("results", build=build, schema=SCHEMA)
