"""Time integrator (dropkit.sim._integrate) against closed forms and a reference ODE solver."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dropkit.errors import ModelError
from dropkit.sim._integrate import (
    ModalStateSpace,
    ReducedSystem,
    WheelDrop,
    integrate_contact,
    phi_functions,
)
from dropkit.sim._response import track_response
from dropkit.sim.contact import HertzContact, rigid_impact

K_H = 9.8914e10  # N/m^1.5, Hou et al. eq. 15–16 with E = 2.059e11, ν = 0.3, R = 0.43 m
G = 9.80665


def rigid_track() -> ModalStateSpace:
    """A track with no modes and no flexibility: the rigid-backed contact spring."""
    z = np.zeros(0, complex)
    return ModalStateSpace(z, z, z, np.zeros((1, 0), complex), 0.0, np.zeros(1), ("rail",))


def chain(n: int, *, m: float, k: float, c: float) -> ReducedSystem:
    """n equal masses in a chain on springs/dampers to ground at the bottom; contact on top.

    DOF 0 is the top mass (contact), DOF n−1 sits on the ground spring. Mass, stiffness
    and damping of each link are m (kg), k (N/m), c (N s/m). Outputs: every DOF.
    """
    kk = np.zeros((n, n))
    for i in range(n - 1):
        kk[i : i + 2, i : i + 2] += np.array([[1, -1], [-1, 1]])
    kk[n - 1, n - 1] += 1.0
    g = np.zeros(n)
    g[0] = 1.0
    return ReducedSystem(
        mass=m * np.eye(n),
        damping=c * kk,
        stiffness=k * kk,
        contact=g,
        outputs=np.eye(n),
        output_names=tuple(f"dof{i}" for i in range(n)),
    )


def test_phi_functions_series_matches_closed_form_near_switch() -> None:
    """Series and closed forms agree where both are accurate (|z| ≈ 0.1: cancellation ~1e-15)."""
    z = np.array([0.0999, 0.1001, -0.0999 + 0.01j, 0.05j * 2.0001])
    p1, p2 = phi_functions(z)
    np.testing.assert_allclose(p1, np.expm1(z) / z, rtol=1e-13)
    np.testing.assert_allclose(p2, (np.expm1(z) - z) / z**2, rtol=1e-12)
    p1, p2 = phi_functions(np.array([0.0]))
    assert p1[0] == 1.0 and p2[0] == 0.5


def test_sdof_ramp_response_is_exact() -> None:
    """m ẍ + c ẋ + k x = a t from rest; closed form (Duhamel integral of a ramp):

    x = (a/k)[t − 2ζ/ω + e^(−ζωt)((2ζ/ω) cos ω_d t + ((2ζ² − 1)/ω_d) sin ω_d t)].

    A ramp is piecewise linear, for which the modal propagators are exact: rel. error 1e-9
    (round-off of the FFT convolution over 4000 samples).
    """
    m, k, c, a = 20.0, 4e6, 300.0, 1e3
    sys = ReducedSystem(np.array([[m]]), np.array([[c]]), np.array([[k]]), np.array([1.0]),
                        np.array([[1.0]]), ("x",))
    ss = ModalStateSpace.from_reduced(sys)
    dt, n = 2e-5, 4000
    t = dt * np.arange(n + 1)
    x = track_response(ss, a * t, dt_s=dt, quantity="displacement")[0]
    w = math.sqrt(k / m)
    z = c / (2 * math.sqrt(k * m))
    wd = w * math.sqrt(1 - z * z)
    x_ref = (a / k) * (t - 2 * z / w + np.exp(-z * w * t) * (
        (2 * z / w) * np.cos(wd * t) + ((2 * z * z - 1) / wd) * np.sin(wd * t)))
    np.testing.assert_allclose(x, x_ref, rtol=0, atol=1e-9 * np.max(np.abs(x_ref)))
    # equation of motion with the velocity and acceleration outputs (full basis: exact)
    v = track_response(ss, a * t, dt_s=dt, quantity="velocity")[0]
    acc = track_response(ss, a * t, dt_s=dt, quantity="acceleration")[0]
    np.testing.assert_allclose(m * acc + c * v + k * x, a * t, rtol=0, atol=1e-8 * a * t[-1])


def test_weighted_output_is_the_equation_of_motion_in_one_pass() -> None:
    """A per-output weight triple (a, b, c) gives a·x + b·ẋ + c·ẍ in one pass: with (k, c, m)
    on an SDOF driven by a ramp it is the applied force itself (the equation of motion; full
    basis, exact); a mix of a plain and a weighted row keeps each row's meaning."""
    m, k, c, a = 20.0, 4e6, 300.0, 1e3
    sys = ReducedSystem(np.array([[m]]), np.array([[c]]), np.array([[k]]), np.array([1.0]),
                        np.array([[1.0], [2.0]]), ("x", "two_x"))
    ss = ModalStateSpace.from_reduced(sys)
    dt, n = 2e-5, 4000
    f = a * dt * np.arange(n + 1)
    both = track_response(ss, f, dt_s=dt, quantity=[(k, c, m), (0.0, 1.0, 0.0)])
    np.testing.assert_allclose(both[0], f, rtol=0, atol=1e-8 * f[-1])
    v2 = track_response(ss, f, dt_s=dt, quantity="velocity", names=["two_x"])[0]
    np.testing.assert_allclose(both[1], v2, rtol=1e-12, atol=1e-12 * np.max(np.abs(v2)))
    with pytest.raises(ModelError, match="weight triples"):
        track_response(ss, f, dt_s=dt, quantity=[(1.0, 0.0, 0.0)])


def test_two_dof_non_proportional_damping_against_solve_ivp() -> None:
    """2-DOF rail/sleeper-like system, damping only in the lower spring (non-proportional).

    Reference: scipy solve_ivp (DOP853, rtol 1e-11) on the second-order ODE with the same
    piecewise-linear force (knots on the grid, so our scheme is exact). Tolerance 1e-7 of the
    peak: the reference's own accuracy.
    """
    mm = np.diag([60.0, 125.0])
    kk = np.array([[6.5e7, -6.5e7], [-6.5e7, 6.5e7 + 1.2e8]])
    cc = np.array([[0.0, 0.0], [0.0, 6e4]])
    sys = ReducedSystem(mm, cc, kk, np.array([1.0, 0.0]), np.eye(2), ("rail", "sleeper"))
    ss = ModalStateSpace.from_reduced(sys)
    dt, n = 1e-5, 3000
    t = dt * np.arange(n + 1)
    force = np.interp(t, [0.0, 2e-3, 4e-3, 1.0], [0.0, 1e5, 0.0, 0.0])
    u = track_response(ss, force, dt_s=dt, quantity="displacement")

    def rhs(tt: float, y: np.ndarray) -> np.ndarray:
        f = np.array([np.interp(tt, [0.0, 2e-3, 4e-3, 1.0], [0.0, 1e5, 0.0, 0.0]), 0.0])
        acc = np.linalg.solve(mm, f - cc @ y[2:] - kk @ y[:2])
        return np.concatenate([y[2:], acc])

    ref = solve_ivp(rhs, (0, t[-1]), np.zeros(4), t_eval=t, method="DOP853", rtol=1e-11,
                    atol=1e-16, max_step=5e-5)
    np.testing.assert_allclose(u, ref.y[:2], rtol=0, atol=1e-7 * np.max(np.abs(ref.y[:2])))


def test_rigid_backed_hertz_impact_matches_closed_form() -> None:
    """Rigid mass on a rigid-backed Hertz spring (gravity negligible, 1e-12 m/s²).

    Closed form (dropkit.sim.contact.rigid_impact, Johnson §11.4): t_c = 2.943 δ_max/v, F_max =
    k δ_max^1.5. At dt = 5e-6 s (≈ 360 steps per contact) the scheme's O(dt²) error is < 1e-4;
    the rebound speed equals the impact speed (elastic, 1e-6).
    """
    contact = HertzContact(K_H)
    m, v = 600.0, math.sqrt(2 * G * 0.025)
    wheel = WheelDrop(m, v * v / (2 * 1e-12), 1e-12)
    ref = rigid_impact(contact, mass_kg=m, speed_m_s=v)
    errs = []
    for dt in (1e-5, 5e-6):
        hist = integrate_contact(rigid_track(), contact, wheel, dt_s=dt, duration_s=2.5e-3)
        d = hist.compression_m
        last = np.nonzero(hist.force_n > 0)[0][-1]
        t_end = (last + d[last] / (d[last] - d[last + 1])) * dt  # linear zero crossing
        errs.append(t_end / ref.contact_time_s - 1)
    assert abs(errs[1]) < 1e-4
    assert 3.0 < errs[0] / errs[1] < 5.0  # second order: halving dt divides the error by ~4
    assert hist.force_n.max() == pytest.approx(ref.peak_force_n, rel=1e-4)
    assert hist.compression_m.max() == pytest.approx(ref.max_compression_m, rel=1e-4)
    assert hist.wheel_vel_m_s[-1] == pytest.approx(-v, rel=1e-6)


def test_free_fall_from_release_is_exact_and_agrees_with_contact_start() -> None:
    """Before contact z(t) = −h + g t²/2 exactly; first touch at √(2h/g) with √(2gh).

    Starting the integration at the first touch with the free-fall speed must give the same
    impact: peak force within 1e-3 (the release grid puts the touch between steps, an O(dt)
    shift of the force samples) and the same bounce apex within 1e-3.
    """
    sys = chain(3, m=40.0, k=2e8, c=2e3)
    ss = ModalStateSpace.from_reduced(sys)
    contact = HertzContact(K_H)
    wheel = WheelDrop(600.0, 0.025, G)
    dt = 1e-5
    rel = integrate_contact(ss, contact, wheel, dt_s=dt, duration_s=0.09, start="release")
    t = rel.time_s
    before = t < wheel.fall_time_s - dt
    np.testing.assert_allclose(rel.wheel_disp_m[before], -0.025 + 0.5 * G * t[before] ** 2,
                               rtol=0, atol=1e-15)
    first = np.nonzero(rel.force_n > 0)[0][0]
    assert t[first - 1] <= wheel.fall_time_s <= t[first]
    con = integrate_contact(ss, contact, wheel, dt_s=dt,
                            duration_s=0.09 - wheel.fall_time_s, start="contact")
    assert con.force_n.max() == pytest.approx(rel.force_n.max(), rel=1e-3)
    apex_rel = -rel.compression_m[first:].min()
    assert apex_rel > 1e-3  # it does bounce
    assert -con.compression_m.min() == pytest.approx(apex_rel, rel=1e-3)


def _energy(ss: ModalStateSpace, sys: ReducedSystem, hist, contact: HertzContact,
            wheel: WheelDrop) -> np.ndarray:
    """Total energy: wheel kinetic + gravity potential + Hertz (2/5 k δ^2.5) + track."""
    u = track_response(ss, hist.force_n, dt_s=hist.dt_s, quantity="displacement")
    v = track_response(ss, hist.force_n, dt_s=hist.dt_s, quantity="velocity")
    d = np.maximum(hist.compression_m, 0)
    e_track = 0.5 * np.einsum("it,ij,jt->t", v, sys.mass, v) + 0.5 * np.einsum(
        "it,ij,jt->t", u, sys.stiffness, u)
    return (0.5 * wheel.mass_kg * hist.wheel_vel_m_s**2
            - wheel.mass_kg * wheel.gravity_m_s2 * hist.wheel_disp_m
            + 0.4 * contact.k_n_m15 * d**2.5 + e_track)


def test_undamped_impact_conserves_energy_through_bounces() -> None:
    """Undamped 3-DOF track: energy (wheel + gravity + Hertz + track) stays at ½ m v₀².

    The scheme is not symplectic, but exact for the linear part; the energy error is O(dt²) of
    the contact force representation: < 1e-4 of ½ m v₀² at dt = 1e-5 s, over 60 ms with
    several contacts and losses of contact (asserted > 1).
    """
    sys = chain(3, m=40.0, k=2e8, c=0.0)
    ss = ModalStateSpace.from_reduced(sys)
    contact = HertzContact(K_H)
    wheel = WheelDrop(600.0, 0.025, G)
    hist = integrate_contact(ss, contact, wheel, dt_s=1e-5, duration_s=0.06)
    e = _energy(ss, sys, hist, contact, wheel)
    e0 = 0.5 * wheel.mass_kg * wheel.impact_speed_m_s**2
    assert np.max(np.abs(e - e0)) < 1e-4 * e0
    on = hist.force_n > 0
    assert np.count_nonzero(np.diff(on.astype(int)) == -1) >= 1  # lost contact at least once


def test_damped_track_settles_on_static_deflection() -> None:
    """After the bounces die out F → m g and the rail sits at m g · (b^T K⁻¹ b) (statics).

    Tolerance 1e-4: residual vibration after 0.6 s with ≈ 5 % damping.
    """
    sys = chain(2, m=60.0, k=1e8, c=2e5)
    ss = ModalStateSpace.from_reduced(sys)
    contact = HertzContact(K_H)
    wheel = WheelDrop(600.0, 0.005, G)
    hist = integrate_contact(ss, contact, wheel, dt_s=2e-5, duration_s=0.6)
    w = wheel.mass_kg * G
    assert hist.force_n[-1] == pytest.approx(w, rel=1e-4)
    flex = sys.contact @ np.linalg.solve(sys.stiffness, sys.contact)
    assert hist.contact_disp_m[-1] == pytest.approx(w * flex, rel=1e-4)
    assert hist.compression_m[-1] == pytest.approx(contact.compression(w), rel=1e-4)


def test_residual_flexibility_restores_truncated_modes() -> None:
    """A 40-mass chain (a rod: modes every ≈ 550 Hz), impact with all modes vs modes <= 8 kHz.

    The 1.8 ms Hertz pulse has little energy above ~2 kHz, so the 25 modes above 8 kHz respond
    quasi-statically. With their static residual the peak force stays within 0.2 % of the
    full model (observed 0.05 %); without it (residual forced to 0) the contact is too stiff
    (> 1 % off, observed 1.7 %). The statics is exact by construction (asserted: 1e-10).
    """
    sys = chain(40, m=2.0, k=4e9, c=400.0)
    full = ModalStateSpace.from_reduced(sys)
    trunc = ModalStateSpace.from_reduced(sys, f_max_hz=8000.0)
    assert trunc.n_modes == 15
    flex = sys.contact @ np.linalg.solve(sys.stiffness, sys.contact)
    kept = float(np.real(np.sum(trunc.contact_row * (-trunc.input / trunc.eigvals))))
    assert kept + trunc.residual_contact_m_per_n == pytest.approx(flex, rel=1e-10)
    no_res = ModalStateSpace(trunc.eigvals, trunc.input, trunc.contact_row, trunc.output_rows,
                             0.0, trunc.residual_outputs_m_per_n, trunc.output_names)
    contact = HertzContact(K_H)
    wheel = WheelDrop(600.0, 0.025, G)
    peaks = [integrate_contact(s, contact, wheel, dt_s=5e-6, duration_s=4e-3).force_n.max()
             for s in (full, trunc, no_res)]
    assert peaks[1] == pytest.approx(peaks[0], rel=2e-3)
    assert abs(peaks[2] / peaks[0] - 1) > 1e-2


def test_contact_loop_and_convolution_outputs_agree() -> None:
    """The rail displacement at the contact from the loop equals the FFT-convolution output."""
    sys = chain(4, m=30.0, k=3e8, c=1e3)
    ss = ModalStateSpace.from_reduced(sys, f_max_hz=None)
    hist = integrate_contact(ss, HertzContact(K_H), WheelDrop(600.0, 0.025, G), dt_s=1e-5,
                             duration_s=0.05)
    u = track_response(ss, hist.force_n, dt_s=1e-5, quantity="displacement", names=["dof0"])[0]
    np.testing.assert_allclose(u, hist.contact_disp_m, rtol=0,
                               atol=1e-9 * np.max(np.abs(u)))


def test_bad_inputs_raise() -> None:
    ss = rigid_track()
    with pytest.raises(ModelError):
        integrate_contact(ss, HertzContact(K_H), WheelDrop(600.0, 0.025, G), dt_s=1e-5,
                          duration_s=1e-3, start="sideways")
    with pytest.raises(ModelError):
        track_response(ss, np.ones(5), dt_s=1e-5, quantity="displacement")
    with pytest.raises(ModelError):
        WheelDrop(-1.0, 0.025, G)
    for dt, dur in ((1e-5, math.inf), (math.nan, 1e-3), (1e-5, -1.0)):  # no OverflowError
        with pytest.raises(ModelError, match="must be finite and > 0"):
            integrate_contact(ss, HertzContact(K_H), WheelDrop(600.0, 0.025, G), dt_s=dt,
                              duration_s=dur)


def test_compiled_contact_kernel_equals_the_interpreted_one(monkeypatch) -> None:  # noqa: ANN001
    """The contact loop's scalar kernel runs compiled (numba) and, as plain Python, gives the
    same history: force and wheel displacement to 1e-12 of their peaks over a drop with
    several contacts (the only difference allowed is the order of rounding)."""
    import dropkit.sim._integrate as integ

    compiled = integ._contact_kernel()
    assert compiled is not integ._contact_steps_py  # numba is installed (a dependency)
    ss = ModalStateSpace.from_reduced(chain(3, m=40.0, k=2e8, c=1e3))
    args = (ss, HertzContact(K_H), WheelDrop(600.0, 0.025, G))
    a = integrate_contact(*args, dt_s=1e-5, duration_s=0.03)
    monkeypatch.setattr(integ, "_contact_kernel", lambda: integ._contact_steps_py)
    b = integrate_contact(*args, dt_s=1e-5, duration_s=0.03)
    assert np.count_nonzero(np.diff((a.force_n > 0).astype(int)) == 1) >= 2
    np.testing.assert_allclose(a.force_n, b.force_n, rtol=0, atol=1e-12 * a.force_n.max())
    np.testing.assert_allclose(a.wheel_disp_m, b.wheel_disp_m, rtol=0,
                               atol=1e-12 * np.max(np.abs(a.wheel_disp_m)))
    assert a.n_newton == b.n_newton > 0
