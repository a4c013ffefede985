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


def calibration_summary(result: CalibrationResult) -> list[Any]:
    """What ``dropkit calibrate`` prints (:class:`dropkit.tables.Table` and lines): the estimates
    with their 95 % intervals and verdicts (the joint posterior's when there is one), trade-offs,
    χ² and conditioning per stage, the discrepancy, the adequacy and predictive checks, and the
    rms level error before and after."""
    from dropkit.tables import Col, Table

    doc = result.to_dict()
    rows = []
    for s in result.stages:
        for e in s.estimates:
            p = doc["params"][e.key]
            verdict = p["verdict"] + (f"; {p['model_form']}" if p.get("model_form") else "")
            rows.append([s.name, e.key, e.unit, f"{e.initial:.4g}", f"{p['value']:.4g}",
                         f"{p['low_95']:.3g} – {p['high_95']:.3g}", verdict])
    out: list[Any] = [Table(
        "calibrated parameters" + (" (joint posterior of both stages)" if result.posterior
                                   else ""),
        ["stage", Col("parameter", no_wrap=True), "unit", "shipped", "calibrated",
         "95 % interval", "verdict"], rows)]
    out += [f"{a} and {b} trade off (correlation {c:+.2f})"
            for a, b, c in ((t["keys"][0], t["keys"][1], t["correlation"])
                            for t in doc["trade_offs"])]
    for s in result.stages:
        out.append(f"{s.name}: chi2 {s.chi2_before:.1f} -> {s.chi2_after:.1f} over "
                   f"{s.n_residuals} residuals; condition number {s.condition_number:.3g}")
    post = result.posterior
    if post is not None:
        for sec, d in post.discrepancy["sections"].items():
            out.append(f"discrepancy {sec}: {_discrepancy_text(d)}")
        out.append(f"adequacy: {post.adequacy['verdict']}")
        for line in _validation_lines(post.holdout):
            out.append(line)
    for when in ("before", "after"):
        parts = [f"{sec} " + ", ".join(f"{p} {v:.2f}" for p, v in pos.items())
                 for sec, pos in result.rms_db[when].items()]
        out.append(f"rms dB {when}: " + "; ".join(parts))
    out.append("Agreement on the drops used for the fit is not validation: hold drops out "
               "(--holdout) or check a second campaign.")
    return out


def _discrepancy_text(d: Mapping[str, Any]) -> str:
    """``sigma 0.59 dB (0.41-1.23), correlation 2.85 octaves, between positions 0.40``."""
    def num(v: float | None) -> str:
        return "inf" if v is None else f"{v:.2f}"

    if not d["sigma_db"]:
        return f"none detected (sigma < {num(d['sigma_high_db'])} dB)"
    text = (f"sigma {num(d['sigma_db'])} dB ({num(d['sigma_low_db'])}-{num(d['sigma_high_db'])})"
            f", correlation {num(d['correlation_octaves'])} octaves")
    if d["position_correlation"] is not None:
        text += f", between positions {num(d['position_correlation'])}"
    return text


def _validation_lines(holdout: Mapping[str, Any]) -> list[str]:
    level = 100 * holdout.get("level", 0.9)
    out = []
    for what, name in (("fitted", "fitted drops (agreement)"),
                       ("held_out", "held-out drops (prediction)")):
        b = holdout.get(what)
        if b and b.get("n"):
            out.append(f"{name}: {100 * b['share']:.0f} % of {b['n']} band levels inside the "
                       f"{level:.0f} % predictive band")
    return out
