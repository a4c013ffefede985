"""Track variability of a Monte Carlo sample: log-normal factors, hanging sleepers, drop height.

Every sample is a pure function of (spec, base parameters, sample index): sample ``i`` draws from
``numpy.random.SeedSequence(seed).spawn(n)[i]`` (the same as ``SeedSequence(seed,
spawn_key=(i,))``), so a sample's numbers do not depend on N, on the order the samples run in, or
on the machine that runs them. The sample's sequence spawns one child per section
(:data:`~dropkit.studies.spec.SECTIONS`); ``paired`` uses the first child for both.

Models
------
- Varied parameter: ``value · f`` with ``f`` mean-one log-normal, coefficient of variation
  ``cov``: ``σ² = ln(1 + cov²)``, ``f = exp(σ z − σ²/2)``, ``z ~ N(0, 1)``; then ``E f = 1`` and
  ``sd f = cov`` exactly (log-normal moments: Johnson, Kotz & Balakrishnan, *Continuous
  Univariate Distributions* vol. 1, 2nd ed. 1994, ch. 14). Log-normal because stiffnesses
  are positive and their scatter multiplicative.
- Per support: one factor per support, written into the parameter set's explicit per-support
  factor array ``site.<section>_<quantity>_factor`` (e.g. ``pad.stiffness_n_m`` →
  ``site.pad_stiffness_factor``; any ``site.*_factor`` key the parameter set has works, also given
  directly); ``ballast.modulus_pa`` maps to ``site.ballast_stiffness_factor`` (the pyramid
  stiffness is proportional to it). Per section: one factor for the whole section, on the
  array when there is one, else on the scalar key itself (any numeric parameter).
- Hanging sleeper: each support independently with probability ``hanging_fraction`` gets its
  ballast stiffness (``site.ballast_stiffness_factor``) multiplied by ``hanging_factor``
  (default 0.1). dropkit choice: a *reduced stiffness*, not a gap that closes under load — the
  track is linear (the reduced modal model of :mod:`dropkit.sim.drop` integrates a linear track
  through the one nonlinear Hertz contact), and a void that the sleeper closes during the impact
  acts, over the load cycle, as a much softer secant support; a gap would need a second contact
  nonlinearity per support in the simulator.
- Drop height: ``h + sd · z`` (normal, m); ``sd`` must stay below h/5 so the height stays
  positive (P(h ≤ 0) < 3e-7).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from dropkit.errors import StudyError, StudyOptionError
from dropkit.studies.spec import SECTIONS, MonteCarloSpec

#: the per-support array a hanging sleeper scales
HANGING_KEY = "site.ballast_stiffness_factor"
#: keys that scale a per-support array's quantity one to one: Zhai's pyramid stiffness is
#: proportional to the ballast modulus E_b (isolated and overlapping pyramid alike,
#: :func:`dropkit.sim._ballast.pyramid`), when the parameter set computes it
PROPORTIONAL_KEYS = {"ballast.modulus_pa": "ballast.stiffness_n_m"}
#: a drop-height SD above this fraction of the height is refused (the height could go negative)
MAX_HEIGHT_SD_FRACTION = 0.2


def lognormal_factors(rng: np.random.Generator, cov: float, size: int) -> np.ndarray:
    """``size`` mean-one log-normal factors with coefficient of variation ``cov``.

    ``f = exp(σ z − σ²/2)``, ``σ² = ln(1 + cov²)`` (module docstring; Johnson, Kotz &
    Balakrishnan 1994, ch. 14); ``cov = 0`` gives ones exactly. The normal deviates are drawn
    even then, so one parameter's CoV never shifts another's draws.

    Parameters
    ----------
    rng : numpy.random.Generator
        The source of the ``size`` standard normal deviates.
    cov : float
        Coefficient of variation of the factors (sd / mean, dimensionless), >= 0.
    size : int
        Number of factors.

    Returns
    -------
    ndarray
        ``size`` factors (dimensionless), mean 1 and standard deviation ``cov`` in
        expectation.

    Examples
    --------
    >>> import numpy as np
    >>> from dropkit.studies import lognormal_factors
    >>> f = lognormal_factors(np.random.default_rng(0), 0.15, 200_000)
    >>> print(f"mean {f.mean():.3f}, sd {f.std():.3f}, min {f.min() > 0}")
    mean 1.000, sd 0.150, min True
    >>> lognormal_factors(np.random.default_rng(0), 0.0, 3).tolist()
    [1.0, 1.0, 1.0]
    """
    z = rng.standard_normal(size)
    sigma2 = math.log1p(cov * cov)
    return np.exp(math.sqrt(sigma2) * z - 0.5 * sigma2)


@dataclass(frozen=True)
class Varied:
    """A varied parameter resolved against the parameter set.

    ``target`` is the key the factor is written to: a per-support array (``per_support_array``)
    whose base factors are ``base`` (ones when the set has none), or the scalar key with its
    value ``base``.
    """

    key: str
    cov: float
    target: str
    per_support_array: bool
    base: Any


def site_factor_key(key: str, site_keys: list[str]) -> str | None:
    """The per-support factor array of ``key`` (``pad.stiffness_n_m`` →
    ``site.pad_stiffness_factor``), or None. The array's name is the section, then the start
    of the field name up to a ``_``, then ``_factor``; the longest such name wins."""
    sec, _, name = key.partition(".")
    if sec == "site":
        return key if name in site_keys else None
    best = None
    for s in site_keys:
        if not (s.startswith(sec + "_") and s.endswith("_factor")):
            continue
        quantity = s[len(sec) + 1:-len("_factor")]
        if (name == quantity or name.startswith(quantity + "_")) and (
                best is None or len(s) > len(best)):
            best = s
    return None if best is None else f"site.{best}"


def n_supports(params: Any) -> int:
    """Number of discrete supports of the parameter set's track."""
    from dropkit.sim._track import support_positions

    return len(support_positions(params))


def resolve(spec: MonteCarloSpec, params: Any) -> list[Varied]:
    """Check the varied keys against ``params`` and find where each factor goes.

    Raises :class:`~dropkit.errors.StudyOptionError` (setting ``covs``) for an unknown key, a
    per-support CoV on a key without a
    per-support array, or a per-section CoV on a non-numeric or computed (absent) key.
    """
    d = params.to_dict()
    site_keys = [k for k in d.get("site", {}) if k.endswith("_factor")]
    n_sup = n_supports(params)
    out = []
    for c in spec.covs:
        sec, _, name = c.key.partition(".")
        if sec not in d or name not in d[sec]:
            raise StudyOptionError("covs", f" {c.key}: unknown parameter (sections: "
                                   f"{', '.join(d)})")
        scaled = PROPORTIONAL_KEYS.get(c.key)
        if scaled is not None:
            ssec, _, sname = scaled.partition(".")
            if d[ssec].get(sname) is not None:
                raise StudyOptionError("covs", f" {c.key}: {scaled} is given "
                                       f"({d[ssec][sname]:g}), so {c.key} does not set it; "
                                       f"vary {scaled} instead")
        arr = site_factor_key(scaled or c.key, site_keys)
        if arr is not None:
            base = np.asarray(d["site"][arr.split(".", 1)[1]] or np.ones(n_sup), dtype=float)
            if base.size != n_sup:
                raise StudyError(f"{arr}: {base.size} factors for {n_sup} supports")
            out.append(Varied(c.key, c.cov, arr, True, base))
            continue
        if spec.per_support:
            raise StudyOptionError("covs", f" {c.key}: no per-support factor array "
                                   "(site.*_factor) for this parameter; use one factor per "
                                   "section (per_support false)")
        v = d[sec][name]
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise StudyOptionError("covs", f" {c.key}: {v!r} is not a number (computed "
                                   "parameters need a value: set it, or vary their site "
                                   "factor)")
        out.append(Varied(c.key, c.cov, c.key, False, float(v)))
    if spec.hanging_fraction > 0 and HANGING_KEY.split(".", 1)[1] not in site_keys:
        raise StudyOptionError("hanging_fraction", f": the parameter set has no {HANGING_KEY}")
    if spec.drop_height_sd_m > MAX_HEIGHT_SD_FRACTION * params.drop.height_m:
        raise StudyOptionError("drop_height_sd_m", f" {spec.drop_height_sd_m:g} m: must stay "
                               f"below {MAX_HEIGHT_SD_FRACTION:g} × the drop height "
                               f"({params.drop.height_m:g} m)")
    return out


@dataclass(frozen=True)
class SectionDraw:
    """One section's draw: parameter overrides, the drawn factors per varied key, the hanging
    supports (bool per support) and the drop height (m)."""

    overrides: Mapping[str, Any]
    factors: Mapping[str, np.ndarray]
    hanging: np.ndarray
    drop_height_m: float


def _draw_section(rng: np.random.Generator, spec: MonteCarloSpec, varied: list[Varied],
                  params: Any, n_sup: int) -> SectionDraw:
    arrays: dict[str, np.ndarray] = {}
    overrides: dict[str, Any] = {}
    factors: dict[str, np.ndarray] = {}
    for v in varied:  # the spec keeps covs sorted: a fixed draw order
        f = lognormal_factors(rng, v.cov, n_sup if spec.per_support else 1)
        factors[v.key] = f
        if v.per_support_array:
            arrays[v.target] = arrays.get(v.target, v.base) * (f if f.size == n_sup else f[0])
        else:
            overrides[v.target] = v.base * float(f[0])
    hanging = rng.random(n_sup) < spec.hanging_fraction
    if hanging.any():
        d = params.to_dict()["site"][HANGING_KEY.split(".", 1)[1]]
        base = arrays.get(HANGING_KEY, np.asarray(d or np.ones(n_sup), dtype=float))
        arrays[HANGING_KEY] = base * np.where(hanging, spec.hanging_factor, 1.0)
    z = rng.standard_normal()
    height = params.drop.height_m + spec.drop_height_sd_m * z
    if spec.drop_height_sd_m > 0:
        overrides["drop.height_m"] = height
    overrides.update({k: [float(x) for x in a] for k, a in arrays.items()})
    return SectionDraw(overrides=overrides, factors=factors, hanging=hanging,
                       drop_height_m=float(height))


def sample_seed(seed: int, i: int) -> np.random.SeedSequence:
    """Sample ``i``'s seed sequence: ``SeedSequence(seed).spawn(n)[i]`` for any n > i."""
    return np.random.SeedSequence(seed, spawn_key=(i,))


def draw_sample(spec: MonteCarloSpec, params: Any, i: int, *,
                varied: list[Varied] | None = None) -> dict[str, SectionDraw]:
    """The draws of sample ``i`` per section (``reference``, ``treated``).

    Paired: both sections get the draw of the first child sequence (identical overrides);
    independent: each section its own child. The draw depends only on ``spec.seed`` and
    ``i`` (module docstring), not on N or the order the samples run in.

    Parameters
    ----------
    spec : MonteCarloSpec
        The study (seed, varied keys, hanging sleepers, drop-height scatter).
    params : Params
        The base parameter set (:func:`dropkit.sim.load_params`).
    i : int
        Sample index, ``0 <= i < spec.n``.
    varied : list of Varied, optional
        ``resolve(spec, params)``, when already computed (it checks the keys).

    Returns
    -------
    dict of str to SectionDraw
        Per section: the parameter overrides of the drop, the factors per varied key, the
        hanging supports and the drop height (m).

    Raises
    ------
    StudyOptionError
        A varied key the parameter set does not have (setting ``covs``), or hanging sleepers
        without a per-support ballast factor array.

    Examples
    --------
    >>> from dropkit.sim import load_params
    >>> from dropkit.studies import CovSpec, MonteCarloSpec, draw_sample
    >>> params = load_params(None)  # the shipped parameter set
    >>> spec = MonteCarloSpec(n=100, seed=1, covs=(CovSpec("pad.stiffness_n_m", 0.15),),
    ...                       hanging_fraction=0.1)
    >>> draw = draw_sample(spec, params, 0)
    >>> ref = draw["reference"]
    >>> draw["treated"] is ref, ref.factors["pad.stiffness_n_m"].shape  # paired, per support
    (True, (100,))
    >>> sorted(ref.overrides), ref.drop_height_m  # drop height in m
    (['site.ballast_stiffness_factor', 'site.pad_stiffness_factor'], 0.025)
    >>> again = draw_sample(spec, params, 0)["reference"]
    >>> bool((again.factors["pad.stiffness_n_m"] == ref.factors["pad.stiffness_n_m"]).all())
    True
    """
    varied = resolve(spec, params) if varied is None else varied
    n_sup = n_supports(params)
    children = sample_seed(spec.seed, i).spawn(len(SECTIONS))
    if spec.paired:
        one = _draw_section(np.random.default_rng(children[0]), spec, varied, params, n_sup)
        return dict.fromkeys(SECTIONS, one)
    return {s: _draw_section(np.random.default_rng(c), spec, varied, params, n_sup)
            for s, c in zip(SECTIONS, children, strict=True)}
