"""The calibration fit: staged weighted least squares in log space, intervals, identifiability.

Method (dropkit choice, after the weighted least-squares model updating of Friswell &
Mottershead, "Finite Element Model Updating in Structural Dynamics", 1995, ch. 7, and the
identifiability reporting of Lam, Hu & Wong 2014):

- Parameters are fitted in log space, ``x = ln θ``, inside bounds, in two stages: stage 1 the
  reference section (pad, ballast, base), stage 2 the treated section (mat, and site factors
  on the ballast and base stiffness: the two sections are different tracks) with stage 1 fixed;
  which keys by default follows the layer stack (:mod:`dropkit.studies._calibration_stack`).
- Residuals (each divided by its standard deviation, so the objective is a χ²):
  band levels ``(L_sim − L_meas) / √(se² + σ_m²)`` over the measured positions and the reliable
  bands in range (se the drop-to-drop standard error, σ_m a model-error floor); the flight time
  between the first two impacts (σ 1 ms); ``ln`` of the sleeper/rail first-peak ratio (σ 0.15);
  and log-normal priors ``(x − ln θ₀)/σ``. Simulated drops go through the same DSP, window and
  bands as the measured ones (:mod:`dropkit.studies._targets`).
- Solver: ``scipy.optimize.least_squares`` (trust-region reflective, bounds) with a forward
  finite-difference Jacobian in log space (step 0.05; the n + 1 simulations of one Jacobian are
  evaluated together, in parallel on Dask when a client is given). Seeded Latin-hypercube starts
  are screened in one batch and local fits run from the shipped start and the best screened
  ones (impact-timing interference ripples band levels by about ±1 dB, so one start can stop in
  a ripple).
- Uncertainty: Gauss–Newton covariance ``s² (JᵀJ)⁺`` with ``s² = max(1, Σr²/(m − n))`` (Bates &
  Watts, "Nonlinear Regression Analysis", 1988, §2.3), intervals ``exp(x̂ ± z·se)``; a parameter is
  ``not identifiable`` when its log standard error exceeds 0.3 or its profile is flat
  (χ²/s² rises by less than 1 over ±0.3 in ln θ on either side, the others held), ``weak``
  above 0.1 or on a bound, else ``well determined``
  (dropkit choice: ±10 % is what a track engineer can act on, ±35 % is not a value).
- Stability: a linearised leave-one-drop-out check — the Gauss–Newton step that the targets
  without each drop would take from the optimum.
- Stage 2 is fitted with stage 1 fixed at its optimum: its intervals are conditional on stage 1
  (narrower than a joint fit would give); the calibration reports instead the joint posterior
  of both stages (:mod:`dropkit.studies._posterior`), these fits giving its mode and emulator.
- The level residuals may instead be whitened by a full covariance (:func:`weigh`, the model
  discrepancy of :mod:`dropkit.studies._joint`: generalised least squares).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import linalg, optimize, stats

from dropkit.errors import CalibrationError, CalibrationOptionError
from dropkit.studies._targets import SectionTargets, SimulatedTargets

#: model-error floor σ_m added to the drop-to-drop standard error of a band level, dB
DEFAULT_MODEL_ERROR_DB = 1.0
#: standard deviation of the flight-time residual, s
FLIGHT_SIGMA_S = 1e-3
#: standard deviation of the ln(sleeper/rail first-peak ratio) residual
PEAK_RATIO_SIGMA = 0.15
#: prior σ of the treated section's site factors (ln), the two sections being different tracks
SITE_FACTOR_SIGMA = 0.15
#: forward-difference step of the Jacobian in ln θ
FD_STEP_LOG = 0.05
#: ln-standard-error above which a parameter is not identifiable / weak (module docstring)
NOT_IDENTIFIABLE_SE_LOG = 0.3
WEAK_SE_LOG = 0.1
#: half-width of the profile probe in ln θ and the χ² rise below which the profile is flat
PROFILE_STEP_LOG = 0.3
PROFILE_FLAT_CHI2 = 1.0
#: local least-squares fits per stage: the shipped start and the best screened starts
LOCAL_FITS = 2
#: |correlation| above which two parameters are named as trading off
TRADE_OFF_CORRELATION = 0.9

#: units of the keys the defaults fit (others are shown with the unit in their name)
UNITS = {"_n_m": "N/m", "_n_s_m": "N s/m", "_pa": "Pa", "_n_m3": "N/m³", "_kg": "kg",
         "_m": "m", "_hz": "Hz"}


def unit_of(key: str) -> str:
    """Unit of a dotted key from its suffix (``pad.stiffness_n_m`` → ``N/m``); ``1`` if none."""
    for suffix in sorted(UNITS, key=len, reverse=True):
        if key.endswith(suffix):
            return UNITS[suffix]
    return "1"


@dataclass(frozen=True)
class FitParameter:
    """One fitted parameter.

    Attributes
    ----------
    key : str
        Dotted parameter key (or a site-factor key).
    initial : float
        Shipped (or given) value, in the key's unit.
    low, high : float
        Bounds, same unit (0 < low < high).
    prior : (value, sigma_ln) or None
        Log-normal prior: residual ``(ln θ − ln value)/sigma_ln``.
    """

    key: str
    initial: float
    low: float
    high: float
    prior: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if not (0 < self.low < self.high):
            raise CalibrationOptionError("bounds", f" {self.key}={self.low:g}:{self.high:g}: "
                                         "need 0 < low < high")
        if not (self.low <= self.initial <= self.high):
            raise CalibrationError(
                f"{self.key}: start {self.initial:g} lies outside its bounds "
                f"{self.low:g}:{self.high:g} (widen its bounds or fix it)")
        if self.prior is not None and not (self.prior[0] > 0 and self.prior[1] > 0):
            raise CalibrationOptionError("priors", f" {self.key}: value and SD must be positive")

    @property
    def log_bounds(self) -> tuple[float, float]:
        return math.log(self.low), math.log(self.high)


#: simulate one section at parameter overrides → its simulated targets
Simulator = Callable[[Mapping[str, float]], SimulatedTargets]
#: evaluate many override sets at once (serially, or mapped over a Dask cluster)
BatchEvaluator = Callable[[Sequence[Mapping[str, float]]], list[SimulatedTargets]]


def target_vector(sim: SimulatedTargets, meas: SectionTargets) -> np.ndarray:
    """The simulated values the residuals compare, in residual order: every position's levels
    (dB), the flight time (s), the ln peak ratio (those ``meas`` has)."""
    parts = [np.asarray(sim.level_db[p], dtype=float) for p in meas.positions]
    if meas.flight_s is not None:  # a track that does not bounce has flight 0
        parts.append(np.array([sim.flight_s or 0.0]))
    if meas.log_peak_ratio is not None:
        parts.append(np.array([meas.log_peak_ratio if sim.log_peak_ratio is None
                               else sim.log_peak_ratio]))
    return np.concatenate(parts)


def measured_vector(meas: SectionTargets) -> np.ndarray:
    """The measured values in the order of :func:`target_vector`."""
    parts = [np.asarray(t.level_db, dtype=float) for t in meas.positions.values()]
    parts += [np.array([v]) for v in (meas.flight_s, meas.log_peak_ratio) if v is not None]
    return np.concatenate(parts)


def weigh(diff: np.ndarray, meas: SectionTargets, *,
          model_error_db: float = DEFAULT_MODEL_ERROR_DB,
          whitening: np.ndarray | None = None) -> np.ndarray:
    """Residuals (module docstring) of differences ``simulated − measured`` in the order of
    :func:`target_vector`; ``diff`` may be k × m (one row per point).

    ``whitening``: the lower Cholesky factor ``L`` of the level residuals' covariance (all
    positions' fitted bands in order, dB²; :meth:`~dropkit.studies.discrepancy.Discrepancy.
    whitening`): the level part is then ``L⁻¹ (L_sim − L_meas)`` (generalised least squares)
    instead of the independent ``/ √(se² + σ_m²)``.
    """
    d = np.array(diff, dtype=float)
    n_lev = sum(t.level_db.size for t in meas.positions.values())
    if whitening is not None:
        d[..., :n_lev] = linalg.solve_triangular(whitening, d[..., :n_lev].T, lower=True).T
    else:
        d[..., :n_lev] /= _sigmas(meas, model_error_db)
    k = n_lev
    for v, sigma in ((meas.flight_s, FLIGHT_SIGMA_S), (meas.log_peak_ratio, PEAK_RATIO_SIGMA)):
        if v is not None:
            d[..., k] /= sigma
            k += 1
    return d


def residuals(sim: SimulatedTargets, meas: SectionTargets, *,
              model_error_db: float = DEFAULT_MODEL_ERROR_DB,
              whitening: np.ndarray | None = None) -> np.ndarray:
    """Weighted residuals of one section (module docstring, :func:`weigh`); a fixed length for
    a section."""
    return weigh(target_vector(sim, meas) - measured_vector(meas), meas,
                 model_error_db=model_error_db, whitening=whitening)


def rms_db(sim: SimulatedTargets, meas: SectionTargets) -> dict[str, float]:
    """RMS level difference per position over the fitted bands, dB."""
    return {p: float(np.sqrt(np.mean((sim.level_db[p] - t.level_db) ** 2)))
            for p, t in meas.positions.items()}


@dataclass(frozen=True)
class Stage:
    """One stage: which section, which parameters, and how x maps to section overrides."""

    name: str
    targets: SectionTargets
    parameters: tuple[FitParameter, ...]
    to_overrides: Callable[[Mapping[str, float]], dict[str, float]]

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(p.key for p in self.parameters)

    def values(self, x: np.ndarray) -> dict[str, float]:
        return {k: float(math.exp(v)) for k, v in zip(self.keys, x, strict=True)}


@dataclass
class _Objective:
    """Residual function of one stage with a memo of evaluated points (one Jacobian = one batch)."""

    stage: Stage
    evaluate: BatchEvaluator
    model_error_db: float
    on_evaluations: Callable[[int, float], None] | None = None
    whitening: np.ndarray | None = None
    n_evaluations: int = 0
    best_chi2: float = math.inf
    memo: dict[bytes, tuple[SimulatedTargets, np.ndarray]] = field(default_factory=dict)

    def _prior_residuals(self, x: np.ndarray) -> np.ndarray:
        r = [(xi - math.log(p.prior[0])) / p.prior[1]
             for xi, p in zip(x, self.stage.parameters, strict=True) if p.prior is not None]
        return np.asarray(r, dtype=float)

    def batch(self, xs: Sequence[np.ndarray]) -> list[np.ndarray]:
        todo = [x for x in xs if x.tobytes() not in self.memo]
        if todo:
            sims = self.evaluate([self.stage.to_overrides(self.stage.values(x)) for x in todo])
            for x, s in zip(todo, sims, strict=True):
                r = np.concatenate([residuals(s, self.stage.targets,
                                              model_error_db=self.model_error_db,
                                              whitening=self.whitening),
                                    self._prior_residuals(x)])
                self.memo[x.tobytes()] = (s, r)
                self.best_chi2 = min(self.best_chi2, float(r @ r))
            self.n_evaluations += len(todo)
            if self.on_evaluations is not None:
                self.on_evaluations(len(todo), self.best_chi2)
        return [self.memo[x.tobytes()][1] for x in xs]

    def simulated(self, x: np.ndarray) -> SimulatedTargets:
        """The simulated targets at ``x`` (evaluating it if needed)."""
        self.batch([x])
        return self.memo[x.tobytes()][0]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.batch([np.asarray(x, dtype=float)])[0]

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """Forward differences in ln θ (backward where the step would leave the bounds)."""
        x = np.asarray(x, dtype=float)
        points, steps = [x], []
        for i, p in enumerate(self.stage.parameters):
            lo, hi = p.log_bounds
            h = min(FD_STEP_LOG, 0.25 * (hi - lo))  # stays inside bounds narrower than the step
            if x[i] + h > hi:
                h = -h
            xp = x.copy()
            xp[i] += h
            points.append(xp)
            steps.append(h)
        r = self.batch(points)
        return np.column_stack([(r[i + 1] - r[0]) / steps[i] for i in range(len(steps))])


@dataclass(frozen=True)
class ParameterEstimate:
    """A fitted parameter with its intervals and verdict (units of the key)."""

    key: str
    unit: str
    initial: float
    value: float
    low_68: float
    high_68: float
    low_95: float
    high_95: float
    se_log: float
    spread_factor: float
    at_bound: bool
    profile_flat: bool
    verdict: str

    def to_dict(self) -> dict[str, Any]:
        return {"value": _num(self.value), "low_95": _num(self.low_95),
                "high_95": _num(self.high_95), "low_68": _num(self.low_68),
                "high_68": _num(self.high_68), "unit": self.unit,
                "initial": self.initial, "verdict": self.verdict, "se_log": _num(self.se_log),
                "spread_factor": _num(self.spread_factor), "at_bound": self.at_bound,
                "profile_flat": self.profile_flat}


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


@dataclass(frozen=True)
class StageResult:
    """Outcome of one stage."""

    name: str
    section: str
    estimates: tuple[ParameterEstimate, ...]
    correlation: np.ndarray
    condition_number: float
    trade_offs: tuple[tuple[str, str, float], ...]
    chi2_before: float
    chi2_after: float
    n_residuals: int
    starts: tuple[dict[str, Any], ...]
    leave_one_out: dict[str, Any]
    n_evaluations: int
    x_log: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: the simulations at the optimum (first) and on the axes through it (the Jacobian's steps
    #: and the profile probes): ``(x, simulated)`` pairs, for the posterior's emulator
    near: tuple[tuple[np.ndarray, SimulatedTargets], ...] = ()

    @property
    def values(self) -> dict[str, float]:
        return {e.key: e.value for e in self.estimates}


def verdict(se_log: float, *, profile_flat: bool, at_bound: bool = False) -> str:
    """``not identifiable`` / ``weak`` / ``well determined`` (module docstring); a value on its
    bound is at best ``weak`` (the data pushed it there; the bound, not the data, holds it)."""
    if profile_flat or not math.isfinite(se_log) or se_log > NOT_IDENTIFIABLE_SE_LOG:
        return "not identifiable"
    if se_log > WEAK_SE_LOG or at_bound:
        return "weak"
    return "well determined"


#: singular values of the weighted Jacobian below this fraction of the largest are rank defects
RANK_TOLERANCE = 1e-8
#: a parameter whose loading on a rank-defect direction exceeds this has no finite error
RANK_LOADING = 1e-3


def residual_variance(res: np.ndarray, n_params: int) -> float:
    """``s² = max(1, Σr²/(m − n))`` (Bates & Watts 1988, §2.3).

    The residuals are already divided by their standard deviations, so s² = 1 is the stated
    error; the residual variance scales the covariance up when the fit is worse than stated
    (Birge ratio) but never down (dropkit choice: a fit of exact synthetic data would otherwise
    claim intervals far narrower than the model-error floor it was weighted with).
    """
    m = res.size
    if m <= n_params:
        raise CalibrationError(f"{m} residuals for {n_params} parameters: widen the band "
                               "range or fit fewer parameters")
    return max(1.0, float(res @ res) / (m - n_params))


def gauss_newton_covariance(jac: np.ndarray, res: np.ndarray) -> np.ndarray:
    """``s² (JᵀJ)⁻¹`` in ln θ from the SVD of J (:func:`residual_variance` for s²).

    Directions with a singular value below :data:`RANK_TOLERANCE` of the largest carry no
    information: the parameters that load on them get an infinite variance (a pseudo-inverse
    would instead report them as well determined).
    """
    s2 = residual_variance(res, jac.shape[1])
    _, sv, vt = np.linalg.svd(jac, full_matrices=False)
    keep = sv > RANK_TOLERANCE * (sv[0] if sv.size else 0.0)
    v = vt[keep].T
    cov = s2 * (v / sv[keep] ** 2) @ v.T
    defect = vt[~keep]
    if defect.size:
        bad = np.any(np.abs(defect) > RANK_LOADING, axis=0)
        cov[bad, :] = np.nan
        cov[:, bad] = np.nan
        cov[bad, bad] = np.inf
    return cov


def correlation_from_covariance(cov: np.ndarray) -> np.ndarray:
    """ρ_ij = C_ij / √(C_ii C_jj) (NaN where a variance is zero or infinite)."""
    d = np.sqrt(np.diag(cov))
    with np.errstate(invalid="ignore", divide="ignore"):
        return cov / np.outer(d, d)


def latin_hypercube_starts(params: Sequence[FitParameter], n_starts: int, seed: int
                           ) -> list[np.ndarray]:
    """The shipped point (first) and ``n_starts − 1`` Latin-hypercube points in ln θ."""
    x0 = np.log([p.initial for p in params])
    lo = np.array([p.log_bounds[0] for p in params])
    hi = np.array([p.log_bounds[1] for p in params])
    # strictly inside the bounds, as the trust-region reflective solver needs
    span = hi - lo
    x0 = np.clip(x0, lo + 1e-6 * span, hi - 1e-6 * span)
    starts = [x0]
    if n_starts > 1:
        u = stats.qmc.LatinHypercube(d=len(params), seed=seed).random(n_starts - 1)
        starts.extend(lo + span * (0.05 + 0.9 * row) for row in u)
    return starts


def fit_stage(stage: Stage, evaluate: BatchEvaluator, *, starts: int = 6, seed: int = 0,
              model_error_db: float = DEFAULT_MODEL_ERROR_DB, max_nfev: int = 15,
              local_fits: int = LOCAL_FITS,
              on_evaluations: Callable[[int, float], None] | None = None,
              whitening: np.ndarray | None = None,
              start_log: np.ndarray | None = None) -> StageResult:
    """Fit one stage (module docstring) and report intervals and identifiability.

    The ``starts`` points (the shipped one and Latin-hypercube ones) are evaluated in one batch;
    a local least-squares fit runs from the shipped point and from the best others, ``local_fits``
    in all; the best fit is kept. ``start_log`` (ln θ) instead runs one local fit from there (a
    refit, e.g. with a new ``whitening``, see :func:`residuals`).
    """
    if starts < 1:
        raise CalibrationOptionError("starts", f" {starts}: must be at least 1")
    obj = _Objective(stage, evaluate, model_error_db, on_evaluations, whitening=whitening)
    params = stage.parameters
    lo = np.array([p.log_bounds[0] for p in params])
    hi = np.array([p.log_bounds[1] for p in params])
    x_init = latin_hypercube_starts(params, starts, seed) if start_log is None else [
        np.clip(np.asarray(start_log, dtype=float), lo, hi)]
    r_init = obj.batch(x_init)
    r_before = r_init[0]
    order = [0] + sorted(range(1, len(x_init)), key=lambda i: float(r_init[i] @ r_init[i]))
    chosen = order[:max(1, local_fits)]
    # the solver's tolerances and first trust radius scale with |z|: solve for z = x − c with
    # c = lo − 1, so z ≥ 1 everywhere and xtol is a step in ln θ (c at the centre of the bounds
    # would make a centred start z ≈ 0 and stop the solver where it began)
    c = lo - 1.0
    runs = {}
    for i in chosen:
        runs[i] = optimize.least_squares(
            lambda z: obj(z + c), x_init[i] - c, jac=lambda z: obj.jacobian(z + c),
            bounds=(lo - c, hi - c), method="trf", max_nfev=max_nfev, xtol=1e-3, ftol=1e-4)
    best = min(runs.values(), key=lambda sol: float(sol.fun @ sol.fun))
    x_hat = np.clip(best.x + c, lo, hi)
    res = obj(x_hat)
    jac = obj.jacobian(x_hat)
    s2 = residual_variance(res, len(params))
    cov = gauss_newton_covariance(jac, res)
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    flat = _flat_profiles(obj, x_hat, lo, hi, chi2=float(res @ res), s2=s2)
    z68, z95 = stats.norm.ppf(0.5 + 0.6826894921370859 / 2), stats.norm.ppf(0.975)
    estimates = []
    for i, p in enumerate(params):
        si = float(se[i])
        at_bound = bool(min(x_hat[i] - lo[i], hi[i] - x_hat[i]) < 1e-3)

        def bound(z: float, i: int = i, si: float = si) -> float:
            """exp(x̂ ± z·se), clipped to the bounds (the fit cannot leave them)."""
            with np.errstate(invalid="ignore", over="ignore"):
                return math.exp(float(np.clip(x_hat[i] + z * si, lo[i], hi[i])))

        estimates.append(ParameterEstimate(
            key=p.key, unit=unit_of(p.key), initial=p.initial, value=math.exp(x_hat[i]),
            low_68=bound(-z68), high_68=bound(z68), low_95=bound(-z95), high_95=bound(z95),
            se_log=si, spread_factor=math.exp(si) if si < 700 else math.inf,
            at_bound=at_bound, profile_flat=bool(flat[i]),
            verdict=verdict(si, profile_flat=bool(flat[i]), at_bound=at_bound),
        ))
    corr = correlation_from_covariance(cov)
    sv = np.linalg.svd(jac, compute_uv=False)
    cond = float((sv[0] / sv[-1]) ** 2) if sv[-1] > 0 else math.inf  # cond(JᵀJ)
    keys = stage.keys
    pairs = tuple((keys[i], keys[j], float(corr[i, j])) for i in range(len(keys))
                  for j in range(i + 1, len(keys))
                  if np.isfinite(corr[i, j]) and abs(corr[i, j]) > TRADE_OFF_CORRELATION)
    loo = _leave_one_out(stage, obj, x_hat, jac, se, lo, hi, model_error_db)
    near = [(x_hat, obj.simulated(x_hat))] + [
        (x, sim) for x, sim in ((np.frombuffer(b), v[0]) for b, v in obj.memo.items())
        if x.size == x_hat.size and np.count_nonzero(x != x_hat) == 1]
    return StageResult(
        name=stage.name, section=stage.targets.section, estimates=tuple(estimates),
        correlation=corr, condition_number=cond, trade_offs=pairs,
        chi2_before=float(r_before @ r_before), chi2_after=float(res @ res),
        n_residuals=int(res.size),
        starts=tuple({"start": stage.values(x_init[i]),
                      "chi2_start": float(r_init[i] @ r_init[i]),
                      "chi2": float(runs[i].fun @ runs[i].fun) if i in runs else None,
                      "nfev": int(runs[i].nfev) if i in runs else 0,
                      "status": int(runs[i].status) if i in runs else None}
                     for i in range(len(x_init))),
        leave_one_out=loo, n_evaluations=obj.n_evaluations, x_log=x_hat, near=tuple(near),
    )


def _flat_profiles(obj: _Objective, x: np.ndarray, lo: np.ndarray, hi: np.ndarray, *,
                   chi2: float, s2: float) -> np.ndarray:
    """Per parameter: does χ²/s² rise by less than PROFILE_FLAT_CHI2 over ±PROFILE_STEP_LOG on
    either side (a side the bounds cut short is not probed)?"""
    probes: list[tuple[int, np.ndarray]] = []
    for i in range(x.size):
        for sgn in (-1.0, 1.0):
            target = x[i] + sgn * PROFILE_STEP_LOG
            if lo[i] <= target <= hi[i]:
                xp = x.copy()
                xp[i] = target
                probes.append((i, xp))
    r = obj.batch([xp for _, xp in probes])
    flat = np.zeros(x.size, dtype=bool)
    for (i, _), ri in zip(probes, r, strict=True):
        flat[i] |= (float(ri @ ri) - chi2) / s2 < PROFILE_FLAT_CHI2
    return flat


def _leave_one_out(stage: Stage, obj: _Objective, x: np.ndarray, jac: np.ndarray,
                   se: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   model_error_db: float) -> dict[str, Any]:
    """Linearised leave-one-drop-out: the Gauss–Newton step from the full-data optimum that the
    targets without each drop call for, ``J_i⁺ r_i − J⁺ r`` with ``J_i`` the Jacobian
    re-weighted by the reduced targets' standard errors (the full-data step is subtracted, so an
    optimum that is not exactly converged adds no common offset)."""
    t = stage.targets
    if t.n_drops < 3:
        return {"drops": [], "max_shift_in_se": None, "stable": None,
                "note": "needs at least 3 drops"}
    sim = obj.simulated(x)
    priors = obj._prior_residuals(x)
    r_full = obj(x)
    sigma_full = _sigmas(t, model_error_db)
    base_step = np.linalg.pinv(jac, rcond=1e-12) @ r_full
    drops, worst = [], 0.0
    for i, rid in enumerate(t.drop_ids):
        sub = t.without_drop(i)
        kept = _rows_kept(t, sub, r_full.size)
        r_i = np.concatenate([residuals(sim, sub, model_error_db=model_error_db,
                                        whitening=obj.whitening), priors])
        w = np.ones(r_i.size)
        sig_i = _sigmas(sub, model_error_db)
        if obj.whitening is None:  # whitened: the covariance of the full data is kept
            w[:sig_i.size] = sigma_full / sig_i
        step = base_step - np.linalg.pinv(w[:, None] * jac[kept], rcond=1e-12) @ r_i
        with np.errstate(divide="ignore", invalid="ignore"):
            in_se = np.abs(step) / se
        finite = in_se[np.isfinite(in_se)]
        worst = max(worst, float(finite.max()) if finite.size else 0.0)
        drops.append({"left_out": rid,
                      "values": {k: float(math.exp(np.clip(x[j] + step[j], lo[j], hi[j])))
                                 for j, k in enumerate(stage.keys)},
                      "shift_in_se": {k: _num(float(in_se[j]))
                                      for j, k in enumerate(stage.keys)}})
    return {"drops": drops, "max_shift_in_se": worst, "stable": bool(worst <= 1.0),
            "note": "linearised at the optimum (one Gauss-Newton step per left-out drop)"}


def _rows_kept(full: SectionTargets, sub: SectionTargets, n_rows: int) -> np.ndarray:
    """Which residual rows of ``full`` (levels, flight time, peak ratio, priors) ``sub`` still
    has: a flight time or peak ratio that only the left-out drop gave is gone from ``sub``."""
    kept = np.ones(n_rows, dtype=bool)
    k = sum(p.level_db.size for p in full.positions.values())
    for whole, part in ((full.flight_s, sub.flight_s),
                        (full.log_peak_ratio, sub.log_peak_ratio)):
        if whole is not None:
            kept[k] = part is not None
            k += 1
    return kept


def _sigmas(t: SectionTargets, model_error_db: float) -> np.ndarray:
    """Standard deviations of the level residuals of ``t``, in residual order, dB."""
    return np.concatenate([np.sqrt(np.nan_to_num(p.se_db) ** 2 + model_error_db ** 2)
                           for p in t.positions.values()])
