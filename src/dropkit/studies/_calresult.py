"""The result of a calibration: both stages, the joint posterior, and the ``--json`` summary.

Split from :mod:`dropkit.studies._fit` (the stage fit) so each module keeps one subject: this one
assembles what ``dropkit calibrate --json`` prints and ``<stem>.calibration.json`` holds.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from dropkit.studies._fit import StageResult, _num
from dropkit.studies._posterior import Posterior


@dataclass(frozen=True)
class CalibrationResult:
    """Both stages, the fixed values, and before/after agreement (``to_dict`` = ``--json``)."""

    stages: tuple[StageResult, ...]
    fixed: Mapping[str, float]
    rms_db: Mapping[str, Mapping[str, Mapping[str, float]]]
    runtime_s: float
    out: str | None = None
    #: the joint posterior of both stages (None: the stage fits only, each conditional on the
    #: one before)
    posterior: Posterior | None = None

    @property
    def values(self) -> dict[str, float]:
        """The calibrated values: the joint posterior's medians, else the stage optima."""
        out: dict[str, float] = {}
        for s in self.stages:
            out.update(s.values)
        if self.posterior is not None:
            out.update(self.posterior.values)
        return out

    @property
    def n_evaluations(self) -> int:
        """Section simulations made: every stage fit (refits included) and the posterior's."""
        return sum(s.n_evaluations for s in self.stages) + (
            self.posterior.n_evaluations if self.posterior is not None else 0)

    def to_dict(self) -> dict[str, Any]:
        keys: list[str] = []
        params: dict[str, Any] = {}
        blocks, conds, loo = [], {}, {}
        for s in self.stages:
            for e in s.estimates:
                params[e.key] = e.to_dict() | {"stage": s.name}
            keys.extend(e.key for e in s.estimates)
            blocks.append(s.correlation)
            conds[s.name] = _num(s.condition_number)
            loo[s.name] = s.leave_one_out
        n = len(keys)
        corr = np.full((n, n), np.nan)
        k = 0
        for b in blocks:  # stages are fitted separately: cross-stage correlation is not estimated
            m = b.shape[0]
            corr[k:k + m, k:k + m] = b
            k += m
        doc = {
            "params": params,
            "fixed": dict(self.fixed),
            "correlation": {"keys": keys,
                            "matrix": [[_num(v) for v in row] for row in corr]},
            "condition_number": max((c for c in conds.values() if c is not None),
                                    default=None),
            "condition_number_per_stage": conds,
            "trade_offs": [{"keys": [a, b], "correlation": c} for s in self.stages
                           for a, b, c in s.trade_offs],
            "rms_db": {k: {s: dict(p) for s, p in v.items()} for k, v in self.rms_db.items()},
            "chi2": {s.name: {"before": s.chi2_before, "after": s.chi2_after,
                              "n_residuals": s.n_residuals} for s in self.stages},
            "starts": {s.name: list(s.starts) for s in self.stages},
            "leave_one_out": loo,
            "n_evaluations": self.n_evaluations,
            "runtime_s": self.runtime_s,
            "out": self.out,
        }
        if self.posterior is None:
            return doc
        post = self.posterior.to_dict()
        for key, p in post.pop("params").items():
            params[key] = params.get(key, {}) | p
        doc["correlation"] = post.pop("correlation")
        doc["condition_number"] = post["identifiability"]["condition_number"]
        doc["trade_offs"] = post["identifiability"]["trade_offs"]
        return doc | post
