"""A calibration set with posterior samples, as ``dropkit calibrate`` writes it: the parameter
files and summary by the calibration's own writer, the samples by the contract of
:func:`dropkit.store._paramfiles.posterior_path_of` (one float64 column per calibration key,
``log_posterior``; metadata ``dropkit.calibration_set`` and ``dropkit.campaign``)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from dropkit.store._paramfiles import SET_LINE, posterior_path_of, summary_path_of
from dropkit.studies._calresult import CalibrationResult
from dropkit.studies._calset import write_calibrated_params
from dropkit.studies._fit import ParameterEstimate, StageResult


def _stage(values: Mapping[str, float]) -> StageResult:
    est = tuple(ParameterEstimate(key=k, unit="", initial=v, value=v, low_68=v, high_68=v,
                                  low_95=v, high_95=v, se_log=0.1, spread_factor=1.1,
                                  at_bound=False, profile_flat=False, verdict="well determined")
                for k, v in values.items())
    n = len(est)
    return StageResult(name="treated", section="mat", estimates=est, correlation=np.eye(n),
                       condition_number=1.0, trade_offs=(), chi2_before=0.0, chi2_after=0.0,
                       n_residuals=0, starts=(), leave_one_out={}, n_evaluations=0)


def write_posterior_set(out: Path, values: Mapping[str, float], draws: np.ndarray, *,
                        campaign: str = "site-a", discrepancy: Mapping[str, float] | None = None,
                        fixed: Mapping[str, float] | None = None) -> Path:
    """Write ``out`` (p.toml), its twin, summary (with ``discrepancy``) and posterior samples
    (``draws``: draws × keys of ``values``, SI); returns ``out``."""
    result = CalibrationResult(stages=(_stage(values),), fixed=dict(fixed or {}),
                               rms_db={"before": {}, "after": {}}, runtime_s=0.0)
    write_calibrated_params(result, out, params_path=None, header={"campaign": campaign})
    if discrepancy is not None:
        summary = summary_path_of(out)
        doc = json.loads(summary.read_text(encoding="utf-8"))
        # the calibration's shape: one entry per measured section, naming its stage (role)
        doc["discrepancy"] = {"estimated": "per section (rows: its positions)", "sections": {
            "nomat": {**discrepancy, "stage": "reference"},
            "mat": {**discrepancy, "stage": "treated"}}}
        summary.write_text(json.dumps(doc), encoding="utf-8")
    set_id = next(line[len(SET_LINE):].strip() for line in out.read_text().splitlines()
                  if line.startswith(SET_LINE))
    d = np.asarray(draws, dtype=np.float64)
    cols = {k: pa.array(d[:, i]) for i, k in enumerate(values)}
    cols["log_posterior"] = pa.array(-0.5 * np.arange(d.shape[0], dtype=np.float64))
    table = pa.table(cols).replace_schema_metadata(
        {"dropkit.calibration_set": set_id, "dropkit.campaign": campaign})
    pq.write_table(table, posterior_path_of(out))
    return out
