"""Design sweeps: one or two parameters on a grid, a deterministic pair of drops per point.

Per point: the full IL per band and position, the named metrics
(:class:`~dropkit.studies.spec.Metric`) per position, the bounce, and whether the point meets the
target. The design chart is drawn by :mod:`dropkit.studies.chart`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dropkit.errors import StudyOptionError
from dropkit.studies.montecarlo import positions_of
from dropkit.studies.run import StudyRun, run_study
from dropkit.studies.spec import SECTIONS, SweepSpec
from dropkit.tables import Col, Table


@dataclass(frozen=True)
class SweepResult:
    """Result of :func:`run_sweep`; ``to_dict()`` is ``dropkit sweep --json``."""

    run: StudyRun
    spec: SweepSpec
    bands: list[dict[str, float]]
    positions: list[str]

    def column(self, name: str) -> np.ndarray:
        """A column of the stored table as an array (points × … )."""
        return np.asarray(self.run.table.column(name).to_pylist(), dtype=float)

    def metric(self, name: str, position: str) -> np.ndarray:
        """Metric values per point (grid order), reshaped to the grid (n1[, n2])."""
        return self.column(f"{name}@{position}").reshape([p.n for p in self.spec.params])

    def meets(self, position: str) -> np.ndarray | None:
        """Per point whether the target is met at ``position`` (grid shape), or None."""
        t = self.spec.target
        return None if t is None else t.met(self.metric(t.metric.name, position))

    def summary(self) -> list[Table]:
        """What ``dropkit sweep`` prints: the metrics of every grid point at ``spec.position``
        and whether each meets the target."""
        spec, d = self.spec, self.to_dict()
        pos, met = spec.position, d["target"]["met"] if d["target"] else None
        rows = []
        for i, pt in enumerate(d["points"]):
            cells = [f"{pt['params'][p.key]:.4g}" for p in spec.params]
            cells += ["–" if (v := pt["metrics"][pos][m.name]) is None else f"{v:.2f}"
                      for m in spec.metrics]
            rows.append(cells if met is None else [*cells, "yes" if met[i] else "no"])
        return [Table(f"sweep {d['study_id']} at {pos}"
                      + ("" if spec.target is None else f" (target {spec.target.text})"),
                      [*(Col(p.key, True) for p in spec.params),
                       *(Col(f"{m.name} [{m.unit}]", True) for m in spec.metrics),
                       *(["meets"] if spec.target is not None else [])], rows)]

    def to_dict(self) -> dict[str, Any]:
        spec = self.spec
        pts = []
        for i in range(spec.n):
            pts.append({
                "params": {p.key: self.column(f"param_{p.key}")[i] for p in spec.params},
                "il_db": {p: self.column(f"il_{p}_db")[i].tolist() for p in self.positions},
                "metrics": {p: {m.name: _num(self.column(f"{m.name}@{p}")[i])
                                for m in spec.metrics} for p in self.positions},
                "bounce_mm": {s: float(self.column(f"{s}_bounce_mm")[i]) for s in SECTIONS},
            })
        target = None
        if spec.target is not None:
            target = {"target": spec.target.text, "position": spec.position,
                      "met": [bool(x) for x in np.ravel(self.meets(spec.position))]}
        return {
            "study_id": self.run.study_id,
            "n": spec.n,
            "spec": spec.to_dict(),
            "bands": [{"nominal_hz": b["nominal_hz"], "centre_hz": b["centre_hz"]}
                      for b in self.bands],
            "params": [{"key": p.key, "values": p.values().tolist(), "log": p.log}
                       for p in spec.params],
            "points": pts,
            "target": target,
            "runtime_s": self.run.runtime_s,
            "workers": self.run.workers,
        }


def _num(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def check_params(spec: SweepSpec, params_file: str | Path | None) -> Any:
    """The base parameter set; every swept key and both ends of its range are checked."""
    from dropkit.sim import load_params
    from dropkit.studies.kind import load_base_params
    from dropkit.studies.tasks import point_overrides

    params = load_base_params(spec, params_file)
    base = dict(spec.overrides)
    d = params.to_dict()
    for p in spec.params:
        sec, _, name = p.key.partition(".")
        v = d.get(sec, {}).get(name, "missing")
        if v != "missing" and v is not None and (
                isinstance(v, bool) or not isinstance(v, int | float)):
            raise StudyOptionError("params", f" {p.key}: not a numeric parameter ({v!r})")
        for x in (p.low, p.high):
            load_params(params_file, overrides={**base, **point_overrides(params, {p.key: x})})
    if spec.position not in ("rail", "sleeper", "ballast"):
        raise StudyOptionError("position", f" {spec.position!r}: must be rail, sleeper or "
                               "ballast")
    return params


def run_sweep(
    spec: SweepSpec,
    *,
    store: str | Path,
    params_file: str | Path | None = None,
    on_client: Callable[[Any], None] | None = None,
    **engine: Any,
) -> SweepResult:
    """Run (or find) a sweep; ``engine`` as :func:`dropkit.studies.run.run_study`."""
    from dropkit.studies.tasks import sim_meta, sweep_chunk

    params = check_params(spec, params_file)
    run = run_study(spec, params, chunk_fn=sweep_chunk, store=store, on_client=on_client,
                    meta=sim_meta(spec), **engine)
    return result_of(run, spec)


def result_of(run: StudyRun, spec: SweepSpec) -> SweepResult:
    """The summary of a stored sweep."""
    return SweepResult(run=run, spec=spec, bands=run.meta["bands"],
                       positions=positions_of(run.table))
