"""The wheelset drop on the real track (dropkit.sim.drop): recording, consistency, convergence.

Runs are kept short (0.08–0.14 s records; a first impact lasts ≈ 8 ms, the second one comes
≈ 63 ms later) so the whole file stays within a few seconds per test.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from dropkit.errors import ModelError
from dropkit.sim._impacts import MIN_FLIGHT_M, major_impacts
from dropkit.sim._track import build_track
from dropkit.sim.drop import (
    contact_episodes,
    reduce_track,
    simulate_drop,
)
from dropkit.sim.params import load_params
from newmark_reference import newmark_states

G = 9.80665


@pytest.fixture(scope="module")
def shipped():
    return load_params()


@pytest.fixture(scope="module")
def coarse():
    """The paper's 0.3 m rail mesh (Hou et al. Sec. 2.2.2): fast, same physics."""
    return load_params(overrides={"rail.element_length_m": 0.3})


@pytest.fixture(scope="module")
def nomat_run(shipped):
    return simulate_drop(shipped, mat=False, duration_s=0.14, pre_trigger_s=0.05)


def test_recording_layout_and_pre_trigger(shipped, nomat_run) -> None:
    """Channels/positions as the brief says; the record starts 50 ms before the touch.

    Before the touch the track is at rest: accelerations are 0 except the zero-phase FIR's
    pre-echo within its half length (≈ 3 ms at 50 kHz → 5 kHz stop band) — so < 1e-6 of the
    peak earlier than 4 ms before the touch. The wheel height is the free fall
    h − g t²/2 (t from release, 25 mm at release) to 1e-7 m.
    """
    sim = nomat_run
    rec = sim.recording
    assert rec.fs_hz == 10_000.0 and rec.n_samples == 1400
    assert rec.flags == ("simulated",)
    assert [(c.position, c.quantity) for c in rec.channels] == [
        ("wheel", "displacement"), ("wheel", "force"), ("rail", "acceleration"),
        ("sleeper", "acceleration"), ("ballast", "acceleration"), ("base", "force")]
    assert rec.names[-1] == "base_force" and rec.meta["base_link"] == "subgrade"
    assert rec.meta["layers"] == ["pad", "sleeper", "ballast", "subgrade"]
    assert rec.meta["params_hash"] == shipped.params_hash()
    assert rec.meta["section"] == "sim-nomat"
    assert rec.meta["n_modes"] == sim.n_modes > 50
    assert sim.impacts[0].t_s == pytest.approx(0.05, abs=1e-12)
    t = rec.time_s
    early = t < 0.05 - 0.004
    for pos in ("rail", "sleeper", "ballast"):
        a = rec.signal(pos)
        assert np.max(np.abs(a[early])) < 1e-6 * np.max(np.abs(a))
    t_from_release = t + (math.sqrt(2 * 0.025 / G) - 0.05)  # touch at 0.05 s
    assert rec.meta["t_release_s"] == pytest.approx(0.05 - math.sqrt(2 * 0.025 / G), abs=1e-9)
    fall = 0.025 - 0.5 * G * t_from_release**2
    z = rec.signal("wheel", quantity="displacement")
    np.testing.assert_allclose(z[t < 0.049], fall[t < 0.049], rtol=0, atol=1e-7)
    d = sim.to_dict()
    for key in ("impacts", "n_impacts", "first_bounce_mm", "peak_rail_m_s2",
                "peak_sleeper_m_s2", "peak_ballast_m_s2", "runtime_s"):
        assert key in d
    assert d["n_impacts"] == len(d["impacts"]) >= 2


def test_release_and_contact_starts_agree(coarse) -> None:
    """Integrating the 71 ms free fall gives the same drop as starting at the touch with
    √(2 g h): peak force and bounce to 1e-3 (the touch falls between steps: O(dt) shift of
    the force samples), second impact within two steps."""
    a = simulate_drop(coarse, mat=False, duration_s=0.14, pre_trigger_s=0.05, start="contact")
    b = simulate_drop(coarse, mat=False, duration_s=0.14, pre_trigger_s=0.05, start="release")
    assert b.impacts[0].peak_force_n == pytest.approx(a.impacts[0].peak_force_n, rel=1e-3)
    assert b.first_bounce_mm == pytest.approx(a.first_bounce_mm, rel=1e-3)
    assert abs(b.impacts[1].t_s - a.impacts[1].t_s) <= 2 * a.dt_s + 1e-12


def test_time_step_convergence(coarse) -> None:
    """dt = 5e-5, 2e-5 (default), 1e-5 s against 5e-6 s: the peak force error falls as dt
    shrinks and is < 0.1 % at the default; the bounce is converged to 1e-4 (the flight is
    exact; the error lives in the contact force's linear-in-time representation)."""
    runs = {dt: simulate_drop(coarse, mat=False, duration_s=0.125, pre_trigger_s=0.05, dt_s=dt)
            for dt in (5e-5, 2e-5, 1e-5, 5e-6)}
    ref = runs[5e-6]
    err = {dt: abs(r.impacts[0].peak_force_n / ref.impacts[0].peak_force_n - 1)
           for dt, r in runs.items() if dt != 5e-6}
    assert err[5e-5] > err[2e-5] > err[1e-5]
    assert err[2e-5] < 1e-3
    for r in runs.values():
        assert r.first_bounce_mm == pytest.approx(ref.first_bounce_mm, rel=1e-4)


def test_mesh_convergence() -> None:
    """Rail elements 0.2, 0.1 (default), 0.05 m: successive differences shrink for the peak
    force and the peak rail acceleration; the bounce agrees to 0.1 % at <= 0.1 m.
    (The 0.3 m mesh of the paper overestimates the rail peak by ≈ 20 %: README.)"""
    runs = [simulate_drop(load_params(overrides={"rail.element_length_m": le}), mat=False,
                          duration_s=0.125, pre_trigger_s=0.05) for le in (0.2, 0.1, 0.05)]
    f = [r.impacts[0].peak_force_n for r in runs]
    a = [r.peak_rail_m_s2 for r in runs]
    assert abs(f[2] - f[1]) < abs(f[1] - f[0])
    assert abs(a[2] - a[1]) < abs(a[1] - a[0])
    assert abs(f[2] / f[1] - 1) < 0.01 and abs(a[2] / a[1] - 1) < 0.02
    assert runs[1].first_bounce_mm == pytest.approx(runs[2].first_bounce_mm, rel=1e-3)


def _newmark(model, params, *, dt: float, n: int, base: bool = False) -> tuple[np.ndarray, ...]:
    """Independent reference (:func:`newmark_reference.newmark_states`): (force, rail
    displacement) and with ``base`` the base force k w·u + c w·u̇ of the support nearest to the
    drop (compression)."""
    force, disp, vel = newmark_states(model, params, dt=dt, n=n)
    rail = disp @ model.contact_vector
    if not base:
        return force, rail
    k_row, c_row = model.base_force_rows(model.drop_x_m)
    return force, rail, -(disp @ k_row + vel @ c_row)  # u, v positive down here


def test_first_impact_matches_direct_newmark_on_a_short_track() -> None:
    """A 9 m track (15 supports, 0.15 m elements, 150 DOF), first 12 ms of the impact:
    the reduced model against an independent direct Newmark run of the full matrices at
    dt = 5e-6 s (converged to 1e-4 in this window). Peak force within 0.5 %, rail
    displacement history within 1 % of its peak."""
    p = load_params(overrides={"rail.length_m": 9.0, "rail.element_length_m": 0.15,
                               "drop.position_m": 4.5})
    model = build_track(p, mat=False)
    sim = simulate_drop(p, mat=False, duration_s=0.012 + 0.001, pre_trigger_s=0.001,
                        dt_s=1e-5)
    n = 1200
    f_ref, u_ref = _newmark(model, p, dt=5e-6, n=2 * n)
    h = sim.history
    assert h.force_n[: n + 1].max() == pytest.approx(f_ref.max(), rel=5e-3)
    np.testing.assert_allclose(h.contact_disp_m[: n + 1], u_ref[::2][: n + 1], rtol=0,
                               atol=1e-2 * np.max(np.abs(u_ref)))


@pytest.mark.parametrize("stack", ["pad,sleeper,ballast,subgrade",
                                   "pad,sleeper,ballast,mat,subgrade",
                                   "pad,sleeper,usp,ballast,mat,deck"])
def test_base_force_matches_direct_newmark(stack: str) -> None:
    """The base_force channel (nearest support, the link landing on the base) against the
    same force k w·u + c w·u̇ from the independent direct Newmark run of the full matrices
    (9 m track, first 12 ms, dt = 5e-6 s): within 2 % of its peak at every record sample
    (the record is the 10 kHz DAQ output; the base force lies far below its passband edge).
    The deck stack also records the deck's acceleration."""
    p = load_params(overrides={"rail.length_m": 9.0, "rail.element_length_m": 0.15,
                               "drop.position_m": 4.5, "stack.layers": stack})
    model = build_track(p)
    sim = simulate_drop(p, duration_s=0.013, pre_trigger_s=0.001, dt_s=1e-5)
    rec = sim.recording
    _, _, f_ref = _newmark(model, p, dt=5e-6, n=2400, base=True)
    got = rec.signal("base", quantity="force")[10:130]  # record sample 10 = the touch
    want = f_ref[::20][:120]  # every 1e-4 s
    assert np.max(np.abs(got - want)) < 0.02 * np.max(np.abs(want))
    assert np.max(want) > 100.0  # the force reached the base within the window
    if "deck" in stack:
        assert rec.channel("deck").name == "deck_acceleration"
        assert rec.meta["base_link"] == "mat" and rec.meta["section"] == "sim-mat-usp-deck"


def test_base_force_balances_the_wheel_load_at_rest() -> None:
    """Statics (an independent truth from the full FE model): a wheel set down gently (0.1 mm
    drop) settles on the track; the mean base force under the nearest support over the last
    0.1 s equals the wheel load's static share there, m g · (k w)·K⁻¹ b (one sparse solve), to
    1 %, without and with mat."""
    for mat in (False, True):
        p = load_params(overrides={"rail.element_length_m": 0.3, "drop.height_m": 1e-4})
        model = build_track(p, mat=mat)
        sim = simulate_drop(p, mat=mat, duration_s=0.6, pre_trigger_s=0.01)
        k_row, _ = model.base_force_rows(model.drop_x_m)
        share = k_row @ spla.spsolve(sp.csc_array(model.K), model.contact_vector)
        want = -p.wheel.mass_kg * G * share  # the wheel pushes down: u = −K⁻¹ b m g
        assert 0.1 < want / (p.wheel.mass_kg * G) < 0.5
        f = sim.recording.signal("base_force", quantity=None)
        assert np.mean(f[-1000:]) == pytest.approx(want, rel=0.01)
        assert sim.n_impacts == 1
        d = sim.to_dict()  # one impact: no first rise; still valid JSON
        assert d["first_rise_mm"] is None
        json.dumps(d, allow_nan=False)


def test_krylov_basis_reproduces_the_direct_receptance(shipped) -> None:
    """Contact-point receptance of the reduced model vs the direct sparse solution of the full
    model (K + iωC − ω²M)⁻¹ at 150 frequencies 2–3000 Hz: rms relative error < 1 %, and
    < 3 % of the largest |H| everywhere (the residual errors sit at sharp, narrow features)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):  # small dense solves: see dropkit.sim._blas
        _check_receptance(shipped, mat=False)


@pytest.mark.parametrize("mat", [False, True])
def test_krylov_basis_holds_for_a_lightly_damped_pad(mat: bool) -> None:
    """The same check with the pad damping at the low end of the calibration range (1e4 N s/m
    instead of 7.5e4): the finite rail's bending modes in 0.4–5 kHz are then sharp (ζ ≈ 0.005–
    0.05), and the refining passes must pin every one the contact force excites (with two
    passes of at most six shifts the receptance was ≈ 50 % rms off). Also the sleeper and ballast
    outputs: rms error < 1 % of max(|H|, a tenth of its peak)."""
    from threadpoolctl import threadpool_limits

    p = load_params(overrides={"pad.damping_n_s_m": 1e4})
    with threadpool_limits(limits=1, user_api="blas"):
        _check_receptance(p, mat=mat, outputs=True)


def _check_receptance(params, *, mat: bool, outputs: bool = False) -> None:
    model = build_track(params, mat=mat)
    red = reduce_track(model)  # the basis simulate_drop uses (defaults)
    b = model.contact_vector
    rows = np.stack([b, model.unit_vector(model.sleeper_dof_near(model.drop_x_m)),
                     model.unit_vector(model.ballast_dof_near(model.drop_x_m))])
    assert red.output_names[:3] == ("rail", "sleeper", "ballast")
    fs = np.linspace(2.0, 3000.0, 150)
    hd = np.empty((3, fs.size), complex)
    hr = np.empty((3, fs.size), complex)
    for i, f in enumerate(fs):
        w = 2 * math.pi * f
        hd[:, i] = rows @ spla.spsolve(sp.csc_array(model.K + 1j * w * model.C - w * w * model.M),
                                       b.astype(complex))
        hr[:, i] = red.outputs[:3] @ np.linalg.solve(
            red.stiffness + 1j * w * red.damping - w * w * red.mass, red.contact
        ) + red.residual_outputs_m_per_n[:3]
    err = np.abs(hr[0] / hd[0] - 1)
    assert math.sqrt(np.mean(np.square(err))) < 0.01
    assert np.max(np.abs(hr[0] - hd[0])) < 0.03 * np.max(np.abs(hd[0]))
    for j in range(1, 3 if outputs else 1):
        # as tests/test_sim_reduction.py: relative to at least a tenth of the peak (an output
        # passing near a node says nothing of the basis)
        scale = np.maximum(np.abs(hd[j]), 0.1 * np.abs(hd[j]).max())
        assert math.sqrt(np.mean(np.square(np.abs(hr[j] - hd[j]) / scale))) < 0.01


def test_mat_lowers_the_bounce_and_brings_the_second_impact_forward(shipped) -> None:
    """Hou et al. Sec. 3.1: with the mat the first peaks are nearly the same (rail 2960 vs
    2919 m/s², −1.4 %), the bounce is lower (9.33 → 3.82 mm) and the second impact comes
    earlier (≈ 0.03 s). Asserted as trends: first peak force within 2 %, bounce lower, second
    onset earlier (our magnitudes differ: README)."""
    a = simulate_drop(shipped, mat=False, duration_s=0.14, pre_trigger_s=0.05)
    b = simulate_drop(shipped, mat=True, duration_s=0.14, pre_trigger_s=0.05)
    assert b.impacts[0].peak_force_n == pytest.approx(a.impacts[0].peak_force_n, rel=0.02)
    assert b.first_bounce_mm < a.first_bounce_mm
    assert b.impacts[1].t_s < a.impacts[1].t_s


def test_contact_episodes() -> None:
    """Runs of F > 0 are contact episodes; onset is the last zero sample (the touch)."""
    f = np.array([0, 0, 1, 3, 2, 0, 0, 0, 5, 4, 0.0])
    imps = contact_episodes(f, t0_s=0.0, dt_s=0.1)
    assert [(i.t_s, i.t_peak_s, i.peak_force_n) for i in imps] == [
        (pytest.approx(0.1), pytest.approx(0.3), 3.0), (pytest.approx(0.7), pytest.approx(0.8),
                                                       5.0)]


def test_bad_requests_raise_model_error(coarse) -> None:
    with pytest.raises(ModelError):
        simulate_drop(coarse, mat=False, duration_s=0.1, dt_s=3e-5)  # not 1/(N·fs_out)
    with pytest.raises(ModelError):
        simulate_drop(coarse, mat=False, duration_s=0.04, pre_trigger_s=0.05)
    with pytest.raises(ModelError):
        simulate_drop(coarse, mat=False, duration_s=0.1, basis="magic")
    massless = load_params(overrides={"rail.element_length_m": 0.3, "mat.node": "massless"})
    with pytest.raises(ModelError):
        simulate_drop(massless, mat=True, duration_s=0.1)


@pytest.mark.parametrize("shear_n_m", [1.0, 1e3])
def test_weak_shear_coupling_basis_stays_m_orthonormal(shear_n_m) -> None:
    """Nearly uncoupled ballast masses (shear 1 and 1e3 N/m, no shear damping) made the Krylov
    basis lose M-orthogonality (round-off directions divided by √w ≈ 1e-8) and the Ritz step
    crash with a raw LinAlgError. Now: V^T M V = I to 1e-8 (round-off of ~150 Gram–Schmidt
    blocks is ≈ 1e-13; 1e-8 is far below what would disturb the projection), and the drop
    agrees with the independent textbook reduction (undamped eigenmodes to 4 kHz + static
    residual, basis="eigen"): first peak force and first bounce within 0.5 %, peak ballast
    acceleration within 1 % (on the shipped shear the two bases agree to 0.05 % / 0.1 % /
    0.1 %; the tolerances leave room for the eigen basis' own truncation error)."""
    from dropkit.sim.drop import krylov_basis

    p = load_params(overrides={"shear.stiffness_n_m": shear_n_m, "shear.damping_n_s_m": 0,
                               "rail.element_length_m": 0.3})
    model = build_track(p, mat=False)
    x = model.drop_x_m
    loads = np.stack([model.contact_vector, model.unit_vector(model.sleeper_dof_near(x)),
                      model.unit_vector(model.ballast_dof_near(x))]).T
    v = krylov_basis(model.K, model.M, model.C, loads, f_max_hz=4000.0)
    gram = v.T @ (model.M @ v)
    assert np.max(np.abs(gram - np.eye(gram.shape[0]))) < 1e-8
    kry = simulate_drop(p, mat=False, duration_s=0.15, pre_trigger_s=0.02)
    eig = simulate_drop(p, mat=False, duration_s=0.15, pre_trigger_s=0.02, basis="eigen")
    assert kry.impacts[0].peak_force_n == pytest.approx(eig.impacts[0].peak_force_n, rel=5e-3)
    assert kry.first_bounce_mm == pytest.approx(eig.first_bounce_mm, rel=5e-3)
    assert kry.peak_ballast_m_s2 == pytest.approx(eig.peak_ballast_m_s2, rel=1e-2)


def test_indefinite_projected_mass_is_a_model_error() -> None:
    """A projected mass matrix that is not positive definite (what a broken basis gives) is a
    ModelError with a clear message, not a raw numpy LinAlgError."""
    from dropkit.sim._integrate import ModalStateSpace, ReducedSystem
    from dropkit.sim.drop import _ritz

    k = np.diag([1.0, 2.0])
    m = np.diag([1.0, -1e-3])
    with pytest.raises(ModelError, match="not positive definite"):
        _ritz(k, m)
    red = ReducedSystem(mass=m, damping=np.zeros((2, 2)), stiffness=k,
                        contact=np.array([1.0, 0.0]), outputs=np.eye(2),
                        output_names=("rail", "sleeper"), residual_contact_m_per_n=0.0,
                        residual_outputs_m_per_n=np.zeros(2))
    with pytest.raises(ModelError):
        ModalStateSpace.from_reduced(red)


def test_major_impacts_group_contacts_separated_by_short_flights() -> None:
    """Hand-made history (dt = 1 ms): contacts at samples 1–2, 4–5, 9–10, 13; flights in
    between rise 0.2 mm (< MIN_FLIGHT_M = 0.5 mm: same impact), 3 mm (a bounce), 0.07 mm.
    So 4 contact episodes, 2 major impacts (2 contacts each), first bounce = the 3 mm flight
    (not the 0.2 mm one); the major impact's peak is its largest episode peak."""
    f = np.array([0, 5, 8, 0, 2, 1, 0, 0, 0, 4, 3, 0, 0, 1, 0.0])
    gap = np.array([1, -1, -1, 0.2, -1, -1, 1, 3, 1, -1, -1, 0.07, 0.01, -1, 0.05]) * 1e-3
    s = major_impacts(f, gap, t0_s=0.0, dt_s=1e-3)
    assert MIN_FLIGHT_M == 0.5e-3
    assert len(s.contacts) == 4 and len(s.impacts) == 2
    np.testing.assert_allclose(s.flights_m, [0.2e-3, 3e-3, 0.07e-3, 0.05e-3], rtol=1e-12)
    assert s.first_bounce_m == pytest.approx(3e-3)
    a, b = s.impacts
    assert (a.n_contacts, b.n_contacts) == (2, 2)
    assert a.t_s == pytest.approx(0.0) and a.t_end_s == pytest.approx(6e-3)
    assert a.peak_force_n == 8.0 and a.t_peak_s == pytest.approx(2e-3)
    assert b.t_s == pytest.approx(8e-3) and b.peak_force_n == 4.0
    # a lower threshold counts every separation as an impact (the raw definition)
    raw = major_impacts(f, gap, t0_s=0.0, dt_s=1e-3, min_flight_m=0.0)
    assert len(raw.impacts) == 4 and raw.first_bounce_m == pytest.approx(0.2e-3)


def test_heavy_wheel_on_mat_first_bounce_is_the_real_flight() -> None:
    """1200 kg on the matted track (paper's 0.3 m mesh): the first impact splits into two
    contact episodes separated by a ≈ 0.15 mm separation, which the old definition reported
    as the first bounce. Now major impact 1 holds both episodes and first_bounce_mm is the max
    wheel rise above the rail surface (−compression on the internal grid, from the contact
    history itself) between the end of major impact 1 and the onset of major impact 2: > 0.5 mm
    while the short separation stays below it (exact: same samples)."""
    p = load_params(overrides={"wheel.mass_kg": 1200.0, "rail.element_length_m": 0.3})
    sim = simulate_drop(p, mat=True, duration_s=0.2, pre_trigger_s=0.02)
    assert len(sim.contacts) > sim.n_impacts >= 2
    assert sim.impacts[0].n_contacts >= 2
    assert sim.flights_mm[0] < MIN_FLIGHT_M * 1e3 < sim.first_bounce_mm
    h = sim.history
    dt = sim.dt_s
    i_a = int(round(sim.impacts[0].t_end_s / dt))
    i_b = int(round(sim.impacts[1].t_s / dt))
    n_pre = int(round(sim.recording.meta["pre_trigger_s"] / dt))
    gap = -h.compression_m[i_a - n_pre:i_b - n_pre]
    assert sim.first_bounce_mm == pytest.approx(1e3 * gap.max(), rel=1e-12)
    d = sim.to_dict()
    assert d["n_contacts"] == len(d["contacts"]) == len(sim.contacts) > d["n_impacts"]
    assert set(d["impacts"][0]) >= {"t_s", "peak_force_n", "n_contacts"}


def test_params_given_as_a_file_path_or_wrong_type(tmp_path) -> None:  # noqa: ANN001
    """``simulate_drop`` takes a TrackParams or the path of a TOML parameter set (as
    ``dropkit simulate --params``); anything else is a clear ModelError, not an AttributeError."""
    from pathlib import Path

    import dropkit.sim.params as params_module

    shipped = Path(params_module.__file__).parent / "data" / "paper_table1.toml"
    a = simulate_drop(str(shipped), mat=False, duration_s=0.11, pre_trigger_s=0.001)
    b = simulate_drop(load_params(), mat=False, duration_s=0.11, pre_trigger_s=0.001)
    np.testing.assert_array_equal(a.recording.data, b.recording.data)
    with pytest.raises(ModelError, match="params must be TrackParams"):
        simulate_drop({"rail": {}}, mat=False)


def test_reduction_cache_keys_on_the_resolved_stack() -> None:
    """A stack that lists the mat, simulated with mat=None (as listed) and with mat=False (mat
    removed): two different tracks, never one cached reduction for both; mat=None and
    mat=True on it are the same track (a cache hit, the same record)."""
    from dropkit.sim._cache import REDUCTION_CACHE

    p = load_params(overrides={"rail.element_length_m": 0.3,
                               "stack.layers": "pad,sleeper,ballast,mat,subgrade"})
    run = {m: simulate_drop(p, mat=m, duration_s=0.06, pre_trigger_s=0.01)
           for m in (None, False)}
    assert run[None].recording.meta["layers"] == list(p.stack.layers)
    assert "mat" not in run[False].recording.meta["layers"]
    assert run[None].n_modes != run[False].n_modes
    hits = REDUCTION_CACHE.hits
    again = simulate_drop(p, mat=True, duration_s=0.06, pre_trigger_s=0.01)
    assert REDUCTION_CACHE.hits == hits + 1
    np.testing.assert_array_equal(again.recording.data, run[None].recording.data)


def test_drop_settings_carry_the_keywords_of_simulate_drop() -> None:
    """``simulate_drop`` passes its keywords on as one DropSettings: every keyword but the
    parameter set and the progress callback is a field of it, with the same default (a default
    changed on one side only would silently change what a bare call simulates)."""
    import dataclasses
    import inspect

    from dropkit.sim.drop import DropSettings

    sig = inspect.signature(simulate_drop).parameters
    keywords = {n: p.default for n, p in sig.items() if n not in ("params", "progress")}
    fields = {f.name: f.default for f in dataclasses.fields(DropSettings)}
    assert fields == keywords
