"""The simulated ensemble of a fit: the expected level of a drop whose height is uniform in the
rig's ±1 mm (studies/_calibrate.py, studies/_targets.py, dsp/_averaging.py).

Truths: closed forms. A weighted energy mean of two levels is ``10 lg Σ wᵢ 10^(Lᵢ/10)``; the
uniform expectation of a band energy polynomial in the height, ``∫ E(h) dh / 2a``, is integrated
exactly by the 3-point Gauss–Legendre rule up to degree 5 (Abramowitz & Stegun 25.4.29), and
its heights' variance is the uniform one, a²/3.
"""

from __future__ import annotations

import numpy as np
import pytest

from dropkit.dsp._averaging import mean_level_db
from dropkit.studies._calibrate import (
    DROP_HEIGHT_HALF_RANGE_M,
    GAUSS_LEGENDRE_HEIGHTS,
    SINGLE_DROP,
)
from dropkit.studies._targets import SimulatedTargets, mean_of_drops

A = DROP_HEIGHT_HALF_RANGE_M


def test_weighted_energy_and_arithmetic_means_are_the_closed_forms():
    L = np.array([[80.0, 60.0], [70.0, 66.0]])
    w = np.array([0.25, 0.75])
    energy = 10 * np.log10(w @ 10 ** (L / 10))
    np.testing.assert_allclose(mean_level_db(L, mode="energy", weights=w), energy, atol=1e-12)
    np.testing.assert_allclose(mean_level_db(L, mode="arithmetic", weights=w), w @ L,
                               atol=1e-12)
    np.testing.assert_allclose(mean_level_db(L, mode="energy"),
                               10 * np.log10(np.mean(10 ** (L / 10), axis=0)), atol=1e-12)


def test_the_rule_has_the_uniform_heights_mean_and_variance():
    dh = np.array([h for h, _ in GAUSS_LEGENDRE_HEIGHTS])
    w = np.array([w for _, w in GAUSS_LEGENDRE_HEIGHTS])
    assert w.sum() == pytest.approx(1.0, abs=1e-14)
    assert w @ dh == pytest.approx(0.0, abs=1e-18)
    assert w @ dh**2 == pytest.approx(A**2 / 3.0, rel=1e-12)
    assert SINGLE_DROP == ((0.0, 1.0),)


@pytest.mark.parametrize("coeffs", [
    (1.0, 0.3, -0.8, 0.2, 0.5, -0.1),      # degree 5: exact
    (2.0, -1.0, 0.9, 0.0, 0.0, 0.0),
])
def test_the_ensemble_mean_is_the_expected_energy_of_a_uniform_height(coeffs):
    """Band energy E(x) = Σ cₖ xᵏ in the normalised height offset x = Δh/a (positive on
    [−1, 1]); the expected level is 10 lg (Σ_{k even} cₖ/(k+1))."""
    c = np.asarray(coeffs)
    drops = []
    for dh, _ in GAUSS_LEGENDRE_HEIGHTS:
        x = dh / A
        energy = np.polynomial.polynomial.polyval(x, c)
        drops.append(SimulatedTargets(level_db={"rail": np.array([10 * np.log10(energy)])},
                                      flight_s=0.01 * (1 + x), log_peak_ratio=None))
    mean = mean_of_drops(drops, weights=[w for _, w in GAUSS_LEGENDRE_HEIGHTS])
    expected = 10 * np.log10(sum(ck / (k + 1) for k, ck in enumerate(c) if k % 2 == 0))
    assert mean.level_db["rail"][0] == pytest.approx(expected, abs=1e-10)
    assert mean.flight_s == pytest.approx(0.01, rel=1e-12)   # linear in x: its mean
    assert mean.log_peak_ratio is None



def test_a_drop_without_a_flight_time_leaves_the_others_weights_to_carry_it():
    level = {"rail": np.array([70.0])}
    drops = [SimulatedTargets(level_db=level, flight_s=f, log_peak_ratio=r)
             for f, r in ((0.010, None), (None, None), (0.013, -0.5))]
    mean = mean_of_drops(drops, weights=[0.2, 0.5, 0.3])
    assert mean.flight_s == pytest.approx((0.2 * 0.010 + 0.3 * 0.013) / 0.5, rel=1e-12)
    assert mean.log_peak_ratio == pytest.approx(-0.5, rel=1e-12)
    assert mean.level_db["rail"][0] == pytest.approx(70.0, abs=1e-12)
