"""Modal basis, complex modes of the damped reduction, residual flexibility (short rails)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spl

from dropkit.errors import ModelError
from dropkit.sim._modes import (
    complex_modes,
    modal_basis,
    residual_flexibility,
    residual_shape,
)
from dropkit.sim._track import build_track
from dropkit.sim.params import load_params, with_overrides

SHORT = with_overrides(load_params(), {"rail.length_m": 9.0, "drop.position_m": 4.5})


@pytest.fixture(scope="module")
def model():
    return build_track(SHORT, mat=True)


def test_undamped_modes_match_lanczos(model) -> None:
    """Lowest 12 eigenvalues against ARPACK shift-invert Lanczos (scipy.sparse.linalg.eigsh),
    an independent solver; both are exact to round-off → 1e-8. Φ is mass-orthonormal."""
    basis = modal_basis(model, n_modes=40)
    ref = spl.eigsh(model.K.tocsc(), k=12, M=model.M.tocsc(), sigma=0.0, which="LM",
                    return_eigenvectors=False)
    np.testing.assert_allclose(basis.omega_rad_s[:12] ** 2, np.sort(ref), rtol=1e-8)
    phi = basis.shapes
    np.testing.assert_allclose(phi.T @ (model.M @ phi), np.eye(40), atol=1e-9)
    np.testing.assert_allclose(phi.T @ (model.K @ phi), np.diag(basis.omega_rad_s**2),
                               rtol=1e-8, atol=1e-6 * basis.omega_rad_s[-1] ** 2)
    by_f = modal_basis(model, f_max_hz=float(basis.freq_hz[19]) * (1 + 1e-9))
    assert by_f.n_modes == 20
    assert np.all(np.diff(basis.omega_rad_s) >= 0)


def test_damping_is_non_proportional(model) -> None:
    """The pads/ballast/subgrade dampers are not a Rayleigh combination: the projected damping
    has off-diagonal coupling coefficients |c_ij|/√(c_ii c_jj) of order one; a Rayleigh
    C = αM + βK gives 0 (to round-off)."""
    basis = modal_basis(model, n_modes=60)
    assert basis.non_proportionality() > 0.3
    from dropkit.sim._modes import ModalBasis

    cr = basis.shapes.T @ ((0.3 * model.M + 1e-4 * model.K) @ basis.shapes)
    assert ModalBasis(basis.omega_rad_s, basis.shapes, cr).non_proportionality() < 1e-8


def test_complex_modes_reproduce_the_reduced_solve(model) -> None:
    """Partial fractions Σ r_j/(iω − λ_j) (Tisseur & Meerbergen 2001) equal the direct solve of
    the reduced system (Ω² − ω² I + iω C_r) q = Φᵀb to round-off."""
    basis = modal_basis(model, n_modes=50)
    cm = complex_modes(basis)
    assert len(cm.eigenvalues) == 100
    assert np.all(cm.eigenvalues.real < 0)
    b = model.contact_vector
    c = model.unit_vector(model.sleeper_dof_near(4.5))
    qb, qc = basis.project(b), basis.project(c)
    f = np.array([3.0, 47.0, 150.0, 900.0, 2500.0])
    h = cm.frf(qb, qc, f)
    for fi, hi in zip(f, h, strict=True):
        w = 2 * np.pi * fi
        a = np.diag(basis.omega_rad_s**2) - w * w * np.eye(50) + 1j * w * basis.damping
        assert hi == pytest.approx(qc @ np.linalg.solve(a, qb), rel=1e-9)


def test_residual_flexibility(model) -> None:
    """R(N) = bᵀK⁻¹b − Σ_N (φᵀb)²/ω² is ≥ 0, decreases with N and vanishes with all modes;
    the residual shape makes the static response exact."""
    b = model.contact_vector
    full = modal_basis(model, n_modes=model.n_dof)
    rs = [residual_flexibility(model, full.truncate(n), b) for n in (10, 40, 160)]
    static = b @ spl.spsolve(model.K.tocsc(), b)
    assert 0 < rs[2] < rs[1] < rs[0] < static
    assert abs(residual_flexibility(model, full, b)) < 1e-9 * static
    basis = full.truncate(40)
    u = basis.shapes @ (basis.project(b) / basis.omega_rad_s**2) + residual_shape(model, basis, b)
    np.testing.assert_allclose(u, spl.spsolve(model.K.tocsc(), b), rtol=1e-9, atol=1e-20)


def test_time_domain_modal_equations(model) -> None:
    """The first-order modal equations ż = λ z + ψᵀΦᵀf/a decouple the reduced system: the
    step response from them at t (closed form z = (e^{λt} − 1)/λ · ψᵀq_b/a) equals a fine
    RK4 integration of q̈ + C_r q̇ + Ω² q = Φᵀ b (error O(dt⁴), dt = 2 µs → 1e-6)."""
    basis = modal_basis(model, f_max_hz=400.0)
    cm = complex_modes(basis)
    qb, qc = basis.project(model.contact_vector), basis.project(model.contact_vector)
    t = 0.01
    r = cm.residues(qb, qc)
    u_modal = np.real(np.sum(r * (np.exp(cm.eigenvalues * t) - 1) / cm.eigenvalues))
    n, dt = basis.n_modes, 2e-6
    w2, cr = basis.omega_rad_s**2, basis.damping

    def rhs(y):
        q, v = y[:n], y[n:]
        return np.concatenate([v, qb - w2 * q - cr @ v])

    y = np.zeros(2 * n)
    for _ in range(round(t / dt)):
        k1 = rhs(y)
        k2 = rhs(y + dt / 2 * k1)
        k3 = rhs(y + dt / 2 * k2)
        k4 = rhs(y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert u_modal == pytest.approx(qc @ y[:n], rel=1e-6)


def test_errors() -> None:
    massless = build_track(with_overrides(SHORT, {"mat.node": "massless"}), mat=True)
    with pytest.raises(ModelError, match="mass on every DOF"):
        modal_basis(massless, n_modes=10)
    m = build_track(SHORT, mat=False)
    with pytest.raises(ModelError, match="exactly one"):
        modal_basis(m)
    with pytest.raises(ModelError, match="exactly one"):
        modal_basis(m, n_modes=3, f_max_hz=100.0)
    with pytest.raises(ModelError, match="no mode below"):
        modal_basis(m, f_max_hz=1.0)
    with pytest.raises(ModelError):
        modal_basis(m, n_modes=10).truncate(11)
