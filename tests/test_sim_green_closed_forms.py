"""The exact rail references (:mod:`dropkit.sim._green`) and the semi-infinite ends
(:mod:`dropkit.sim._ends`) against truths derived apart from them: the Euler–Bernoulli beam on
a continuous Winkler foundation, the Timoshenko beam's Fourier integral, a long clamped rail."""

from __future__ import annotations

import numpy as np
import pytest

from dropkit.errors import ModelError
from dropkit.sim import load_params, receptance
from dropkit.sim._green import beam_green, periodic_track_receptance


def test_dense_soft_supports_are_the_winkler_beam() -> None:
    """Supports every s = 0.05 m of stiffness (k_f + iωc_f) s on an Euler rail are the beam on
    a continuous foundation: EI w'''' + (k_f + iωc_f + iωc − ω²m) w = F δ, whose driving point
    is (1/2π) ∫ dξ/(EI ξ⁴ + K) = 1/(2√2 EI a³), a⁴ = K/EI (static: β/(2k_f), Hetényi 1946).
    Below and above the cut-on √(k_f/m)/2π = 204 Hz, to 1e-5 (measured ≤ 9e-7; the lattice's
    discreteness). The rail's light damping (500 N s/m²) leaves the free waves' poles ≈ 1e-4
    from the real μ axis: a fixed rule of 4096 points was off by up to 640 % here, hence the
    points set by the pole's distance."""
    rail = load_params(overrides={"rail.theory": "euler", "rail.damping_n_s_m2": 500.0}).rail
    ei, m, c = rail.E_pa * rail.I_m4, rail.mass_kg_m, rail.damping_n_s_m2
    kf, cf, s = 1e8, 5e4, 0.05
    f = np.array([20.0, 150.0, 300.0, 1000.0])
    w = 2 * np.pi * f
    big_k = kf + 1j * w * cf + 1j * w * c - w * w * m
    want = 1 / (2 * np.sqrt(2) * ei * (big_k / ei) ** 0.75)
    for x in (0.0, s / 2):
        got = periodic_track_receptance(rail, f, s, (kf + 1j * w * cf) * s, x)
        np.testing.assert_allclose(got, want, rtol=1e-5)


def test_timoshenko_green_equals_its_fourier_integral() -> None:
    """G(0) = (1/2π) ∫ N(ξ²)/D(ξ²) dξ from the Fourier transform of the two beam equations
    (derived here: (κGAξ² − q)W + iξκGA Θ = F, (EIξ² + κGA − ω²ρI)Θ = iξκGA W), by the
    trapezoidal rule to 400 k plus the tail 1/(π κGA ξ_max), against the residues of
    :func:`beam_green` at 100, 1000 and 3000 Hz: within 1e-5 (measured ≈ 3e-7)."""
    rail = load_params(overrides={"rail.damping_n_s_m2": 3000.0}).rail
    assert rail.theory == "timoshenko"
    ei = rail.E_pa * rail.I_m4
    kga = rail.shear_coefficient * rail.G_pa * rail.area_m2
    for f in (100.0, 1000.0, 3000.0):
        w = 2 * np.pi * f
        q = w * w * rail.mass_kg_m - 1j * w * rail.damping_n_s_m2
        k = (w * w * rail.mass_kg_m / ei) ** 0.25
        xi = np.linspace(0.0, 400 * k, 2_000_001)
        n = kga + ei * xi**2 - w * w * rail.rho_i_kg_m
        integrand = n / ((kga * xi**2 - q) * n - kga * kga * xi**2)
        want = np.trapezoid(integrand, xi) / np.pi + 1 / (np.pi * kga * xi[-1])
        got = beam_green(rail, np.array([f]), np.array(0.0))[0]
        assert abs(got / want - 1) < 1e-5, f


def test_exact_periodic_track_refuses_an_undamped_rail() -> None:
    """Without rail damping the free waves do not decay and the lattice sums diverge: refused
    (it returned a value 10.8 dB rms off the damped track's, physically 0.1 dB)."""
    rail = load_params(overrides={"rail.damping_n_s_m2": 0.0}).rail
    with pytest.raises(ModelError, match="the rail is lossless"):
        periodic_track_receptance(rail, np.array([100.0]), 0.6, np.array([1e8 + 1e7j]), 0.3)


def test_semi_infinite_ends_equal_a_long_clamped_rail() -> None:
    """12 m of rail with semi-infinite ends against 96 m with clamped ends (the waves decay
    through the supports' damping before the ends' reflections come back), shipped track
    and 2000 N s/m² rail damping, 20–3000 Hz: within 0.01 dB (measured 4e-4 dB; 48 m clamped:
    0.09 dB, 24 m: 0.07 dB rms)."""
    f = np.geomspace(20.0, 3000.0, 40)

    def h(length_m: float, **over: object) -> np.ndarray:
        p = load_params(overrides={"rail.length_m": length_m, "drop.position_m": length_m / 2,
                                   "rail.absorber_length_m": 1.0,
                                   "rail.damping_n_s_m2": 2000.0, **over})
        return receptance(p, freq_hz=f).h_m_per_n

    d = 20 * np.log10(np.abs(h(96.0) / h(12.0, **{"rail.boundary": "semi_infinite"})))
    assert np.abs(d).max() < 0.01


@pytest.mark.parametrize("pad", [
    {"pad.model": "loss_factor", "pad.loss_factor": 0.2},
    {"pad.model": "sls", "pad.stiffening_ratio": 1.5, "pad.at_hz": 100.0,
     "pad.loss_factor": 0.2}])
def test_semi_infinite_ends_continue_a_viscoelastic_track_exactly(pad: dict) -> None:
    """The continuation is the frequency domain's track: with a loss-factor pad (exact there,
    refused in the time domain) and with an SLS pad (massless internal nodes), 12 m and 24 m
    of modelled rail give the same receptance to 1e-12 (measured 1e-15). Continued
    as the time-domain track instead, the loss-factor pad is refused and the SLS pad's ends
    carry the internal masses (7e-7)."""
    f = np.array([50.0, 300.0, 1000.0])

    def h(length_m: float) -> np.ndarray:
        p = load_params(overrides={"rail.length_m": length_m, "drop.position_m": length_m / 2,
                                   "rail.absorber_length_m": 1.0,
                                   "rail.boundary": "semi_infinite", **pad})
        return receptance(p, freq_hz=f).h_m_per_n

    np.testing.assert_allclose(h(12.0), h(24.0), rtol=1e-12)


def test_exact_track_takes_the_supports_damping_models() -> None:
    """The exact periodic track's support stiffness carries a viscoelastic pad (SLS 1.8 at
    200 Hz, η = 0.25) and a loss-factor subgrade (η = 0.3): the FE track with the same layers
    and semi-infinite ends (Stampka ballasted rail, 0.05 m Euler elements, 12 m) agrees within
    0.01 dB at 100–1500 Hz (measured 1.6e-3 dB); the layers' Kelvin–Voigt values alone
    were 8.8 dB off."""
    from pathlib import Path

    from dropkit.sim._green import support_stiffness

    f = np.array([100.0, 300.0, 800.0, 1500.0])
    p = load_params(Path(__file__).parent / "data" / "rolland" / "stampka_ballasted.toml",
                    overrides={"rail.length_m": 12.0, "supports.count": None,
                               "drop.position_m": 6.27, "rail.absorber_length_m": 1.0,
                               "pad.model": "sls", "pad.stiffening_ratio": 1.8,
                               "pad.at_hz": 200.0, "pad.loss_factor": 0.25,
                               "pad.damping_n_s_m": 0.0, "subgrade.model": "loss_factor",
                               "subgrade.loss_factor": 0.3})
    fe = receptance(p, freq_hz=f, at=p.drop.position_m).h_m_per_n
    exact = periodic_track_receptance(p.rail, f, p.supports.spacing_m, support_stiffness(p, f),
                                      p.drop.position_m)
    assert np.abs(20 * np.log10(np.abs(fe / exact))).max() < 0.01
