"""Which parameter controls which band: Sobol indices of the band levels and the IL
(``dropkit sensitivity``; the kind ``sensitivity``).

The parameters vary independently over their ranges (uniform, or log-uniform with ``:log``:
uniform in ln x). The design is Saltelli's (Saltelli 2002, "Making best use of model
evaluations to compute sensitivity indices", CPC 145; Saltelli et al. 2010, CPC 181, Table 2)
on a scrambled Sobol' sequence, ``N (D + 2)`` samples for D parameters and a base sample N
(:func:`SALib.sample.sobol.sample` with ``calc_second_order=False``; N a power of 2 keeps the
sequence's balance). Every sample is one deterministic drop per section, simulated and
analysed as a sweep point (:mod:`dropkit.studies._tasks`).

Per output (the IL and each section's level, per position and band) the first-order index
``S1`` (the share of the output's variance explained by one parameter alone) and the total
index ``ST`` (its share with all its interactions), with bootstrap 95 % intervals: SALib's
estimators (Saltelli et al. 2010, eq. (b) of Table 2 for S1 and Jansen 1999 for ST) and
bootstrap (:func:`sobol_indices`). A parameter that does not act on an output has S1 = ST = 0
exactly (every pair of its rows gives the same value); an output that does not vary at all has
no indices (``None``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from dropkit.errors import StudyOptionError
from dropkit.options import parse_span
from dropkit.studies.spec import SECTIONS, SimulatedSpec, check_n_seed
from dropkit.tables import Col, Table

#: the outputs whose indices are computed: the IL and each section's levels
OUTPUTS = ("il", *SECTIONS)
#: bootstrap resamples of the intervals (SALib's default, ``num_resamples``)
RESAMPLES = 100
#: the positions the summary prints and the chart draws (all positions are in ``--json``)
PRINTED_POSITIONS = ("rail", "sleeper", "ballast")


@dataclass(frozen=True)
class Factor:
    """A varied parameter: ``key`` uniform on [``low``, ``high``] (log-uniform with ``log``),
    in the key's unit."""

    key: str
    low: float
    high: float
    log: bool = True

    @property
    def label(self) -> str:
        return f"{self.key}={self.low:g}:{self.high:g}" + (":log" if self.log else "")


def parse_factor(text: str, params: Any = None) -> Factor:
    """Parse one ``--param`` value: ``KEY=LOW:HIGH[:log|:lin]``, or ``KEY`` alone for the
    calibration's default range of the key (log-uniform; needs ``params``, the parameter set).

    Raises
    ------
    StudyOptionError
        Setting ``params``: malformed, LOW >= HIGH, a log range with LOW <= 0, or a bare key
        without a default range.

    Examples
    --------
    >>> from dropkit.studies._sensitivity import parse_factor
    >>> parse_factor("pad.stiffness_n_m=4e7:2e8")
    Factor(key='pad.stiffness_n_m', low=40000000.0, high=200000000.0, log=True)
    >>> parse_factor("drop.height_m=0.02:0.06:lin").log
    False
    >>> parse_factor("pad.stiffness_n_m=2e8:4e7")
    Traceback (most recent call last):
    ...
    dropkit.errors.StudyOptionError: params 'pad.stiffness_n_m=2e8:4e7': need LOW < HIGH
    """
    form = "section.key=LOW:HIGH[:log|:lin] or section.key"
    if "=" not in text:
        from dropkit.studies._calibration_stack import default_bounds

        key = text.strip()
        bounds = None if params is None else default_bounds(key, params)
        if bounds is None:
            raise StudyOptionError("params", f" {text!r}: no default range; give "
                                             f"{key}=LOW:HIGH")
        return Factor(key, float(bounds[0]), float(bounds[1]), True)
    log = True
    body = text
    for spacing in (":log", ":lin"):
        if text.endswith(spacing):
            body, log = text[:-len(spacing)], spacing == ":log"
    s = parse_span(body, setting="params", points="none", dotted=True, form=form,
                   error=StudyOptionError)
    if not s.low < s.high:
        raise StudyOptionError("params", f" {text!r}: need LOW < HIGH")
    if log and s.low <= 0:
        raise StudyOptionError("params", f" {text!r}: a log range needs LOW > 0 (or :lin)")
    return Factor(s.key, s.low, s.high, log)


@dataclass(frozen=True)
class SensitivitySpec(SimulatedSpec):
    """A Sobol sensitivity study (module docstring).

    Attributes
    ----------
    factors : tuple of Factor
        The varied parameters (at least two), in the given order.
    base_n : int
        Saltelli base sample N; the study has ``N (D + 2)`` samples.
    seed : int
        Seed of the scrambling of the Sobol' sequence and of the bootstrap.

    and the fields of :class:`~dropkit.studies.spec.SimulatedSpec` (``overrides``, ``sim``).

    Examples
    --------
    >>> from dropkit.studies._sensitivity import SensitivitySpec, parse_factor
    >>> spec = SensitivitySpec(factors=(parse_factor("pad.stiffness_n_m=4e7:2e8"),
    ...                                 parse_factor("mat.bedding_modulus_n_m3=1e7:1.5e8")),
    ...                        base_n=8)
    >>> spec.n, spec.design().shape     # N (D + 2) samples × D values
    (32, (32, 2))
    >>> bool((spec.design()[:, 0] >= 4e7).all() and (spec.design()[:, 0] <= 2e8).all())
    True
    """

    factors: tuple[Factor, ...]
    base_n: int = 64
    seed: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_n_seed(self.base_n, self.seed)
        keys = [f.key for f in self.factors]
        if len(keys) < 2:
            raise StudyOptionError("params", f": Sobol indices need at least two parameters, "
                                             f"got {len(keys)}")
        if len(set(keys)) != len(keys):
            raise StudyOptionError("params", f": a key is given twice ({', '.join(keys)})")

    @property
    def n(self) -> int:
        """Number of samples, ``N (D + 2)``."""
        return self.base_n * (len(self.factors) + 2)

    def problem(self) -> dict[str, Any]:
        """SALib's problem: names and bounds (in ln x for a log range)."""
        return {"num_vars": len(self.factors), "names": [f.key for f in self.factors],
                "bounds": [[math.log(f.low), math.log(f.high)] if f.log else [f.low, f.high]
                           for f in self.factors]}

    def design(self) -> np.ndarray:
        """The parameter values of every sample, samples × factors, in the keys' units."""
        return _design(self).copy()

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "sensitivity",
                "factors": [{"key": f.key, "low": f.low, "high": f.high, "log": f.log}
                            for f in self.factors],
                "base_n": self.base_n, "n": self.n, "seed": self.seed,
                "overrides": dict(self.overrides),
                "sim": {k: getattr(self.sim, k) for k in self.sim.__dataclass_fields__}}


@lru_cache(maxsize=8)
def _design(spec: SensitivitySpec) -> np.ndarray:
    import warnings

    from SALib.sample import sobol

    with warnings.catch_warnings():  # a base N that is not a power of 2: SALib warns, still fine
        warnings.simplefilter("ignore")
        x = sobol.sample(spec.problem(), spec.base_n, calc_second_order=False, seed=spec.seed)
    for j, f in enumerate(spec.factors):
        if f.log:
            x[:, j] = np.exp(x[:, j])
    return x


def sobol_indices(problem: dict[str, Any], y: np.ndarray, *, seed: int = 0
                  ) -> list[dict[str, np.ndarray] | None]:
    """First-order and total Sobol indices of each output column of ``y`` (samples of the
    Saltelli design of ``problem`` × outputs; one column or a 1-D array for one output), with
    their bootstrap 95 % half-widths; None for an output that does not vary or is not finite.

    SALib's estimators (:func:`SALib.analyze.sobol.first_order`, ``total_order``: Saltelli
    et al. 2010, Jansen 1999) and its bootstrap (:func:`SALib.analyze.sobol.analyze`: the
    same resampled rows for every index, half-width ``z₀.₉₇₅ · sd``), applied to every output
    column at once instead of one :func:`~SALib.analyze.sobol.analyze` call per output
    (dropkit choice: ~100 bands × positions × sections per study; the values are SALib's,
    tested below against the closed form).

    Examples
    --------
    The Ishigami function, whose indices are known in closed form (Ishigami & Homma 1990;
    Saltelli et al. 2008, "Global sensitivity analysis: the primer", §4.6):
    S1 = (0.314, 0.442, 0), ST = (0.558, 0.442, 0.244).

    >>> import numpy as np
    >>> from SALib.sample import sobol
    >>> from SALib.test_functions import Ishigami
    >>> from dropkit.studies._sensitivity import sobol_indices
    >>> problem = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-np.pi, np.pi]] * 3}
    >>> x = sobol.sample(problem, 1024, calc_second_order=False, seed=1)
    >>> [s] = sobol_indices(problem, Ishigami.evaluate(x))
    >>> s["ST"].round(1).tolist()
    [0.6, 0.4, 0.2]
    """
    from SALib.analyze.sobol import first_order, total_order
    from scipy.stats import norm

    y = np.asarray(y, dtype=float)
    y = y[:, None] if y.ndim == 1 else y
    d = int(problem["num_vars"])
    step = d + 2
    if y.shape[0] % step:
        raise StudyOptionError("base_n", f": {y.shape[0]} samples are not N ({d} + 2)")
    n = y.shape[0] // step
    ok = np.all(np.isfinite(y), axis=0) & (np.ptp(np.where(np.isfinite(y), y, 0), axis=0) > 0)
    out: list[dict[str, np.ndarray] | None] = [None] * y.shape[1]
    if not ok.any():
        return out
    z = y[:, ok]
    z = (z - z.mean(axis=0)) / z.std(axis=0)
    a, b = z[0::step], z[step - 1::step]
    r = np.random.default_rng(seed).integers(n, size=(n, RESAMPLES))
    zq = float(norm.ppf(0.975))
    res = {k: np.empty((d, z.shape[1])) for k in ("S1", "S1_conf", "ST", "ST_conf")}
    for j in range(d):
        ab = z[j + 1::step]
        res["S1"][j] = first_order(a, ab, b)
        res["ST"][j] = total_order(a, ab, b)
        res["S1_conf"][j] = zq * first_order(a[r], ab[r], b[r]).std(axis=0, ddof=1)
        res["ST_conf"][j] = zq * total_order(a[r], ab[r], b[r]).std(axis=0, ddof=1)
    for c, col in enumerate(np.flatnonzero(ok)):
        out[col] = {k: v[:, c] for k, v in res.items()}
    return out


def sensitivity_chunk(indices: Sequence[int], *, spec: SensitivitySpec, params: Any
                      ) -> tuple[list[dict[str, Any]], float]:
    """Samples ``indices`` of the design: rows (``param_{key}``, the sweep point's columns
    without metrics) and the compute time, s."""
    from dropkit.studies._tasks import _params_with, point_overrides, simulate_pair

    t0 = time.perf_counter()
    x = _design(spec)
    rows = []
    for i in indices:
        point = point_overrides(params, {f.key: float(v)
                                         for f, v in zip(spec.factors, x[int(i)], strict=True)})
        row = simulate_pair(dict.fromkeys(SECTIONS, _params_with(params, point)), spec.sim)
        row.pop("_bands")
        rows.append({"sample": int(i), **{f"param_{k}": float(v) for k, v in point.items()},
                     **row})
    return rows, time.perf_counter() - t0


def prepare(spec: SensitivitySpec, params_file: str | Path | None) -> Any:
    """The base parameter set; both ends of every range are checked before a cluster
    starts."""
    from dropkit.sim import load_params
    from dropkit.studies._tasks import point_overrides
    from dropkit.studies.kind import load_base_params

    params = load_base_params(spec, params_file)
    for f in spec.factors:
        for v in (f.low, f.high):
            load_params(params_file, overrides={**dict(spec.overrides),
                                                **point_overrides(params, {f.key: v})})
    return params


@dataclass(frozen=True)
class SensitivityResult:
    """Sobol indices of a stored sensitivity study; ``to_dict()`` is ``dropkit sensitivity
    --json``.

    Attributes
    ----------
    run : StudyRun
        The stored study.
    spec : SensitivitySpec
        Its spec.
    bands : list of dict
        The study's bands (``nominal_hz``, ``centre_hz``, Hz).
    indices : dict
        ``{output: {position: {key: {"S1", "S1_conf", "ST", "ST_conf"}}}}`` per band (lists;
        ``None`` where the output does not vary); outputs :data:`OUTPUTS`.
    """

    run: Any
    spec: SensitivitySpec
    bands: list[dict[str, float]]
    indices: dict[str, dict[str, dict[str, dict[str, list[float | None]]]]]

    def dominant(self, position: str, output: str = "il") -> list[str | None]:
        """Per band the key of the largest total index at ``position`` (None: no indices)."""
        d = self.indices[output][position]
        out: list[str | None] = []
        for b in range(len(self.bands)):
            st = {k: v["ST"][b] for k, v in d.items() if v["ST"][b] is not None}
            out.append(max(st, key=lambda k: st[k]) if st else None)
        return out

    def summary(self) -> list[Table | str]:
        """The study line, and per printed position the total (first-order) index of each key
        per band of the IL."""
        r, spec = self.run, self.spec
        how = "already stored" if r.computed == 0 else f"{r.computed} samples computed"
        out: list[Table | str] = [
            f"study {r.study_id}: sensitivity, N = {spec.base_n}, {len(spec.factors)} "
            f"parameters, n = {spec.n} ({how}; {r.runtime_s:.1f} s on {r.workers} workers)"]
        keys = [f.key for f in spec.factors]

        def cell(v: dict[str, list[float | None]], b: int) -> str:
            st, s1 = v["ST"][b], v["S1"][b]
            return "–" if st is None or s1 is None else f"{st:.2f} ({s1:.2f})"

        for p in PRINTED_POSITIONS:
            d = self.indices["il"].get(p)
            if d is None:
                continue
            out.append(Table(f"Sobol total (first-order) index of the IL at {p}",
                             ["band [Hz]", *(Col(k, True) for k in keys)],
                             [[f"{bd['nominal_hz']:g}", *(cell(d[k], b) for k in keys)]
                              for b, bd in enumerate(self.bands)]))
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"study_id": self.run.study_id, "kind": "sensitivity", "n": self.spec.n,
                "base_n": self.spec.base_n, "spec": self.spec.to_dict(),
                "bands": [{"nominal_hz": b["nominal_hz"], "centre_hz": b["centre_hz"]}
                          for b in self.bands],
                "params": [{"key": f.key, "low": f.low, "high": f.high, "log": f.log}
                           for f in self.spec.factors],
                "indices": self.indices, "runtime_s": self.run.runtime_s,
                "workers": self.run.workers}


def indices_of(table: Any, spec: SensitivitySpec) -> dict[str, Any]:
    """The indices of every output, position and band of a stored study's table (sorted by
    sample, as stored)."""
    from dropkit.studies.montecarlo import _matrix, positions_of

    problem = spec.problem()
    keys = [f.key for f in spec.factors]
    out: dict[str, Any] = {}
    for o in OUTPUTS:
        out[o] = {}
        for p in positions_of(table):
            y = _matrix(table, f"il_{p}_db" if o == "il" else f"{o}_{p}_level_db")
            per = sobol_indices(problem, y, seed=spec.seed)
            out[o][p] = {k: {q: [None if s is None else float(s[q][j]) for s in per]
                             for q in ("S1", "S1_conf", "ST", "ST_conf")}
                         for j, k in enumerate(keys)}
    return out


def result_of(run: Any, spec: SensitivitySpec) -> SensitivityResult:
    """The summary of a stored sensitivity study."""
    return SensitivityResult(run=run, spec=spec, bands=run.meta["bands"],
                             indices=indices_of(run.table, spec))
