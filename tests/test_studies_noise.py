"""The drop noise's correlation between positions, against closed forms.

Truths: levels that share a common normal term of variance 1 and add independent terms of
variance σ² correlate at 1/(1 + σ²); the noise covariance of one band is ``C_ab se_a se_b`` and
0 between bands; the discrepancy's null likelihood under it is the multivariate normal's
(scipy.stats.multivariate_normal).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from dropkit.studies._noise import noise_covariance
from dropkit.studies._targets import NOISE_CORRELATION_SHRINK, drop_correlation
from dropkit.studies.discrepancy import log_marginal_likelihood


def test_drop_correlation_of_a_common_term():
    rng = np.random.default_rng(1)
    n, bands = 60, 80
    common = rng.standard_normal((n, bands))
    per = {p: common + s * rng.standard_normal((n, bands))
           for p, s in (("rail", 1.0), ("sleeper", 1.0), ("ballast", 0.5))}
    masks = {p: np.ones(bands, dtype=bool) for p in per}
    c = drop_correlation(per, masks)
    lam = NOISE_CORRELATION_SHRINK
    rho = {("rail", "sleeper"): 1 / 2, ("rail", "ballast"): 1 / np.sqrt(2 * 1.25),
           ("sleeper", "ballast"): 1 / np.sqrt(2 * 1.25)}
    names = list(per)
    for (a, b), r in rho.items():
        assert c[names.index(a), names.index(b)] == pytest.approx((1 - lam) * r, abs=0.03)
    assert np.allclose(np.diag(c), 1.0) and np.all(np.linalg.eigvalsh(c) > 0)


def test_drop_correlation_uses_common_bands_and_needs_three_drops():
    rng = np.random.default_rng(2)
    a = rng.standard_normal((4, 6))
    masks = {"rail": np.array([1, 1, 1, 1, 1, 1, 0], dtype=bool),
             "sleeper": np.array([0, 1, 1, 1, 1, 1, 1], dtype=bool)}
    # sleeper's bands 1..6 = rail's bands 1..5 where they overlap: perfectly correlated there
    sleeper = np.column_stack([a[:, 1:], rng.standard_normal(4)])
    c = drop_correlation({"rail": a, "sleeper": sleeper}, masks)
    assert c[0, 1] == pytest.approx(1 - NOISE_CORRELATION_SHRINK, abs=1e-12)
    assert drop_correlation({"rail": a[:2], "sleeper": sleeper[:2]}, masks) is None
    assert drop_correlation({"rail": a}, {"rail": masks["rail"]}) is None


def test_noise_covariance_and_its_likelihood():
    se = np.array([[0.1, 0.2, np.nan], [0.3, 0.4, 0.5]])
    c = np.array([[1.0, 0.6], [0.6, 1.0]])
    cov = noise_covariance(se, c)
    # observed values row-major: (0,0) (0,1) (1,0) (1,1) (1,2)
    assert cov[0, 2] == pytest.approx(0.6 * 0.1 * 0.3) and cov[1, 3] == pytest.approx(
        0.6 * 0.2 * 0.4)
    assert cov[0, 1] == 0.0 and cov[0, 3] == 0.0 and cov[4, 4] == pytest.approx(0.25)
    assert noise_covariance(se) == pytest.approx(np.diag([0.01, 0.04, 0.09, 0.16, 0.25]))
    r = np.array([[0.05, -0.1, np.nan], [0.2, 0.1, -0.3]])
    ll = log_marginal_likelihood(r, se, [100.0, 125.0, 160.0], sigma_db=0.0,
                                 correlation_octaves=1.0)
    obs = r[np.isfinite(r)]
    assert ll == pytest.approx(stats.multivariate_normal(np.zeros(5), np.diag(
        np.diag(cov))).logpdf(obs))
    ll_c = log_marginal_likelihood(r, se, [100.0, 125.0, 160.0], sigma_db=0.0,
                                   correlation_octaves=1.0, noise_correlation=c)
    assert ll_c == pytest.approx(stats.multivariate_normal(np.zeros(5), cov).logpdf(obs))
