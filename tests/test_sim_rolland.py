"""Rolland's Stampka tracks (tests/data/rolland/*.toml) against the exact solution of the same
rail theory: an infinite rail on supports at every n·s (:mod:`dropkit.sim.green`, Floquet
integral), independent of the FE mesh and of the semi-infinite end treatment.

The stored FDM mobilities themselves are compared by ``benchmarks/rolland.py`` (the data are
not part of the tree: tests/data/rolland/README.md); docs/verification.md has its table.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dropkit.sim import load_params, receptance
from dropkit.sim.green import periodic_track_receptance, support_stiffness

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
    asserted ≤ 0.2 dB below 1500 Hz (the stated tolerance) and ≤ 0.05 dB above. The rail's
    damping matters at this level: without it the ballasted track (FE; the exact solution needs
    a damped rail) moves by 0.106 dB rms below 1500 Hz (slab 0.109), over 100 times the FE's
    departure (asserted 10 times)."""
    name, params, fe, exact = track
    below = FREQ_HZ < 1500
    d = _db(fe.h_m_per_n, exact)
    assert _rms(d[below]) <= RMS_DB_BELOW_1500, name
    assert _rms(d[~below]) <= 0.05, name
    undamped = load_params(DATA / f"{name}.toml", overrides={"rail.damping_n_s_m2": 0.0})
    fe_undamped = receptance(undamped, freq_hz=FREQ_HZ, at=params.drop.position_m).h_m_per_n
    assert _rms(_db(fe_undamped, exact)[below]) > 10 * _rms(d[below])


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
    lossless = load_params(DATA / "stampka_ballasted.toml", overrides=uic60)
    fe_lossless = receptance(lossless, freq_hz=FREQ_HZ, at=params.drop.position_m).h_m_per_n
    assert _rms(_db(fe_lossless, exact)[below]) > 1.5 * _rms(d[below])
