"""Rail damping, rotary inertia, supports placed by count, semi-infinite rail ends and the
Timoshenko element's mesh convergence (docs/model.md, docs/verification.md)."""

from __future__ import annotations

import numpy as np
import pytest

from dropkit.errors import ModelError
from dropkit.sim import build_track, load_params, receptance, simulate_drop
from dropkit.sim._ends import end_continuation, semi_infinite_chain
from dropkit.sim._rail import timoshenko_dispersion_omega
from dropkit.sim._track import support_positions
from dropkit.sim.receptance import direct_frf

F_HZ = np.geomspace(20.0, 3000.0, 60)
SHORT = {"rail.length_m": 12.0, "drop.position_m": 6.0, "rail.absorber_length_m": 1.0}


def _db(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return 20 * np.log10(np.abs(a) / np.abs(b))


def _h(**over: object) -> np.ndarray:
    return receptance(load_params(overrides={**SHORT, **over}), freq_hz=F_HZ).h_m_per_n


def test_semi_infinite_ends_make_the_receptance_independent_of_the_rail_length() -> None:
    """Default track, mid-span driving point: 12 m vs 24 m of modelled rail changes |H| by
    1e-13 dB with semi-infinite ends (asserted < 1e-3 dB; the stated bound is 0.1 dB) and by
    3.7 dB with the clamped ends (the finite rail's reflections)."""
    long = {"rail.length_m": 24.0, "drop.position_m": 12.0}
    d_inf = _db(_h(**{"rail.boundary": "semi_infinite"}),
                _h(**{"rail.boundary": "semi_infinite"}, **long))
    d_clamped = _db(_h(), _h(**long))
    assert np.abs(d_inf).max() < 1e-3
    assert np.abs(d_clamped).max() > 1.0


def test_semi_infinite_chain_against_the_quadratic_root() -> None:
    """A scalar chain with damping: S = a − b²/S, S the root of S² − aS + b² = 0 whose chain
    decays (|b/S| < 1), at several complex a."""
    a = np.array([2.5 + 0.1j, 3.0 - 0.0j + 0.5j, -1.5 + 0.2j])[:, None, None]
    b = np.full_like(a, -1.0)
    s = semi_infinite_chain(a, b, b)[:, 0, 0]
    roots = np.stack([(a[:, 0, 0] + sg * np.sqrt(a[:, 0, 0] ** 2 - 4)) / 2 for sg in (1, -1)])
    want = roots[np.argmax(np.abs(roots), axis=0), np.arange(3)]
    np.testing.assert_allclose(s, want, rtol=1e-12)


def test_end_continuation_needs_a_periodic_track() -> None:
    """An element length that does not divide the spacing, or supports that stop short of a
    rail end, cannot be continued periodically: a one-line ModelError."""
    bad_mesh = load_params(overrides={**SHORT, "rail.boundary": "semi_infinite",
                                      "rail.element_length_m": 0.07})
    with pytest.raises(ModelError, match="periodic track"):
        end_continuation(build_track(bad_mesh))
    short_supports = load_params(overrides={**SHORT, "rail.boundary": "semi_infinite",
                                            "supports.count": 10})
    with pytest.raises(ModelError, match="periodic track"):
        end_continuation(build_track(short_supports))


def test_time_domain_absorber_against_the_exact_continuation() -> None:
    """The time-domain model's end ramps (20 m, quadratic to 4e5 N s/m²) on the shipped 60 m
    track, seen in the frequency domain: 0.045 dB rms over 20–3000 Hz, 0.57 dB at most
    (asserted 0.1 / 1.0 dB); what the frequency domain replaces by the exact ends."""
    model = build_track(load_params(overrides={"rail.boundary": "semi_infinite"}))
    b = model.rail_point(model.midspan_x_m(30.0))
    f = np.geomspace(20.0, 3000.0, 300)
    d = _db(direct_frf(model, b, b, f, exact=False), direct_frf(model, b, b, f))
    assert np.sqrt(np.mean(d * d)) < 0.1
    assert np.abs(d).max() < 1.0
    assert model.C_approx.nnz > 0


def test_drop_with_semi_infinite_ends_and_rail_damping() -> None:
    """The shipped drop with the end absorbers instead of clamped ends: peak contact force
    within 0.1 % (measured +0.02 %), first bounce within 0.5 %; the energy balance closes (the
    drop raises otherwise). Rail damping of 1000 N s/m² takes energy: the bounce is lower."""
    base = simulate_drop(load_params())
    ends = simulate_drop(load_params(overrides={"rail.boundary": "semi_infinite"}))
    damped = simulate_drop(load_params(overrides={"rail.damping_n_s_m2": 1000.0}))

    def peak(sim) -> float:
        return max(c["peak_force_n"] for c in sim.to_dict()["contacts"])

    assert abs(peak(ends) / peak(base) - 1) < 1e-3
    assert abs(ends.first_bounce_mm / base.first_bounce_mm - 1) < 5e-3
    assert damped.first_bounce_mm < base.first_bounce_mm
    assert ends.energy.relative_error < 1e-2


def test_supports_by_count_and_first_position() -> None:
    """``supports.count`` places that many supports from ``first_m`` on, independently of the
    rail length; without it they fill the rail (strictly inside for fixed ends, ends
    included for semi-infinite ones); supports beyond the rail are refused by key."""
    p = load_params(overrides={"supports.first_m": 3.3, "supports.count": 90})
    x = support_positions(p)
    assert len(x) == 90 and x[0] == 3.3 and np.isclose(x[-1], 3.3 + 89 * 0.6)
    assert len(build_track(p).support_x_m) == 90
    filled = load_params(overrides={**SHORT, "supports.first_m": 0.0})
    assert support_positions(filled)[0] == 0.6
    semi = load_params(overrides={**SHORT, "supports.first_m": 0.0,
                                  "rail.boundary": "semi_infinite"})
    assert support_positions(semi)[0] == 0.0 and np.isclose(support_positions(semi)[-1], 12.0)
    with pytest.raises(ModelError, match="supports.count"):
        load_params(overrides={"supports.count": 101})


def test_rail_parameters_are_checked() -> None:
    with pytest.raises(ModelError, match="rail.loss_factor_freq_hz"):
        load_params(overrides={"rail.loss_factor": 0.01})
    with pytest.raises(ModelError, match="rail.damping_n_s_m2"):
        load_params(overrides={"rail.damping_n_s_m2": -1.0})
    with pytest.raises(ModelError, match="rail.absorber_length_m"):
        load_params(overrides={"rail.boundary": "semi_infinite", "rail.absorber_length_m": 30})


def test_rail_loss_factor_time_domain_equals_frequency_domain_at_its_frequency() -> None:
    """η K as the stiffness-proportional damping η/(2π f_ref) K: at f_ref the two dynamic
    stiffnesses are the same matrix, so the receptances agree to rounding; at f_ref / 4 they
    differ (the viscous stand-in damps less there)."""
    p = load_params(overrides={"rail.loss_factor": 0.05, "rail.loss_factor_freq_hz": 800.0})
    model = build_track(p)
    b = model.rail_point(30.0)
    f = np.array([800.0, 200.0])
    h_fd, h_td = direct_frf(model, b, b, f), direct_frf(model, b, b, f, exact=False)
    assert np.isclose(h_fd[0], h_td[0], rtol=1e-9, atol=0.0)
    assert not np.isclose(h_fd[1], h_td[1], rtol=1e-4, atol=0.0)
    lossless = direct_frf(build_track(load_params()), b, b, f)
    assert not np.isclose(h_fd[0], lossless[0], rtol=1e-3, atol=0.0)


def test_rotary_inertia_density_as_a_parameter() -> None:
    """``rail.rotary_inertia_kg_m2_m`` equal to the derived (m/A)·I gives the same matrices; twice
    it moves the second pinned–pinned peak (nodes at the supports: the free Timoshenko beam's
    k = 2π/s, Graff eq. 3.4.15) from 2853.6 to 2803.1 Hz, and the FE follows within 0.3 %."""
    base = load_params()
    same = load_params(overrides={"rail.rotary_inertia_kg_m2_m": base.rail.rho_i_kg_m})
    assert (build_track(same).M != build_track(base).M).nnz == 0
    for factor in (1.0, 2.0):
        p = load_params(overrides={**SHORT, "rail.boundary": "semi_infinite",
                                   "rail.element_length_m": 0.025,
                                   "rail.rotary_inertia_kg_m2_m": factor * base.rail.rho_i_kg_m})
        f2 = timoshenko_dispersion_omega(p.rail, 2 * np.pi / 0.6) / (2 * np.pi)
        r = receptance(p, freq_hz=np.linspace(0.9 * f2, 1.1 * f2, 41), at=5.85)
        assert abs(r.peaks_hz[0] / f2 - 1) < 3e-3, factor
    assert timoshenko_dispersion_omega(p.rail, 2 * np.pi / 0.6) < 0.99 * (
        timoshenko_dispersion_omega(base.rail, 2 * np.pi / 0.6))


def test_timoshenko_element_mesh_convergence_order() -> None:
    """The second pinned–pinned peak (the mode with nodes at the supports, driven a quarter
    bay off a support) for 6, 12 and 24 elements per 0.6 m bay: +3.23 %, +0.81 %, +0.20 %
    against the Timoshenko frequency equation. Observed order log2((f₆ − f₁₂)/(f₁₂ − f₂₄)) =
    2.00 (asserted 2 ± 0.15: the consistent-mass Friedman–Kosmatka element converges at
    second order in its frequencies here), and the Richardson extrapolation
    f₂₄ + (f₂₄ − f₁₂)/(2^p − 1) lands within 0.01 % of the analytic 2853.59 Hz."""
    peaks = []
    for n in (6, 12, 24):
        p = load_params(overrides={**SHORT, "rail.boundary": "semi_infinite",
                                   "rail.element_length_m": 0.6 / n})
        r = receptance(p, freq_hz=np.linspace(2500.0, 3200.0, 71), at=5.85)
        peaks.append(float(r.peaks_hz[0]))
    f6, f12, f24 = peaks
    order = np.log2((f6 - f12) / (f12 - f24))
    assert abs(order - 2.0) < 0.15
    richardson = f24 + (f24 - f12) / (2**order - 1)
    analytic = timoshenko_dispersion_omega(p.rail, 2 * np.pi / 0.6) / (2 * np.pi)
    assert abs(richardson / analytic - 1) < 1e-4
    assert f24 / analytic - 1 > 1e-3  # the finest mesh alone is not there yet
