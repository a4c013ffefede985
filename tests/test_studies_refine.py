"""The refined section emulator against closed forms and a brute-force posterior.

Truths: a surface of the fitted form is recovered exactly from its own values; the roughness
estimate of independent noise of known variance is that variance; on a curved ridge (two
springs in series) the refined emulator's posterior is not narrower than a grid quadrature of
the exact likelihood, and at most 1.8× wider, where the axis-wise emulator's is more than 1.4×
too narrow.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dropkit.dsp.iec61260 import Bands
from dropkit.studies._adequacy import BandLayout
from dropkit.studies._fit import FitParameter
from dropkit.studies._posterior import LogPosterior, build_emulator, sample
from dropkit.studies._refine import fit_surface, principal_axes, probe_points, refine
from dropkit.studies._targets import PositionTarget, SectionTargets, SimulatedTargets

N_BANDS = 12
BANDS = Bands.from_index(np.arange(-18, -18 + N_BANDS))


def _targets(level_db: np.ndarray, se_db: float) -> SectionTargets:
    per = np.tile(level_db, (4, 1))
    return SectionTargets(
        section="s", bands=BANDS,
        positions={"rail": PositionTarget(level_db=np.asarray(level_db, dtype=float),
                                          se_db=np.full(level_db.size, se_db),
                                          per_drop_db=per)},
        flight_s=None, per_drop_flight_s=(None,) * 4, log_peak_ratio=None,
        per_drop_log_peak_ratio=(None,) * 4, drop_ids=("d0", "d1", "d2", "d3"))


def _sim(levels: np.ndarray) -> SimulatedTargets:
    return SimulatedTargets(level_db={"rail": levels}, flight_s=None, log_peak_ratio=None)


def test_surface_of_the_fitted_form_is_recovered_exactly():
    """s₀ + J d + ½ Σ h_k (u_kᵀ d)² with rotated u_k, sampled at random points: coefficients
    exact, roughness 0."""
    rng = np.random.default_rng(3)
    n, m = 3, N_BANDS
    cov = np.array([[1.0, 0.8, 0.1], [0.8, 1.0, 0.0], [0.1, 0.0, 0.5]]) * 0.01
    _, basis = principal_axes(cov, [0, 1, 2])
    s0, jac, h = rng.normal(80, 1, m), rng.normal(size=(m, n)), rng.normal(size=(m, n))
    centre = np.array([0.2, -0.1, 0.3])

    def f(x):
        d = x - centre
        u = d @ basis
        return s0 + jac @ d + 0.5 * h @ (u * u)

    xs = [centre] + [centre + 0.1 * rng.standard_normal(n) for _ in range(30)]
    emu, var = fit_surface("s", _targets(f(centre), 0.1), [(x, _sim(f(x))) for x in xs],
                           [0, 1, 2], basis, cov)
    x = centre + np.array([0.05, -0.07, 0.02])
    assert emu.predict(x)[0] == pytest.approx(f(x), abs=1e-9)
    assert emu.jacobian(centre) == pytest.approx(jac, abs=1e-9)
    assert np.all(var < 1e-18)


def test_roughness_is_the_variance_of_independent_noise():
    """A linear surface plus N(0, 0.2²) at 400 points with equal weights (a very wide
    covariance): the pooled estimate is 0.04 dB² within 4 % (χ² with ~4 700 degrees of
    freedom: sd 2 %)."""
    rng = np.random.default_rng(5)
    jac = rng.normal(size=(N_BANDS, 2))
    cov = np.eye(2) * 1e6
    _, basis = principal_axes(cov, [0, 1])
    xs = [np.zeros(2)] + [rng.uniform(-0.3, 0.3, 2) for _ in range(399)]
    pts = [(x, _sim(80 + jac @ x + 0.2 * rng.standard_normal(N_BANDS))) for x in xs]
    _, var = fit_surface("s", _targets(np.full(N_BANDS, 80.0), 0.1), pts, [0, 1], basis, cov)
    assert float(np.mean(var)) == pytest.approx(0.04, rel=0.04)


def test_probes_stay_inside_the_bounds():
    centre = np.array([0.0, 0.9])
    pts = probe_points(centre, np.array([0.5, 0.5]), np.eye(2), (-4.0, 4.0),
                       np.array([-1.0, -1.0]), np.array([1.0, 1.0]))
    assert len(pts) == 4
    assert all(np.all(p >= -1.0) and np.all(p <= 1.0) for p in pts)


#: amplitude of the simulator's ripple, dB (its variance over the parameters is half its square)
RIPPLE_DB = 0.03


def _series_problem():
    """Levels that depend on two log-stiffnesses a, b mostly through their series stiffness
    ln k = −ln(e^−a + e^−b) (a curved ridge) and weakly on a alone; the simulator adds a ripple
    that varies on a scale of 0.02 in ln θ (as a simulated drop's bounces do)."""
    f = np.linspace(0.0, 1.0, N_BANDS)
    c = 4.0 + 2.0 * f
    e = 0.1 * np.cos(3.0 * f)
    phase = np.linspace(0.0, 5.0, N_BANDS)

    def smooth(x):
        a, b = x
        k = -math.log(math.exp(-a) + math.exp(-b)) + math.log(2.0)
        return 80.0 + c * k + e * a

    def rugged(x):
        return smooth(x) + RIPPLE_DB * np.sin(60.0 * x[0] + 45.0 * x[1] + phase)

    se = 0.05
    y = smooth(np.zeros(2)) + se * np.random.default_rng(11).standard_normal(N_BANDS)
    return smooth, rugged, y, se


def _grid_sd(levels, y, se, lo, hi) -> np.ndarray:
    """Marginal posterior sd of (a, b) by quadrature on a 241² grid (uniform prior)."""
    g = np.linspace(lo, hi, 241)
    ll = np.array([[-0.5 * float(np.sum(((levels((a, b)) - y) / se) ** 2)) for b in g]
                   for a in g])
    w = np.exp(ll - ll.max())
    w /= w.sum()
    aa, bb = np.meshgrid(g, g, indexing="ij")
    out = []
    for v in (aa, bb):
        mean = float(np.sum(w * v))
        out.append(math.sqrt(float(np.sum(w * (v - mean) ** 2))))
    return np.array(out)


def test_refined_emulator_follows_a_curved_ridge():
    """The refined posterior's sd of both keys against the grid quadrature's of the smooth
    trend with the ripple's variance as noise, as a geometric mean over 4 refinement seeds
    (the later rounds' probes are random draws, so one seed's ratio scatters by ±30 %): not
    narrower than 0.85×, and at most 1.8× wider (the quadratic's lack of fit along the ridge's
    bend counts as roughness); the axis-wise emulator, whose finite-difference slopes follow
    the ripple, is more than 1.4× too narrow."""
    smooth, levels, y, se = _series_problem()
    lo, hi = -1.2, 1.2
    params = tuple(FitParameter(k, 1.0, math.exp(lo), math.exp(hi)) for k in ("a", "b"))
    t = _targets(y, se)
    centre = np.zeros(2)
    points = [(centre, _sim(levels(centre)))]
    for i in range(2):
        for h in (0.05, -0.3, 0.3):
            x = centre.copy()
            x[i] += h
            points.append((x, _sim(levels(x))))
    axis = build_emulator("s", t, points, whitening=np.diag(np.full(N_BANDS, se)))
    logp0 = LogPosterior((axis,), params)
    layout = BandLayout.of(BANDS, {"rail": np.ones(N_BANDS, dtype=bool)})
    truth = _grid_sd(smooth, y, math.sqrt(se ** 2 + 0.5 * RIPPLE_DB ** 2), lo, hi)
    log_ratio = []
    for seed in range(4):
        refined, n_sims, growth = refine(
            [("s", t, layout, points, [0, 1], lambda xs: [_sim(levels(x)) for x in xs])],
            params, centre, logp0.laplace_covariance(centre), seed=seed)
        assert n_sims > 0 and growth
        draws, _, _ = sample(LogPosterior((refined[0].emulator,), params), centre, seed=4,
                             steps=4000, burn=1000)
        log_ratio.append(np.log(np.std(draws, axis=0) / truth))
    ratio = np.exp(np.mean(log_ratio, axis=0))
    assert np.all((ratio > 0.85) & (ratio < 1.8)), ratio
    axis_draws, _, _ = sample(logp0, centre, seed=4, steps=4000, burn=1000)
    assert np.all(np.std(axis_draws, axis=0) < truth / 1.4)
