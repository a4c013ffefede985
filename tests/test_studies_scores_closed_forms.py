"""The predictive study's statistics against truths derived apart from them: the rank test's
size and its smallest p-value, the discrepancy draw's covariance entry by entry, and the Sobol
indices of Sobol's g-function."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from dropkit.studies._scores import (
    MIN_TEST_MEMBERS,
    TEST_LEVEL,
    band_score,
    pool_energy_scores,
)


def test_rank_test_has_its_stated_size_and_uniform_ranks() -> None:
    """m = 19 members and the measurement drawn from one correlated Gaussian (12 bands,
    lag-1 correlation 0.9): the pool is exchangeable, so p = #{S ≥ S(y)}/(m + 1) is uniform on
    {1/20, …, 1}. 4000 trials: refused (p ≤ 0.05, i.e. p = 1/20 in a tie-free continuous
    pool; band_score's rule, checked on the first 200) in 0.05 ± 3 sd = ±0.010 (measured
    0.051; refusing only below 0.05 had size 0 at m = 19), and the 20 ranks uniform (χ²₁₉
    below its 0.999 quantile, 43.8; measured 16.9). The score is the energy score of the
    measurement against the ensemble (Gneiting & Raftery 2007, eq. 22)."""
    rng = np.random.default_rng(3)
    k, m, trials = 12, 19, 4000
    lag = np.abs(np.subtract.outer(np.arange(k), np.arange(k)))
    chol = np.linalg.cholesky(0.9 ** lag)
    ranks = np.empty(trials, dtype=int)
    for t in range(trials):
        ens, y = (chol @ rng.standard_normal((k, m))).T, chol @ rng.standard_normal(k)
        s = pool_energy_scores(ens, y)
        ranks[t] = int(np.sum(s >= s[-1]))                 # (m + 1) p
        if t < 200:
            score = band_score(ens, y)
            assert score["p_value"] == ranks[t] / (m + 1)
            assert score["consistent"] is bool(ranks[t] / (m + 1) > TEST_LEVEL)
    assert abs(np.mean(ranks == 1) - 0.05) < 3 * math.sqrt(0.05 * 0.95 / trials)
    counts = np.bincount(ranks, minlength=m + 2)[1:]
    expected = trials / (m + 1)
    assert np.sum((counts - expected) ** 2 / expected) < 43.8
    ens, y = rng.standard_normal((m, k)), rng.standard_normal(k)
    want = (np.mean(np.linalg.norm(ens - y, axis=1))
            - 0.5 * np.mean(np.linalg.norm(ens[:, None] - ens[None], axis=2)))
    assert pool_energy_scores(ens, y)[-1] == pytest.approx(want, rel=1e-12)


def test_a_small_ensemble_cannot_refuse_and_says_so() -> None:
    """With m members the smallest p-value is 1/(m + 1): below 19 members it exceeds 0.05 and
    the test cannot refuse even a measurement 50 sd away. ``consistent`` is then None (it was
    True); from 19 members such a measurement is refused."""
    assert MIN_TEST_MEMBERS == 19
    rng = np.random.default_rng(0)
    far = np.full(4, 50.0)
    small = band_score(rng.standard_normal((18, 4)), far)
    assert small["p_value"] == pytest.approx(1 / 19) and small["consistent"] is None
    enough = band_score(rng.standard_normal((19, 4)), far)
    assert enough["p_value"] == pytest.approx(1 / 20) and enough["consistent"] is False


def test_montecarlo_summary_does_not_call_an_untested_prediction_wrong() -> None:
    """The study's verdict line with ``consistent`` None: not tested (it said "does not
    hold")."""
    from dropkit.studies.montecarlo import MonteCarloResult

    run = SimpleNamespace(computed=1, study_id="s", runtime_s=0.0, workers=1)
    spec = SimpleNamespace(n=10, seed=0)
    cov = {"positions": {}, "share": 1.0, "p_value": 1 / 11, "consistent": None}
    lines = MonteCarloResult(run=run, spec=spec, bands=[], il={}, levels={},
                             coverage=cov).summary()
    assert any("not tested" in str(x) for x in lines)
    assert not any("does not hold" in str(x) for x in lines)


def test_discrepancy_factor_is_the_kernel_entry_by_entry() -> None:
    """L Lᵀ of the draw's factor equals σ² [(1 − ρ) I + ρ 11ᵀ] ⊗ exp(−|Δlog₂ f|/ℓ) built
    here with np.kron, to the stated jitter 1e-10 σ² (so δ_ref − δ_treated at one band has
    variance 2σ²(1 − ρ))."""
    from dropkit.studies.discrepancy import discrepancy_factor

    f = 50.0 * 2.0 ** (np.arange(10) / 3.0)
    sigma, ell, rho, rows = 1.7, 0.8, 0.35, 6
    chol = discrepancy_factor(f, rows, sigma_db=sigma, correlation_octaves=ell,
                              position_correlation=rho)
    band = np.exp(-np.abs(np.subtract.outer(np.log2(f), np.log2(f))) / ell)
    want = sigma ** 2 * np.kron((1 - rho) * np.eye(rows) + rho, band)
    np.testing.assert_allclose(chol @ chol.T, want, rtol=0, atol=2e-10 * sigma ** 2)


def test_sobol_indices_of_the_g_function() -> None:
    """Sobol's g-function Π (|4x_i − 2| + a_i)/(1 + a_i) on [0, 1]⁴, a = (0, 1, 4.5, 99):
    V_i = 1/(3 (1 + a_i)²), S1_i = V_i / V, ST_i = V_i Π_{j≠i}(1 + V_j) / V,
    V = Π(1 + V_j) − 1 (Saltelli et al. 2008, §3.6): S1 = (0.724, 0.181, 0.0239, 0.0001),
    ST = (0.793, 0.244, 0.0346, 0.0001). N = 4096: within 0.02, and equal to SALib's
    analyze."""
    from SALib.analyze import sobol as salib
    from SALib.sample import sobol

    from dropkit.studies._sensitivity import sobol_indices

    a = np.array([0.0, 1.0, 4.5, 99.0])
    problem = {"num_vars": 4, "names": ["x1", "x2", "x3", "x4"], "bounds": [[0.0, 1.0]] * 4}
    x = sobol.sample(problem, 4096, calc_second_order=False, seed=5)
    y = np.prod((np.abs(4 * x - 2) + a) / (1 + a), axis=1)
    vi = 1 / (3 * (1 + a) ** 2)
    v = np.prod(1 + vi) - 1
    s1, st = vi / v, vi * np.prod(1 + vi) / (1 + vi) / v
    np.testing.assert_allclose(s1, [0.724, 0.181, 0.0239, 0.0001], atol=1e-3)
    np.testing.assert_allclose(st, [0.793, 0.244, 0.0346, 0.0001], atol=1e-3)
    [s] = sobol_indices(problem, y, seed=5)
    np.testing.assert_allclose(s["S1"], s1, atol=0.02)
    np.testing.assert_allclose(s["ST"], st, atol=0.02)
    ref = salib.analyze(problem, y, calc_second_order=False, seed=5)
    for key in ("S1", "ST", "S1_conf", "ST_conf"):
        np.testing.assert_allclose(s[key], ref[key], rtol=1e-9, atol=1e-12)


def test_module_examples_run() -> None:
    """The scores module's examples, also those of names it does not export (the pool's
    example printed 1.125 for a member's score: (2 + 1)/2 − ½ (0 + 1 + 1 + 0)/4 = 1.25)."""
    import doctest

    import dropkit.studies._scores as scores

    result = doctest.testmod(scores, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 6 and result.failed == 0
