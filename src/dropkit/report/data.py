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

from dropkit.report.criteria import (
    DECISION_RULE,
    Assessment,
    CriteriaSet,
    align_bands,
)

#: version of the template data layout (``schema.json``); bump on incompatible changes
SCHEMA_VERSION = 1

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
) -> dict[str, Any]:
    """``agreement``: per position mean and max |measured − predicted| over the reliable bands of
    ``il`` (the output of :func:`il_results`), with the tolerance of a ``max_abs_difference``
    criterion when one is stated (judged over that criterion's band range)."""
    nominal = np.array([b["nominal_hz"] for b in il["bands"]], dtype=float)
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
        holds = None
        if tol is not None:
            sel = ok & (nominal >= tol.band_min_hz) & (nominal <= tol.band_max_hz)
            holds = bool(np.all(np.abs(d[sel]) <= tol.limit_db)) if np.any(sel) else None
        rows.append(
            {
                "position": p["position"],
                "n_bands": int(np.sum(ok)),
                "mean_abs_db": float(np.mean(np.abs(d[ok]))) if np.any(ok) else None,
                "max_abs_db": float(np.max(np.abs(d[ok]))) if np.any(ok) else None,
                "tolerance_db": None if tol is None else tol.limit_db,
                "tolerance_range_hz": None if tol is None else [tol.band_min_hz, tol.band_max_hz],
                "holds": holds,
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
    manifest's ``[campaign]`` keys ``prepared_by`` / ``checked_by`` / ``approved_by`` (a name, or
    a table ``{name, role}``); empty otherwise. Only the preparer's row gets ``date``."""
    camp = dict((campaign or {}).get("campaign", campaign or {}))
    rows = []
    for action, name in (("Prepared", prepared), ("Checked", checked), ("Approved", approved)):
        entry = camp.get(f"{action.lower()}_by")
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
