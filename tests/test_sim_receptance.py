"""Receptance: direct solver against sparse LU and closed forms; modal convergence; passivity;
paper comparison; the mat damping claim; the geometry defaults' receptance peaks; other
stacks."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spl

from dropkit.errors import ModelError
from dropkit.sim._modes import modal_basis
from dropkit.sim._rail import timoshenko_dispersion_omega
from dropkit.sim._track import build_track
from dropkit.sim.params import PAPER_MAT_DAMPING_N_S_M, load_params, with_overrides
from dropkit.sim.receptance import direct_frf, find_receptance_peaks, receptance

BASE = load_params()
SHORT = with_overrides(BASE, {"rail.length_m": 12.0, "drop.position_m": 6.0})
FREQ = np.geomspace(1.0, 3000.0, 600)
#: 3 m rail with 5 supports: a rigid (E = 1e18) clamped rail's compliance relative to a
#: support's is k L³/(192 EI) ≈ 3e-7
TINY = with_overrides(BASE, {"rail.length_m": 3.0, "drop.position_m": 1.5})


def _z(k: float, c: float, w: np.ndarray) -> np.ndarray:
    return k + 1j * w * c


@pytest.mark.parametrize("mat", [False, True])
@pytest.mark.parametrize("mesh", [0.1, 0.3, 0.07])
def test_direct_matches_sparse_lu(mat: bool, mesh: float) -> None:
    """The condensed banded LDLᵀ solver against scipy.sparse.linalg.spsolve (SuperLU with
    pivoting) of the uncondensed system, at 60 random frequencies in 1–3000 Hz, at mid-span,
    above a sleeper and for a cross receptance rail → ballast. Both are exact Gaussian
    elimination: agreement to 1e-9 relative (round-off with condition numbers ≲ 1e5)."""
    p = with_overrides(SHORT, {"rail.element_length_m": mesh})
    m = build_track(p, mat=mat)
    f = np.sort(np.random.default_rng(1).uniform(1.0, 3000.0, 60))
    cases = [(m.rail_point(6.0), m.rail_point(6.0)), (m.rail_point(5.7), m.rail_point(5.7)),
             (m.rail_point(6.0), m.unit_vector(m.ballast_dof_near(6.0)))]
    for b, c in cases:
        h = direct_frf(m, b, c, f)
        ref = [c @ spl.spsolve((m.K - (2 * np.pi * fi) ** 2 * m.M
                                + 2j * np.pi * fi * m.C).tocsc(), b.astype(complex))
               for fi in f]
        np.testing.assert_allclose(h, ref, rtol=1e-9)


def test_single_dof_limit() -> None:
    """Rigid clamped rail (E = 1e18), ballast rigidly tied to the sleeper (K_b = 1e17, C_b = 0),
    no shear: the sleeper is one mass m_s + M_b on the pad (to the fixed rail) in parallel with
    the subgrade: H = 1/(k_p + k_f − ω²(m_s + M_b) + iω(c_p + c_f)). Neglected: ω²M_b/K_b and
    the rail compliance k L³/(192 EI) ≈ 3e-7, both < 1e-6 → 1e-5."""
    p = with_overrides(TINY, {"rail.E_pa": 1e18, "ballast.stiffness_n_m": 1e17,
                               "ballast.damping_n_s_m": 0.0, "shear.stiffness_n_m": 1e-3,
                               "shear.damping_n_s_m": 0.0})
    m = build_track(p, mat=False)
    s = m.supports
    e = m.unit_vector(m.sleeper_dof_near(1.5))
    w = 2 * np.pi * FREQ
    expected = 1 / (_z(s.pad_k_n_m[0] + s.subgrade_k_n_m[0],
                       s.pad_c_n_s_m[0] + s.subgrade_c_n_s_m[0], w)
                    - w**2 * (s.sleeper_mass_kg[0] + s.ballast_mass_kg[0]))
    np.testing.assert_allclose(direct_frf(m, e, e, FREQ), expected, rtol=1e-5)


@pytest.mark.parametrize("node", ["mass", "massless"])
@pytest.mark.parametrize("mat", [False, True])
def test_two_dof_limit(mat: bool, node: str) -> None:
    """Rigid clamped rail, shear off: sleeper (pad to the fixed rail) → ballast spring-damper →
    ballast mass → ground impedance Z_g (subgrade; with mat: mat in series with the subgrade
    through the interface node, with or without its mass). Closed form:
    H_s = 1/(Z_p − ω² m_s + Z_b Y/(Z_b + Y)),  Y = Z_g − ω² M_b,
    Z_g = Z_m (Z_f − ω² m_i)/(Z_m + Z_f − ω² m_i). Rail compliance ≈ 3e-7 → 1e-5."""
    p = with_overrides(TINY, {"rail.E_pa": 1e18, "shear.stiffness_n_m": 1e-3,
                               "shear.damping_n_s_m": 0.0, "mat.node": node})
    m = build_track(p, mat=mat)
    s = m.supports
    w = 2 * np.pi * FREQ
    zf = _z(s.subgrade_k_n_m[0], s.subgrade_c_n_s_m[0], w)
    if mat:
        mi = p.mat.interface_mass_kg if node == "mass" else 0.0
        zm = _z(s.mat_k_n_m[0], s.mat_c_n_s_m[0], w)
        zg = zm * (zf - w**2 * mi) / (zm + zf - w**2 * mi)
    else:
        zg = zf
    y = zg - w**2 * s.ballast_mass_kg[0]
    zb = _z(s.ballast_k_n_m[0], s.ballast_c_n_s_m[0], w)
    expected = 1 / (_z(s.pad_k_n_m[0], s.pad_c_n_s_m[0], w) - w**2 * s.sleeper_mass_kg[0]
                    + zb * y / (zb + y))
    e = m.unit_vector(m.sleeper_dof_near(1.5))
    np.testing.assert_allclose(direct_frf(m, e, e, FREQ), expected, rtol=1e-5)


@pytest.mark.parametrize("mat", [False, True])
def test_passivity(mat: bool) -> None:
    """e^{iωt} convention: a passive driving point absorbs power P = ½ ω |F|² (−Im H) ≥ 0, so
    Im H ≤ 0 at every frequency, for the direct and the modal (Galerkin-reduced, still
    passive) solutions; phase in [−180°, 0°]."""
    m = build_track(SHORT, mat=mat)
    for at in ("midspan", "sleeper"):
        for modes in (None, 60):
            r = receptance(SHORT, mat=mat, at=at, freq_hz=FREQ, modes=modes, model=m)
            assert np.all(r.h_m_per_n.imag <= 0)
            assert np.all((r.phase_deg <= 0) & (r.phase_deg >= -180))


@pytest.mark.parametrize("mat", [False, True])
def test_modal_converges_to_direct(mat: bool) -> None:
    """Complex modes with the full projected damping converge to the direct solution: the
    error decreases with N, and with all modes the reduction is the identity (error ≤ 1e-8,
    round-off of the eigen-decomposition). The residual flexibility makes ω → 0 exact."""
    m = build_track(SHORT, mat=mat)
    direct = receptance(SHORT, mat=mat, freq_hz=FREQ, model=m).h_m_per_n
    full = modal_basis(m, n_modes=m.n_dof)
    errs = []
    for n in (25, 50, 100, 200, m.n_dof):
        h = receptance(SHORT, mat=mat, freq_hz=FREQ, modes=full.truncate(n), model=m).h_m_per_n
        errs.append(np.linalg.norm(h - direct) / np.linalg.norm(direct))
    assert all(a > b for a, b in zip(errs, errs[1:], strict=False))
    assert errs[-1] < 1e-8
    low = np.array([0.01])
    d0 = receptance(SHORT, mat=mat, freq_hz=low, model=m).h_m_per_n[0]
    h0 = receptance(SHORT, mat=mat, freq_hz=low, modes=full.truncate(25), residual=True,
                    model=m).h_m_per_n[0]
    assert h0 == pytest.approx(d0, rel=1e-6)  # ω²-terms at 0.01 Hz: ~1e-9


def test_modal_receptance_valid_range_of_the_shipped_track() -> None:
    """The shipped track's modal receptance against the direct solution, on 30 m of rail (the
    60 m track has the same modes twice as dense: 300 modes reach 1121 Hz there, 150 here
    1125 Hz, with the same errors): within 0.75 dB below ``valid_below_hz`` (a quarter of the
    highest mode, 281 Hz; measured 0.27 dB, 0.20 dB with the residual; 60 m: 0.28 / 0.20),
    while at the pinned–pinned peak near the highest mode the truncation costs over 5 dB
    (measured 9.7 / 11.5 dB; 60 m: 15 / 17 dB) and above it more: those dB are the truncation,
    not a defect, and the stated range is where the method stands for the track."""
    p = load_params(overrides={"rail.length_m": 30.0, "drop.position_m": 15.0})
    m = build_track(p)
    f = np.geomspace(2.0, 3000.0, 100)
    direct = receptance(p, freq_hz=f, model=m).h_m_per_n
    basis = modal_basis(m, n_modes=150)
    for residual in (False, True):
        r = receptance(p, freq_hz=f, modes=basis, residual=residual, model=m)
        assert r.valid_below_hz == pytest.approx(r.modal_f_max_hz / 4)
        assert r.modal_f_max_hz == pytest.approx(1125.2, rel=1e-3)
        err = np.abs(20 * np.log10(np.abs(r.h_m_per_n) / np.abs(direct)))
        assert err[f < r.valid_below_hz].max() < 0.75
        near = (f > 0.9 * r.modal_f_max_hz) & (f < r.modal_f_max_hz)
        assert err[near].max() > 5.0
    assert receptance(p, freq_hz=f[:3], model=m).valid_below_hz is None


@pytest.mark.parametrize(("theory", "tol"), [("timoshenko", 0.01), ("euler", 0.005)])
def test_pinned_pinned_peak(theory: str, tol: float) -> None:
    """The mid-span receptance of the 60 m track peaks at the pinned–pinned frequency: the bay
    mode with nodes at the supports, whose frequency is the beam's dispersion value at k = π/a
    (1072.7 Hz Timoshenko κ = 0.4, 1442.1 Hz Euler). Tolerance: 0.5 % for the 6-element FE bay
    (see test_sim_track) plus the small shift of a damped peak by the neighbouring response
    (Timoshenko: 1 %, Euler, whose FE bay is converged to 1e-4: 0.5 %)."""
    p = with_overrides(BASE, {"rail.theory": theory})
    f_pp = timoshenko_dispersion_omega(p.rail, np.pi / 0.6) / (2 * np.pi)
    f = np.linspace(0.8 * f_pp, 1.2 * f_pp, 401)
    r = receptance(p, mat=False, at="midspan", freq_hz=f)
    assert r.x_m == pytest.approx(30.0)
    pk = r.peaks_hz
    assert len(pk) == 1 and pk[0] == pytest.approx(f_pp, rel=tol)


def test_paper_peaks() -> None:
    """Hou et al. Sec. 2.2.5: first two resonances 51.7 and 149.3 Hz (mid-span, no mat). The
    second (rail mass on the pads) depends on Table 1 values only: tolerance 3 %. The first
    (track on ballast and subgrade) depends on the Zhai-pyramid inputs l_e, l_b, α that the
    paper does not give (dropkit chose them) and on the shear coupling: tolerance 10 %.
    Measured here: about 51.2 and 145.8 Hz (docs/model.md)."""
    f = np.geomspace(20.0, 400.0, 400)
    r = receptance(BASE, mat=False, freq_hz=f)
    pk = r.peaks_hz
    assert len(pk) == 2
    assert pk[0] == pytest.approx(51.7, rel=0.10)
    assert pk[1] == pytest.approx(149.3, rel=0.03)


def test_geometry_defaults_receptance_oracle() -> None:
    """The geometry defaults (overlapping pyramid, bounded mat area) against the oracle peaks of
    an independent implementation: 51.2 / 145.8 / 1077.6 Hz without mat and 23.2 Hz with it
    (c_mat = 1.36e4 N s/m), mid-span, within 2 %. The earlier defaults (isolated pyramid,
    k_mat = 2.8544e7 N/m) stay reachable by their keys and give the earlier ≈ 48.5 Hz."""
    f = np.geomspace(5.0, 3000.0, 2500)
    nomat = receptance(BASE, mat=False, freq_hz=f).peaks_hz
    assert len(nomat) == 3
    for got, want in zip(nomat, (51.2, 145.8, 1077.6), strict=True):
        assert got == pytest.approx(want, rel=0.02)
    assert BASE.mat.damping_n_s_m == 1.36e4
    withmat = receptance(BASE, mat=True, freq_hz=f)
    assert withmat.mat and withmat.layers == ("pad", "sleeper", "ballast", "mat", "subgrade")
    assert withmat.peaks_hz[0] == pytest.approx(23.2, rel=0.02)
    old = with_overrides(BASE, {"ballast.pyramid": "isolated", "mat.stiffness_n_m": 2.8544e7})
    old_pk = receptance(old, mat=False, freq_hz=f).peaks_hz[0]
    assert old_pk == pytest.approx(48.5, rel=0.01) and old_pk < nomat[0]


def test_receptance_of_other_stacks() -> None:
    """A deck base and an under-sleeper pad: the direct solver against sparse LU of the full
    system (exact elimination both, 1e-9), and the rigid base: with the mat on fixed ground the
    track is stiffer than on mat + subgrade (in series), so the first peak moves up."""
    f = np.sort(np.random.default_rng(3).uniform(2.0, 2000.0, 25))
    for stack in ("pad,sleeper,ballast,deck", "pad,sleeper,usp,ballast,mat,deck",
                  "pad,sleeper,ballast,mat,rigid"):
        p = with_overrides(SHORT, {"stack.layers": stack})
        m = build_track(p)
        b = m.rail_point(6.0)
        h = direct_frf(m, b, b, f)
        ref = np.array([b @ spl.spsolve((m.K + 2j * np.pi * fi * m.C
                                         - (2 * np.pi * fi) ** 2 * m.M).tocsc(), b.astype(complex))
                        for fi in f])
        assert np.max(np.abs(h / ref - 1)) < 1e-9
    fr = np.geomspace(5.0, 300.0, 600)
    rigid = with_overrides(BASE, {"stack.layers": "pad,sleeper,ballast,mat,rigid"})
    assert (receptance(rigid, freq_hz=fr).peaks_hz[0]
            > receptance(BASE, mat=True, freq_hz=fr).peaks_hz[0])


def test_mat_damping_claim_and_series_node() -> None:
    """With Table 1's literal mat damping 1.36e6 N s/m and the bounded mat stiffness k = 2e7 ·
    0.6 · (0.95 + 0.9 tan 35°) = 1.896e7 N/m, cω/k at 50 Hz is about 22.5, so the damper
    locks the mat (corner k/(2πc) ≈ 2.2 Hz) and the track behaves almost as without
    mat: the first receptance peak moves < 10 % from the no-mat one (measured ≈ 6 %); the
    default 1.36e4 N s/m leaves a soft mat: the first peak drops by > 30 % (measured ≈ 47 %).
    The series node: 1 kg interface mass vs an exactly massless node change |H| by < 0.5 %
    up to 3 kHz (node resonance √(k/m)/2π ≈ 1.6 kHz is over-damped, ζ ≈ 2)."""
    m_default = build_track(BASE, mat=True)
    k = m_default.supports.mat_k_n_m[0]
    assert PAPER_MAT_DAMPING_N_S_M == 1.36e6  # Table 1
    assert k == pytest.approx(2e7 * 0.6 * (0.95 + 0.9 * np.tan(np.radians(35.0))), rel=1e-12)
    assert 1.36e6 * 2 * np.pi * 50.0 / k == pytest.approx(22.5, rel=0.01)
    assert k / (2 * np.pi * 1.36e6) == pytest.approx(2.22, rel=0.01)
    f = np.geomspace(10.0, 300.0, 200)
    nomat = receptance(BASE, mat=False, freq_hz=f).peaks_hz[0]
    soft = receptance(BASE, mat=True, freq_hz=f).peaks_hz[0]
    lit = with_overrides(BASE, {"mat.damping_n_s_m": PAPER_MAT_DAMPING_N_S_M})
    locked = receptance(lit, mat=True, freq_hz=f).peaks_hz[0]
    assert abs(locked / nomat - 1) < 0.10
    assert soft / nomat < 0.7
    fw = np.geomspace(1.0, 3000.0, 150)
    for q in (BASE, lit):
        h_mass = receptance(q, mat=True, freq_hz=fw).h_m_per_n
        q0 = with_overrides(q, {"mat.node": "massless"})
        h_0 = receptance(q0, mat=True, freq_hz=fw).h_m_per_n
        assert np.max(np.abs(np.abs(h_mass) / np.abs(h_0) - 1)) < 5e-3


def test_peak_finder_on_sdof() -> None:
    """Receptance of an SDOF (k = 1e9 N/m, m = 100 kg, ζ = 0.02, f_n = 503 Hz) peaks at
    f_n √(1 − 2ζ²) (den Hartog); the parabolic refinement on a 1 Hz grid is good to 0.05 Hz."""
    k, mass, zeta = 1e9, 100.0, 0.02
    fn = np.sqrt(k / mass) / (2 * np.pi)
    f = np.arange(100.0, 900.0, 1.0)
    w = 2 * np.pi * f
    h = 1 / (k - mass * w**2 + 2j * zeta * np.sqrt(k * mass) * w)
    pk = find_receptance_peaks(f, np.abs(h))
    assert len(pk) == 1 and pk[0] == pytest.approx(fn * np.sqrt(1 - 2 * zeta**2), abs=0.05)


def test_api_errors_and_dict() -> None:
    with pytest.raises(ModelError, match="positive"):
        receptance(SHORT, mat=False, freq_hz=[0.0, 1.0])
    with pytest.raises(ModelError, match="at ="):
        receptance(SHORT, mat=False, freq_hz=[1.0], at="rail")
    with pytest.raises(ModelError, match="residual"):
        receptance(SHORT, mat=False, freq_hz=[1.0], residual=True)
    m = build_track(SHORT, mat=False)
    with pytest.raises(ModelError, match="other parameters"):
        receptance(SHORT, mat=True, freq_hz=[1.0], model=m)
    r = receptance(SHORT, mat=False, freq_hz=[10.0, 20.0], at=5.9, model=m)
    d = r.to_dict()
    assert d["at"] == "x=5.9" and d["method"] == "direct"
    assert set(d) >= {"freq_hz", "magnitude_m_per_n", "phase_deg", "peaks_hz"}
    assert d["params_hash"] == SHORT.params_hash()


def test_package_export_survives_submodule_import() -> None:
    """``dropkit.sim.receptance`` is the function (lazy export) or, once the submodule of the
    same name is imported, the module — which is callable with the same signature."""
    import dropkit.sim as sim
    import dropkit.sim.receptance  # noqa: F401

    r = sim.receptance(TINY, mat=False, freq_hz=[50.0])
    assert isinstance(r, sim.Receptance) and r.h_m_per_n.shape == (1,)


def test_peaks_do_not_depend_on_the_grid() -> None:
    """One peak, one number: the receptance peaks on the grid of ``dropkit receptance``
    (1–3000 Hz, 2000 points), of the report's model check (10–3000 Hz, 400 points) and of a
    coarse 300-point grid agree to 0.01 Hz, and the sharp third (pinned–pinned) peak is the
    maximum of |H| on a dense direct scan (0.005 Hz steps over ±5 Hz: truth to 0.005 Hz). A
    three-point parabola on the 400-point grid (spacing 1.4 %, 16 Hz at 1 kHz) was 1.4 Hz off."""
    from dropkit.cli.receptance import DEFAULT_FMAX_HZ, DEFAULT_FMIN_HZ, DEFAULT_N_FREQ
    from dropkit.report.pipeline import receptance_peaks

    cli = receptance(BASE, mat=False, freq_hz=np.geomspace(DEFAULT_FMIN_HZ, DEFAULT_FMAX_HZ,
                                                           DEFAULT_N_FREQ)).peaks_hz
    report, _ = receptance_peaks(BASE, lambda _msg: None)
    coarse = receptance(BASE, mat=False, freq_hz=np.geomspace(1.0, 3000.0, 300)).peaks_hz
    assert len(cli) == 3
    np.testing.assert_allclose(report, cli[:3], atol=0.01)
    np.testing.assert_allclose(coarse, cli, atol=0.01)
    m = build_track(BASE, mat=False)
    b = m.rail_point(m.midspan_x_m(m.drop_x_m))
    scan = np.arange(cli[2] - 5.0, cli[2] + 5.0, 0.005)
    f_max = scan[np.argmax(np.abs(direct_frf(m, b, b, scan)))]
    assert cli[2] == pytest.approx(f_max, abs=0.005)
