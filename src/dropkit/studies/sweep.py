"""Design sweeps: one or two parameters on a grid, a deterministic pair of drops per point.

Per point: the full IL per band and position, the named metrics
(:class:`~dropkit.studies.spec.Metric`) per position, the bounce, and whether the point meets the
target. The design chart is drawn by :mod:`dropkit.studies.chart`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dropkit.errors import StudyOptionError
from dropkit.studies._run import StudyRun
from dropkit.studies.montecarlo import positions_of
from dropkit.studies.spec import SECTIONS, SweepSpec
from dropkit.tables import Col, Table


@dataclass(frozen=True)
class SweepResult:
    """Result of :func:`run_sweep`; ``to_dict()`` is ``dropkit sweep --json``.

    Attributes
    ----------
    run : StudyRun
        The stored sweep (:class:`dropkit.studies._run.StudyRun`): one row per grid point.
    spec : SweepSpec
        Its spec.
    bands : list of dict
        The study's bands (``nominal_hz``, ``centre_hz``, Hz; IEC 61260-1 one-third octaves).
    positions : list of str
        Positions with an IL column.

    Examples
    --------
    Two grid points computed in this process (a sweep normally runs on Dask,
    :func:`run_sweep`) and summarised:

    >>> import pyarrow as pa
    >>> from dropkit.sim import load_params
    >>> from dropkit.studies import SweepSpec, parse_range, parse_target
    >>> from dropkit.studies._run import StudyRun
    >>> from dropkit.studies.sweep import result_of
    >>> from dropkit.studies._tasks import sim_meta, sweep_chunk
    >>> spec = SweepSpec(params=(parse_range("mat.bedding_modulus_n_m3=2e7:8e7:2"),),
    ...                  target=parse_target("il_min:63:63>=5"))
    >>> rows, compute_s = sweep_chunk([0, 1], spec=spec, params=load_params(None))
    >>> run = StudyRun("example", None, pa.Table.from_pylist(rows), sim_meta(spec),
    ...                computed=2, resumed=0, runtime_s=compute_s, compute_s=compute_s,
    ...                workers=1)
    >>> res = result_of(run, spec)
    >>> res.column("param_mat.bedding_modulus_n_m3").tolist()  # N/m³
    [20000000.0, 80000000.0]
    >>> res.metric("il_min:63:63", "rail").shape, res.meets("rail").shape  # IL in dB
    ((2,), (2,))
    >>> table = res.summary()[0]
    >>> table.title, len(table.rows)
    ('sweep example at rail (target il_min:63:63>=5)', 2)
    """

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
    from dropkit.studies._tasks import point_overrides
    from dropkit.studies.kind import load_base_params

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


def run_sweep(spec: SweepSpec, *, store: str | Path, params_file: str | Path | None = None,
              **engine: Any) -> SweepResult:
    """Run (or find) a sweep: :func:`dropkit.studies.kind.run_kind` of the ``sweep`` kind.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    store, params_file, **engine
        As :func:`dropkit.studies.kind.run_kind`.

    Returns
    -------
    SweepResult
        IL, metrics and target per grid point.

    Raises
    ------
    StudyOptionError
        A swept key that is not a numeric parameter, a range end the parameter set refuses,
        or an unknown position; checked before any cluster starts.

    Examples
    --------
    A range end the parameter set refuses is one line before any cluster starts, and nothing
    is written to the store (a stored sweep is found by its id and returned without computing,
    as :func:`dropkit.studies.kind.run_kind` shows):

    >>> import os
    >>> import tempfile
    >>> from dropkit.studies import SweepSpec, parse_range, run_sweep
    >>> spec = SweepSpec(params=(parse_range("pad.stiffness_n_m=-1:1e8:2"),))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     try:
    ...         run_sweep(spec, store=d)
    ...     except Exception as exc:
    ...         print(type(exc).__name__, str(exc), os.listdir(d))
    ModelError parameter pad.stiffness_n_m: must be in [0.001, 1e+18] N/m, got -1.0 []
    """
    from dropkit.studies.kind import KINDS, run_kind

    result = run_kind(KINDS["sweep"], spec, store=store, params_file=params_file, **engine)
    assert isinstance(result, SweepResult)
    return result


def result_of(run: StudyRun, spec: SweepSpec) -> SweepResult:
    """The summary of a stored sweep."""
    return SweepResult(run=run, spec=spec, bands=run.meta["bands"],
                       positions=positions_of(run.table))
