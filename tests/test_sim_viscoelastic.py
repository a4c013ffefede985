"""Viscoelastic spring layers (:mod:`dropkit.viscoelastic`): closed forms, the receptance, a
drop, its energy balance, the data-sheet fit and the parameter keys."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dropkit.errors import ModelError
from dropkit.sim._energy import track_energy
from dropkit.sim._track import build_track
from dropkit.sim.drop import simulate_drop
from dropkit.sim.params import load_params, shipped_path, with_overrides
from dropkit.sim.receptance import direct_frf, receptance
from dropkit.viscoelastic import PronySeries, SpringModel, fit_maxwell, prony_series, sls_series
from newmark_reference import newmark_states

G = 9.80665
#: the standard linear solid mat of the tests: stiffening ratio 1.5 at 100 Hz, η = 0.2 there
SLS_MAT = {"mat.model": "sls", "mat.stiffening_ratio": 1.5, "mat.at_hz": 100.0,
           "mat.loss_factor": 0.2, "mat.damping_n_s_m": 0.0}
MAT_ON_RIGID = {"stack.layers": "pad,sleeper,ballast,mat,rigid"}
SHORT = {"rail.length_m": 9.0, "rail.element_length_m": 0.15, "drop.position_m": 4.5}
#: the shipped data-sheet mat (EN 17282 style: |k_dyn|/k_stat and η at eight frequencies, two
#: decimals): the points of a four-branch solid, relaxation frequencies 3, 20, 100, 600 Hz and
#: strengths 0.15, 0.2, 0.25, 0.3 (TRUTH_SHEET.kappa at the points, rounded)
SHEET = load_params(shipped_path("mat_datasheet.toml")).mat
TRUTH_SHEET = PronySeries(1.0, np.array([0.15, 0.2, 0.25, 0.3]),
                          1 / (2 * np.pi * np.array([3.0, 20.0, 100.0, 600.0])))


@pytest.mark.parametrize("stated", [{"loss_factor": 0.2}, {"relaxation_time_s": 1e-3}])
def test_standard_linear_solid_hits_its_stated_point(stated: dict) -> None:
    """Zener element κ = 1 + r iωτ/(1 + iωτ) (Tschoegl 1989): |κ(100 Hz)| = 1.5 as stated, with
    the stated loss factor or relaxation time; κ(0) = 1 (the static stiffness) and κ(∞) = 1 + r
    (the Zener's unrelaxed stiffness)."""
    s = sls_series(SpringModel(model="sls", stiffening_ratio=1.5, at_hz=100.0, **stated),
                   section="mat")
    k = complex(s.kappa(100.0))
    assert abs(k) == pytest.approx(1.5, rel=1e-12)
    if "loss_factor" in stated:
        assert k.imag / k.real == pytest.approx(0.2, rel=1e-12)
    else:
        assert s.tau_s[0] == 1e-3
    assert complex(s.kappa(1e-9)).real == pytest.approx(1.0, abs=1e-9)
    assert complex(s.kappa(1e9)).real == pytest.approx(1.0 + s.strength[0], rel=1e-6)


def test_maxwell_fit_reproduces_the_data_sheet() -> None:
    """Park & Schapery's least squares with preset relaxation times (NNLS): the sheet's points
    within 1 % in |k*| and 0.005 in η (the sheet is rounded to 0.005 at most), every branch
    passive (r_i ≥ 0), the loss factor positive over the whole band (a passive solid), and
    between the points (10–200 Hz, where the sheet's points are dense) the solid the sheet was
    printed from within 1 % and 0.01."""
    truth = TRUTH_SHEET.kappa(np.asarray(SHEET.sheet_freq_hz))
    np.testing.assert_allclose(np.abs(truth), SHEET.sheet_stiffening_ratio, atol=0.005)
    fit = fit_maxwell(SHEET.sheet_freq_hz, SHEET.sheet_stiffening_ratio,
                      SHEET.sheet_loss_factor, section="mat")
    k = fit.kappa(np.asarray(SHEET.sheet_freq_hz))
    np.testing.assert_allclose(np.abs(k), SHEET.sheet_stiffening_ratio, rtol=0.01)
    np.testing.assert_allclose(k.imag / k.real, SHEET.sheet_loss_factor, atol=0.005)
    assert np.all(fit.strength >= 0) and fit.r_inf == 1.0
    assert np.all(fit.kappa(np.geomspace(0.1, 1e4, 200)).imag > 0)
    between = np.geomspace(10.0, 200.0, 50)
    kf, kt = fit.kappa(between), TRUTH_SHEET.kappa(between)
    np.testing.assert_allclose(np.abs(kf), np.abs(kt), rtol=0.01)
    np.testing.assert_allclose(kf.imag / kf.real, kt.imag / kt.real, atol=0.01)


def test_maxwell_fit_refuses_a_sheet_no_passive_solid_matches() -> None:
    """A stiffness falling with frequency cannot come from non-negative Maxwell branches."""
    with pytest.raises(ModelError, match=r"^parameter mat\.sheet_freq_hz: .* misses the data "
                                         r"sheet at"):
        fit_maxwell((10.0, 100.0), (1.5, 1.1), (0.1, 0.1), section="mat")


def _kv_equivalent(base, kappa: complex, f_hz: float):
    """The Kelvin–Voigt mat with the complex stiffness k_s κ at f: k = k_s Re κ, c = k_s Im κ/ω."""
    ks = float(build_track(base).supports.mat_k_n_m[0])
    return with_overrides(base, {"mat.stiffness_n_m": ks * kappa.real,
                                 "mat.damping_n_s_m": ks * kappa.imag / (2 * math.pi * f_hz)})


def test_receptance_of_a_standard_linear_solid_mat_is_exact() -> None:
    """At each frequency f the track with the SLS mat has the receptance of the Kelvin–Voigt
    track whose mat has the SLS's closed-form complex stiffness at f (the same dynamic
    stiffness matrix at that f): equal to 1e-9 (round-off), at 10–300 Hz around the stated
    100 Hz. The time-domain model (internal nodes of mass 1e-4 k τ²) departs by < 1e-4."""
    base = load_params(overrides={**SHORT, "stack.layers": "pad,sleeper,ballast,mat,subgrade"})
    sls = with_overrides(base, SLS_MAT)
    series = prony_series(sls.mat, causal=False)
    freq = np.array([10.0, 50.0, 100.0, 300.0])
    model = build_track(sls, causal=False)
    b = model.rail_point(model.midspan_x_m(model.drop_x_m))
    h = direct_frf(model, b, b, freq)
    for f, hf in zip(freq, h, strict=True):
        kv = build_track(_kv_equivalent(base, complex(series.kappa(f)), f))
        bk = kv.rail_point(kv.midspan_x_m(kv.drop_x_m))
        assert abs(hf / direct_frf(kv, bk, bk, np.array([f]))[0] - 1) < 1e-9
    causal = build_track(sls)
    bc = causal.rail_point(causal.midspan_x_m(causal.drop_x_m))
    assert np.max(np.abs(direct_frf(causal, bc, bc, freq) / h - 1)) < 1e-4
    assert causal.n_dof == model.n_dof == build_track(base).n_dof + len(model.support_x_m)


def test_loss_factor_pad_exact_in_frequency_refused_in_time() -> None:
    """k(1 + iη): the receptance equals that of the viscous pad c = η k/ω at each f (the same
    complex stiffness at that f), to 1e-9; a drop refuses it naming the key and the fix."""
    base = load_params(overrides={**SHORT, "pad.damping_n_s_m": 0.0})
    lf = with_overrides(base, {"pad.model": "loss_factor", "pad.loss_factor": 0.25})
    freq = np.array([30.0, 200.0, 1000.0])
    r = receptance(lf, freq_hz=freq)
    for f, hf in zip(freq, r.h_m_per_n, strict=True):
        kv = with_overrides(base, {"pad.damping_n_s_m": 0.25 * base.pad.stiffness_n_m
                                   / (2 * math.pi * f)})
        assert abs(hf / receptance(kv, freq_hz=np.array([f])).h_m_per_n[0] - 1) < 1e-9
    with pytest.raises(ModelError, match=r'^parameter pad\.model: "loss_factor" .* no causal '
                                         r'time-domain form .* model = "sls"'):
        simulate_drop(lf, duration_s=0.02, pre_trigger_s=0.001)


def _stiffness_ratio(force: np.ndarray, motion: np.ndarray, fs_hz: float, f_hz: float,
                     power: int) -> complex:
    """k*(f) = (iω)^power F̂/X̂ of a mat force F and its deflection's ``power``-th derivative X,
    both differenced first (a drop ends with the wheel at rest on the track: a static offset
    whose truncation the difference removes; the same filter on both cancels)."""
    fr = np.fft.rfftfreq(force.size - 1, 1 / fs_hz)
    i = int(np.argmin(np.abs(fr - f_hz)))
    ratio = np.fft.rfft(np.diff(force))[i] / np.fft.rfft(np.diff(motion))[i]
    return complex((2j * math.pi * fr[i]) ** power * ratio)


@pytest.fixture(scope="module")
def newmark_sls():
    """A 0.2 s drop on the 9 m track with the SLS mat on a rigid base (so the base force is the
    mat force and the ballast displacement its compression), by direct Newmark at 1e-5 s."""
    p = load_params(overrides={**SHORT, **MAT_ON_RIGID, **SLS_MAT})
    model = build_track(p)
    return p, model, *newmark_states(model, p, dt=1e-5, n=20_000)


def test_drop_by_direct_newmark_has_the_stated_stiffening(newmark_sls) -> None:
    """The mat force against the mat compression of the full augmented model: |k*(100 Hz)|/k_s
    = 1.5 within 0.5 % (the discretisation at 1e-5 s and the internal masses, ≤ 1e-4)."""
    p, model, _, disp, vel = newmark_sls
    k_row, c_row = model.base_force_rows(model.drop_x_m)
    mat_force = -(disp @ k_row + vel @ c_row)  # DOFs positive down here
    j = model.nearest_support(model.drop_x_m)
    k = _stiffness_ratio(mat_force, disp[:, model.ballast_dof[j]], 1e5, 100.0, 0)
    assert abs(k) / model.supports.mat_k_n_m[j] == pytest.approx(1.5, rel=5e-3)


def test_energy_balance_includes_the_internal_dissipation(newmark_sls) -> None:
    """W_t (contact force × rail velocity) = stored + dissipated energy of the track within
    1 % of W_t at every step, the dissipation of the Maxwell dashpots included (it is part of
    C: without it the balance would be off by its share, asserted to exceed 5 %)."""
    _, model, force, disp, vel = newmark_sls
    u_c = disp @ model.contact_vector
    w_t = np.concatenate([[0.0], np.cumsum(0.5 * (force[1:] + force[:-1]) * np.diff(u_c))])
    stored, dissipated = track_energy(model.M, model.C, model.K, disp, vel, dt_s=1e-5)
    assert np.max(np.abs(stored + dissipated - w_t)) < 0.01 * w_t.max()
    branch = np.concatenate([model.node_dof[n] for n in model.node_dof if "_branch" in n])
    c_branch = model.C.tocsr()[branch][:, branch]
    _, internal = track_energy(c_branch * 0, c_branch, c_branch * 0, disp[:, branch],
                               vel[:, branch], dt_s=1e-5)
    assert internal[-1] > 0.05 * w_t[-1]


def test_reduced_drop_matches_direct_newmark_of_the_augmented_model(newmark_sls) -> None:
    """The reduced drop (Krylov basis of the augmented model, complex modes) against the
    direct Newmark run: peak contact force within 0.5 %, base (= mat) force within 1 % of its
    peak at every record sample of the first 0.1 s; its own energy check passes (1 %)."""
    p, model, force, disp, vel = newmark_sls
    sim = simulate_drop(p, duration_s=0.101, pre_trigger_s=0.001, dt_s=1e-5, start="contact")
    assert sim.history.force_n.max() == pytest.approx(force.max(), rel=5e-3)
    k_row, c_row = model.base_force_rows(model.drop_x_m)
    want = -(disp @ k_row + vel @ c_row)[::10][:1000]
    got = sim.recording.signal("base", quantity="force")[10:1010]
    assert np.max(np.abs(got - want)) < 0.01 * np.max(np.abs(want))
    assert sim.energy.relative_error < 0.01


def test_reduced_drop_recording_has_the_stated_stiffening() -> None:
    """The shipped track with the SLS mat on a rigid base, the default 0.5 s drop: the recorded
    base force (the mat's) against the recorded ballast acceleration gives |k*(100 Hz)|/k_s =
    1.5 within 1 % (k* = ω² F̂/Â; the acceleration's quasi-static residual is what the
    reduction leaves out), and the Kelvin–Voigt mat of the same file |1 + iωc/k| within 1 %."""
    base = load_params(overrides=MAT_ON_RIGID)
    for params, want in ((with_overrides(base, SLS_MAT), 1.5), (base, None)):
        rec = simulate_drop(params, duration_s=0.5).recording
        model = build_track(params)
        ks = model.supports.mat_k_n_m[model.nearest_support(model.drop_x_m)]
        k = _stiffness_ratio(rec.signal("base", quantity="force"), rec.signal("ballast"),
                             rec.fs_hz, 100.0, 2)
        expected = want or abs(1 + 2j * math.pi * 100.0 * params.mat.damping_n_s_m / ks)
        assert abs(k) / ks == pytest.approx(expected, rel=0.01)


@pytest.mark.parametrize("overrides, message", [
    ({"mat.model": "zener"}, r"^parameter mat\.model: 'zener' is not one of kelvin_voigt, "),
    ({"mat.model": "sls", "mat.at_hz": 100.0}, r"^parameter mat\.stiffening_ratio: model = "
                                               r"\"sls\" needs stiffening_ratio"),
    ({"mat.model": "sls", "mat.stiffening_ratio": 1.5, "mat.at_hz": 100.0},
     r"^parameter mat\.loss_factor: model = \"sls\" needs exactly one of"),
    ({**SLS_MAT, "mat.stiffening_ratio": 1.01}, r"^parameter mat\.loss_factor: 0\.2 with "
                                                r"stiffening_ratio 1\.01"),
    ({"pad.stiffening_ratio": 1.5}, r"^parameter pad\.stiffening_ratio: applies to "
                                    r"pad\.model = \"sls\" only"),
    ({"pad.loss_factor": 0.1}, r"^parameter pad\.loss_factor: applies to pad\.model = "),
    ({**SLS_MAT, "mat.loss_factor_freq_hz": 20.0}, r"^parameter mat\.loss_factor_freq_hz: "
                                                   r"applies to mat\.model = \"kelvin_voigt\""),
    ({"ballast.model": "maxwell", "ballast.sheet_freq_hz": [10.0, 100.0],
      "ballast.sheet_stiffening_ratio": [1.2]},
     r"^parameter ballast\.sheet_stiffening_ratio: needs one value per"),
    ({"subgrade.model": "sls", "subgrade.stiffening_ratio": 0.9, "subgrade.at_hz": 50.0,
      "subgrade.loss_factor": 0.1}, r"^parameter subgrade\.stiffening_ratio: must be in"),
])
def test_bad_damping_model_keys_name_the_key(overrides: dict, message: str) -> None:
    """One-line errors naming the key and the fix, before anything runs."""
    with pytest.raises(ModelError, match=message) as info:
        load_params(overrides=overrides)
    assert "\n" not in str(info.value)


def test_every_spring_layer_takes_a_damping_model() -> None:
    """pad, usp, ballast, mat, subgrade and the deck bearings: a standard linear solid adds one
    internal node per support; Kelvin–Voigt keeps the shipped model's matrices exactly."""
    base = load_params(overrides={**SHORT, "stack.layers": "pad,sleeper,usp,ballast,mat,deck"})
    n0 = build_track(base).n_dof
    n_sup = len(build_track(base).support_x_m)
    for sec in ("pad", "usp", "ballast", "mat", "deck"):
        p = with_overrides(base, {f"{sec}.model": "sls", f"{sec}.stiffening_ratio": 1.3,
                                  f"{sec}.at_hz": 50.0, f"{sec}.relaxation_time_s": 2e-3})
        assert build_track(p).n_dof == n0 + n_sup, sec
    sub = load_params(overrides={**SHORT, "subgrade.model": "sls", "subgrade.at_hz": 50.0,
                                 "subgrade.stiffening_ratio": 1.3, "subgrade.loss_factor": 0.1})
    model = build_track(sub)  # the branch dashpot grounds the internal node: one entry a row
    assert model.base_branch_c is not None
    assert model.base_branch_c.nnz == len(model.support_x_m)
    kv = build_track(load_params(overrides=SHORT))
    explicit = build_track(load_params(overrides={**SHORT, "pad.model": "kelvin_voigt"}))
    for a, b in ((kv.K, explicit.K), (kv.C, explicit.C), (kv.M, explicit.M)):
        assert (a != b).nnz == 0


def test_prony_series_of_kelvin_voigt_is_the_spring() -> None:
    """No branches, κ = 1 at every frequency."""
    s = prony_series(SpringModel(), causal=True)
    assert s.n_branches == 0 and np.all(s.kappa(np.array([1.0, 1e3])) == 1.0)
    assert isinstance(s, PronySeries)


def test_module_examples_run() -> None:
    """The examples of :mod:`dropkit.viscoelastic` (not a package, so not in the API-example
    test) run and hold."""
    import doctest

    import dropkit.viscoelastic as module

    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 8 and result.failed == 0
