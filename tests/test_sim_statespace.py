"""First-order systems and their complex modes (dropkit.sim._statespace) against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from dropkit.sim._statespace import FirstOrderSystem, ModalStateSpace, ReducedSystem


def _modal_receptance(track: ModalStateSpace, freq_hz: np.ndarray) -> np.ndarray:
    """Contact-point receptance of the kept modes plus the residual flexibility, m/N: each
    upper mode stands for its conjugate pair (its row carries the factor 2)."""
    s = 2j * np.pi * np.asarray(freq_hz)[:, None]
    lam = track.eigvals[None, :]
    upper = track.eigvals.imag > 0
    r = track.contact_row * track.input / np.where(upper, 2.0, 1.0)
    terms = r / (s - lam) + np.where(upper, np.conj(r) / (s - np.conj(lam)), 0.0)
    return terms.sum(axis=1) + track.residual_contact_m_per_n


def test_a_first_order_internal_state_is_carried_exactly() -> None:
    """A mass on a spring with a Maxwell branch (spring k_m in series with a massless dashpot
    c_m, its dashpot displacement y a first-order internal state: c_m ẏ = k_m (x − y)) has the
    receptance 1 / (k − m ω² + k_m iωτ / (1 + iωτ)), τ = c_m / k_m (harmonic: c_m iω Y =
    k_m (X − Y), so the branch force k_m (X − Y) is k_m iωτ / (1 + iωτ) X). The augmented
    state [x, ẋ, y] has a damped pair and one real relaxation mode; the complex
    modes of the FirstOrderSystem reproduce the closed form to 1e-10 at 0.1–1000 Hz and the
    static flexibility 1/k exactly (the Maxwell branch carries no static load)."""
    m, k, k_m, c_m = 2.0, 4e4, 1e4, 30.0
    a = np.array([[0.0, 1.0, 0.0],
                  [-(k + k_m) / m, 0.0, k_m / m],
                  [k_m / c_m, 0.0, -k_m / c_m]])
    system = FirstOrderSystem(
        state=a, input=np.array([0.0, 1.0 / m, 0.0]), contact=np.array([1.0, 0.0, 0.0]),
        outputs=np.array([[1.0, 0.0, 0.0]]), output_names=("x",),
        static_contact_m_per_n=1.0 / k, static_outputs_m_per_n=np.array([1.0 / k]))
    track = ModalStateSpace.from_first_order(system)
    assert track.n_modes == 2 and np.sum(track.eigvals.imag == 0) == 1  # pair + relaxation
    assert track.residual_contact_m_per_n == pytest.approx(0.0, abs=1e-12 / k)
    f = np.geomspace(0.1, 1000.0, 60)
    w = 2 * np.pi * f
    tau = c_m / k_m
    exact = 1.0 / (k - m * w**2 + k_m * 1j * w * tau / (1 + 1j * w * tau))
    np.testing.assert_allclose(_modal_receptance(track, f), exact, rtol=1e-10)


def test_the_companion_form_of_a_second_order_system() -> None:
    """FirstOrderSystem.from_second_order of a damped 2-DOF chain (masses 1 and 2 kg, springs
    1e4 and 2e4 N/m, dampers 5 and 8 N s/m, ground–1–2) gives the receptance at DOF 1 of the
    direct solve of (K + iωC − ω²M) x = e₁ to 1e-10, and from_reduced is the same object."""
    mass = np.diag([1.0, 2.0])
    stiff = np.array([[3e4, -2e4], [-2e4, 2e4]])
    damp = np.array([[13.0, -8.0], [-8.0, 8.0]])
    g = np.array([1.0, 0.0])
    red = ReducedSystem(mass=mass, damping=damp, stiffness=stiff, contact=g,
                        outputs=g[None, :], output_names=("x1",))
    track = ModalStateSpace.from_first_order(FirstOrderSystem.from_second_order(red))
    f = np.geomspace(1.0, 300.0, 50)
    exact = np.array([g @ np.linalg.solve(stiff + 2j * np.pi * x * damp
                                          - (2 * np.pi * x) ** 2 * mass, g) for x in f])
    np.testing.assert_allclose(_modal_receptance(track, f), exact, rtol=1e-10)
    other = ModalStateSpace.from_reduced(red)
    np.testing.assert_array_equal(other.eigvals, track.eigvals)
