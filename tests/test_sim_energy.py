"""Energy balance of every drop (dropkit.sim._energy) and the contact step chosen from the Hertz
contact's own frequency (dropkit.sim.drop)."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

from dropkit.errors import ModelError
from dropkit.sim import _integrate as integrate
from dropkit.sim._energy import ENERGY_TOLERANCE, energy_balance
from dropkit.sim._integrate import ModalStateSpace, WheelDrop, integrate_contact
from dropkit.sim._response import track_response
from dropkit.sim.contact import (
    HERTZ_TIME_INTEGRAL,
    HertzContact,
    linearised_frequency_rad_s,
    rigid_impact,
)
from dropkit.sim.drop import CONTACT_STEP_OMEGA, hertz_for, simulate_drop
from dropkit.sim.params import HOU_READING, load_params, shipped_path

K_H = 9.8914e10  # N/m^1.5, Hou et al. eq. 15–16 with E = 2.059e11, ν = 0.3, R = 0.43 m
G = 9.80665
H = 0.025  # m, the shipped drop height


def _omega_c(p) -> float:
    return linearised_frequency_rad_s(hertz_for(p), mass_kg=p.wheel.mass_kg,
                                      speed_m_s=math.sqrt(2 * G * p.drop.height_m))


def test_linearised_contact_frequency_closed_forms() -> None:
    """ω_c² m = dF/dδ at the rigid-impact compression (central difference, 1e-7), and the rigid
    contact time is t_c = I √7.5 / ω_c for any mass (δ_max^(5/2) = 5 m v²/(4 k_H))."""
    c = HertzContact(K_H)
    for m in (1e-3, 0.1, 600.0, 1200.0):
        imp = rigid_impact(c, mass_kg=m, speed_m_s=0.7)
        w = linearised_frequency_rad_s(c, mass_kg=m, speed_m_s=0.7)
        d, eps = imp.max_compression_m, 1e-6 * imp.max_compression_m
        k_num = (c.force(d + eps) - c.force(d - eps)) / (2 * eps)
        assert w**2 * m == pytest.approx(k_num, rel=1e-7)
        assert imp.contact_time_s * w == pytest.approx(HERTZ_TIME_INTEGRAL * math.sqrt(7.5),
                                                       rel=1e-12)


def test_track_work_is_the_tracks_stored_plus_dissipated_energy() -> None:
    """W_t = ∫ F u̇_c dt (trapezoid on the history) against the damped 2-DOF track's own
    energy ½ u̇ᵀM u̇ + ½ uᵀK u + ∫ u̇ᵀC u̇ dt (responses from track_response; the integral by
    the trapezoid on a 5e-6 s grid): both second order in the step, agree to 1e-3 of m g h."""
    from test_sim_integrate import chain

    sys = chain(2, m=60.0, k=1e8, c=2e4)
    ss = ModalStateSpace.from_reduced(sys)
    contact, wheel = HertzContact(K_H), WheelDrop(600.0, H, G)
    hist = integrate_contact(ss, contact, wheel, dt_s=5e-6, duration_s=0.05)
    bal = energy_balance(hist, contact, wheel)
    u = track_response(ss, hist.force_n, dt_s=5e-6, quantity="displacement")
    v = track_response(ss, hist.force_n, dt_s=5e-6, quantity="velocity")
    p_c = np.einsum("it,ij,jt->t", v, sys.damping, v)
    stored = (0.5 * v[:, -1] @ sys.mass @ v[:, -1] + 0.5 * u[:, -1] @ sys.stiffness @ u[:, -1])
    dissipated = float(np.sum(0.5 * (p_c[1:] + p_c[:-1])) * 5e-6)
    assert dissipated > 0.1 * bal.initial_j  # the damping matters
    assert bal.track_j == pytest.approx(stored + dissipated, abs=1e-3 * bal.initial_j)
    assert bal.relative_error < 1e-3


@pytest.mark.parametrize("params_file", [None, HOU_READING])
def test_default_drops_close_their_energy_balance(params_file: str | None) -> None:
    """The shipped 600 kg and the 1200 kg reading: the balance closes within 0.1 % (the scheme's
    residual ≈ 0.09 (h ω_c)² = 2e-4 at h ω_c = 0.045), every bounce stays below the drop
    height, the track only takes energy (passive, from rest), and the default step stands."""
    p = load_params(None if params_file is None else shipped_path(params_file))
    sim = simulate_drop(p, mat=False, duration_s=0.5)
    e = sim.energy
    assert sim.dt_s == 2e-5 and sim.dt_s * _omega_c(p) <= CONTACT_STEP_OMEGA
    assert e.relative_error < 1e-3
    assert e.initial_j == pytest.approx(p.wheel.mass_kg * G * p.drop.height_m, rel=1e-12)
    assert e.track_j > 0.9 * e.initial_j  # the wheel comes to rest: the track took it all
    assert max(sim.flights_mm) <= p.drop.height_m * 1e3
    assert sim.to_dict()["energy"]["relative_error"] == e.relative_error


def test_light_wheel_gets_a_step_from_its_contact_frequency() -> None:
    """A 0.1 kg wheel: at the default 2e-5 s step (h ω_c = 1.5, 3 steps per contact) it gained
    energy (flights of 25.6, 27.3, 28.1 mm after a 25 mm drop), which the balance now refuses;
    with the step from ω_c it closes within 0.2 % and never rises above the drop height."""
    p = load_params(overrides={"wheel.mass_kg": 0.1})
    with pytest.raises(ModelError, match="energy balance of the drop off by"):
        simulate_drop(p, mat=False, duration_s=0.3, dt_s=2e-5)
    sim = simulate_drop(p, mat=False, duration_s=0.5)
    assert sim.dt_s * _omega_c(p) <= CONTACT_STEP_OMEGA < 2 * sim.dt_s * _omega_c(p)
    assert round(1 / (sim.dt_s * 1e4)) * sim.dt_s * 1e4 == pytest.approx(1.0)  # N per sample
    assert sim.energy.relative_error < 2e-3
    assert len(sim.flights_mm) >= 3 and max(sim.flights_mm) <= H * 1e3


def test_very_light_wheel_is_refused_over_the_step_limit_or_runs_short() -> None:
    """A 1 g wheel needs h <= 2.2e-7 s: the default 1.3 s record would take 6e6 internal steps,
    over the limit (a one-line refusal naming it); a 0.2 s record runs and conserves energy."""
    p = load_params(overrides={"wheel.mass_kg": 0.001})
    with pytest.raises(ModelError) as err:
        simulate_drop(p, mat=False, duration_s=1.3)
    msg = str(err.value)
    assert "internal steps" in msg and "4e+06" in msg and "0.001 kg wheel" in msg
    assert "\n" not in msg
    sim = simulate_drop(p, mat=False, duration_s=0.2, pre_trigger_s=0.05)
    assert sim.energy.relative_error < ENERGY_TOLERANCE
    assert max(sim.flights_mm) <= H * 1e3


def test_a_broken_integrator_step_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """The classic explicit-contact mistake: the wheel advanced with the force at the start of
    the step (v += g h − h F_n / m, z with F_n: first order, lagging) instead of the implicit
    linear force. On a 10 kg wheel (some 20 contacts in 0.15 s) it is off by ≈ 8 % of m g h and
    the drop is refused; the scheme itself closes within 0.1 % on the same drop (measured
    0.76 % for the lagging step on the 600 kg wheel's three contacts: under the 1 % limit, a
    first-order error at h ω_c = 0.045)."""
    p = load_params(overrides={"rail.element_length_m": 0.3, "wheel.mass_kg": 10.0})
    assert simulate_drop(p, mat=False, duration_s=0.15).energy.relative_error < 1e-3
    src = inspect.getsource(integrate._contact_steps_py)
    for good, bad in (("v = v + grav * h - 0.5 * h * (f_n + f_next) / m_w",
                       "v = v + grav * h - h * f_n / m_w"),
                      ("z = z_free - hh * f_next / (6.0 * m_w)",
                       "z = z_free - hh * f_n / (6.0 * m_w)")):
        assert good in src
        src = src.replace(good, bad)
    ns: dict = {}
    exec(src, vars(integrate), ns)  # noqa: S102
    monkeypatch.setattr(integrate, "_contact_kernel", lambda: ns["_contact_steps_py"])
    with pytest.raises(ModelError, match="energy balance of the drop off by"):
        simulate_drop(p, mat=False, duration_s=0.15)


def test_non_finite_history_is_an_energy_error() -> None:
    """A nan anywhere in the history fails the check (nan is not <= the tolerance)."""
    contact, wheel = HertzContact(K_H), WheelDrop(600.0, H, G)
    hist = integrate_contact(integrate_rigid(), contact, wheel, dt_s=1e-5, duration_s=0.01)
    hist.wheel_vel_m_s[5] = np.nan
    with pytest.raises(ModelError, match="energy balance"):
        energy_balance(hist, contact, wheel).check(dt_s=1e-5)


def integrate_rigid() -> ModalStateSpace:
    from test_sim_integrate import rigid_track

    return rigid_track()
