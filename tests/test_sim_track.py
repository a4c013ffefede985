"""Rail element and track assembly: closed forms for beams, Winkler statics, DOF maps."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sl
import scipy.sparse.linalg as spl

from dropkit.errors import ModelError
from dropkit.sim._rail import beam_element, displacement_shape, timoshenko_dispersion_omega
from dropkit.sim._track import build_track, support_positions, support_properties
from dropkit.sim.params import RailParams, load_params, with_overrides

BASE = load_params()


def _rail(theory: str) -> RailParams:
    return with_overrides(BASE, {"rail.theory": theory}).rail


def _beam(rail: RailParams, span_m: float, n_el: int) -> tuple[np.ndarray, np.ndarray]:
    """Free-free assembly of n_el equal elements (DOFs w0, θ0, w1, θ1, …), dense."""
    el = beam_element(rail, span_m / n_el)
    n = 2 * (n_el + 1)
    K, M = np.zeros((n, n)), np.zeros((n, n))
    for e in range(n_el):
        s = slice(2 * e, 2 * e + 4)
        K[s, s] += el.stiffness
        M[s, s] += el.mass
    return K, M


@pytest.mark.parametrize("theory", ["timoshenko", "euler"])
def test_cantilever_tip_load_is_exact(theory: str) -> None:
    """Tip load P on a cantilever: w(x) = P x²(3L − x)/(6EI) + P x/(κGA) (Timoshenko beam
    theory; the shear term is absent for Euler). The Friedman–Kosmatka element is exact for
    end loads, and its interpolation reproduces w(x) inside the element (FK 1993, Sec. 2)."""
    rail = _rail(theory)
    L, P = 1.3, 1.0e4
    for n_el in (1, 3):
        K, _ = _beam(rail, L, n_el)
        f = np.zeros(len(K))
        f[-2] = P
        u = np.zeros(len(K))
        u[2:] = np.linalg.solve(K[2:, 2:], f[2:])  # clamped at x = 0
        ei = rail.E_pa * rail.I_m4
        kga = rail.shear_coefficient * rail.G_pa * rail.area_m2
        if theory == "euler":
            kga = np.inf

        def exact(x: float) -> float:
            return P * x * x * (3 * L - x) / (6 * ei) + P * x / kga  # noqa: B023

        assert u[-2] == pytest.approx(exact(L), rel=1e-10)
        le = L / n_el
        el = beam_element(rail, le)
        for xi in (0.25, 0.5, 0.8):
            w = displacement_shape(xi, le, el.phi) @ u[-4:]
            assert w == pytest.approx(exact(L - le + xi * le), rel=1e-10)


@pytest.mark.parametrize("theory", ["timoshenko", "euler"])
def test_pinned_pinned_bay_frequency_matches_dispersion(theory: str) -> None:
    """The pinned–pinned mode of a periodically supported beam has nodes at the supports; each
    bay vibrates as a simply supported beam of span l = 0.6 m with wavenumber k = π/l, so its
    frequency is the beam's dispersion value at k (Timoshenko: Graff 1975 eq. 3.4.15; Euler:
    (π/l)² √(EI/m) = 1442.1 Hz). 6 elements per bay (the 0.1 m default mesh) within 0.5 %; and
    the FE frequency converges to the analytic one from above at second order (error ratio
    4 ± 0.5 per halving of h: Timoshenko; the cubic Euler element converges faster, O(h⁴))."""
    rail = _rail(theory)
    l = 0.6
    f_exact = timoshenko_dispersion_omega(rail, np.pi / l) / (2 * np.pi)
    if theory == "euler":
        ei_m = rail.E_pa * rail.I_m4 / rail.mass_kg_m
        assert f_exact == pytest.approx((np.pi / l) ** 2 * np.sqrt(ei_m) / (2 * np.pi), rel=1e-12)
        assert f_exact == pytest.approx(1442.1, abs=0.1)
    else:
        assert f_exact == pytest.approx(1072.7, abs=0.1)  # analytic Timoshenko, κ = 0.4
    errs = []
    for n_el in (6, 12, 24):
        K, M = _beam(rail, l, n_el)
        keep = [i for i in range(len(K)) if i not in (0, len(K) - 2)]  # w = 0 at both ends
        ev = sl.eigh(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)], eigvals_only=True)
        errs.append(np.sqrt(ev[0]) / (2 * np.pi) / f_exact - 1)
    assert 0 < errs[0] < 5e-3
    assert all(e > 0 for e in errs)
    if theory == "timoshenko":
        assert 3.5 < errs[0] / errs[1] < 4.5 and 3.5 < errs[1] / errs[2] < 4.5
    else:
        assert errs[0] / errs[1] > 12


def test_static_deflection_matches_zimmermann() -> None:
    """Euler rail on discrete supports, shear springs off: Zimmermann's Winkler beam gives
    w0 = F/(8 EI β³), β = (k/(4 EI a))^¼ with k the series pad–ballast–subgrade stiffness and
    a = 0.6 m. βa = 0.70 < π/4, the usual validity range of the continuous-support
    approximation; its discreteness error is a few tenths of a percent there, bracketed by the
    mid-span and above-support values → tolerance 1 %."""
    p = with_overrides(BASE, {"rail.theory": "euler", "shear.stiffness_n_m": 1e-3})
    m = build_track(p, mat=False)
    sup = m.supports
    k = 1 / (1 / sup.pad_k_n_m[0] + 1 / sup.ballast_k_n_m[0] + 1 / sup.subgrade_k_n_m[0])
    ei = p.rail.E_pa * p.rail.I_m4
    beta = (k / (4 * ei * 0.6)) ** 0.25
    w0 = 1 / (8 * ei * beta**3)
    lu = spl.splu(m.K.tocsc())
    for x in (30.0, 30.3):
        b = m.rail_point(x)
        assert b @ lu.solve(b) == pytest.approx(w0, rel=1e-2)


@pytest.mark.parametrize("mat", [False, True])
def test_rigid_rail_sleeper_static_flexibility(mat: bool) -> None:
    """Under a (nearly) rigid clamped rail and with shear springs off, a force on one sleeper
    meets the pad (to the fixed rail) in parallel with ballast in series with the ground
    (subgrade, or mat + subgrade in series): 1/(k_p + 1/(1/k_b + 1/k_g)). Rail compliance with
    E = 1e18 Pa relative to the support's is ≈ k L³/(192 EI) ≈ 2e-6 → tolerance 1e-5."""
    p = with_overrides(BASE, {"rail.E_pa": 1e18, "shear.stiffness_n_m": 1e-3,
                              "rail.length_m": 6.0, "drop.position_m": 3.0})
    m = build_track(p, mat=mat)
    s = m.supports
    kg = 1 / (1 / s.mat_k_n_m[0] + 1 / s.subgrade_k_n_m[0]) if mat else s.subgrade_k_n_m[0]
    expected = 1 / (s.pad_k_n_m[0] + 1 / (1 / s.ballast_k_n_m[0] + 1 / kg))
    e = m.unit_vector(m.sleeper_dof_near(3.0))
    assert e @ spl.spsolve(m.K.tocsc(), e) == pytest.approx(expected, rel=1e-5)


def test_matrices_are_symmetric_and_definite() -> None:
    p = with_overrides(BASE, {"rail.length_m": 6.0, "drop.position_m": 3.0})
    for mat in (False, True):
        m = build_track(p, mat=mat)
        for a in (m.M, m.C, m.K):
            assert abs(a - a.T).max() <= 1e-12 * abs(a).max()
        assert sl.eigh(m.K.toarray(), eigvals_only=True)[0] > 0
        assert sl.eigh(m.M.toarray(), eigvals_only=True)[0] > 0
        assert sl.eigh(m.C.toarray(), eigvals_only=True)[0] > -1e-9 * abs(m.C).max()


def test_masses_and_counts() -> None:
    """Shipped set: supports at 0.3 + 0.6 j inside 60 m → 100; rail DOFs 2·601 − 4 (clamped)."""
    m = build_track(BASE, mat=False)
    assert len(m.support_x_m) == 100
    assert m.support_x_m[0] == pytest.approx(0.3) and m.support_x_m[-1] == pytest.approx(59.7)
    assert m.n_dof == 2 * 601 - 4 + 2 * 100
    assert np.all(m.mat_dof == -1)
    mm = build_track(BASE, mat=True)
    assert mm.n_dof == m.n_dof + 100
    d = mm.M.diagonal()
    assert np.allclose(d[mm.sleeper_dof], 125.5)
    assert np.allclose(d[mm.ballast_dof], support_properties(BASE).ballast_mass_kg)
    assert np.allclose(d[mm.mat_dof], BASE.mat.interface_mass_kg)
    massless = build_track(with_overrides(BASE, {"mat.node": "massless"}), mat=True)
    assert np.all(massless.M.diagonal()[massless.mat_dof] == 0.0)
    # translational rail mass: u = 1 on every rail w DOF gives ρA·L minus what the clamped end
    # nodes carry (less than one element's mass at each end)
    u = np.zeros(m.n_dof)
    u[m.rail_w_dof[m.rail_w_dof >= 0]] = 1.0
    rail_mass = u @ (m.M @ u)
    assert 60.64 * 60.0 - 2 * 60.64 * 0.1 < rail_mass < 60.64 * 60.0
    assert m.bandwidth <= 20  # DOFs numbered along x


def test_dof_maps() -> None:
    m = build_track(BASE, mat=True)
    i = 300  # node at x = 30.0
    assert m.node_x_m[i] == pytest.approx(30.0)
    b = m.rail_point(30.0)
    assert np.array_equal(b, m.unit_vector(m.rail_w_dof[i]))
    assert np.array_equal(m.contact_vector, b)
    assert m.nearest_support(30.0) == 49 and m.support_x_m[49] == pytest.approx(29.7)
    assert m.nearest_support(30.31) == 50
    assert m.sleeper_dof_near(30.0) == m.sleeper_dof[49]
    assert m.ballast_dof_near(30.0) == m.ballast_dof[49]
    assert m.midspan_x_m(30.0) == pytest.approx(30.0)
    assert m.midspan_x_m(30.5) == pytest.approx(30.6)
    with pytest.raises(ModelError):
        m.rail_point(60.5)
    with pytest.raises(ModelError):
        m.midspan_x_m(0.1)


@pytest.mark.parametrize("theory", ["timoshenko", "euler"])
def test_rail_point_reproduces_rigid_motion(theory: str) -> None:
    """A rigid-body field w = a + c x, θ = c is interpolated exactly (no shear strain)."""
    p = with_overrides(BASE, {"rail.theory": theory, "rail.element_length_m": 0.25,
                              "rail.length_m": 6.0, "drop.position_m": 3.0})
    m = build_track(p, mat=False)
    a, c = 0.3, -0.7
    u = np.zeros(m.n_dof)
    for i, x in enumerate(m.node_x_m):
        if m.rail_w_dof[i] >= 0:
            u[m.rail_w_dof[i]] = a + c * x
        if m.rail_theta_dof[i] >= 0:
            u[m.rail_theta_dof[i]] = c
    for x in (0.61, 1.0, 2.37, 4.9):
        assert m.rail_point(x) @ u == pytest.approx(a + c * x, rel=1e-12)


def test_supports_off_nodes_and_coarse_mesh() -> None:
    """0.3 m (paper) and an off-node 0.07 m mesh both build. With the load and the supports on
    nodes, FK elements are statically exact, so 0.3 m and 0.1 m agree to round-off (1e-9). Off the
    nodes, a point force inside a shear-flexible element is not reproduced exactly (the exact
    deflection has a slope jump P/κGA): error bound ≈ h/(4κGA)/w0 = 0.07/(4·2.45e8)/1.23e-8
    ≈ 6e-3 (relative)."""
    ref = build_track(BASE, mat=False)
    coarse = build_track(with_overrides(BASE, {"rail.element_length_m": 0.3}), mat=False)
    s_ref = ref.contact_vector @ spl.spsolve(ref.K.tocsc(), ref.contact_vector)
    s_c = coarse.contact_vector @ spl.spsolve(coarse.K.tocsc(), coarse.contact_vector)
    assert s_c == pytest.approx(s_ref, rel=1e-9)
    off = build_track(with_overrides(BASE, {"rail.element_length_m": 0.07}), mat=False)
    assert off.element_length_m <= 0.07
    s_off = off.contact_vector @ spl.spsolve(off.K.tocsc(), off.contact_vector)
    assert s_off == pytest.approx(s_ref, rel=6e-3)


def test_site_perturbation() -> None:
    """Log-normal factors with mean 1 and CoV = scatter; 100 supports → the sample CoV has a
    standard error ≈ 0.15/√200 ≈ 0.011, so ±0.05 (4.7σ) and the mean within ±0.05 (3.3σ)."""
    p = with_overrides(BASE, {"site.ballast_stiffness_scatter": 0.15, "site.seed": 3})
    s0, s1 = support_properties(BASE), support_properties(p)
    f = s1.ballast_k_n_m / s0.ballast_k_n_m
    assert abs(f.mean() - 1) < 0.05 and abs(f.std() / f.mean() - 0.15) < 0.05
    assert np.array_equal(s1.pad_k_n_m, s0.pad_k_n_m)
    assert np.array_equal(support_properties(p).ballast_k_n_m, s1.ballast_k_n_m)  # seeded
    q = with_overrides(p, {"site.pad_stiffness_scatter": 0.3})
    assert np.array_equal(support_properties(q).ballast_k_n_m, s1.ballast_k_n_m)
    n = len(support_positions(BASE))
    fac = [1.0] * n
    fac[49] = 0.5
    r = with_overrides(BASE, {"site.pad_stiffness_factor": fac})
    assert support_properties(r).pad_k_n_m[49] == pytest.approx(0.5 * 6.5e7)
    with pytest.raises(ModelError, match="factors for 100 supports"):
        support_properties(with_overrides(BASE, {"site.pad_stiffness_factor": [1.0, 2.0]}))
