"""The data the report template receives (documented in ``schema.json`` and the README).

Pure builders, one per report section, from typed results; the insertion-loss numbers are copied
from ``InsertionLoss.to_dict()`` (what ``dropkit il --json`` prints) and never recomputed, so the
report and ``il --json`` cannot disagree. :mod:`dropkit.report.build` gathers the inputs from the
store, the DSP and the simulator and calls these.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from dropkit.plot._figures import INFORMATIVE_OUTSIDE_HZ, RELIABLE_RANGE_HZ
from dropkit.report._criteria import (
    DECISION_RULE,
    Assessment,
    CriteriaSet,
    align_bands,
)
from dropkit.viscoelastic import absent_model_keys

#: version of the template data layout (``schema.json``); bump on incompatible changes
SCHEMA_VERSION = 1

def il_nature(fmax_hz: float) -> str:
    """What a drop-test insertion loss is and where it holds (DIN SPEC 45673-3), for the first
    page, the summary and the IL section; the ranges are :data:`figures.RELIABLE_RANGE_HZ` and
    :data:`figures.INFORMATIVE_OUTSIDE_HZ`."""
    (lo, hi), (olo, ohi) = RELIABLE_RANGE_HZ, INFORMATIVE_OUTSIDE_HZ
    return (f"An insertion loss from wheelset drops (artificial excitation) is a relative "
            f"comparison of the two sections tested, not a property of the treatment alone: "
            f"DIN SPEC 45673-3 treats it as relative and reliable in about {lo:g}–{hi:g} Hz "
            f"(shaded in the insertion-loss figure), at most in {olo:g}–{ohi:g} Hz. The "
            f"comparison is shown over 0–{fmax_hz:g} Hz; outside {olo:g}–{ohi:g} Hz it is "
            f"informative only.")


#: DIN SPEC 45673-3 treats insertion loss from artificial excitation as reliable around 20–100 Hz
AGREEMENT_NOTE = (
    "Comparisons outside roughly 10–200 Hz are informative only: DIN SPEC 45673-3 treats "
    "insertion loss determined with artificial excitation (such as a wheelset drop) as reliable "
    "around 20–100 Hz. Below, the drop excites little energy and the SNR falls; above, the "
    "result depends on local contact and sensor mounting more than on the track support."
)


@dataclass(frozen=True)
class ReportMeta:
    """Identification of the report (cover, running header and footer, sign-off).

    ``issue_date`` and ``test_dates`` are ISO dates (YYYY-MM-DD); ``status`` is draft or final.
    """

    title: str
    number: str
    revision: str
    status: str
    issue_date: str
    site: str
    test_dates: tuple[str, ...] = ()
    subtitle: str | None = None
    campaign_id: str | None = None
    laboratory: str | None = None
    client: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "title": self.title,
            "subtitle": self.subtitle,
            "number": self.number,
            "revision": self.revision,
            "status": self.status,
            "issue_date": self.issue_date,
            "test_dates": list(self.test_dates),
            "site": self.site,
            "campaign_id": self.campaign_id,
            "laboratory": self.laboratory,
            "client": self.client,
        }


def clean(x: Any) -> Any:
    """JSON-safe copy: NaN/inf → ``None``, numpy scalars/arrays → Python, tuples → lists."""
    if isinstance(x, Mapping):
        return {str(k): clean(v) for k, v in x.items()}
    if isinstance(x, np.ndarray):
        return [clean(v) for v in x.tolist()]
    if isinstance(x, list | tuple):
        return [clean(v) for v in x]
    if isinstance(x, np.bool_ | bool):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        return float(x) if np.isfinite(x) else None
    return x


def band_mask(il: Mapping[str, Any], *, fmax_hz: float) -> np.ndarray:
    """Bands of ``il`` inside 0–``fmax_hz`` (exact band centre ≤ fmax)."""
    return np.array([float(b["centre_hz"]) <= fmax_hz for b in il["bands"]], dtype=bool)


def _pick(values: Sequence[Any], mask: np.ndarray) -> list[Any]:
    return [v for v, keep in zip(values, mask, strict=True) if keep]


def il_results(
    measured: Mapping[str, Any],
    predicted: Mapping[str, Any] | None,
    *,
    fmax_hz: float,
    interval_label: str,
) -> dict[str, Any]:
    """``results.il``: the band table, measured values copied from ``measured``
    (``InsertionLoss.to_dict()``), the prediction matched by nominal band, and the difference."""
    mask = band_mask(measured, fmax_hz=fmax_hz)
    positions = []
    for pos, m in measured["positions"].items():
        pred = None
        if predicted is not None and pos in predicted["positions"]:
            pred = align_bands(measured, predicted, pos)
        il = np.array([np.nan if v is None else v for v in m["il_db"]], dtype=float)
        diff = il - pred if pred is not None else np.full(il.shape, np.nan)
        positions.append(
            {
                "position": pos,
                "il_db": _pick(m["il_db"], mask),
                "low_db": _pick(m["low_db"], mask),
                "high_db": _pick(m["high_db"], mask),
                "reliable": [bool(x) for x in _pick(m["reliable"], mask)],
                "predicted_db": _pick(clean(pred) if pred is not None else [None] * len(il), mask),
                "difference_db": _pick(clean(diff), mask),
            }
        )
    return clean(
        {
            "fmax_hz": fmax_hz,
            "interval_label": interval_label,
            "valid_range": {"reliable_hz": list(RELIABLE_RANGE_HZ),
                            "at_most_hz": list(INFORMATIVE_OUTSIDE_HZ),
                            "statement": il_nature(fmax_hz)},
            "bands": [
                {k: b[k] for k in ("nominal_hz", "centre_hz", "lower_hz", "upper_hz")}
                for b in _pick(measured["bands"], mask)
            ],
            "positions": positions,
        }
    )


def agreement(
    il: Mapping[str, Any],
    criteria: CriteriaSet | None,
    *,
    predicted_available: bool,
    assessment: Assessment | None = None,
) -> dict[str, Any]:
    """``agreement``: per position mean and max |measured − predicted| over the reliable bands of
    ``il`` (the output of :func:`il_results`), with the tolerance of a ``max_abs_difference``
    criterion when one is stated and that criterion's verdict from ``assessment`` — the same
    verdict the summary prints (one vocabulary: PASS / FAIL / INCONCLUSIVE)."""
    rows = []
    for p in il["positions"]:
        d = np.array([np.nan if v is None else v for v in p["difference_db"]], dtype=float)
        ok = np.array(p["reliable"], dtype=bool) & np.isfinite(d)
        tol = None
        if criteria is not None:
            tol = next(
                (c for c in criteria.criteria
                 if c.kind == "max_abs_difference" and c.position in (p["position"], "all")),
                None,
            )
        judged = None
        if assessment is not None:
            judged = next((v for v in assessment.verdicts
                           if v.criterion.kind == "max_abs_difference"
                           and v.criterion.position == p["position"]), None)
        rows.append(
            {
                "position": p["position"],
                "n_bands": int(np.sum(ok)),
                "mean_abs_db": float(np.mean(np.abs(d[ok]))) if np.any(ok) else None,
                "max_abs_db": float(np.max(np.abs(d[ok]))) if np.any(ok) else None,
                "tolerance_db": None if tol is None else tol.limit_db,
                "tolerance_range_hz": None if tol is None else [tol.band_min_hz, tol.band_max_hz],
                "criterion": None if judged is None else judged.criterion.id,
                "verdict": None if judged is None else judged.verdict,
                "reason": None if judged is None or not judged.reason else judged.reason,
            }
        )
    return clean(
        {
            "fmax_hz": il["fmax_hz"],
            "predicted_available": predicted_available,
            "positions": rows,
            "note": AGREEMENT_NOTE,
        }
    )


def summary(assessment: Assessment, *, notes: Sequence[str] = ()) -> dict[str, Any]:
    """``summary``: criteria with verdicts, per-position and overall verdict, decision rule."""
    return clean(
        {
            "criteria_supplied": assessment.supplied,
            "criteria_source": assessment.source,
            "decision_rule": DECISION_RULE,
            "criteria": [v.to_dict() for v in assessment.verdicts],
            "positions": [{"position": p, "verdict": v} for p, v in assessment.positions],
            "overall": assessment.overall,
            "statement": assessment.statement,
            "notes": list(notes),
        }
    )


def signoff(
    *,
    prepared: str | None,
    checked: str | None,
    approved: str | None,
    campaign: Mapping[str, Any] | None = None,
    date: str | None = None,
) -> list[dict[str, Any]]:
    """``signoff``: prepared / checked / approved rows. Names from the options, else from the
    manifest's ``[signoff]`` (or ``[campaign]``) keys ``prepared_by`` / ``checked_by`` /
    ``approved_by`` (a name, or a table ``{name, role}``); empty otherwise. Only the preparer's
    row gets ``date``."""
    camp = campaign_keys(campaign)
    table = camp.get("signoff") if isinstance(camp.get("signoff"), Mapping) else {}
    rows = []
    for action, name in (("Prepared", prepared), ("Checked", checked), ("Approved", approved)):
        key = f"{action.lower()}_by"
        entry = table.get(key) or camp.get(key)
        role = None
        if isinstance(entry, Mapping):
            role = entry.get("role")
            entry = entry.get("name")
        rows.append(
            {
                "action": action,
                "name": name if name else (str(entry) if entry else None),
                "role": None if role is None else str(role),
                "date": date if action == "Prepared" and (name or entry) else None,
            }
        )
    return rows


# -- sections from the analysis (``SectionAnalysis.to_dict()``) and the store catalog ----------
def campaign_keys(campaign: Mapping[str, Any] | None) -> dict[str, Any]:
    """The manifest's ``[campaign]`` keys, whether nested under ``campaign`` or flattened."""
    c = dict(campaign or {})
    inner = c.get("campaign")
    return {**c, **inner} if isinstance(inner, Mapping) else c


def _section_info(campaign: Mapping[str, Any] | None, section: str) -> Mapping[str, Any]:
    secs = (campaign or {}).get("sections") or {}
    info = secs.get(section) if isinstance(secs, Mapping) else None
    return info if isinstance(info, Mapping) else {}


def section_label(campaign: Mapping[str, Any] | None, section: str) -> str | None:
    """The manifest's ``label`` of ``section`` (``[sections.<name>]``), or None."""
    label = _section_info(campaign, section).get("label")
    return str(label) if label else None


#: manifest keys shown elsewhere (not repeated under "further manifest keys")
_KNOWN_KEYS = {
    "id", "site", "sample_rate_hz", "reference_section", "treated_section", "sections",
    "criteria", "campaign", "recordings", "description", "test_object", "title", "client",
    "laboratory", "report_number", "revision", "test_dates", "date", "wheelset_mass_kg",
    "drop_height_mm", "prepared_by", "checked_by", "approved_by", "deviations", "signoff",
}


def test_object(
    campaign: Mapping[str, Any] | None,
    *,
    reference: Mapping[str, Any],
    treated: Mapping[str, Any],
) -> dict[str, Any]:
    """``test_object`` from the manifest and the two section analyses (``SectionAnalysis``
    dicts, for the drop counts)."""
    c = campaign_keys(campaign)

    def sec(a: Mapping[str, Any]) -> dict[str, Any]:
        info = _section_info(campaign, a["section"])
        has = info.get("has_mat")
        return {"section": a["section"], "label": info.get("label"),
                "has_mat": None if has is None else bool(has), "n_drops": int(a["n_drops"])}

    def show(v: Any) -> str:
        return ("yes" if v else "no") if isinstance(v, bool) else str(v)

    extras = [{"key": str(k).replace("_", " ").capitalize(), "value": show(v)}
              for k, v in sorted(c.items())
              if k not in _KNOWN_KEYS and not isinstance(v, Mapping | list)]
    return {
        "site": str(c.get("site") or "not stated"),
        "description": c.get("test_object") or c.get("description"),
        "reference": sec(reference),
        "treated": sec(treated),
        "extras": extras,
    }


def procedure(
    campaign: Mapping[str, Any] | None,
    *,
    il: Mapping[str, Any],
    sections: Sequence[Mapping[str, Any]],
    positions: Sequence[str],
    deviations: Sequence[str] = (),
) -> dict[str, Any]:
    """``procedure``: from the manifest (mass, height, deviations) and the IL dict (window,
    method, averaging, interval — as ``dropkit il --json`` states them)."""
    c = campaign_keys(campaign)
    w = il.get("window") or {}
    interval = il.get("interval") or {}
    conf = interval.get("confidence")
    snr = sections[0]["positions"][positions[0]].get("snr_threshold_db") if positions else None
    mass = c.get("wheelset_mass_kg")
    height = c.get("drop_height_mm")
    devs = list(deviations) + [str(x) for x in (c.get("deviations") or [])]
    return clean({
        "wheelset_mass_kg": None if mass is None else float(mass),
        "drop_height_mm": None if height is None else float(height),
        "drops_per_section": [{"section": s["section"], "n_drops": int(s["n_drops"])}
                              for s in sections],
        "positions": list(positions),
        "window": (f"{w.get('pre_s', float('nan')):g} s pre-trigger before the first impact "
                   f"onset, {w.get('length_s', float('nan')):g} s in total, the same for every "
                   "drop; DC removed (pre-trigger mean); rectangular window"),
        "bands": ("IEC 61260-1:2014 one-third-octave bands, base 10 (exact mid-band "
                  f"frequencies); {il.get('method_description', il.get('method', ''))}"),
        "levels": str(il.get("level", "")),
        "averaging": f"{il.get('averaging', '')} mean over drops",
        "il_formula": str(il.get("definition", "IL = L_reference − L_treated")),
        "interval": (f"{100 * conf:g} % interval, {interval.get('method', '')}"
                     if conf is not None else str(interval.get("method", "not stated"))),
        "reliability": (f"bands with SNR < {snr:g} dB, a noise estimate the pre-trigger cannot "
                        "resolve, or a clipped channel are unreliable (greyed in the level and "
                        "insertion-loss tables and figures)" if snr is not None
                        else "not stated"),
        "deviations": devs,
    })


#: sensor keys of the manifest's ``[instrumentation.sensors.<channel or position>]`` tables
SENSOR_KEYS = ("model", "serial", "sensitivity", "calibration_date")
#: DAQ keys of ``[instrumentation.daq]`` shown by name; any other key is listed as a setting
DAQ_KEYS = ("model", "serial")


def _text(v: Any) -> str | None:
    """A manifest value as report text; ``None`` for absent or empty (→ "not stated")."""
    if v is None or (isinstance(v, str) and not v.strip()):
        return None
    if isinstance(v, Mapping):
        return ", ".join(f"{k.replace('_', ' ')} {_text(x)}" for k, x in v.items())
    return str(v)


def instrumentation(recordings: Sequence[Any],
                    campaign: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """``instrumentation`` (ISO/IEC 17025:2017, 7.8.2.1 and 7.8.3: equipment identification,
    calibration status and settings) from the catalog entries (``RecordingInfo``) of the compared
    sections and the manifest's ``[instrumentation]`` table::

        [instrumentation.daq]
        model = "…"; serial = "…"; anti_alias_filter = "…"   # other keys: settings
        [instrumentation.sensors.rail]                       # channel name or position
        model = "…"; serial = "…"; sensitivity = "10.2 mV/g"; calibration_date = 2026-01-10

    One channel row per section and channel name (with the number of recordings holding it);
    a sensor field the manifest does not give is ``None`` (printed "not stated")."""
    from dropkit.units import STANDARD_GRAVITY_M_S2

    inst = (campaign or {}).get("instrumentation")
    inst = inst if isinstance(inst, Mapping) else {}
    sensors = inst.get("sensors") if isinstance(inst.get("sensors"), Mapping) else {}
    rows: dict[tuple[str, str], dict[str, Any]] = {}
    for info in recordings:
        for ch in info.channels:
            key = (info.section, ch.name)
            if key not in rows:
                rng = ch.sensor_range
                sensor = sensors.get(ch.name, sensors.get(ch.position))
                sensor = sensor if isinstance(sensor, Mapping) else {}
                rows[key] = {
                    "section": info.section, "name": ch.name, "position": ch.position,
                    "quantity": ch.quantity, "unit_in": ch.unit_in,
                    "sensor_range_g": None if rng is None else rng / STANDARD_GRAVITY_M_S2,
                    "fs_hz": float(info.fs_hz), "n_recordings": 0,
                    **{k: _text(sensor.get(k)) for k in SENSOR_KEYS},
                }
            rows[key]["n_recordings"] += 1
    daq = inst.get("daq") if isinstance(inst.get("daq"), Mapping) else {}
    notes = []
    if any(r["sensor_range_g"] is None for r in rows.values()):
        notes.append("Channels without a stated sensor range were not checked for clipping "
                     "against a range (only for flat tops at the file maximum).")
    if not sensors or not daq:
        notes.append("Equipment not stated in the campaign manifest is shown as \"not stated\" "
                     "(manifest tables [instrumentation.daq] and [instrumentation.sensors.*]).")
    return clean({
        "channels": list(rows.values()),
        "daq": {"model": _text(daq.get("model")), "serial": _text(daq.get("serial")),
                "settings": [{"key": str(k).replace("_", " "), "value": _text(v) or ""}
                             for k, v in daq.items() if k not in DAQ_KEYS]},
        "notes": notes,
    })


def peaks(reference: Mapping[str, Any], treated: Mapping[str, Any], *,
          positions: Sequence[str]) -> list[dict[str, Any]]:
    """``results.peaks``: the sections' Table 2 rows (``SectionAnalysis`` ``peak_table``)."""
    def row(s: Mapping[str, Any], p: str) -> dict[str, Any]:
        r = s.get("peak_table", {}).get(p) or {}
        return {"first_m_s2": r.get("first_m_s2"), "second_m_s2": r.get("second_m_s2"),
                "ratio": r.get("ratio")}

    return clean([{"position": p, "reference": row(reference, p), "treated": row(treated, p)}
                  for p in positions])


def levels(il: Mapping[str, Any], *, positions: Sequence[str], fmax_hz: float,
           reference: str, treated: str,
           sections: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, Any]:
    """``results.levels``: the section levels the IL was formed from (``reference_level_db``
    and ``treated_level_db`` of ``dropkit il --json``), bands 0–fmax, each with the section's
    own band reliability (``SectionAnalysis`` dicts by name in ``sections``; all reliable when
    not given)."""
    mask = band_mask(il, fmax_hz=fmax_hz)
    rows = []
    for p in positions:
        pos = il["positions"][p]
        for name, key in ((reference, "reference_level_db"), (treated, "treated_level_db")):
            sec = (sections or {}).get(name, {}).get("positions", {}).get(p, {})
            ok = sec.get("reliable") or [True] * len(mask)
            rows.append({"position": p, "section": name, "level_db": _pick(pos[key], mask),
                         "reliable": [bool(x) for x in _pick(ok, mask)]})
    return clean({
        "kind": f"energy level, {il.get('averaging', '')} mean",
        "nominal_hz": [b["nominal_hz"] for b in _pick(il["bands"], mask)],
        "rows": rows,
    })


#: unit of a parameter from its name's suffix (the simulator names units in names)
_SUFFIX_UNITS = (
    ("_n_s_m2", "N·s/m²"), ("_kg_m2_m", "kg·m²/m"),
    ("_n_s_m", "N·s/m"), ("_n_m", "N/m"), ("_n_mm3", "N/mm³"), ("_n_m3", "N/m³"),
    ("_pa", "Pa"), ("_kg_m3", "kg/m³"), ("_kg_m", "kg/m"), ("_kg", "kg"), ("_m4", "m⁴"),
    ("_m2", "m²"), ("_mm", "mm"), ("_m", "m"), ("_s", "s"), ("_hz", "Hz"), ("_deg", "°"),
    ("_rad", "rad"),
)


def unit_of(name: str) -> str:
    for suffix, unit in _SUFFIX_UNITS:
        if name.endswith(suffix):
            return unit
    return "–"


def flatten_params(params: Mapping[str, Any], prefix: str = "") -> list[dict[str, Any]]:
    """``model.params`` rows from a nested parameter mapping (``TrackParams.to_dict()``); a
    spring layer's damping-model keys that are absent are left out
    (:func:`dropkit.viscoelastic.absent_model_keys`)."""
    rows = []
    for k, v in params.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            absent = absent_model_keys(v)
            rows += flatten_params({f: x for f, x in v.items() if f not in absent},
                                   prefix=f"{name}.")
        elif isinstance(v, list | tuple):
            rows.append({"name": name, "value": ", ".join(f"{x:g}" if isinstance(x, float)
                                                           else str(x) for x in v),
                         "unit": unit_of(k)})
        else:
            rows.append({"name": name, "value": clean(v), "unit": unit_of(k)})
    return rows
