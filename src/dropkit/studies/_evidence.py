"""The evidence of a calibrated model class: nested sampling over the joint posterior's model.

The log evidence of a model class M given the data y (Lam, Hu & Wong 2014, "Bayesian model
class selection", and Beck & Yuen 2004, J. Eng. Mech. 130),

    ln Z = ln p(y | M) = ln ∫ L(x) π(x) dx,    x = ln θ,

is computed over the same likelihood and prior the joint posterior samples
(:class:`dropkit.studies._posterior.LogPosterior`): each section's targets from its emulator,
the level residuals whitened by the discrepancy's covariance ``K + diag(se²)`` at its
maximum-likelihood σ_d, ℓ, ρ (a plug-in: the evidence is conditional on them, an empirical-Bayes
evidence that does not charge for those hyperparameters), the flight time and the ln peak ratio
with their fixed σ. Unlike the posterior, the evidence needs the normalised densities:

- ``ln L(x) = −½ |W (s(x) − y)|² − (m/2) ln 2π + ln |det W|`` per section (W the weighting of
  :func:`dropkit.studies._fit.weigh`, ``Wᵀ W = Σ⁻¹``), so a candidate whose discrepancy is larger
  pays for it in ``ln |det W|``;
- ``π(x)``: uniform in ``x`` inside the bounds (density ``1/(ln high − ln low)``) where no prior is
  given, else the log-normal prior truncated to the bounds (a normal in ``x``, renormalised).

The evidence therefore depends on the bounds of keys without a prior (an Occam factor: twice
the width, ln 2 less evidence for each such key the data determine), which is why candidates
compared must share the bounds and priors of their common keys.

Sampler: dynesty's static nested sampler (Speagle 2020, MNRAS 493; Skilling 2006, Bayesian
Analysis 1), its unit cube mapped onto the prior by the inverse CDF of each key; ``logzerr`` is
its own error estimate (the statistical one of the prior-volume shrinkage, Skilling 2006 §9).
A Laplace evidence at the posterior mode is given beside it as a check
(``ln L + ln π + (n/2) ln 2π + ½ ln det Σ``, Kass & Raftery 1995 eq. 4; it ignores truncation
by the bounds).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from scipy import optimize, special

from dropkit.sim._blas import one_blas_thread
from dropkit.studies._fit import FitParameter, weigh
from dropkit.studies._posterior import LogPosterior

#: dynesty's live points and its stopping criterion (the remaining ln Z estimated below this);
#: dropkit choice: 400 live points give a ln Z error of about √(H/400) ≈ 0.2–0.3 for the
#: information H ≈ 20–40 nats of a calibration, below the differences that matter (ln B ≥ 1)
N_LIVE = 400
DLOGZ = 0.05


@dataclass(frozen=True)
class Evidence:
    """The log evidence of one model class and how it was computed.

    Attributes
    ----------
    log_z, log_z_err : float
        ln Z and dynesty's error estimate of it (nats).
    laplace_log_z : float
        The Laplace approximation at the posterior mode (a check; nats).
    information_nats : float
        The information H (Kullback–Leibler divergence of posterior from prior), nats.
    n_calls : int
        Likelihood evaluations the sampler made.
    sampler : str
        What computed it.
    shift_sd_max : float or None
        Largest difference of the nested sampler's posterior mean from the reference draws'
        (the MCMC of the joint posterior), in their standard deviations: large when the
        sampler found mass the MCMC did not (a second mode of the emulator far from the fit,
        where it is not checked), and then ln Z is not to be trusted.
    """

    log_z: float
    log_z_err: float
    laplace_log_z: float
    information_nats: float
    n_calls: int
    sampler: str
    shift_sd_max: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"log_z": self.log_z, "log_z_err": self.log_z_err,
                "laplace_log_z": self.laplace_log_z, "information_nats": self.information_nats,
                "n_calls": self.n_calls, "sampler": self.sampler,
                "shift_sd_max": self.shift_sd_max,
                "likelihood": "emulated targets, discrepancy at its ML values (plug-in)",
                "prior": "uniform in ln(value) within the bounds, or the log-normal prior "
                         "truncated to them"}


def _log_det_weighting(logp: LogPosterior) -> float:
    """Σ over sections of ``ln |det W| − (m/2) ln 2π`` (module docstring)."""
    total = 0.0
    for e in logp.emulators:
        m = e.value.size
        w = weigh(np.eye(m), e.targets, model_error_db=e.model_error_db, whitening=e.whitening)
        total += float(np.sum(np.log(np.abs(np.diag(w))))) - 0.5 * m * math.log(2 * math.pi)
    return total


def log_likelihood(logp: LogPosterior) -> Callable[[np.ndarray], np.ndarray]:
    """The normalised ``ln L(x)`` of ``logp``'s sections (k × n points → k values; −∞ outside
    the bounds). ``W`` is triangular (a Cholesky solve, then diagonal scalings), so its
    determinant is the product of its diagonal."""
    const = _log_det_weighting(logp)
    flat = LogPosterior(logp.emulators, tuple(replace(p, prior=None) for p in logp.parameters))
    chi2 = flat.compiled()
    return lambda x: chi2(x) + const


def _prior_terms(parameters: Sequence[FitParameter]) -> dict[str, np.ndarray]:
    lo = np.array([p.log_bounds[0] for p in parameters])
    hi = np.array([p.log_bounds[1] for p in parameters])
    has = np.array([p.prior is not None for p in parameters])
    # a key without a prior: any finite normal (unused; keeps the terms below finite)
    mu = np.where(has, [math.log(p.prior[0]) if p.prior else 0.0 for p in parameters],
                  0.5 * (lo + hi))
    sd = np.where(has, [p.prior[1] if p.prior else 1.0 for p in parameters], hi - lo)
    c_lo, c_hi = special.ndtr((lo - mu) / sd), special.ndtr((hi - mu) / sd)
    return {"lo": lo, "hi": hi, "has": has, "mu": mu, "sd": sd, "c_lo": c_lo, "c_hi": c_hi}


def prior_transform(parameters: Sequence[FitParameter]) -> Callable[[np.ndarray], np.ndarray]:
    """The unit cube → ``x`` by each key's inverse prior CDF (uniform in ``x`` between the
    bounds, or the truncated normal of its log-normal prior)."""
    t = _prior_terms(parameters)

    def transform(u: np.ndarray) -> np.ndarray:
        uniform = t["lo"] + u * (t["hi"] - t["lo"])
        normal = t["mu"] + t["sd"] * special.ndtri(t["c_lo"] + u * (t["c_hi"] - t["c_lo"]))
        return np.clip(np.where(t["has"], normal, uniform), t["lo"], t["hi"])

    return transform


def log_prior(parameters: Sequence[FitParameter]) -> Callable[[np.ndarray], float]:
    """The normalised prior density ``ln π(x)`` (one point, inside the bounds)."""
    t = _prior_terms(parameters)
    uniform = -np.log(t["hi"] - t["lo"])
    norm = -np.log(t["sd"] * math.sqrt(2 * math.pi) * (t["c_hi"] - t["c_lo"]))

    def lp(x: np.ndarray) -> float:
        normal = norm - 0.5 * ((x - t["mu"]) / t["sd"]) ** 2
        return float(np.sum(np.where(t["has"], normal, uniform)))

    return lp


def laplace_log_evidence(logp: LogPosterior, start: np.ndarray) -> float:
    """The Laplace evidence (module docstring) at the mode of ``logp`` found from ``start``
    (bounded L-BFGS-B), with the Gauss–Newton covariance there."""
    f = logp.compiled()
    lo, hi = logp.bounds
    res = optimize.minimize(lambda x: -float(f(x)[0]), np.clip(start, lo, hi),
                            method="L-BFGS-B", bounds=list(zip(lo, hi, strict=True)))
    mode = res.x
    cov = logp.laplace_covariance(mode)
    sign, logdet = np.linalg.slogdet(cov)
    if sign <= 0:
        return -math.inf
    n = mode.size
    ll = float(log_likelihood(logp)(mode)[0])
    return float(ll + log_prior(logp.parameters)(mode) + 0.5 * n * math.log(2 * math.pi)
                 + 0.5 * logdet)


def log_evidence(logp: LogPosterior, *, start: np.ndarray | None = None, seed: int = 0,
                 n_live: int = N_LIVE, dlogz: float = DLOGZ,
                 reference_draws: np.ndarray | None = None) -> Evidence:
    """ln Z of ``logp``'s model class by nested sampling (module docstring).

    Parameters
    ----------
    logp : LogPosterior
        The joint posterior's model (emulators, discrepancy whitening, priors, bounds).
    start : ndarray, optional
        A point near the mode (ln θ) for the Laplace check (default: mid-bounds).
    seed : int
        Seed of the sampler.
    n_live : int
        Live points.
    dlogz : float
        Stop when the remaining evidence is estimated below this, nats.
    reference_draws : ndarray, optional
        Draws × keys (ln θ) of the same posterior by another sampler, for
        :attr:`Evidence.shift_sd_max`.

    Returns
    -------
    Evidence

    Examples
    --------
    One key, one band measured at 0.3 dB ± 0.1 dB whose level is ``x`` (ln θ), a uniform prior
    over x ∈ [−1, 1]: Z = ½ ∫ N(0.3; x, 0.1²) dx ≈ ½, ln Z ≈ −0.69.

    >>> import math
    >>> import numpy as np
    >>> from dropkit.dsp.iec61260 import Bands
    >>> from dropkit.studies._fit import FitParameter
    >>> from dropkit.studies._posterior import LogPosterior, SectionEmulator
    >>> from dropkit.studies._targets import PositionTarget, SectionTargets
    >>> one = PositionTarget(level_db=np.array([0.3]), se_db=np.array([0.1]),
    ...                      per_drop_db=np.full((2, 1), 0.3))
    >>> t = SectionTargets(section="s", bands=Bands.from_index(np.array([0])),
    ...                    positions={"rail": one}, flight_s=None, per_drop_flight_s=(None,) * 2,
    ...                    log_peak_ratio=None, per_drop_log_peak_ratio=(None,) * 2,
    ...                    drop_ids=("d1", "d2"))
    >>> em = SectionEmulator("reference", t, np.zeros(1), np.zeros(1), np.ones((1, 1)),
    ...                      np.zeros((1, 1)), whitening=np.array([[0.1]]))
    >>> p = FitParameter("a", 1.0, math.exp(-1), math.exp(1))
    >>> ev = log_evidence(LogPosterior((em,), (p,)), n_live=100)
    >>> abs(ev.log_z - math.log(0.5)) < 3 * ev.log_z_err
    True
    """
    import dynesty

    lo, hi = logp.bounds
    loglike = log_likelihood(logp)
    n = lo.size
    sampler = dynesty.NestedSampler(lambda x: float(loglike(x)[0]),
                                    prior_transform(logp.parameters), n, nlive=n_live,
                                    rstate=np.random.default_rng(seed))
    with one_blas_thread():  # products of ~100 × 10: threads only contend (sim.integrate)
        sampler.run_nested(dlogz=dlogz, print_progress=False)
    r = sampler.results
    x0 = 0.5 * (lo + hi) if start is None else np.asarray(start, dtype=float)
    shift = None
    if reference_draws is not None:
        w = np.exp(r["logwt"] - r["logwt"].max())
        mean = np.average(r["samples"], axis=0, weights=w)
        ref = np.asarray(reference_draws, dtype=float)
        sd = np.std(ref, axis=0)
        shift = float(np.max(np.abs(mean - ref.mean(axis=0)) / np.where(sd > 0, sd, np.inf)))
    return Evidence(log_z=float(r["logz"][-1]), log_z_err=float(r["logzerr"][-1]),
                    laplace_log_z=laplace_log_evidence(logp, x0),
                    information_nats=float(r["information"][-1]),
                    n_calls=int(np.sum(r["ncall"])),
                    sampler=f"dynesty {dynesty.__version__} (static nested sampling, "
                            f"{n_live} live points)", shift_sd_max=shift)


def model_probabilities(log_z: Sequence[float], log_prior_odds: Sequence[float] | None = None
                        ) -> np.ndarray:
    """Posterior model probabilities ``P(M_k | y) ∝ Z_k P(M_k)`` (equal prior probabilities by
    default; ``log_prior_odds`` their logarithms up to a constant).

    Examples
    --------
    >>> import math
    >>> model_probabilities([0.0, math.log(3.0)]).round(3).tolist()
    [0.25, 0.75]
    """
    a = np.asarray(log_z, dtype=float)
    if log_prior_odds is not None:
        a = a + np.asarray(log_prior_odds, dtype=float)
    return np.exp(a - special.logsumexp(a))
