"""The report's "Model calibration" section, from a calibrated parameter file.

``dropkit calibrate --out params.toml`` writes ``params.toml`` (the reference section),
``params.treated.toml`` and the summary ``params.calibration.json``
(:func:`dropkit.studies.calibrate.write_calibrated_params`, file names
:mod:`dropkit.store.paramfiles`); ``dropkit report --params
params.toml`` simulates its prediction with the two parameter files and shows the summary.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from dropkit.errors import ReportError
from dropkit.store.paramfiles import CalibrationSet, read_calibration_set

#: the plain statement the section always carries
NOT_VALIDATION = ("Agreement on the drops used for the fit is not validation: the "
                  "leave-one-drop-out check below, or a second campaign, is.")


def calibration_section(params: Path | CalibrationSet | None) -> dict[str, Any] | None:
    """``calibration`` of the template data, or None without ``--params``.

    ``params`` is the parameter file, or its set as the report read it once
    (:func:`~dropkit.store.paramfiles.read_calibration_set`, which refuses a mixed set).

    Raises
    ------
    ReportError
        The summary beside the file exists but is not readable JSON.
    """
    if params is None:
        return None
    cal = params if isinstance(params, CalibrationSet) else read_calibration_set(params)
    summary = cal.summary_path
    out: dict[str, Any] = {
        "file": str(cal.path), "sha256": hashlib.sha256(cal.data).hexdigest(),
        "treated_file": None if cal.treated_data is None else str(cal.treated_path),
        "params": [], "rms_db": [], "trade_offs": [], "leave_one_out_stable": None,
        "leave_one_out_max_shift_in_se": None, "statement": NOT_VALIDATION,
        "summary_found": cal.summary_data is not None,
    }
    if cal.summary_data is None:
        return out
    try:
        doc = json.loads(cal.summary_data.decode("utf-8"))
    except ValueError as exc:
        raise ReportError(f"{summary}: not a readable calibration summary ({exc})") from None
    for key, p in (doc.get("params") or {}).items():
        out["params"].append({
            "key": key, "stage": p.get("stage"), "unit": p.get("unit"),
            "initial": p.get("initial"), "value": p.get("value"), "low_95": p.get("low_95"),
            "high_95": p.get("high_95"), "verdict": p.get("verdict")})
    rms = doc.get("rms_db") or {}
    for section, pos in (rms.get("after") or {}).items():
        for position, after in pos.items():
            before = ((rms.get("before") or {}).get(section) or {}).get(position)
            out["rms_db"].append({"section": section, "position": position,
                                  "before_db": before, "after_db": after})
    out["trade_offs"] = [f"{t['keys'][0]} and {t['keys'][1]} (correlation "
                         f"{t['correlation']:+.2f})" for t in doc.get("trade_offs") or []]
    loo = [v for v in (doc.get("leave_one_out") or {}).values() if v.get("stable") is not None]
    if loo:
        out["leave_one_out_stable"] = all(v["stable"] for v in loo)
        out["leave_one_out_max_shift_in_se"] = max(v["max_shift_in_se"] for v in loo)
    return out
