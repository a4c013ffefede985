"""Rolland's tracks (tests/data/rolland/*.toml) against the exact solution of the same rail
theory, independent of the FE mesh and of the semi-infinite end treatment: the Stampka tracks
against an infinite rail on supports at every n·s (:mod:`dropkit.sim._green`, Floquet integral),
the two Timoshenko tracks on hysteretic (loss-factor) supports (``tsdiscr_*.toml``) against 241
supports on an infinite rail (the Green's-function solution Rolland's ``TSDiscr1LSupp`` and
``TSDiscr2LSupp`` compute).

The stored mobilities themselves are compared by ``benchmarks/rolland.py`` (the data are not
part of the tree: tests/data/rolland/README.md); docs/verification.md has its table.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dropkit.errors import ModelError
from dropkit.sim import load_params, receptance
from dropkit.sim._green import (
    beam_green,
    periodic_track_receptance,
    support_stiffness,
    supported_rail_receptance,
)

DATA = Path(__file__).parent / "data" / "rolland"
#: every 8th frequency of the FDM dataset's grid (102.5–3000 Hz in 2.5 Hz steps)
FREQ_HZ = np.arange(102.5, 3000.1, 2.5)[::8]
#: trapezoidal points of the reference's Floquet integral (8192 vs 16384: ≤ 5e-5 dB below
#: 1500 Hz, ≤ 3e-3 dB above; tested below)
N_MU = 8192
#: the brief's tolerance of the comparison below 1500 Hz, dB rms
RMS_DB_BELOW_1500 = 0.2


def _db(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return 20 * np.log10(np.abs(a) / np.abs(b))


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x)))


def _exact(params, freq_hz: np.ndarray = FREQ_HZ, n_mu: int = N_MU) -> np.ndarray:
    return periodic_track_receptance(params.rail, freq_hz, params.supports.spacing_m,
                                     support_stiffness(params, freq_hz),
                                     params.drop.position_m, n_mu=n_mu)


@pytest.fixture(scope="module", params=["stampka_ballasted", "stampka_slab"])
def track(request):
    params = load_params(DATA / f"{request.param}.toml")
    fe = receptance(params, freq_hz=FREQ_HZ, at=params.drop.position_m)
    return request.param, params, fe, _exact(params)


def test_stampka_track_matches_the_exact_infinite_track(track) -> None:
    """FE Euler–Bernoulli rail (0.05 m), viscous rail damping, exact semi-infinite ends against
    the Floquet solution: measured 0.0009 dB rms below 1500 Hz, 0.003 dB above (both tracks);
    asserted ≤ 0.2 dB below 1500 Hz (the stated tolerance) and ≤ 0.05 dB above. The FE resolves
    the rail's damping: without it the exact track (150 supports on an infinite rail) moves by
    0.064 / 0.118 dB rms below 1500 Hz (ballasted / slab), over 20 times the FE's error."""
    name, params, fe, exact = track
    below = FREQ_HZ < 1500
    d = _db(fe.h_m_per_n, exact)
    assert _rms(d[below]) <= RMS_DB_BELOW_1500, name
    assert _rms(d[~below]) <= 0.05, name
    undamped = load_params(DATA / f"{name}.toml", overrides={"rail.damping_n_s_m2": 0.0})
    assert _rms(_db(_finite(undamped, FREQ_HZ), exact)[below]) > 20 * _rms(d[below])


def test_stampka_pinned_pinned_frequency(track) -> None:
    """The receptance peak near the pinned–pinned frequency against the Euler beam's
    f_pp = (π/s)² √(EI/m) / 2π (1420.8 Hz) and against the exact track's peak, located on the
    exact solution itself: FE 1420.6 Hz, within 0.3 % of both (measured 0.013 %)."""
    _, params, fe, _ = track
    r = params.rail
    f_pp = (np.pi / params.supports.spacing_m) ** 2 * np.sqrt(r.E_pa * r.I_m4 / r.mass_kg_m)
    f_pp /= 2 * np.pi
    peak = float(fe.peaks_hz[np.argmin(np.abs(fe.peaks_hz - f_pp))])
    assert abs(peak / f_pp - 1) < 3e-3
    fine = np.linspace(peak - 5.0, peak + 5.0, 101)  # 0.1 Hz steps
    exact_peak = fine[np.argmax(np.abs(_exact(params, fine)))]
    assert abs(peak / exact_peak - 1) < 3e-3


def test_exact_reference_converged_in_its_quadrature() -> None:
    """The reference is converged: doubling the Floquet points moves it by < 1e-3 dB below
    1500 Hz and < 0.01 dB above (measured 4.4e-5 / 3.1e-3 dB), far below what is asserted."""
    params = load_params(DATA / "stampka_ballasted.toml")
    d = _db(_exact(params), _exact(params, n_mu=2 * N_MU))
    below = FREQ_HZ < 1500
    assert np.abs(d[below]).max() < 1e-3
    assert np.abs(d[~below]).max() < 1e-2


def test_timoshenko_rail_with_loss_factor_matches_exact() -> None:
    """The same track on a Timoshenko UIC60 (κ = 0.4, G = 81 GPa, ρ = 7850 kg/m³ — Rolland's
    rail database) with its loss factor η = 0.01 instead of the viscous damping: the FE's
    hysteretic rail stiffness K (1 + iη) against the exact beam with EI, κGA × (1 + iη)."""
    uic60 = {"rail.theory": "timoshenko", "rail.poisson": 210.0 / 162.0 - 1.0,
             "rail.rotary_inertia_kg_m2_m": 7850.0 * 3.0383e-5, "rail.damping_n_s_m2": 0.0,
             "rail.element_length_m": 0.025}
    params = load_params(DATA / "stampka_ballasted.toml", overrides={
        **uic60, "rail.loss_factor": 0.01, "rail.loss_factor_freq_hz": 1000.0})
    fe = receptance(params, freq_hz=FREQ_HZ, at=params.drop.position_m).h_m_per_n
    exact = _exact(params)
    d = _db(fe, exact)
    below = FREQ_HZ < 1500
    # measured 0.052 dB rms below 1500 Hz, 0.17 dB above (the 0.025 m mesh near the
    # Timoshenko pinned–pinned peak, 1068 Hz, and above it)
    assert _rms(d[below]) <= RMS_DB_BELOW_1500
    assert _rms(d[~below]) <= 0.3
    # the rail's loss factor moves the exact track by 0.14 dB rms below 1500 Hz (150
    # supports on a lossless infinite rail; the Floquet integral needs a lossy rail), and the
    # FE's error is below half of that
    lossless = load_params(DATA / "stampka_ballasted.toml", overrides=uic60)
    assert _rms(_db(_finite(lossless, FREQ_HZ), exact)[below]) > 2 * _rms(d[below])


# -- the Timoshenko tracks on loss-factor supports (Rolland's TSDiscr1LSupp, TSDiscr2LSupp) -----

#: every 8th frequency of Rolland's grid for these solutions (20–3000 Hz, 1500 points)
TS_FREQ_HZ = np.linspace(20.0, 3000.0, 1500)[::8]
#: the antiresonance near the second pinned–pinned frequency of the driving point above a
#: support (2863.9 Hz exact): a dip of the undamped rail that a 0.2 % shift of the FE's
#: frequency turns into dB (docs/verification.md); the band above 1500 Hz is asserted without it
TS_DIP_BAND_HZ = (2750.0, 2950.0)


def _finite(params, freq_hz: np.ndarray) -> np.ndarray:
    """The exact receptance of the parameter set's supports on an infinite rail."""
    s = params.supports
    xs = s.first_m + s.spacing_m * np.arange(s.count)
    return supported_rail_receptance(params.rail, freq_hz, xs,
                                     support_stiffness(params, freq_hz), params.drop.position_m)


@pytest.fixture(scope="module", params=["tsdiscr_slab", "tsdiscr_ballasted"])
def ts_track(request):
    params = load_params(DATA / f"{request.param}.toml")
    fe = receptance(params, freq_hz=TS_FREQ_HZ, at=params.drop.position_m).h_m_per_n
    return request.param, params, fe, _finite(params, TS_FREQ_HZ)


def test_loss_factor_tracks_match_the_exact_solution(ts_track) -> None:
    """Undamped Timoshenko UIC60 (0.025 m elements, semi-infinite ends) on pads of 300 MN/m,
    η = 0.25 (and sleepers on ballast of 50 MN/m, η = 1), hysteretic in the FE (K + iH),
    against 241 supports on an infinite rail: measured 0.045 / 0.043 dB rms below 1500 Hz
    (slab / ballasted; asserted ≤ 0.2 dB), 0.074 / 0.073 dB rms above outside the
    antiresonance band (asserted ≤ 0.2 dB), 0.68 dB rms above with it (asserted ≤ 1.5 dB).
    The loss factor matters at this level: the same pad as a Kelvin–Voigt damper matched to
    η at 100 Hz (c = η k / ω) misses the exact solution by more than 1 dB rms."""
    name, params, fe, exact = ts_track
    d = _db(fe, exact)
    below = TS_FREQ_HZ < 1500
    dip = (TS_FREQ_HZ > TS_DIP_BAND_HZ[0]) & (TS_FREQ_HZ < TS_DIP_BAND_HZ[1])
    assert _rms(d[below]) <= RMS_DB_BELOW_1500, name
    assert _rms(d[~below & ~dip]) <= RMS_DB_BELOW_1500, name
    assert _rms(d[~below]) <= 1.5, name
    k, eta = params.pad.stiffness_n_m, params.pad.loss_factor
    viscous = load_params(DATA / f"{name}.toml", overrides={
        "pad.model": "kelvin_voigt", "pad.loss_factor": None,
        "pad.damping_n_s_m": eta * k / (2 * np.pi * 100.0)})
    assert _rms(_db(_finite(viscous, TS_FREQ_HZ), exact)) > 1.0


def test_toeplitz_solution_equals_the_dense_solve() -> None:
    """Identical equally spaced supports go through the Levinson recursion (O(n²)); a
    per-support stiffness through the dense solve: the same receptance to 1e-9."""
    params = load_params(DATA / "tsdiscr_ballasted.toml")
    f = TS_FREQ_HZ[::10]
    xs = 0.6 * np.arange(241)
    ks = support_stiffness(params, f)
    fast = supported_rail_receptance(params.rail, f, xs, ks, 72.0, x_force_m=71.7)
    dense = supported_rail_receptance(params.rail, f, xs, np.repeat(ks[:, None], 241, axis=1),
                                      72.0, x_force_m=71.7)
    assert np.max(np.abs(fast / dense - 1)) < 1e-9


def test_lossless_rail_green_function_radiates() -> None:
    """A lossless rail's waves travel outwards (the limit of vanishing damping): the free
    Euler–Bernoulli rail's G(0) = −(1 + i) / (4 EI k³) (Graff 1975, Sec. 3.1) with no damping
    at all, and the Timoshenko rail's G(0) → the Euler one at low frequency; the Floquet
    integral refuses a lossless rail."""
    euler = load_params(overrides={"rail.theory": "euler", "rail.damping_n_s_m2": 0.0}).rail
    f = np.array([50.0, 500.0])
    ei, w = euler.E_pa * euler.I_m4, 2 * np.pi * f
    k = (w * w * euler.mass_kg_m / ei) ** 0.25
    assert np.allclose(beam_green(euler, f, np.array(0.0)), -(1 + 1j) / (4 * ei * k**3),
                       rtol=1e-12)
    timo = load_params(overrides={"rail.damping_n_s_m2": 0.0}).rail
    g = beam_green(timo, np.array([5.0]), np.array(0.0))[0]
    k5 = ((2 * np.pi * 5.0) ** 2 * timo.mass_kg_m / (timo.E_pa * timo.I_m4)) ** 0.25
    assert abs(g / (-(1 + 1j) / (4 * timo.E_pa * timo.I_m4 * k5**3)) - 1) < 1e-2
    with pytest.raises(ModelError, match="lossless"):
        periodic_track_receptance(timo, f, 0.6, np.full(2, 1e8 + 0j), 0.3)
