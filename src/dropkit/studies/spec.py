"""What a study is: the frozen, hashable specification of a Monte Carlo or a sweep, and the
parsers of its pieces (``covs``, ``params``, ``metrics``, ``target``; the grammar of
:mod:`dropkit.options`). A refused value is a :class:`~dropkit.errors.StudyOptionError` naming
the spec's field; the CLI renames it to its flag.

A study's id is the SHA-256 of its canonical JSON (the spec and the hash of the base parameter
set), so running the same study twice finds the stored one. The dropkit version is kept in the
catalog row, not in the id.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from dropkit.errors import StudyError, StudyOptionError  # noqa: F401 - StudyError re-exported
from dropkit.options import parse_number, parse_span, split_pair
from dropkit.studies._metrics import (  # noqa: F401 - re-exported: a sweep spec's parts
    BAND_METRICS,
    SCALAR_METRICS,
    Metric,
    Target,
    parse_metric,
    parse_target,
)

#: record length of a study drop, s: the DSP's default event window (0.05 s pre-trigger + 1.0 s)
#: after the 0.1 s pre-trigger, plus 0.2 s margin (as ``dropkit simulate``)
DEFAULT_DURATION_S = 1.3
#: record time before the first contact, s (as ``dropkit simulate``)
DEFAULT_PRE_TRIGGER_S = 0.1
#: event window of the band levels, s (dropkit.dsp._window defaults, as ``dropkit il``)
DEFAULT_WINDOW_PRE_S = 0.05
DEFAULT_WINDOW_LENGTH_S = 1.0
#: largest coefficient of variation of a ``--cov`` factor (dropkit choice: at CoV 10 the mean-one
#: log-normal's median is already 1/√101 ≈ 0.1, so most supports are ten times softer and the
#: mean rests on rare stiff ones; far beyond, σ² = ln(1 + CoV²) overflows and the factors are NaN)
MAX_COV = 10.0
#: the two simulated sections of a study: without and with the ballast mat
SECTIONS = ("reference", "treated")
#: default summary metrics of a sweep (the design questions of a mat: the gain in the 40–125 Hz
#: band where the paper's mat works, the loss below 40 Hz around the mat resonance, the bounce)
DEFAULT_METRICS = ("il_max:40:125", "il_mean:40:125", "il_min:1:40", "bounce_mm")


@dataclass(frozen=True)
class SimSettings:
    """How each drop is simulated and analysed (same for every sample of a study).

    Attributes
    ----------
    duration_s, pre_trigger_s : float
        Record length and time before the first contact, s (:func:`dropkit.sim.simulate_drop`).
    window_pre_s, window_length_s : float
        Event window of the band levels, s (:class:`dropkit.dsp._window.WindowSpec`).
    method : str
        Band method (``"fft"`` or ``"filterbank"``, :mod:`dropkit.dsp._levels`).

    Raises
    ------
    StudyOptionError
        Not ``duration_s > pre_trigger_s >= 0``, or not ``window_length_s > window_pre_s > 0``.

    Examples
    --------
    >>> from dropkit.studies import SimSettings
    >>> s = SimSettings()
    >>> s.duration_s, s.pre_trigger_s, s.window_pre_s, s.window_length_s, s.method
    (1.3, 0.1, 0.05, 1.0, 'fft')
    >>> SimSettings(duration_s=0.05)
    Traceback (most recent call last):
    ...
    dropkit.errors.StudyOptionError: duration_s 0.05: need duration > pre-trigger (0.1 s) >= 0
    """

    duration_s: float = DEFAULT_DURATION_S
    pre_trigger_s: float = DEFAULT_PRE_TRIGGER_S
    window_pre_s: float = DEFAULT_WINDOW_PRE_S
    window_length_s: float = DEFAULT_WINDOW_LENGTH_S
    method: str = "fft"

    def __post_init__(self) -> None:
        if not self.duration_s > self.pre_trigger_s >= 0:
            raise StudyOptionError("duration_s", f" {self.duration_s:g}: need duration > "
                                   f"pre-trigger ({self.pre_trigger_s:g} s) >= 0")
        if not self.window_length_s > self.window_pre_s > 0:
            raise StudyOptionError("window_length_s", f" {self.window_length_s:g}: need window "
                                   f"length > window pre-trigger ({self.window_pre_s:g} s) > 0")


@dataclass(frozen=True)
class CovSpec:
    """Variability of one parameter: a mean-one log-normal factor with coefficient of variation
    ``cov`` (dimensionless) on ``key`` (``section.field``, e.g. ``pad.stiffness_n_m``).

    Attributes
    ----------
    key : str
        The varied parameter, ``section.field`` of the parameter set.
    cov : float
        Coefficient of variation of its factor (sd / mean, dimensionless), 0 to :data:`MAX_COV`.

    Examples
    --------
    >>> from dropkit.studies import CovSpec
    >>> c = CovSpec("pad.stiffness_n_m", 0.15)
    >>> c.key, c.cov
    ('pad.stiffness_n_m', 0.15)
    """

    key: str
    cov: float


def parse_cov(text: str) -> CovSpec:
    """Parse one ``--cov`` value, ``section.key=COV``.

    Parameters
    ----------
    text : str
        E.g. ``"pad.stiffness_n_m=0.15"`` (CoV dimensionless, 0 to :data:`MAX_COV`).

    Returns
    -------
    CovSpec

    Raises
    ------
    StudyOptionError
        Setting ``covs``: not ``section.key=COV``, not a number, negative or above
        :data:`MAX_COV`.

    Examples
    --------
    >>> from dropkit.studies import parse_cov
    >>> parse_cov("pad.stiffness_n_m=0.15")
    CovSpec(key='pad.stiffness_n_m', cov=0.15)
    >>> parse_cov("pad.stiffness_n_m=-1")
    Traceback (most recent call last):
    ...
    dropkit.errors.StudyOptionError: covs pad.stiffness_n_m=-1: the coefficient of ... >= 0
    """
    key, value = split_pair(text, setting="covs", dotted=True, error=StudyOptionError,
                            form="section.key=COV (e.g. pad.stiffness_n_m=0.15)")
    cov = parse_number(value, setting="covs", item=text, error=StudyOptionError)
    _check_cov(key, cov)
    return CovSpec(key, cov)


def _check_cov(key: str, cov: float) -> None:
    if not (cov >= 0 and math.isfinite(cov)):
        raise StudyOptionError("covs", f" {key}={cov:g}: the coefficient of variation must "
                               "be >= 0")
    if cov > MAX_COV:
        raise StudyOptionError("covs", f" {key}={cov:g}: the coefficient of variation must be "
                               f"at most {MAX_COV:g}")

@dataclass(frozen=True, kw_only=True)
class SimulatedSpec:
    """The fields every simulated study's spec shares (keyword-only; after the kind's own).

    Attributes
    ----------
    overrides : tuple of (key, value)
        ``--set`` overrides of the base parameter set (sorted: the id does not depend on the
        option order).
    sim : SimSettings
        How each drop is simulated and analysed.

    Examples
    --------
    >>> from dropkit.studies import MonteCarloSpec
    >>> MonteCarloSpec(n=2, overrides=(("pad.stiffness_n_m", "2e8"),
    ...                                ("drop.height_m", "0.05"))).overrides
    (('drop.height_m', '0.05'), ('pad.stiffness_n_m', '2e8'))
    """

    overrides: tuple[tuple[str, str], ...] = ()
    sim: SimSettings = field(default_factory=SimSettings)

    def __post_init__(self) -> None:
        object.__setattr__(self, "overrides", tuple(sorted(self.overrides)))


def check_n_seed(n: int, seed: int) -> None:
    """Refuse a sample count below one (or not an integer) and a negative seed (settings ``n``,
    ``seed``)."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise StudyOptionError("n", f" {n}: need at least one sample")
    if seed < 0:
        raise StudyOptionError("seed", f" {seed}: must be >= 0")


@dataclass(frozen=True)
class MonteCarloSpec(SimulatedSpec):
    """A Monte Carlo study of track variability (see :mod:`dropkit.studies._variability`).

    Attributes
    ----------
    n : int
        Number of samples (each one drop per section).
    seed : int
        Root seed; sample i uses ``numpy.random.SeedSequence(seed).spawn(n)[i]``.
    covs : tuple of CovSpec
        Varied parameters and their coefficients of variation.
    per_support : bool
        One factor per support (True) or one per section (False).
    hanging_fraction : float
        Probability that a support is a hanging (voided) sleeper, in [0, 1).
    hanging_factor : float
        Ballast stiffness of a hanging sleeper as a fraction of its own, in (0, 1].
    drop_height_sd_m : float
        Standard deviation of the drop height, m (normal, about the parameter set's height).
    paired : bool
        One track for both sections (True) or an independent draw per section (False).

    and the fields of :class:`SimulatedSpec` (``overrides``, ``sim``).

    Raises
    ------
    StudyOptionError
        A field out of range (named by the error's ``setting``), or a key given twice.

    Examples
    --------
    >>> from dropkit.studies import CovSpec, MonteCarloSpec
    >>> spec = MonteCarloSpec(n=200, seed=7, covs=(CovSpec("pad.stiffness_n_m", 0.15),
    ...                                            CovSpec("ballast.modulus_pa", 0.3)))
    >>> [c.key for c in spec.covs]  # sorted: the id does not depend on the option order
    ['ballast.modulus_pa', 'pad.stiffness_n_m']
    >>> d = spec.to_dict()
    >>> d["kind"], d["n"], d["covs"]
    ('montecarlo', 200, {'ballast.modulus_pa': 0.3, 'pad.stiffness_n_m': 0.15})
    >>> MonteCarloSpec(n=10, hanging_fraction=1.0)
    Traceback (most recent call last):
    ...
    dropkit.errors.StudyOptionError: hanging_fraction 1.0: must be in [0, 1)
    """

    n: int
    seed: int = 0
    covs: tuple[CovSpec, ...] = ()
    per_support: bool = True
    hanging_fraction: float = 0.0
    hanging_factor: float = 0.1
    drop_height_sd_m: float = 0.0
    paired: bool = True

    def __post_init__(self) -> None:
        super().__post_init__()
        check_n_seed(self.n, self.seed)
        # canonical order: the draws follow it, and the id must not depend on the option order
        object.__setattr__(self, "covs", tuple(sorted(self.covs, key=lambda c: c.key)))
        keys = [c.key for c in self.covs]
        if len(set(keys)) != len(keys):
            raise StudyOptionError("covs", f": a key is given twice ({', '.join(keys)})")
        for c in self.covs:
            _check_cov(c.key, c.cov)
        if not 0.0 <= self.hanging_fraction < 1.0:
            raise StudyOptionError("hanging_fraction",
                                   f" {self.hanging_fraction}: must be in [0, 1)")
        if not 0.0 < self.hanging_factor <= 1.0:
            raise StudyOptionError("hanging_factor", f" {self.hanging_factor}: must be in (0, 1]")
        if not self.drop_height_sd_m >= 0:
            raise StudyOptionError("drop_height_sd_m", f" {self.drop_height_sd_m}: must be >= 0")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["covs"] = {c.key: c.cov for c in self.covs}
        d["overrides"] = dict(self.overrides)
        d["kind"] = "montecarlo"
        return d


@dataclass(frozen=True)
class ParamRange:
    """A swept parameter: ``n`` values from ``low`` to ``high`` (inclusive), linear or log.

    Attributes
    ----------
    key : str
        The swept parameter, ``section.field`` of the parameter set.
    low, high : float
        Ends of the range, in the parameter's unit (the key's suffix, e.g. N/m³).
    n : int
        Number of grid values (1: ``low == high``).
    log : bool
        Geometric spacing (``numpy.geomspace``) instead of linear.

    Examples
    --------
    >>> from dropkit.studies import ParamRange
    >>> r = ParamRange("mat.bedding_modulus_n_m3", 1e7, 1e9, 3, log=True)
    >>> r.values().tolist()
    [10000000.0, 100000000.0, 1000000000.0]
    >>> r.label
    'mat.bedding_modulus_n_m3=1e+07:1e+09:3:log'
    """

    key: str
    low: float
    high: float
    n: int
    log: bool = False

    def values(self) -> np.ndarray:
        """The grid values (``numpy.linspace`` or ``numpy.geomspace``), in the key's unit."""
        if self.n == 1:
            return np.array([self.low])
        f = np.geomspace if self.log else np.linspace
        return f(self.low, self.high, self.n)

    @property
    def label(self) -> str:
        return f"{self.key}={self.low:g}:{self.high:g}:{self.n}" + (":log" if self.log else "")


def parse_range(text: str) -> ParamRange:
    """Parse one ``--param`` value, ``section.key=LOW:HIGH:N[:log]``.

    Parameters
    ----------
    text : str
        E.g. ``"mat.bedding_modulus_n_m3=1e7:1.5e8:8:log"`` (LOW and HIGH in the parameter's
        unit).

    Returns
    -------
    ParamRange

    Raises
    ------
    StudyOptionError
        Setting ``params``: malformed, N < 1, an inverted range, one point with LOW != HIGH,
        or a log range with LOW <= 0.

    Examples
    --------
    >>> from dropkit.studies import parse_range
    >>> r = parse_range("pad.stiffness_n_m=1e8:4e8:4")
    >>> r.key, r.n, r.log, r.values().tolist()
    ('pad.stiffness_n_m', 4, False, [100000000.0, 200000000.0, 300000000.0, 400000000.0])
    >>> parse_range("pad.stiffness_n_m=4e8:1e8:4")
    Traceback (most recent call last):
    ...
    dropkit.errors.StudyOptionError: params 'pad.stiffness_n_m=4e8:1e8:4': inverted or ...
    """
    s = parse_span(text, setting="params", points="required", dotted=True,
                   form="section.key=LOW:HIGH:N[:log]", error=StudyOptionError)
    key, low, high, n, log = s.key, s.low, s.high, int(s.n or 0), s.log

    def bad(problem: str) -> StudyOptionError:
        return StudyOptionError("params", f" {text!r}: {problem}")

    if n < 1:
        raise bad(f"empty range (N = {n})")
    if n == 1 and low != high:
        raise bad("one point needs LOW == HIGH")
    if n > 1 and not low < high:
        raise bad("inverted or empty range (LOW must be < HIGH)")
    if log and low <= 0:
        raise bad("a log range needs LOW > 0")
    return ParamRange(key, low, high, n, log)


@dataclass(frozen=True)
class SweepSpec(SimulatedSpec):
    """A design sweep: one or two parameters on a grid, deterministic drops at every point.

    Attributes
    ----------
    params : tuple of ParamRange
        One or two swept parameters (the grid is their outer product, first one slowest).
    metrics : tuple of Metric
        Summary metrics per point (default :data:`DEFAULT_METRICS`; the target's metric is
        added when missing).
    target : Target or None
        The design target the chart marks.
    position : str
        Position the chart and the target use (metrics are computed at every position).

    and the fields of :class:`SimulatedSpec` (``overrides``, ``sim``).

    Raises
    ------
    StudyOptionError
        No parameter, more than two, or the same key twice.

    Examples
    --------
    >>> from dropkit.studies import SweepSpec, parse_range, parse_target
    >>> spec = SweepSpec(params=(parse_range("pad.stiffness_n_m=1e8:4e8:2"),
    ...                          parse_range("mat.bedding_modulus_n_m3=1e7:1e8:3:log")),
    ...                  target=parse_target("il_min:63:63>=10"))
    >>> spec.n, spec.grid()[:2]
    (6, [{'pad.stiffness_n_m': 100000000.0, 'mat.bedding_modulus_n_m3': 10000000.0},
         {'pad.stiffness_n_m': 100000000.0, 'mat.bedding_modulus_n_m3': 31622776.6...}])
    >>> [m.name for m in spec.metrics]  # the defaults and the target's metric
    ['il_max:40:125', 'il_mean:40:125', 'il_min:1:40', 'bounce_mm', 'il_min:63:63']
    """

    params: tuple[ParamRange, ...]
    metrics: tuple[Metric, ...] = ()
    target: Target | None = None
    position: str = "rail"

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 1 <= len(self.params) <= 2:
            raise StudyOptionError("params", f": a sweep takes one or two, got "
                                   f"{len(self.params)}")
        if len(self.params) == 2 and self.params[0].key == self.params[1].key:
            raise StudyOptionError("params", f" {self.params[0].key} is given twice")
        if not self.metrics:
            object.__setattr__(self, "metrics", tuple(parse_metric(m) for m in DEFAULT_METRICS))
        if self.target is not None and self.target.metric not in self.metrics:
            object.__setattr__(self, "metrics", (*self.metrics, self.target.metric))

    @property
    def n(self) -> int:
        """Number of grid points."""
        return int(np.prod([p.n for p in self.params]))

    def grid(self) -> list[dict[str, float]]:
        """The grid points in row-major order (first parameter slowest)."""
        axes = [p.values() for p in self.params]
        mesh = np.meshgrid(*axes, indexing="ij")
        return [{p.key: float(m.ravel()[i]) for p, m in zip(self.params, mesh, strict=True)}
                for i in range(self.n)]

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "sweep",
            "params": [asdict(p) for p in self.params],
            "metrics": [m.name for m in self.metrics],
            "target": None if self.target is None else self.target.text,
            "position": self.position,
            "overrides": dict(self.overrides),
            "sim": asdict(self.sim),
        }


def study_id(spec: Any, params_hash: str) -> str:
    """The study id: the first 16 hex digits of SHA-256 of the spec (``spec.to_dict()``, any
    kind) and the parameter hash."""
    doc = {"spec": spec.to_dict(), "params_hash": params_hash}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
