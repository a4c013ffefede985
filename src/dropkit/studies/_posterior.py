"""The joint posterior of a calibration: an emulator of the targets, MCMC, and what the draws say.

Model (Kennedy & O'Hagan 2001, JRSS B 63; the discrepancy of :mod:`dropkit.studies.discrepancy`):
the measured targets of each section are the simulation at ``x = ln θ`` (all keys of both
stages) plus the discrepancy plus noise; with the discrepancy's σ_d, ℓ and ρ at their
maximum-likelihood values (a plug-in, "empirical Bayes" posterior: their own uncertainty is
reported as σ_d's profile interval, not propagated), the log posterior is

    ln p(x | y) = −½ Σ_sections |weigh(s(x) − y)|² − ½ Σ_priors ((x_i − ln θ₀_i)/σ_i)²,

uniform in ``x`` inside the bounds where no prior is given and −∞ outside them
(:func:`dropkit.studies._fit.weigh` whitens the levels with the discrepancy's covariance). Both
stages are sampled jointly: the treated section informs the stage-1 keys too, so stage 2 is no
longer conditional on a fixed stage 1.

Emulator (dropkit choice: the simulator costs seconds a section, a sampler needs 10⁵ log
posteriors): each section's targets as a quadratic in ``x`` without cross terms about the fit's
optimum, ``s(x) ≈ s₀ + J d + ½ H d²`` (``d = x − x̂``), fitted by least squares per axis to the
simulations the fit already made on the axes through x̂ (the Jacobian's step of 0.05 and the
profile probes at ±0.3); a key a section does not depend on has J = H = 0. It is checked
against the simulator at posterior draws (:func:`emulator_check`).

Sampler: emcee's affine-invariant ensemble (Foreman-Mackey et al. 2013, PASP 125; Goodman &
Weare 2010), walkers started from the Laplace approximation; the bounds make the posterior a
truncated one, which the draws represent and a Gauss–Newton interval does not.

Identifiability (Betancourt 2018, "Calibrating model-based inferences and decisions", and Schad,
Betancourt & Vasishth 2021, Psychological Methods 26, the posterior contraction
``1 − Var_post/Var_prior``): a key whose contraction is below :data:`CONTRACTION_MIN` is held by
its prior or bounds ("not identifiable from these data"); |ρ| > 0.9 pairs and an ill-conditioned
posterior correlation make a key at best "weak". Model-form error: a Hausman (1978,
Econometrica 46) test of the linearised estimate weighted by the drop noise alone against the
discrepancy-weighted one; they agree within their error when the model class follows the site,
and a key where they do not, or where their difference (the model-form error's pull on it)
exceeds its own interval's half-width, is "compensating for model-form error".
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy import linalg, stats

from dropkit.sim._blas import one_blas_thread
from dropkit.studies._fit import NOT_IDENTIFIABLE_SE_LOG as SE_LOG_MAX
from dropkit.studies._fit import TRADE_OFF_CORRELATION as RHO_MAX
from dropkit.studies._fit import (
    WEAK_SE_LOG,
    FitParameter,
    measured_vector,
    target_vector,
    weigh,
)
from dropkit.studies._targets import SectionTargets, SimulatedTargets

#: posterior contraction below which a key is held by its prior, not the data (dropkit choice:
#: the data less than halve the prior variance)
CONTRACTION_MIN = 0.5
#: condition number of the posterior correlation above which the keys that load on its weakest
#: direction by more than :data:`LOADING_MIN` are at best weak (dropkit choice)
CONDITION_MAX = 100.0
LOADING_MIN = 0.5
#: two-sided level of the model-form (Hausman) test
MODEL_FORM_LEVEL = 0.95
#: emcee: walkers (at least), steps, burn-in and thinning (dropkit choice: the steps kept hold
#: the 50 autocorrelation times emcee's documentation asks for; the sample campaign's is 90)
WALKERS_MIN = 32
STEPS = 8000
BURN = 2000
THIN = 10
#: ln θ within this of a bound counts as on it
BOUND_TOL_LOG = 0.01


@dataclass(frozen=True)
class SectionEmulator:
    """A section's targets as a quadratic in ln θ of all keys (module docstring).

    Attributes
    ----------
    name : str
        The stage whose section this is (``reference`` or ``treated``).
    targets : SectionTargets
        The measured targets (the fitted drops).
    centre : ndarray
        ln θ of every key at the expansion point.
    value, slope, curvature : ndarray
        ``target_vector`` there (m), its first derivatives (m × n) and its second derivatives
        along the columns of ``basis`` (m × k).
    whitening : ndarray or None
        Cholesky factor of the level residuals' covariance (:func:`~dropkit.studies._fit.weigh`).
    model_error_db : float
        The independent floor used when ``whitening`` is None, dB.
    basis : ndarray or None
        n × k orthonormal directions of the curvature terms (None: the n coordinate axes).
    """

    name: str
    targets: SectionTargets
    centre: np.ndarray
    value: np.ndarray
    slope: np.ndarray
    curvature: np.ndarray
    whitening: np.ndarray | None
    model_error_db: float = 0.0
    basis: np.ndarray | None = None

    @property
    def n_levels(self) -> int:
        return sum(t.level_db.size for t in self.targets.positions.values())

    def along(self, d: np.ndarray) -> np.ndarray:
        """Offsets ``d`` (k × n) in the curvature's directions (k × columns of ``basis``)."""
        return d if self.basis is None else d @ self.basis

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Emulated targets at ``x`` (k × n ln θ) → k × m."""
        d = np.atleast_2d(x) - self.centre
        q = self.along(d)
        return self.value + d @ self.slope.T + 0.5 * (q * q) @ self.curvature.T

    def jacobian(self, at: np.ndarray) -> np.ndarray:
        """∂(targets)/∂(ln θ) at ``at`` (m × n)."""
        d = np.asarray(at, dtype=float) - self.centre
        if self.basis is None:
            return self.slope + self.curvature * d
        return self.slope + (self.curvature * (d @ self.basis)) @ self.basis.T

    def weighted_terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The weighted residual at the centre and its weighted slope and curvature (weighing
        is linear, so the residuals are a quadratic in ``d`` too)."""
        def w(a: np.ndarray) -> np.ndarray:
            return weigh(a, self.targets, model_error_db=self.model_error_db,
                         whitening=self.whitening)

        return (w(self.value - measured_vector(self.targets)), w(self.slope.T).T,
                w(self.curvature.T).T)

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """Weighted residuals at ``x`` (k × n) → k × m."""
        r0, ws, wc = self.weighted_terms()
        d = np.atleast_2d(x) - self.centre
        q = self.along(d)
        return r0 + d @ ws.T + 0.5 * (q * q) @ wc.T


def build_emulator(name: str, targets: SectionTargets,
                   points: Sequence[tuple[np.ndarray, SimulatedTargets]], *,
                   whitening: np.ndarray | None, model_error_db: float = 0.0
                   ) -> SectionEmulator:
    """Fit :class:`SectionEmulator` to simulations on the axes through ``points[0]``.

    Per axis, the points that differ from the centre in that coordinate only give the slope
    (one offset) or slope and curvature (two or more, least squares of ``a d + ½ b d²``).
    """
    centre = np.asarray(points[0][0], dtype=float)
    f0 = target_vector(points[0][1], targets)
    n, m = centre.size, f0.size
    slope, curv = np.zeros((m, n)), np.zeros((m, n))
    for i in range(n):
        rows = [(float(x[i] - centre[i]), target_vector(s, targets) - f0)
                for x, s in points[1:]
                if abs(x[i] - centre[i]) > 1e-12 and np.count_nonzero(x != centre) == 1]
        if not rows:
            continue
        d = np.array([r[0] for r in rows])
        f = np.vstack([r[1] for r in rows])
        if np.unique(np.round(d, 9)).size == 1:
            slope[:, i] = np.mean(f, axis=0) / d[0]
            continue
        coef = np.linalg.lstsq(np.column_stack([d, 0.5 * d * d]), f, rcond=None)[0]
        slope[:, i], curv[:, i] = coef[0], coef[1]
    return SectionEmulator(name, targets, centre, f0, slope, curv, whitening, model_error_db)


@dataclass(frozen=True)
class LogPosterior:
    """ln p(x | y) of the module docstring over sections' emulators, priors and bounds."""

    emulators: tuple[SectionEmulator, ...]
    parameters: tuple[FitParameter, ...]

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return (np.array([p.log_bounds[0] for p in self.parameters]),
                np.array([p.log_bounds[1] for p in self.parameters]))

    def prior_terms(self) -> tuple[np.ndarray, np.ndarray]:
        """Prior means and precisions of ln θ (precision 0 where only the bounds hold it)."""
        mu = np.array([math.log(p.prior[0]) if p.prior else 0.0 for p in self.parameters])
        prec = np.array([p.prior[1] ** -2 if p.prior else 0.0 for p in self.parameters])
        return mu, prec

    def compiled(self) -> Callable[[np.ndarray], np.ndarray]:
        """``self`` as a function of k × n points with every constant computed once (the
        sampler's inner loop)."""
        lo, hi = self.bounds
        mu, prec = self.prior_terms()
        terms = [(e.centre, e.basis, *e.weighted_terms()) for e in self.emulators]

        def logp(x: np.ndarray) -> np.ndarray:
            x = np.atleast_2d(x)
            out = -0.5 * ((x - mu) ** 2 @ prec)
            for c, basis, r0, ws, wc in terms:
                d = x - c
                q = d if basis is None else d @ basis
                r = r0 + d @ ws.T + 0.5 * (q * q) @ wc.T
                out -= 0.5 * np.einsum("ij,ij->i", r, r)
            inside = np.all((x >= lo) & (x <= hi), axis=1)
            return np.where(inside, out, -np.inf)

        return logp

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.compiled()(np.asarray(x, dtype=float))

    def laplace_covariance(self, at: np.ndarray) -> np.ndarray:
        """``(Σ_s J_wᵀ J_w + P⁻¹)⁻¹`` at ``at`` (J_w the weighted emulator slope there; the
        Gauss–Newton covariance of the joint fit; pseudo-inverse if singular)."""
        _, prec = self.prior_terms()
        info = np.diag(prec)
        for e in self.emulators:
            jac = e.jacobian(at)
            jw = weigh(jac.T, e.targets, model_error_db=e.model_error_db,
                       whitening=e.whitening).T
            info = info + jw.T @ jw
        return np.linalg.pinv(info, hermitian=True)


def sample(logp: LogPosterior, start: np.ndarray, *, seed: int = 0, steps: int = STEPS,
           burn: int = BURN, thin: int = THIN) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Draw from ``logp`` with emcee (module docstring) → (draws × n ln θ, ln p, diagnostics)."""
    import emcee

    n = start.size
    lo, hi = logp.bounds
    rng = np.random.default_rng(seed)
    cov = logp.laplace_covariance(start)
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    sd = np.where(np.isfinite(sd) & (sd > 0), np.minimum(sd, 0.25 * (hi - lo)), 0.1 * (hi - lo))
    walkers = max(WALKERS_MIN, 2 * n + 2)
    p0 = np.clip(start + 0.5 * sd * rng.standard_normal((walkers, n)), lo + 1e-9 * (hi - lo),
                 hi - 1e-9 * (hi - lo))
    sampler = emcee.EnsembleSampler(walkers, n, logp.compiled(), vectorize=True)
    sampler._random = np.random.RandomState(seed)  # noqa: SLF001 (emcee's only seed hook)
    with one_blas_thread():  # products of ~100 × 10: threads only contend (sim.integrate)
        sampler.run_mcmc(p0, steps, progress=False)
    chain = sampler.get_chain(discard=burn, thin=thin, flat=True)
    lp = sampler.get_log_prob(discard=burn, thin=thin, flat=True)
    tau = sampler.get_autocorr_time(discard=burn, tol=0)
    diag = {"sampler": f"emcee {emcee.__version__} (affine-invariant ensemble)",
            "walkers": walkers, "steps": steps, "burn": burn, "thin": thin,
            "draws": int(chain.shape[0]),
            "acceptance": float(np.mean(sampler.acceptance_fraction)),
            "autocorr_steps_max": float(np.max(tau)) if np.all(np.isfinite(tau)) else None,
            "converged": bool(np.all(np.isfinite(tau)) and (steps - burn) > 50 * np.max(tau))}
    return chain, lp, diag


def prior_variance(p: FitParameter) -> float:
    """Variance of ln θ under the prior: the log-normal one truncated to the bounds, else
    uniform in ln θ between them."""
    lo, hi = p.log_bounds
    if p.prior is None:
        return (hi - lo) ** 2 / 12.0
    mu, s = math.log(p.prior[0]), p.prior[1]
    return float(stats.truncnorm((lo - mu) / s, (hi - mu) / s, loc=mu, scale=s).var())


def model_form_z(logp: LogPosterior, noise_only: Sequence[SectionEmulator]
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The model-form pull Δ per key (ln θ) and its Hausman z.

    Δ is the linearised estimate weighted by ``noise_only`` (the drop noise alone: what the
    data ask of the model class) minus the discrepancy-weighted one; z is Δ over the standard
    deviation of that difference when the discrepancy model holds (``Var(x̂₀) − Var(x̂_Σ)``, the
    efficient estimator's variance subtracted; Hausman 1978). Both 0 where no discrepancy was
    detected (the two weightings are one)."""
    mu, prec = logp.prior_terms()
    centre = logp.emulators[0].centre
    n = centre.size
    a_s, g_s = np.diag(prec), prec * (centre - mu)
    a_0, g_0, b_0 = a_s.copy(), g_s.copy(), np.diag(prec)
    for e, e0 in zip(logp.emulators, noise_only, strict=True):
        r = e.residuals(centre)[0]
        jw = weigh(e.slope.T, e.targets, whitening=e.whitening).T
        a_s, g_s = a_s + jw.T @ jw, g_s + jw.T @ r
        r0 = e0.residuals(centre)[0]
        j0 = weigh(e0.slope.T, e0.targets, whitening=e0.whitening).T
        a_0, g_0 = a_0 + j0.T @ j0, g_0 + j0.T @ r0
        # covariance of the noise-weighted residuals when the discrepancy model holds
        m = e.n_levels
        t = linalg.solve_triangular(e0.whitening, e.whitening, lower=True)
        cov = np.eye(r0.size)
        cov[:m, :m] = t @ t.T
        b_0 = b_0 + j0.T @ cov @ j0
    inv_s, inv_0 = np.linalg.pinv(a_s, hermitian=True), np.linalg.pinv(a_0, hermitian=True)
    delta = inv_s @ g_s - inv_0 @ g_0   # x̂₀ − x̂_Σ
    var = np.diag(inv_0 @ b_0 @ inv_0 - inv_s)
    with np.errstate(invalid="ignore", divide="ignore"):
        z = np.where(var > 1e-12 * np.abs(np.diag(inv_0)), delta / np.sqrt(np.abs(var)), 0.0)
    return np.nan_to_num(delta)[:n], np.nan_to_num(z)[:n]


@dataclass(frozen=True)
class Posterior:
    """The joint posterior of both stages and what it says per key (``to_dict`` → ``--json``).

    ``draws_log`` are ln θ (draws × keys); ``summary`` the per-key entries of ``params``.
    """

    keys: tuple[str, ...]
    draws_log: np.ndarray
    log_posterior: np.ndarray
    summary: Mapping[str, dict[str, Any]]
    correlation: np.ndarray
    condition_number: float
    trade_offs: tuple[tuple[str, str, float], ...]
    weakest: tuple[str, ...]
    sampler: Mapping[str, Any]
    discrepancy: Mapping[str, Any] = field(default_factory=dict)
    emulator: Mapping[str, Any] = field(default_factory=dict)
    adequacy: Mapping[str, Any] = field(default_factory=dict)
    holdout: Mapping[str, Any] = field(default_factory=dict)
    #: simulations made for the posterior (the cross-stage Jacobian and the emulator checks)
    n_evaluations: int = 0
    #: the log posterior the draws were sampled from (its emulators and priors; not written)
    model: LogPosterior | None = field(default=None, repr=False, compare=False)
    #: the model class's log evidence (:mod:`dropkit.studies._evidence`), when computed
    evidence: Mapping[str, Any] = field(default_factory=dict)

    @property
    def values(self) -> dict[str, float]:
        """The posterior median of each key, in its unit."""
        return {k: float(s["value"]) for k, s in self.summary.items()}

    @property
    def median_log(self) -> np.ndarray:
        return np.median(self.draws_log, axis=0)

    def samples(self) -> dict[str, np.ndarray]:
        """Columns of ``<stem>.posterior.parquet``: θ per key (its unit) and ``log_posterior``."""
        out = {k: np.exp(self.draws_log[:, i]) for i, k in enumerate(self.keys)}
        return out | {"log_posterior": np.asarray(self.log_posterior, dtype=np.float64)}

    def with_checks(self, **kw: Any) -> Posterior:
        return replace(self, **kw)

    def to_dict(self) -> dict[str, Any]:
        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {
            "params": {k: dict(v) for k, v in self.summary.items()},
            "correlation": {"keys": list(self.keys), "joint": True,
                            "matrix": [[num(v) for v in row] for row in self.correlation]},
            "identifiability": {
                "contraction_min": CONTRACTION_MIN, "condition_number": num(self.condition_number),
                "condition_max": CONDITION_MAX, "weakest_direction": list(self.weakest),
                "trade_offs": [{"keys": [a, b], "correlation": c} for a, b, c in self.trade_offs],
                "not_identifiable": [k for k, s in self.summary.items()
                                     if s["verdict"].startswith("not identifiable")]},
            "posterior": {"joint": True, "stages": "both stages sampled jointly",
                          **dict(self.sampler), "emulator": dict(self.emulator)},
            "discrepancy": dict(self.discrepancy),
            "adequacy": dict(self.adequacy),
            "holdout": dict(self.holdout),
            **({"evidence": dict(self.evidence)} if self.evidence else {}),
        }


def summarise(logp: LogPosterior, draws: np.ndarray, lp: np.ndarray, sampler: Mapping[str, Any],
              *, stage_of: Mapping[str, str], flat: Mapping[str, bool],
              model_form: tuple[np.ndarray, np.ndarray] | None = None,
              dominated: Mapping[str, str] | None = None) -> Posterior:
    """Intervals, contraction, verdicts and trade-offs of posterior ``draws`` (module
    docstring); ``flat`` marks keys whose stage profile was flat; ``model_form`` the pull and
    z of :func:`model_form_z`: a key is "compensating for model-form error" when the Hausman
    test rejects at :data:`MODEL_FORM_LEVEL`, when the pull exceeds its interval's half-width
    (the model-form error, apportioned to the key instead of the discrepancy, would move it
    out of its own interval), or when it is in ``dominated`` (key → the reason: a section it
    changes has a discrepancy above its noise, where a calibrated value is the model class's
    best fit, not the site's physical value: Brynjarsdóttir & O'Hagan 2014, "Learning about
    physical parameters: the importance of model discrepancy", Inverse Problems 30, 114007)."""
    params = logp.parameters
    keys = tuple(p.key for p in params)
    lo, hi = logp.bounds
    n = len(keys)
    corr = np.corrcoef(draws.T) if n > 1 else np.ones((1, 1))
    corr = np.atleast_2d(corr)
    evals, evecs = np.linalg.eigh(corr)
    cond = float(evals[-1] / evals[0]) if evals[0] > 0 else math.inf
    weakest = tuple(keys[i] for i in range(n)
                    if cond > CONDITION_MAX and abs(evecs[i, 0]) > LOADING_MIN)
    pairs = tuple((keys[i], keys[j], float(corr[i, j])) for i in range(n)
                  for j in range(i + 1, n) if abs(corr[i, j]) > RHO_MAX)
    in_pair = {k for a, b, _ in pairs for k in (a, b)}
    z_crit = float(stats.norm.ppf(0.5 + MODEL_FORM_LEVEL / 2))
    laplace = np.sqrt(np.clip(np.diag(logp.laplace_covariance(np.median(draws, axis=0))),
                              0, None))
    summary = {}
    for i, p in enumerate(params):
        x = draws[:, i]
        q = np.quantile(x, [0.025, 0.16, 0.5, 0.84, 0.975])
        sd = float(np.std(x))
        contraction = 1.0 - sd ** 2 / prior_variance(p)
        at_bound = bool(max(np.mean(x < lo[i] + BOUND_TOL_LOG),
                            np.mean(x > hi[i] - BOUND_TOL_LOG)) > 0.025)
        reasons = []
        if contraction < CONTRACTION_MIN:
            reasons.append(f"posterior contraction {contraction:.2f} < {CONTRACTION_MIN:g}: "
                           "held by its prior or bounds")
        if sd > SE_LOG_MAX:
            reasons.append(f"log standard deviation {sd:.2f} > {SE_LOG_MAX:g}")
        if flat.get(p.key):
            reasons.append("flat profile")
        weak = []
        if sd > WEAK_SE_LOG:
            weak.append(f"log standard deviation {sd:.2f} > {WEAK_SE_LOG:g}")
        if at_bound:
            weak.append("the posterior reaches a bound")
        if p.key in in_pair:
            weak.append(f"trades off (|correlation| > {RHO_MAX:g})")
        if p.key in weakest:
            weak.append(f"loads on the weakest direction (condition number {cond:.3g})")
        verdict = ("not identifiable from these data" if reasons else
                   "weak" if weak else "well determined")
        pull, z = (float(model_form[0][i]), float(model_form[1][i])) if model_form \
            is not None else (0.0, 0.0)
        pull_sd = pull / sd if sd > 0 else 0.0
        why = [f"Hausman z {z:+.2f}"] if abs(z) > z_crit else []
        if abs(pull_sd) > z_crit:
            why.append(f"pull {pull_sd:+.1f} posterior sd")
        if dominated and p.key in dominated:
            why.append(dominated[p.key])
        compensating = bool(why)
        summary[p.key] = {
            "value": math.exp(q[2]), "low_95": math.exp(q[0]), "high_95": math.exp(q[4]),
            "low_68": math.exp(q[1]), "high_68": math.exp(q[3]), "se_log": sd,
            "spread_factor": math.exp(sd), "laplace_se_log": float(laplace[i]),
            "prior_sd_log": math.sqrt(prior_variance(p)), "contraction": contraction,
            "at_bound": at_bound, "verdict": verdict, "reasons": reasons + weak,
            "model_form_z": z, "model_form_pull_sd": pull_sd,
            "model_form": "compensating for model-form error" if compensating else None,
            "model_form_reasons": why,
            "stage": stage_of.get(p.key), "interval": "posterior quantiles (joint, both stages)",
        }
    return Posterior(keys, draws, lp, summary, corr, cond, pairs, weakest, dict(sampler))


def emulator_check(emulators: Sequence[SectionEmulator],
                   checks: Sequence[Sequence[tuple[np.ndarray, SimulatedTargets]]]
                   ) -> dict[str, Any]:
    """Largest and rms difference of emulated from simulated band levels at check points
    (one list of ``(x, simulated)`` per section), dB."""
    errs = []
    d_loglike: dict[int, float] = {}  # per check point, summed over the sections
    for e, pts in zip(emulators, checks, strict=True):
        for i, (x, sim) in enumerate(pts):
            diff = e.predict(x)[0] - target_vector(sim, e.targets)
            errs.append(diff[:e.n_levels])
            r_sim = weigh(target_vector(sim, e.targets) - measured_vector(e.targets), e.targets,
                          model_error_db=e.model_error_db, whitening=e.whitening)
            r_em = e.residuals(x)[0]
            d_loglike[i] = d_loglike.get(i, 0.0) - 0.5 * float(r_em @ r_em - r_sim @ r_sim)
    if not errs:
        return {"n_points": 0}
    err = np.abs(np.concatenate(errs))
    return {"n_points": sum(len(p) for p in checks), "max_error_db": float(err.max()),
            "rms_error_db": float(np.sqrt(np.mean(err ** 2))),
            "p95_error_db": float(np.quantile(err, 0.95)),
            # ln L(emulator) − ln L(simulator) at the check points: what the emulator's error
            # does to the likelihood (and so to the evidence, :mod:`dropkit.studies._evidence`)
            "log_likelihood_error_max": float(max(abs(v) for v in d_loglike.values())),
            "form": "quadratic in ln θ along the posterior's principal axes about the optimum, "
                    "weighted least squares on the fit's simulations and axial probes",
            "checked_at": "posterior draws (the median and random draws)"}
