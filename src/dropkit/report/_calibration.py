"""The report's "Model calibration" section, from a calibrated parameter file.

``dropkit calibrate --out params.toml`` writes ``params.toml`` (the reference section),
``params.treated.toml`` and the summary ``params.calibration.json``
(:func:`dropkit.studies._calibrate.write_calibrated_params`, file names
:mod:`dropkit.store._paramfiles`); ``dropkit report --params
params.toml`` simulates its prediction with the two parameter files and shows the summary.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from dropkit.errors import ReportError
from dropkit.store._paramfiles import CalibrationSet, read_calibration_set

#: the plain statement the section always carries
NOT_VALIDATION = ("Agreement on the drops used for the fit is not validation: the prediction "
                  "of held-out drops (dropkit calibrate --holdout), or a second campaign, is.")


def _share(block: Any) -> str | None:
    if not isinstance(block, dict) or not block.get("n"):
        return None
    return (f"{100 * block['share']:.0f} % of {block['n']} band levels inside the "
            f"{100 * block.get('level', 0.9):.0f} % predictive band")


def validation_lines(doc: dict[str, Any]) -> tuple[str, str]:
    """"Agreement on the fitted drops: …" and "Prediction of held-out drops: …" of a summary."""
    h = doc.get("holdout") or {}
    level = h.get("level", 0.9)
    fitted = _share((h.get("fitted") or {}) | {"level": level}) if h.get("fitted") else None
    held = _share((h.get("held_out") or {}) | {"level": level}) if h.get("held_out") else None
    return (f"Agreement on the fitted drops (not validation): {fitted or 'not computed'}.",
            "Prediction of held-out drops: " + (f"{held}." if held else
                                                "none held out (dropkit calibrate --holdout)."))


def _bands_text(position: str, bands: list[dict[str, Any]]) -> str:
    """``sleeper at 40, 50 Hz (+1.2, -0.8 dB)``."""
    hz = ", ".join(f"{b['band_hz']:g}" for b in bands)
    db = ", ".join(f"{b['discrepancy_db']:+.1f}" for b in bands)
    return f"{position} at {hz} Hz ({db} dB)"


def calibration_notes(cal: CalibrationSet | None) -> list[str]:
    """The two validation lines for the report's summary, beside the verdict (none without
    ``--params`` or a summary); ``cal`` is the set as the report read it once."""
    doc = None if cal is None else _summary_doc(cal)
    return list(validation_lines(doc)) if doc is not None else []


def _summary_doc(cal: CalibrationSet) -> dict[str, Any] | None:
    """The summary of a calibration set as parsed JSON (None: there is none)."""
    if cal.summary_data is None:
        return None
    try:
        return json.loads(cal.summary_data.decode("utf-8"))
    except ValueError as exc:
        raise ReportError(f"{cal.summary_path}: not a readable calibration summary ({exc})"
                          ) from None


def calibration_section(params: Path | CalibrationSet | None) -> dict[str, Any] | None:
    """``calibration`` of the template data, or None without ``--params``.

    ``params`` is the parameter file, or its set as the report read it once
    (:func:`~dropkit.store._paramfiles.read_calibration_set`, which refuses a mixed set).

    Raises
    ------
    ReportError
        The summary beside the file exists but is not readable JSON.
    """
    if params is None:
        return None
    cal = params if isinstance(params, CalibrationSet) else read_calibration_set(params)
    doc = _summary_doc(cal)
    out: dict[str, Any] = {
        "file": str(cal.path), "sha256": hashlib.sha256(cal.data).hexdigest(),
        "treated_file": None if cal.treated_data is None else str(cal.treated_path),
        "params": [], "rms_db": [], "trade_offs": [], "leave_one_out_stable": None,
        "leave_one_out_max_shift_in_se": None, "statement": NOT_VALIDATION,
        "summary_found": doc is not None, "discrepancy": [], "adequacy": None,
        "validation": [], "posterior": None,
    }
    if doc is None:
        return out
    for key, p in (doc.get("params") or {}).items():
        out["params"].append({
            "key": key, "stage": p.get("stage"), "unit": p.get("unit"),
            "initial": p.get("initial"), "value": p.get("value"), "low_95": p.get("low_95"),
            "high_95": p.get("high_95"), "verdict": p.get("verdict"),
            "contraction": p.get("contraction"), "model_form": p.get("model_form")})
    for section, dd in ((doc.get("discrepancy") or {}).get("sections") or {}).items():
        out["discrepancy"].append({
            "section": section, "sigma_db": dd.get("sigma_db"),
            "sigma_low_db": dd.get("sigma_low_db"), "sigma_high_db": dd.get("sigma_high_db"),
            "correlation_octaves": dd.get("correlation_octaves"),
            "position_correlation": dd.get("position_correlation")})
    adequacy = doc.get("adequacy") or {}
    if adequacy:
        out["adequacy"] = {"verdict": adequacy.get("verdict"), "sections": [
            {"section": sec, "verdict": a.get("verdict"), "p_value": a.get("p_value"),
             "not_followed": [_bands_text(pos, bands) for pos, bands
                              in (a.get("discrepancy_bands") or {}).items() if bands]}
            for sec, a in (adequacy.get("sections") or {}).items()]}
    if doc.get("holdout"):
        out["validation"] = list(validation_lines(doc))
    post = doc.get("posterior") or {}
    if post:
        emu = post.get("emulator") or {}
        out["posterior"] = {"sampler": post.get("sampler"), "draws": post.get("draws"),
                            "emulator_max_error_db": emu.get("max_error_db")}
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
