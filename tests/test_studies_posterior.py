"""The joint posterior, identifiability, adequacy and validation checks against closed forms.

Truths: on a linear-Gaussian problem the posterior is Gaussian with the generalised
least-squares mean and covariance; next to a bound it is that Gaussian truncated
(scipy.stats.truncnorm); a key the data do not change keeps its prior (contraction 0); the
model-form z is standard normal over data sets drawn from the discrepancy model; the
posterior-predictive p-value is uniform under the model; a predictive band of a known normal
holds its level.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from dropkit.dsp.iec61260 import Bands, exact_centre_hz
from dropkit.studies._adequacy import (
    BandLayout,
    band_coverage,
    predictive_band,
    predictive_check,
    split_holdout,
)
from dropkit.studies._fit import CalibrationError, FitParameter
from dropkit.studies._posterior import (
    LogPosterior,
    SectionEmulator,
    model_form_z,
    prior_variance,
    sample,
    summarise,
)
from dropkit.studies._targets import PositionTarget, SectionTargets
from dropkit.studies.discrepancy import Discrepancy, fit_discrepancy

N_BANDS = 12


def _targets(level_db: np.ndarray, se_db: float = 0.1, n_drops: int = 4) -> SectionTargets:
    """One position ('rail') with ``level_db`` as measured mean, no flight or peak ratio."""
    per = np.tile(level_db, (n_drops, 1))
    return SectionTargets(
        section="s", bands=Bands.from_index(np.arange(-18, -18 + level_db.size)),
        positions={"rail": PositionTarget(level_db=np.asarray(level_db, dtype=float),
                                          se_db=np.full(level_db.size, se_db),
                                          per_drop_db=per)},
        flight_s=None, per_drop_flight_s=(None,) * n_drops, log_peak_ratio=None,
        per_drop_log_peak_ratio=(None,) * n_drops,
        drop_ids=tuple(f"d{i}" for i in range(n_drops)))


def _linear_problem(seed: int = 0, se_db: float = 0.1):
    """y = J x + noise, J two smooth band sensitivities and one zero column."""
    rng = np.random.default_rng(seed)
    f = np.linspace(0, 1, N_BANDS)
    jac = np.column_stack([3.0 + 2.0 * f, 4.0 * np.sin(2.5 * f), np.zeros(N_BANDS)])
    x_true = np.array([0.1, -0.05, 0.0])
    y = jac @ x_true + se_db * rng.standard_normal(N_BANDS)
    return jac, y, x_true


def _emulator(jac, y, se_db, centre, whitening=None):
    return SectionEmulator("reference", _targets(y, se_db), centre, jac @ centre, jac,
                           np.zeros_like(jac),
                           whitening if whitening is not None else np.diag(np.full(y.size,
                                                                                   se_db)))


def test_linear_gaussian_posterior_is_the_closed_form():
    se = 0.1
    jac, y, _ = _linear_problem()
    params = (FitParameter("a", 1.0, math.exp(-3), math.exp(3)),
              FitParameter("b", 1.0, math.exp(-3), math.exp(3)),
              FitParameter("c", 1.0, math.exp(-0.5), math.exp(0.5), prior=(1.0, 0.2)))
    centre = np.zeros(3)
    logp = LogPosterior((_emulator(jac, y, se, centre),), params)
    draws, lp, diag = sample(logp, centre, seed=1, steps=3000, burn=1000)
    prec = np.diag([0.0, 0.0, 0.2 ** -2]) + jac.T @ jac / se ** 2
    cov = np.linalg.inv(prec)
    mean = cov @ (jac.T @ y / se ** 2)
    sd = np.sqrt(np.diag(cov))
    n_eff = diag["draws"] / 5  # thinned by 10 from chains of τ ≲ 40: ≥ 1000 effective draws
    assert np.all(np.abs(draws.mean(axis=0) - mean) < 5 * sd / math.sqrt(n_eff))
    assert np.allclose(draws.std(axis=0), sd, rtol=0.1)
    # the third key: prior N(0, 0.2) truncated to ±0.5, the data give it nothing
    prior_sd = math.sqrt(prior_variance(params[2]))
    assert draws[:, 2].std() == pytest.approx(prior_sd, rel=0.1)
    assert np.allclose(np.sqrt(np.diag(logp.laplace_covariance(centre)))[:2], sd[:2])
    post = summarise(logp, draws, lp, diag, stage_of={}, flat={})
    assert post.summary["c"]["verdict"] == "not identifiable from these data"
    assert abs(post.summary["c"]["contraction"]) < 0.2
    assert post.summary["a"]["contraction"] > 0.99
    assert post.summary["a"]["verdict"] in ("well determined", "weak")
    # a draw's value in SI and the log posterior are the parquet columns
    cols = post.samples()
    assert set(cols) == {"a", "b", "c", "log_posterior"}
    assert np.allclose(np.log(cols["a"]), draws[:, 0])


def test_posterior_next_to_a_bound_is_the_truncated_normal():
    se = 0.1
    jac = np.ones((N_BANDS, 1))
    y = np.full(N_BANDS, 0.0)  # estimate 0, sd se/√m, the upper bound at the estimate
    s = se / math.sqrt(N_BANDS)
    params = (FitParameter("a", 0.9, math.exp(-1.0), 1.0),)
    logp = LogPosterior((_emulator(jac, y, se, np.zeros(1)),), params)
    draws, lp, diag = sample(logp, np.array([-0.01]), seed=2, steps=3000, burn=1000)
    truth = stats.truncnorm(-1.0 / s, 0.0, loc=0.0, scale=s)
    q = np.quantile(draws[:, 0], [0.025, 0.5, 0.975])
    assert np.allclose(q, truth.ppf([0.025, 0.5, 0.975]), atol=0.1 * s)
    post = summarise(logp, draws, lp, diag, stage_of={}, flat={})
    assert post.summary["a"]["at_bound"]
    assert post.summary["a"]["verdict"] == "weak"
    # the Gauss-Newton interval would reach above the bound: the posterior's does not
    assert post.summary["a"]["high_95"] <= 1.0


def test_model_form_z_is_standard_normal_under_the_discrepancy_model():
    freq = exact_centre_hz(np.arange(-18, -18 + N_BANDS))
    d = Discrepancy(1.0, 1.0, None, 0.5, 2.0, 0.95, 1.0, 10.0, 0.0, 0.0, None, 1, N_BANDS, 3.0)
    se = 0.1
    se_tab = np.full((1, N_BANDS), se)
    cov = d.total_covariance(freq, se_tab)
    white = np.linalg.cholesky(cov)
    jac, _, _ = _linear_problem()
    jac = jac[:, :2]
    params = tuple(FitParameter(k, 1.0, math.exp(-3), math.exp(3)) for k in "ab")
    rng = np.random.default_rng(3)
    zs = []
    for _ in range(400):
        y = white @ rng.standard_normal(N_BANDS)
        gls = _emulator(jac, y, se, np.zeros(2), white)
        noise = _emulator(jac, y, se, np.zeros(2))
        zs.append(model_form_z(LogPosterior((gls,), params), (noise,))[1])
    zs = np.array(zs)
    # sd of an sd estimate from 400 draws: 1/√800 ≈ 0.035
    assert np.allclose(zs.std(axis=0), 1.0, atol=0.12)
    # no discrepancy: the two weightings are one, z is 0
    y = se * rng.standard_normal(N_BANDS)
    same = _emulator(jac, y, se, np.zeros(2))
    assert np.allclose(model_form_z(LogPosterior((same,), params), (same,)), 0.0)
    # the pull is the difference of the two linearised estimates, each a weighted least squares
    y = white @ rng.standard_normal(N_BANDS)
    pull = model_form_z(LogPosterior((_emulator(jac, y, se, np.zeros(2), white),), params),
                        (_emulator(jac, y, se, np.zeros(2)),))[0]
    x0 = np.linalg.lstsq(jac, y, rcond=None)[0]
    xs = np.linalg.lstsq(np.linalg.solve(white, jac), np.linalg.solve(white, y), rcond=None)[0]
    assert np.allclose(pull, x0 - xs)


def test_predictive_check_is_uniform_under_the_model_and_small_when_not():
    rng = np.random.default_rng(4)
    m = 40
    p = [predictive_check(rng.standard_normal((1, m)))["p_value"] for _ in range(400)]
    assert stats.kstest(p, "uniform").pvalue > 1e-3
    assert predictive_check(2.0 * rng.standard_normal((50, m)))["p_value"] < 0.01


def test_predictive_band_holds_its_level_for_a_known_normal():
    se, n = 0.2, 4
    level = np.linspace(80.0, 90.0, N_BANDS)
    t = _targets(level, se, n)
    bands = t.bands
    layout = BandLayout.of(bands, {"rail": np.ones(N_BANDS, dtype=bool)})
    d = fit_discrepancy(np.zeros((1, N_BANDS)), np.full((1, N_BANDS), se),
                        layout.freq_hz)
    assert not d.significant
    sims = np.tile(level, (400, 1))
    band = predictive_band(sims, t, layout, d, seed=5, level=0.9)
    half = stats.norm.ppf(0.95) * se * math.sqrt(n)  # one drop's scatter
    # the quantile of 400 draws has an sd of about 6 % of `half`; over 12 bands 2 %
    assert np.mean(band["rail"][1] - level) == pytest.approx(half, rel=0.06)
    assert np.mean(level - band["rail"][0]) == pytest.approx(half, rel=0.06)
    rng = np.random.default_rng(6)
    drops = level + se * math.sqrt(n) * rng.standard_normal((200, N_BANDS))
    cov = band_coverage(band, {"rail": drops})
    assert cov["n"] == 200 * N_BANDS
    assert abs(cov["share"] - 0.9) < 0.03


def test_holdout_split_and_its_bad_input():
    t = _targets(np.linspace(80, 90, N_BANDS), 0.1, 4)
    fitted, held = split_holdout(t, ["d1", "d3"])
    assert fitted.drop_ids == ("d0", "d2")
    assert held["rail"].shape == (2, N_BANDS)
    assert split_holdout(t, [])[0] is t
    with pytest.raises(CalibrationError, match="holdout: leaves 1 drop.*at least 2") as e:
        split_holdout(t, ["d0", "d1", "d2"])
    assert "\n" not in str(e.value)


def test_emulator_is_exact_for_a_diagonal_quadratic_from_axis_points():
    """Points on the axes through the centre (a step and two probes, as the fit makes) give
    slope and curvature exactly for targets quadratic in each key; a key with no point is
    flat."""
    from dropkit.studies._posterior import build_emulator
    from dropkit.studies._targets import SimulatedTargets

    rng = np.random.default_rng(7)
    a, b = rng.normal(size=(N_BANDS, 3)), rng.normal(size=(N_BANDS, 3))
    b[:, 2] = 0.0
    a[:, 2] = 0.0
    c = np.array([0.3, -0.2, 0.1])

    def sim(x):
        d = x - c
        return SimulatedTargets(level_db={"rail": 80 + a @ d + 0.5 * b @ (d * d)},
                                flight_s=None, log_peak_ratio=None)

    points = [(c, sim(c))]
    for i in range(2):
        for h in (0.05, -0.3, 0.3):
            x = c.copy()
            x[i] += h
            points.append((x, sim(x)))
    e = build_emulator("reference", _targets(np.full(N_BANDS, 80.0)), points, whitening=None,
                       model_error_db=1.0)
    assert np.allclose(e.slope, a) and np.allclose(e.curvature, b)
    x = c + np.array([0.2, -0.25, 0.4])
    assert np.allclose(e.predict(x)[0], sim(x).level_db["rail"])


def test_keys_of_a_section_whose_discrepancy_dominates_its_noise_are_flagged():
    """σ_d's interval above the section's median noise flags every key the section changes;
    an interval reaching down to the noise (drop noise and height scatter), or no discrepancy,
    flags none."""
    from types import SimpleNamespace

    from dropkit.studies._joint import dominated_keys

    def part(section, low, significant, depends_on, height_db=None):
        t = SimpleNamespace(section=section, positions={
            "rail": SimpleNamespace(se_db=np.full(4, 0.05))},
            height_noise_db2=None if height_db is None else np.diag(np.full(4, height_db ** 2)))
        d = SimpleNamespace(significant=significant, sigma_low_db=low, sigma_high_db=2 * low)
        return SimpleNamespace(discrepancy=d, stage=SimpleNamespace(targets=t),
                               depends_on=depends_on)

    keys = ("a", "b", "c")
    got = dominated_keys([part("ref", 0.4, True, ("a",)), part("tr", 0.04, True, keys)], keys)
    assert list(got) == ["a"] and "discrepancy of ref 0.4–0.8 dB above its noise 0.05" in got["a"]
    assert dominated_keys([part("ref", 0.4, False, keys)], keys) == {}
    assert dominated_keys([part("ref", 0.4, True, keys, height_db=0.5)], keys) == {}
