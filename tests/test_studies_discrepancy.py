"""The model-discrepancy estimator against independent truths.

Truths: residuals drawn from the model itself with known σ_d, ℓ, ρ (the estimates recover them
and the profile interval covers at its level within binomial bounds); pure noise (the estimate
shrinks to the noise floor); ``scipy.stats.multivariate_normal.logpdf`` of the same covariance
(the likelihood; for the restricted likelihood, the density of error contrasts, Harville 1974);
a linear-Gaussian toy whose estimator is exact (the generalised least-squares covariance covers
at its level, the independent-floor one of ``studies/_fit.py`` does not); a direct numpy Gaussian
conditional (the prediction, and with offsets the limit of a vague Gaussian prior on them,
Rasmussen & Williams 2006 §2.7).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy import stats

from dropkit.dsp.iec61260 import exact_centre_hz
from dropkit.errors import DropkitError
from dropkit.studies import discrepancy as disc

#: 24 third-octave bands 16 Hz … 3150 Hz (IEC 61260-1 exact mid-band frequencies)
FREQ_HZ = exact_centre_hz(np.arange(-18, 6))
X_OCT = np.log2(FREQ_HZ)
N_POS = 3


def _equicorrelation(p: int, rho: float) -> np.ndarray:
    return (1.0 - rho) * np.eye(p) + rho


def _model_covariance(sigma_db: float, ell_oct: float, rho: float, p: int = N_POS,
                      x: np.ndarray = X_OCT) -> np.ndarray:
    """σ² C(ρ) ⊗ exp(−|Δx|/ℓ), element by element (not the module's Kronecker product)."""
    n = x.size
    cov = np.empty((p * n, p * n))
    for a in range(p):
        for b in range(p):
            c_ab = 1.0 if a == b else rho
            for i in range(n):
                for j in range(n):
                    cov[a * n + i, b * n + j] = sigma_db ** 2 * c_ab * math.exp(
                        -abs(x[i] - x[j]) / ell_oct)
    return cov


def _drop_se(rng: np.random.Generator) -> np.ndarray:
    """Drop-to-drop standard errors 0.05–0.07 dB, as measured on drops."""
    return rng.uniform(0.05, 0.07, (N_POS, FREQ_HZ.size))


def test_recovers_a_discrepancy_of_its_own_class() -> None:
    """200 draws with σ_d = 2 dB, ℓ = 1 octave, ρ = 0.7 over 3 positions × 24 bands.

    Tolerances: medians within 15 % (σ_d), 25 % (ℓ: the exponential kernel's σ² and ℓ are
    estimated less well separately than σ²/ℓ, Zhang 2004) and ±0.1 (ρ); the 95 % profile
    interval covers in [0.90, 0.99] (binomial sd at 0.95 over 200 draws is 0.015: −3.2/+2.6 sd).
    Every draw is detected (σ_d = 2 dB is 30× the noise).
    """
    sigma, ell, rho = 2.0, 1.0, 0.7
    chol = np.linalg.cholesky(_model_covariance(sigma, ell, rho))
    est = []
    for seed in range(200):
        rng = np.random.default_rng(seed)
        se = _drop_se(rng)
        r = (chol @ rng.standard_normal(chol.shape[0])).reshape(se.shape) \
            + se * rng.standard_normal(se.shape)
        d = disc.fit_discrepancy(r, se, FREQ_HZ)
        est.append((d.sigma_db, d.correlation_octaves, d.position_correlation,
                    d.sigma_low_db <= sigma <= d.sigma_high_db))
    s_hat, ell_hat, rho_hat, covered = np.array(est, dtype=float).T
    assert np.all(s_hat > 0)
    assert abs(np.median(s_hat) / sigma - 1) < 0.15, np.median(s_hat)
    assert abs(np.median(ell_hat) / ell - 1) < 0.25, np.median(ell_hat)
    assert abs(np.median(rho_hat) - rho) < 0.1, np.median(rho_hat)
    assert 0.90 <= covered.mean() <= 0.99, covered.mean()


@pytest.mark.parametrize("offsets", [False, True])
def test_pure_noise_shrinks_to_the_noise_floor(offsets: bool) -> None:
    """σ_d = 0, se 0.05–0.07 dB: the reported σ_d ≤ 0.3 dB in ≥ 95 % of 100 draws (the
    calibration's goal "≤ 0.3 dB on model-exact campaigns"), and most draws report exactly 0
    (the test against σ_d = 0 is at 2.5 % with ℓ, ρ known; larger here, since they are not:
    at least 80 %)."""
    reported = []
    for seed in range(100):
        rng = np.random.default_rng(1000 + seed)
        se = _drop_se(rng)
        reported.append(disc.fit_discrepancy(se * rng.standard_normal(se.shape), se, FREQ_HZ,
                                             offsets=offsets).sigma_db)
    reported = np.array(reported)
    assert np.mean(reported <= 0.3) >= 0.95
    assert np.mean(reported == 0) >= 0.80, np.mean(reported == 0)


def test_log_likelihood_is_the_gaussian_density() -> None:
    """Against ``multivariate_normal.logpdf`` of σ²C⊗R + diag(se²), one band missing; and with
    offsets against the density of the error contrasts ``Aᵀr`` (A an orthonormal basis of the
    complement of the row indicators H) minus ½ ln|HᵀH| (R&W eq. (2.45) is this REML form)."""
    rng = np.random.default_rng(3)
    se = _drop_se(rng)
    r = rng.normal(0.0, 1.5, se.shape)
    r[1, 5] = np.nan
    keep = np.isfinite(r).ravel()
    sigma, ell, rho = 1.3, 0.7, 0.4
    cov = (_model_covariance(sigma, ell, rho) + np.diag(se.ravel() ** 2))[np.ix_(keep, keep)]
    y = r.ravel()[keep]
    got = disc.log_marginal_likelihood(r, se, FREQ_HZ, sigma_db=sigma, correlation_octaves=ell,
                                       position_correlation=rho)
    assert got == pytest.approx(stats.multivariate_normal(np.zeros(y.size), cov).logpdf(y),
                                abs=1e-8)
    h = (np.repeat(np.arange(N_POS), FREQ_HZ.size)[keep][:, None] == np.arange(N_POS))
    h = h.astype(float)
    q = np.linalg.svd(h, full_matrices=True)[0][:, N_POS:]      # orthonormal, qᵀh = 0
    contrasts = stats.multivariate_normal(np.zeros(q.shape[1]), q.T @ cov @ q).logpdf(q.T @ y)
    want = contrasts - 0.5 * np.linalg.slogdet(h.T @ h)[1]
    got = disc.log_marginal_likelihood(r, se, FREQ_HZ, sigma_db=sigma, correlation_octaves=ell,
                                       position_correlation=rho, offsets=True)
    assert got == pytest.approx(want, abs=1e-8)
    noise_only = disc.log_marginal_likelihood(r, se, FREQ_HZ, sigma_db=0.0,
                                              correlation_octaves=ell)
    assert noise_only == pytest.approx(
        stats.norm(0, se.ravel()[keep]).logpdf(y).sum(), abs=1e-8)


def _toy_jacobian() -> np.ndarray:
    """Smooth band-level sensitivities (dB per unit ln θ) of 3 parameters on 3 positions: a
    resonance shift (tanh step at 40 Hz), a bump at 100 Hz, a tilt; scaled per position."""
    cols = [np.tanh(X_OCT - np.log2(40.0)), np.exp(-0.5 * (X_OCT - np.log2(100.0)) ** 2),
            (X_OCT - X_OCT.mean()) / 4.0]
    scale = np.array([[1.0, 0.8, 0.6], [1.0, 1.2, 0.7], [0.5, 1.0, 1.1]])
    return np.concatenate([np.stack([scale[a, k] * cols[k] for k in range(3)], axis=1)
                           for a in range(N_POS)])


def test_gls_covariance_covers_and_the_independent_floor_does_not() -> None:
    """Linear toy ``r = Jθ + e``, e with lag-1 band correlation 0.8 (ℓ = (1/3)/ln 1.25 octaves),
    positions correlated 0.75, 1 dB, plus 0.06 dB noise; 4000 draws of θ̂.

    Truth: for a linear model with known Gaussian errors the GLS estimate is exactly normal with
    covariance ``(JᵀΣ⁻¹J)⁻¹``, so its 95 % intervals cover at 0.95 (binomial sd 0.0034 over 4000:
    bounds [0.94, 0.96]). The independent-floor fit (weights 1/σ_i, covariance
    ``s²(JᵀWJ)⁻¹``, ``s² = max(1, χ²/(m − n))`` as ``studies/_fit.py``) under-covers: its
    empirical sd is ≥ 1.4× the claimed one and its coverage is below 0.90."""
    rng = np.random.default_rng(11)
    ell = (1.0 / 3.0) / math.log(1.25)
    se = np.full((N_POS, FREQ_HZ.size), 0.06)
    sigma = _model_covariance(1.0, ell, 0.75) + np.diag(se.ravel() ** 2)
    j = _toy_jacobian()
    theta = np.array([0.3, -0.2, 0.1])
    draws = j @ theta + rng.standard_normal((4000, j.shape[0])) @ np.linalg.cholesky(sigma).T

    cov_gls = disc.gls_covariance(j, sigma)
    sigma_inv = np.linalg.inv(sigma)
    theta_gls = draws @ (sigma_inv @ j @ cov_gls)               # (JᵀΣ⁻¹J)⁻¹JᵀΣ⁻¹ r, per row
    z = (theta_gls - theta) / np.sqrt(np.diag(cov_gls))
    cover_gls = np.mean(np.abs(z) <= 1.959964, axis=0)
    assert np.all((cover_gls >= 0.94) & (cover_gls <= 0.96)), cover_gls

    sd = np.sqrt(np.diag(sigma))
    jw = j / sd[:, None]
    cov_floor = np.linalg.inv(jw.T @ jw)
    theta_floor = (draws / sd) @ (jw @ cov_floor)
    chi2 = np.sum(((draws - theta_floor @ j.T) / sd) ** 2, axis=1)
    s2 = np.maximum(1.0, chi2 / (j.shape[0] - j.shape[1]))
    se_floor = np.sqrt(s2[:, None] * np.diag(cov_floor))
    cover_floor = np.mean(np.abs(theta_floor - theta) <= 1.959964 * se_floor, axis=0)
    too_narrow = theta_floor.std(axis=0) / np.sqrt(np.diag(cov_floor))
    assert np.all(too_narrow >= 1.4), too_narrow
    assert np.all(cover_floor < 0.90), cover_floor


def test_gls_covariance_with_a_prior_is_the_gaussian_posterior() -> None:
    """``(JᵀΣ⁻¹J + P⁻¹)⁻¹`` equals the Kalman form ``P − PJᵀ(JPJᵀ + Σ)⁻¹JP`` (Woodbury)."""
    rng = np.random.default_rng(2)
    j = rng.normal(size=(10, 3))
    a = rng.normal(size=(10, 10))
    sigma = a @ a.T + 0.5 * np.eye(10)
    prior = np.diag([0.1, 0.5, 2.0]) ** 2
    want = prior - prior @ j.T @ np.linalg.solve(j @ prior @ j.T + sigma, j @ prior)
    np.testing.assert_allclose(disc.gls_covariance(j, sigma, prior), want, rtol=1e-10)
    with pytest.raises(DropkitError, match="singular"):
        disc.gls_covariance(np.zeros((10, 2)), sigma)


def test_effective_bands() -> None:
    """m for independent values, 1 for identical ones, and for an AR(1) of lag-1 φ on n bands
    ``n² / Σ_ij φ^(2|i−j|)`` (the participation ratio, summed directly)."""
    assert disc.effective_bands(np.diag([1.0, 4.0, 9.0])) == pytest.approx(3.0)
    assert disc.effective_bands(np.full((5, 5), 2.0)) == pytest.approx(1.0)
    phi, n = 0.8, 24
    ar1 = phi ** np.abs(np.subtract.outer(np.arange(n), np.arange(n)))
    want = n ** 2 / sum(phi ** (2 * abs(i - k)) for i in range(n) for k in range(n))
    assert disc.effective_bands(3.0 * ar1) == pytest.approx(want)


def _fitted(offsets: bool) -> tuple[disc.Discrepancy, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(7)
    se = _drop_se(rng)
    chol = np.linalg.cholesky(_model_covariance(1.0, 1.0, 0.5))
    r = (chol @ rng.standard_normal(chol.shape[0])).reshape(se.shape) + 0.8
    r[2, 20:] = np.nan                                          # bands not observed on a row
    return disc.fit_discrepancy(r, se, FREQ_HZ, offsets=offsets), r, se


@pytest.mark.parametrize("offsets", [False, True])
def test_prediction_is_the_gaussian_conditional(offsets: bool) -> None:
    """δ at two unobserved bands (10 and 5000 Hz) given the residuals, against the conditional
    of the joint Gaussian built element by element and solved with numpy; with offsets, the
    joint covariance adds ``B·hhᵀ`` for a Gaussian prior N(0, B) on each row offset, B = 1e6 dB²
    (eqs. (2.41)–(2.42) are its B → ∞ limit; the difference is O(1/B))."""
    fitted, r, se = _fitted(offsets)
    d = dataclasses.replace(fitted, sigma_db=1.2, correlation_octaves=0.8,
                            position_correlation=0.4)
    at_hz = np.array([10.0, 5000.0])
    pred = d.predict(FREQ_HZ, r, se, at_hz)

    x_all = np.concatenate([X_OCT, np.log2(at_hz)])
    joint = _model_covariance(1.2, 0.8, 0.4, x=x_all)
    n_all = x_all.size
    obs = np.concatenate([np.r_[np.isfinite(r[a]), False, False] for a in range(N_POS)])
    at = np.concatenate([np.r_[np.zeros(FREQ_HZ.size, bool), True, True]
                         for _ in range(N_POS)])
    if offsets:
        rows = np.repeat(np.arange(N_POS), n_all)
        joint = joint + 1e6 * (rows[:, None] == rows[None, :])
    y = r.ravel()[np.isfinite(r.ravel())]
    k_oo = joint[np.ix_(obs, obs)] + np.diag(se.ravel()[np.isfinite(r.ravel())] ** 2)
    k_ao = joint[np.ix_(at, obs)]
    mean = k_ao @ np.linalg.solve(k_oo, y)
    cov = joint[np.ix_(at, at)] - k_ao @ np.linalg.solve(k_oo, k_ao.T)
    np.testing.assert_allclose(pred.mean_db.ravel(), mean, atol=1e-5)
    np.testing.assert_allclose(pred.covariance_db2, cov, atol=1e-5)
    assert pred.sd_db.shape == (N_POS, 2)


def test_fit_reports_json_and_whitening() -> None:
    """The JSON shape; the whitening factor reproduces the total covariance; with offsets the
    mean 0.8 dB put into the draw is found on each row (within 3 sd of δ's row mean, ≈ 2 dB)."""
    d, r, se = _fitted(offsets=True)
    out = d.to_dict()
    assert {"sigma_db", "correlation_octaves", "position_correlation", "sigma_low_db",
            "sigma_high_db", "offsets_db", "effective_bands", "lr_statistic"} <= set(out)
    assert out["sigma_low_db"] < out["sigma_db"] < out["sigma_high_db"]
    assert all(abs(o - 0.8) < 2.0 for o in out["offsets_db"])
    assert 1 < out["effective_bands"] < d.n_values == np.isfinite(r).sum()
    se_obs = np.where(np.isfinite(r), se, np.nan)
    low = d.whitening(FREQ_HZ, se_obs)
    np.testing.assert_allclose(low @ low.T, d.total_covariance(FREQ_HZ, se_obs), rtol=1e-12)
    assert d.covariance(FREQ_HZ, N_POS).shape == (N_POS * 24, N_POS * 24)


def test_bad_input_is_one_clear_error() -> None:
    se = np.full((2, 24), 0.05)
    with pytest.raises(DropkitError, match="standard error > 0"):
        disc.fit_discrepancy(np.zeros((2, 24)), np.zeros((2, 24)), FREQ_HZ)
    with pytest.raises(DropkitError, match="rows × 24 bands"):
        disc.fit_discrepancy(np.zeros((2, 23)), se[:, :23], FREQ_HZ)
    with pytest.raises(DropkitError, match="cannot fit"):
        disc.fit_discrepancy(np.zeros((1, 4)), se[:1, :4], FREQ_HZ[:4])
