"""Model discrepancy of band levels: a Gaussian process in log-frequency, correlated across rows.

Model (Kennedy & O'Hagan 2001, "Bayesian calibration of computer models", JRSS B 63: their
``z = ρ η(x, θ) + δ(x) + e`` with ρ = 1). The residual ``r = L_meas − L_sim`` (dB) of band ``i``
on row ``a`` (a position, or a position of one section: rows are flattened positions ×
sections) is ``r_ai = μ_a + δ_ai + ε_ai`` with

- ``ε_ai ~ N(0, se_ai²)``, se the drop-to-drop standard error, independent between bands, and
  between rows unless ``cov(ε_ai, ε_bi) = C_ab se_ai se_bi`` (``noise_correlation`` C); plus,
  where given, a ``noise_extra`` covariance correlated between bands too;
- ``δ ~ GP(0, K)``, ``K = σ_d² · C(ρ) ⊗ R(ℓ)``: ``R_ij = exp(−|log₂ f_i − log₂ f_j| / ℓ)``, the
  Matérn ν = ½ (exponential, Ornstein–Uhlenbeck) kernel of Rasmussen & Williams, "Gaussian
  Processes for Machine Learning", 2006, eq. (4.14), i.e. an AR(1) over bands of equal spacing
  (lag-1 correlation ``exp(−1/(3ℓ))`` between third-octave bands), ℓ in octaves; ``C(ρ)`` the
  equicorrelation ``(1 − ρ) I + ρ 11ᵀ`` between rows, ``ρ ∈ (−1/(p − 1), 1)`` for p rows (one
  coefficient, identifiable with 2–6 rows; dropkit choice);
- ``μ_a`` an optional constant offset per row (``offsets=True``), integrated out with a flat
  prior: the restricted likelihood of R&W eq. (2.45).

Estimator: σ_d, ℓ, ρ maximise the log marginal likelihood (R&W eq. (2.30); its gradient
eq. (5.9)) by L-BFGS-B in ``(ln σ_d, ln ℓ, logit ρ)``, on a Cholesky factor, from the best of a
small grid of starts. ``ln σ_d`` is bounded below at :data:`SIGMA_MIN_DB`, far under any drop
noise, so σ_d can shrink to the noise floor. The interval of σ_d is the profile-likelihood
interval ``{σ : 2 (ℓ̂ − max_{ℓ,ρ} ℓ(σ, ·)) ≤ χ²₁(level)}``; its lower end is 0 when the model
without discrepancy (σ_d = 0) lies inside it. Rule (dropkit choice): ``sigma_db`` is reported 0
(and ℓ, ρ as ``None``) unless the likelihood-ratio statistic against σ_d = 0 exceeds
``χ²₁(0.95) = 3.84``, i.e. unless the 95 % profile interval excludes 0. On its boundary the
statistic is ½χ²₀ + ½χ²₁ with ℓ, ρ known (Self & Liang 1987, JASA 82), a 2.5 % test; ℓ and ρ are
undefined under the null (Davies 1977), which makes the rate of false detections larger
(measured in ``docs/discrepancy.md``).

Hand-written on scipy: scikit-learn's ``GaussianProcessRegressor`` (or GPy) fits a kernel with
a scalar noise, not a known correlated noise with a Kronecker row structure, a restricted
likelihood for offsets and a profile interval at the σ_d = 0 boundary (a few lines of scipy).

For the calibration: :func:`gls_covariance` is the generalised least-squares (Gauss–Newton)
parameter covariance under a full residual covariance, :func:`effective_bands` the number of
independent values that covariance amounts to.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import linalg, optimize, stats
from scipy.special import expit

from dropkit.sim._blas import one_blas_thread
from dropkit.studies._fit import CalibrationError
from dropkit.studies._noise import noise_covariance

#: lower bound of σ_d in the optimiser, dB: 50× under the smallest drop-to-drop se (0.05 dB)
SIGMA_MIN_DB = 1e-3
#: upper bound of σ_d, dB
SIGMA_MAX_DB = 100.0
#: bounds of the correlation length ℓ, octaves (0.05: adjacent third-octave bands independent,
#: correlation 1e-3; 30: nearly constant over 8 octaves)
ELL_BOUNDS_OCT = (0.05, 30.0)
#: bound of the logit of ρ (ρ within 1e-3 of the ends of its range)
LOGIT_RHO_MAX = 7.0
#: level of the profile interval of σ_d and of the likelihood-ratio test against σ_d = 0
LEVEL = 0.95
#: starts of the optimiser: correlation lengths (octaves) × row correlations
START_ELL_OCT = (1.0 / 3.0, 1.0, 3.0)
START_RHO = (0.0, 0.6)
#: step in ln σ_d when bracketing the ends of the profile interval
_BRACKET_STEP = 0.4
#: tolerance of the ends of the profile interval in ln σ_d (0.5 %)
_PROFILE_XTOL = 5e-3


@dataclass(frozen=True)
class _Layout:
    """Observed values of a rows × bands residual table, flattened row-major."""

    n_rows: int
    dist_oct: np.ndarray       # bands × bands, |log2 f_i − log2 f_j|
    observed: np.ndarray       # (n_rows·n_bands,) bool
    y: np.ndarray              # observed residuals, dB
    noise_cov: np.ndarray      # observed noise covariance, dB² (diagonal se² by default)
    basis: np.ndarray          # observed × g (row indicators) or observed × 0

    @property
    def n(self) -> int:
        return int(self.y.size)


def _distances(freq_hz: Sequence[float] | np.ndarray) -> np.ndarray:
    f = np.asarray(freq_hz, dtype=np.float64)
    if f.ndim != 1 or f.size < 2 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise CalibrationError(f"band centres must be ≥ 2 finite frequencies > 0 Hz, got "
                               f"{f.size} with min {np.min(f, initial=np.inf):g} Hz")
    x = np.log2(f)
    return np.abs(x[:, None] - x[None, :])


def _layout(residual_db: np.ndarray, se_db: np.ndarray, freq_hz: Sequence[float] | np.ndarray,
            offsets: bool, noise_correlation: np.ndarray | None = None,
            noise_extra: np.ndarray | None = None) -> _Layout:
    """Validate a residual table (rows × bands, NaN = not observed) and flatten it."""
    r = np.atleast_2d(np.asarray(residual_db, dtype=np.float64))
    se = np.atleast_2d(np.asarray(se_db, dtype=np.float64))
    dist = _distances(freq_hz)
    if r.ndim != 2 or r.shape != se.shape or r.shape[1] != dist.shape[0]:
        raise CalibrationError(f"residuals {r.shape} and standard errors {se.shape} must both be "
                               f"rows × {dist.shape[0]} bands")
    observed = np.isfinite(r).ravel()
    se_obs = se.ravel()[observed]
    if not np.all(np.isfinite(se_obs) & (se_obs > 0)):
        raise CalibrationError("every observed band needs a finite standard error > 0 dB, got "
                               f"min {np.nanmin(se_obs) if se_obs.size else float('nan'):g} dB")
    rows = np.repeat(np.arange(r.shape[0]), r.shape[1])[observed]
    basis = (rows[:, None] == np.unique(rows)[None, :]).astype(np.float64) if offsets \
        else np.zeros((rows.size, 0))
    n_free = 3 + basis.shape[1]
    if rows.size <= n_free + 1:
        raise CalibrationError(f"{rows.size} observed band levels cannot fit a discrepancy "
                               f"(need more than {n_free + 1})")
    return _Layout(r.shape[0], dist, observed, r.ravel()[observed],
                   noise_covariance(np.where(np.isfinite(r), se, np.nan), noise_correlation,
                                    noise_extra),
                   basis)


def _rho_min(n_rows: int) -> float:
    return -1.0 / (n_rows - 1) if n_rows > 1 else 0.0


def _rho(z: float, n_rows: int) -> tuple[float, float]:
    """ρ and dρ/dz of the logit ``z`` on ``(−1/(p − 1), 1)``."""
    lo = _rho_min(n_rows)
    e = float(expit(z))
    return lo + (1.0 - lo) * e, (1.0 - lo) * e * (1.0 - e)


def _logit_rho(rho: float, n_rows: int) -> float:
    lo = _rho_min(n_rows)
    e = min(max((rho - lo) / (1.0 - lo), 1e-9), 1 - 1e-9)
    return math.log(e / (1.0 - e))


def _correlation(dist_oct: np.ndarray, n_rows: int, ell_oct: float, rho: float,
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``C ⊗ R``, ``C ⊗ ∂R/∂ln ℓ`` and ``∂C/∂ρ ⊗ R`` over all rows × bands."""
    band = np.exp(-dist_oct / ell_oct)
    rows = (1.0 - rho) * np.eye(n_rows) + rho
    n = n_rows * band.shape[0]

    def kron(a: np.ndarray, b: np.ndarray) -> np.ndarray:  # np.kron without its overhead
        return (a[:, None, :, None] * b[None, :, None, :]).reshape(n, n)

    return (kron(rows, band), kron(rows, band * dist_oct / ell_oct),
            kron(np.ones((n_rows, n_rows)) - np.eye(n_rows), band))


def _restricted(cov: np.ndarray, lay: _Layout) -> tuple[float, np.ndarray, np.ndarray]:
    """Log (restricted) marginal likelihood, ``P y`` and ``P`` for covariance ``cov``.

    R&W eq. (2.30), with row offsets integrated out eq. (2.45): ``P = K⁻¹ − K⁻¹H A⁻¹ HᵀK⁻¹``,
    ``A = HᵀK⁻¹H``.
    """
    factor = linalg.cho_factor(cov, lower=True, check_finite=False)
    inv = linalg.cho_solve(factor, np.eye(lay.n), check_finite=False)
    logdet = 2.0 * np.sum(np.log(np.diag(factor[0])))
    g = lay.basis.shape[1]
    if g:
        kh = inv @ lay.basis
        a_factor = linalg.cho_factor(lay.basis.T @ kh, lower=True, check_finite=False)
        inv = inv - kh @ linalg.cho_solve(a_factor, kh.T, check_finite=False)
        logdet += 2.0 * np.sum(np.log(np.diag(a_factor[0])))
    alpha = inv @ lay.y
    ll = -0.5 * lay.y @ alpha - 0.5 * logdet - 0.5 * (lay.n - g) * math.log(2.0 * math.pi)
    return float(ll), alpha, inv


def _loglik(theta: np.ndarray, lay: _Layout) -> tuple[float, np.ndarray]:
    """Log marginal likelihood at ``(ln σ_d, ln ℓ, logit ρ)`` and its gradient (R&W eq. (5.9))."""
    sigma2 = math.exp(2.0 * theta[0])
    rho, drho = _rho(theta[2], lay.n_rows)
    corr, d_ell, d_rho = (_observed(m, lay)
                          for m in _correlation(lay.dist_oct, lay.n_rows, math.exp(theta[1]), rho))
    ll, alpha, p = _restricted(sigma2 * corr + lay.noise_cov, lay)
    grad = np.array([0.5 * (alpha @ dk @ alpha - np.sum(p * dk))
                     for dk in (2.0 * sigma2 * corr, sigma2 * d_ell, sigma2 * drho * d_rho)])
    return ll, grad


def _observed(matrix: np.ndarray, lay: _Layout) -> np.ndarray:
    """The rows and columns of the observed values."""
    return matrix if lay.observed.all() else matrix[np.ix_(lay.observed, lay.observed)]


def _bounds(n_rows: int) -> list[tuple[float, float]]:
    z = LOGIT_RHO_MAX if n_rows > 1 else 0.0
    return [(math.log(SIGMA_MIN_DB), math.log(SIGMA_MAX_DB)),
            (math.log(ELL_BOUNDS_OCT[0]), math.log(ELL_BOUNDS_OCT[1])), (-z, z)]


def _maximise(lay: _Layout, start: np.ndarray, free: Sequence[int],
              ) -> tuple[float, np.ndarray]:
    """Maximise over the parameters ``free`` from ``start``; the others held."""
    bounds = _bounds(lay.n_rows)
    free = [i for i in free if bounds[i][0] < bounds[i][1]]
    theta = np.clip(start, [b[0] for b in bounds], [b[1] for b in bounds])

    def neg(x: np.ndarray) -> tuple[float, np.ndarray]:
        full = theta.copy()
        full[free] = x
        ll, grad = _loglik(full, lay)
        return -ll, -grad[free]

    res = optimize.minimize(neg, theta[free], jac=True, method="L-BFGS-B",
                            bounds=[bounds[i] for i in free])
    theta[free] = res.x
    return -float(res.fun), theta


@dataclass(frozen=True)
class Discrepancy:
    """A fitted model discrepancy (module docstring).

    Attributes
    ----------
    sigma_db : float
        Reported standard deviation σ_d of the discrepancy, dB; 0 when the likelihood-ratio
        test against σ_d = 0 is not significant.
    correlation_octaves : float or None
        Correlation length ℓ in log₂ f, octaves (``None`` when ``sigma_db`` is 0).
    position_correlation : float or None
        Equicorrelation ρ between rows (``None`` with one row or when ``sigma_db`` is 0).
    sigma_low_db, sigma_high_db : float
        Profile-likelihood interval of σ_d at ``level``, dB (low 0 when σ_d = 0 is inside).
    level : float
        Level of the interval and of the test.
    sigma_ml_db : float
        Maximum-likelihood σ_d before the test, dB.
    lr_statistic : float
        ``2 (ℓ̂ − ℓ₀)``, the likelihood ratio against σ_d = 0.
    log_likelihood, log_likelihood_null : float
        Log (restricted) marginal likelihood at the optimum and at σ_d = 0.
    offsets_db : tuple of float or None
        Generalised-least-squares offset per row, dB (``None`` when not estimated).
    n_rows, n_values : int
        Rows (positions × sections) and observed band levels fitted.
    effective_bands : float
        Effective number of independent values among the ``n_values`` under the fitted
        covariance (:func:`effective_bands`).
    """

    sigma_db: float
    correlation_octaves: float | None
    position_correlation: float | None
    sigma_low_db: float
    sigma_high_db: float
    level: float
    sigma_ml_db: float
    lr_statistic: float
    log_likelihood: float
    log_likelihood_null: float
    offsets_db: tuple[float, ...] | None
    n_rows: int
    n_values: int
    effective_bands: float

    @property
    def significant(self) -> bool:
        """Whether a discrepancy is detected (``sigma_db > 0``)."""
        return self.sigma_db > 0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (``None`` for an undefined or infinite value)."""
        def num(x: float | None) -> float | None:
            return float(x) if x is not None and math.isfinite(x) else None

        return {
            "sigma_db": num(self.sigma_db),
            "correlation_octaves": num(self.correlation_octaves),
            "position_correlation": num(self.position_correlation),
            "sigma_low_db": num(self.sigma_low_db), "sigma_high_db": num(self.sigma_high_db),
            "level": self.level, "significant": self.significant,
            "sigma_ml_db": num(self.sigma_ml_db), "lr_statistic": num(self.lr_statistic),
            "log_likelihood": num(self.log_likelihood),
            "log_likelihood_null": num(self.log_likelihood_null),
            "offsets_db": None if self.offsets_db is None else [float(x) for x in self.offsets_db],
            "n_rows": self.n_rows, "n_values": self.n_values,
            "effective_bands": num(self.effective_bands),
        }

    def covariance(self, freq_hz: Sequence[float] | np.ndarray, n_rows: int) -> np.ndarray:
        """Covariance of δ over ``n_rows`` rows × the bands ``freq_hz``, row-major, dB².

        ``σ_d² · C(ρ) ⊗ R(ℓ)`` (module docstring); zeros when ``sigma_db`` is 0.
        """
        dist = _distances(freq_hz)
        if self.sigma_db == 0 or self.correlation_octaves is None:
            return np.zeros((n_rows * dist.shape[0],) * 2)
        rho = self.position_correlation if self.position_correlation is not None else 0.0
        return self.sigma_db ** 2 * _correlation(dist, n_rows, self.correlation_octaves, rho)[0]

    def total_covariance(self, freq_hz: Sequence[float] | np.ndarray, se_db: np.ndarray,
                         noise_correlation: np.ndarray | None = None,
                         noise_extra: np.ndarray | None = None) -> np.ndarray:
        """Covariance ``K + N`` of the residuals, dB², over the values with a finite se
        (N: :func:`noise_covariance`, ``diag(se²)`` without a ``noise_correlation``).

        ``se_db`` is rows × bands (NaN: band not observed on that row); the result is ordered
        row-major over the observed values.
        """
        se = np.atleast_2d(np.asarray(se_db, dtype=np.float64))
        observed = np.isfinite(se).ravel()
        k = self.covariance(freq_hz, se.shape[0])[np.ix_(observed, observed)]
        return k + noise_covariance(se, noise_correlation, noise_extra)

    def whitening(self, freq_hz: Sequence[float] | np.ndarray, se_db: np.ndarray,
                  noise_correlation: np.ndarray | None = None,
                  noise_extra: np.ndarray | None = None) -> np.ndarray:
        """Lower Cholesky factor ``L`` of :meth:`total_covariance`: ``L⁻¹ r`` is white."""
        return linalg.cholesky(self.total_covariance(freq_hz, se_db, noise_correlation,
                                                     noise_extra), lower=True)

    def predict(self, freq_hz: Sequence[float] | np.ndarray, residual_db: np.ndarray,
                se_db: np.ndarray, at_freq_hz: Sequence[float] | np.ndarray,
                noise_correlation: np.ndarray | None = None,
                noise_extra: np.ndarray | None = None) -> DiscrepancyPrediction:
        """δ (with the row offsets) at bands ``at_freq_hz`` on every row, given residuals.

        Gaussian-process conditional, R&W eqs. (2.22)–(2.24) (eq. (2.19) with noise), with the
        offsets' generalised-least-squares estimate and its uncertainty, eqs. (2.41)–(2.42).
        """
        offsets = self.offsets_db is not None
        lay = _layout(residual_db, se_db, freq_hz, offsets, noise_correlation, noise_extra)
        f_obs = np.asarray(freq_hz, dtype=np.float64)
        f_at = np.asarray(at_freq_hz, dtype=np.float64)
        joint = self.covariance(np.concatenate([f_obs, f_at]), lay.n_rows)
        nb, na = f_obs.size, f_at.size
        idx_o = (np.arange(lay.n_rows)[:, None] * (nb + na) + np.arange(nb)).ravel()[lay.observed]
        idx_a = (np.arange(lay.n_rows)[:, None] * (nb + na) + nb + np.arange(na)).ravel()
        k_oo = joint[np.ix_(idx_o, idx_o)] + lay.noise_cov
        k_oa, k_aa = joint[np.ix_(idx_o, idx_a)], joint[np.ix_(idx_a, idx_a)]
        factor = linalg.cho_factor(k_oo, lower=True)
        solve_a = linalg.cho_solve(factor, k_oa)
        mean, cov = solve_a.T @ lay.y, k_aa - k_oa.T @ solve_a
        if offsets:
            h = lay.basis
            rows_seen = np.unique(np.repeat(np.arange(lay.n_rows), nb)[lay.observed])
            h_at = (np.repeat(np.arange(lay.n_rows), na)[:, None] == rows_seen).astype(float)
            kh = linalg.cho_solve(factor, h)
            a = linalg.cho_factor(h.T @ kh)
            beta = linalg.cho_solve(a, kh.T @ lay.y)
            resid = h_at.T - h.T @ solve_a                       # R of eq. (2.42)
            mean = h_at @ beta + solve_a.T @ (lay.y - h @ beta)
            cov = cov + resid.T @ linalg.cho_solve(a, resid)
        shape = (lay.n_rows, na)
        return DiscrepancyPrediction(f_at, mean.reshape(shape), cov)


@dataclass(frozen=True)
class DiscrepancyPrediction:
    """Predicted discrepancy at bands on every row.

    Attributes
    ----------
    freq_hz : ndarray
        Band centres of the prediction, Hz.
    mean_db : ndarray
        Conditional mean of δ (+ offset), rows × bands, dB.
    covariance_db2 : ndarray
        Its covariance over rows × bands (row-major), dB².
    """

    freq_hz: np.ndarray
    mean_db: np.ndarray
    covariance_db2: np.ndarray

    @property
    def sd_db(self) -> np.ndarray:
        """Standard deviation of δ, rows × bands, dB."""
        return np.sqrt(np.clip(np.diag(self.covariance_db2), 0, None)).reshape(self.mean_db.shape)


def log_marginal_likelihood(residual_db: np.ndarray, se_db: np.ndarray,
                            freq_hz: Sequence[float] | np.ndarray, *, sigma_db: float,
                            correlation_octaves: float, position_correlation: float = 0.0,
                            offsets: bool = False, noise_correlation: np.ndarray | None = None,
                            noise_extra: np.ndarray | None = None) -> float:
    """Log marginal likelihood of residuals (rows × bands, dB) under the discrepancy model.

    R&W eq. (2.30); with ``offsets`` the restricted likelihood of eq. (2.45) (row offsets
    integrated out under a flat prior). ``sigma_db`` may be 0 (noise only).
    """
    lay = _layout(residual_db, se_db, freq_hz, offsets, noise_correlation, noise_extra)
    return _restricted(_total(lay, sigma_db, correlation_octaves, position_correlation), lay)[0]


def _start(lay: _Layout) -> np.ndarray:
    """The best of a grid of starts (:data:`START_ELL_OCT` × :data:`START_RHO`)."""
    noise = float(np.mean(np.diag(lay.noise_cov)))
    excess = float(np.var(lay.y) - noise) if not lay.basis.shape[1] else \
        float(np.mean((lay.y - lay.basis @ np.linalg.lstsq(lay.basis, lay.y, rcond=None)[0]) ** 2)
              - noise)
    s0 = 0.5 * math.log(max(excess, 0.25 * noise))
    rhos = START_RHO if lay.n_rows > 1 else (0.0,)
    starts = [np.array([s0, math.log(ell), _logit_rho(rho, lay.n_rows) if lay.n_rows > 1 else 0.0])
              for ell in START_ELL_OCT for rho in rhos]
    return max(starts, key=lambda t: _loglik(t, lay)[0])


def _profile_end(lay: _Layout, theta_hat: np.ndarray, target: float, direction: int,
                 ) -> float:
    """End of the profile interval of ln σ_d on the side ``direction`` (±1); ±inf if unbounded.

    Steps out from the optimum (each profile maximisation started from the previous one's ℓ, ρ)
    until the profile falls below ``target``, then solves for the crossing with every
    maximisation started from the last point inside, so the function solved is one function.
    """
    s_lim = _bounds(lay.n_rows)[0][1 if direction > 0 else 0]
    inside = theta_hat.copy()

    def gap(s: float) -> float:
        start = inside.copy()
        start[0] = s
        return _maximise(lay, start, (1, 2))[0] - target

    while True:
        s_out = inside[0] + direction * _BRACKET_STEP
        s_out = min(s_out, s_lim) if direction > 0 else max(s_out, s_lim)
        start = inside.copy()
        start[0] = s_out
        ll, theta = _maximise(lay, start, (1, 2))
        if ll <= target:
            break
        if s_out == s_lim:
            return direction * math.inf
        inside = theta
    if gap(inside[0]) <= 0:  # a flat profile: the step's end is the interval's end
        return float(inside[0])
    return optimize.brentq(gap, *sorted((float(inside[0]), s_out)), xtol=_PROFILE_XTOL)


def fit_discrepancy(residual_db: np.ndarray, se_db: np.ndarray,
                    freq_hz: Sequence[float] | np.ndarray, *, offsets: bool = False,
                    level: float = LEVEL, noise_correlation: np.ndarray | None = None,
                    noise_extra: np.ndarray | None = None) -> Discrepancy:
    """Estimate the model discrepancy of a residual table by maximum marginal likelihood.

    Parameters
    ----------
    residual_db : ndarray
        ``L_meas − L_sim``, rows (positions × sections) × bands, dB; NaN where not observed.
    se_db : ndarray
        Known standard error of each measured level (drop-to-drop), same shape, dB.
    freq_hz : array_like
        Band centres, Hz.
    offsets : bool
        Estimate a constant offset per row (restricted likelihood, R&W eq. (2.45)).
    level : float
        Level of the profile interval of σ_d and of the test against σ_d = 0.
    noise_correlation : ndarray, optional
        Rows × rows correlation of one band's noise (:func:`noise_covariance`).
    noise_extra : ndarray, optional
        Noise covariance correlated between bands, observed × observed (row-major), dB².

    Returns
    -------
    Discrepancy
        σ_d, ℓ, ρ and the interval; ``sigma_db`` is 0 unless the likelihood-ratio statistic
        against σ_d = 0 exceeds ``χ²₁(level)`` (module docstring).
    """
    if not 0 < level < 1:
        raise CalibrationError(f"interval level must be in (0, 1), got {level}")
    lay = _layout(residual_db, se_db, freq_hz, offsets, noise_correlation, noise_extra)
    half = 0.5 * float(stats.chi2.ppf(level, 1))
    with one_blas_thread():  # matrices of ~100: threads only contend (sim.integrate)
        ll_hat, theta = _maximise(lay, _start(lay), (0, 1, 2))
        ll_null = _restricted(lay.noise_cov, lay)[0]
        ll_hat = max(ll_hat, ll_null)
        target = ll_hat - half
        low = 0.0 if ll_null >= target else math.exp(_profile_end(lay, theta, target, -1))
        high = math.exp(_profile_end(lay, theta, target, +1))
    lr = 2.0 * (ll_hat - ll_null)
    significant = lr > 2.0 * half
    sigma = math.exp(theta[0]) if significant else 0.0
    ell = math.exp(theta[1]) if significant else None
    rho = _rho(theta[2], lay.n_rows)[0] if significant and lay.n_rows > 1 else None
    total = _total(lay, sigma, ell, rho)
    beta = None
    if offsets:
        kh = linalg.cho_solve(linalg.cho_factor(total, lower=True), lay.basis)
        beta = tuple(float(b) for b in np.linalg.solve(lay.basis.T @ kh, kh.T @ lay.y))
    return Discrepancy(sigma, ell, rho, low, high, level, math.exp(theta[0]), lr, ll_hat,
                       ll_null, beta, lay.n_rows, lay.n, effective_bands(total))


def _total(lay: _Layout, sigma_db: float, ell_oct: float | None, rho: float | None,
           ) -> np.ndarray:
    """``K + N`` over the observed values of a layout (K = 0 when σ_d is 0)."""
    cov = lay.noise_cov
    if sigma_db > 0 and ell_oct is not None:
        corr = _correlation(lay.dist_oct, lay.n_rows, ell_oct, rho or 0.0)[0]
        cov = cov + sigma_db ** 2 * _observed(corr, lay)
    return cov


def gls_covariance(jacobian: np.ndarray, covariance: np.ndarray,
                   prior_covariance: np.ndarray | None = None) -> np.ndarray:
    """Gauss–Newton covariance of parameters under a full residual covariance.

    ``(Jᵀ Σ⁻¹ J + P⁻¹)⁻¹``: the generalised least-squares result (Bates & Watts 1988, §2.3 with
    Σ-weighted residuals; Tarantola 2005, "Inverse Problem Theory", eq. (3.38) with a Gaussian
    prior).

    Parameters
    ----------
    jacobian : ndarray
        ``∂L/∂x`` of the m band levels (dB) w.r.t. the n log-parameters, m × n.
    covariance : ndarray
        Residual covariance Σ (e.g. :meth:`Discrepancy.total_covariance`), m × m, dB².
    prior_covariance : ndarray, optional
        Prior covariance P of the log-parameters, n × n.

    Returns
    -------
    ndarray
        n × n covariance of the log-parameters.
    """
    j = np.atleast_2d(np.asarray(jacobian, dtype=np.float64))
    sigma = np.asarray(covariance, dtype=np.float64)
    if sigma.shape != (j.shape[0], j.shape[0]):
        raise CalibrationError(f"residual covariance {sigma.shape} does not match the "
                               f"Jacobian's {j.shape[0]} band levels")
    try:
        white = linalg.solve_triangular(linalg.cholesky(sigma, lower=True), j, lower=True)
    except linalg.LinAlgError as exc:
        raise CalibrationError("the residual covariance is not positive definite") from exc
    info = white.T @ white
    if prior_covariance is not None:
        info = info + np.linalg.inv(np.atleast_2d(prior_covariance))
    try:
        return linalg.cho_solve(linalg.cho_factor(info, lower=True), np.eye(info.shape[0]))
    except linalg.LinAlgError as exc:
        raise CalibrationError("the data and prior do not inform every parameter (singular "
                               "information matrix): give each parameter a prior") from exc


def effective_bands(covariance: np.ndarray) -> float:
    """Effective number of independent values of a residual covariance.

    ``(tr R)² / tr(R²)`` of the correlation matrix ``R`` of Σ, the participation ratio of its
    eigenvalues (Bretherton et al. 1999, "The effective number of spatial degrees of freedom of
    a time-varying field", J. Climate 12): m for independent values, 1 for fully correlated ones.
    """
    sigma = np.asarray(covariance, dtype=np.float64)
    d = np.sqrt(np.diag(sigma))
    corr = sigma / np.outer(d, d)
    return float(np.trace(corr) ** 2 / np.sum(corr * corr))


def discrepancy_factor(freq_hz: Sequence[float] | np.ndarray, n_rows: int, *, sigma_db: float,
                       correlation_octaves: float,
                       position_correlation: float = 0.0) -> np.ndarray:
    """Lower Cholesky factor ``L`` of the discrepancy covariance ``σ_d² · C(ρ) ⊗ R(ℓ)`` over
    ``n_rows`` rows × the bands ``freq_hz`` (row-major), dB: ``L z`` with ``z ~ N(0, I)`` is one
    draw of δ (Rasmussen & Williams 2006, §A.2, "generate samples from a Gaussian").

    ρ is clipped into the range where ``C(ρ)`` is positive definite for ``n_rows`` rows; a
    jitter of 1e-10 σ_d² on the diagonal keeps the factor of a smooth kernel (ℓ of many
    octaves) finite (R&W §A.2: dropkit choice of its size, far under any level resolution).

    Examples
    --------
    >>> import numpy as np
    >>> from dropkit.studies.discrepancy import discrepancy_factor
    >>> f = 1000.0 * 2.0 ** (np.arange(-3, 4) / 3.0)        # seven third-octave centres, Hz
    >>> chol = discrepancy_factor(f, 2, sigma_db=1.5, correlation_octaves=1.0,
    ...                           position_correlation=0.5)
    >>> chol.shape
    (14, 14)
    >>> cov = chol @ chol.T                                  # dB²
    >>> round(float(cov[0, 0]), 6), round(float(cov[0, 7]), 6)  # σ², ρ σ² (same band)
    (2.25, 1.125)
    >>> round(float(cov[0, 3] / cov[0, 0]), 4)               # one octave apart: exp(−1)
    0.3679
    """
    if not (sigma_db > 0 and correlation_octaves > 0):
        raise CalibrationError(f"a discrepancy draw needs σ_d > 0 dB and ℓ > 0 octaves, got "
                               f"{sigma_db:g} dB and {correlation_octaves:g} octaves")
    lo = _rho_min(n_rows)
    rho = min(max(float(position_correlation), lo + 1e-6), 1.0 - 1e-6) if n_rows > 1 else 0.0
    cov = sigma_db ** 2 * _correlation(_distances(freq_hz), n_rows, correlation_octaves, rho)[0]
    cov[np.diag_indices_from(cov)] += 1e-10 * sigma_db ** 2
    return linalg.cholesky(cov, lower=True)
