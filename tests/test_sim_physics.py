"""The simulated channels obey physics: channel mapping, sign convention and absolute level.

Each check has a truth outside the recording code that produced the channels:

- Newton's second law for the rigid wheel, m z̈ = F − m g (up positive), ties the wheel
  displacement channel to the contact-force channel (same DAQ filter on both: it is linear and
  passes the constant g unchanged);
- the sign convention (motion positive up, force positive in compression): at the first contact
  the wheel pushes the track down, so the rail's and the sleeper's first large excursions are
  negative and the force is never negative;
- the pad isolates: above the rail-on-pad resonance (147.5 Hz, the second receptance peak of
  ``dropkit receptance``) the sleeper moves less than the rail, and the ballast less than the
  sleeper, increasingly with frequency (transmissibility of a spring-damper below 1 above
  resonance);
- the headline simulator numbers of the documentation (``docs/decisions.md``,
  ``docs/verification.md``) with tolerances stated per number.

The parameter set is the shipped one with the earlier defaults given explicitly
(``ballast.pyramid = "isolated"``, ``mat.stiffness_n_m = 2.8544e7``: the mat on the full
pyramid base), so the geometry defaults do not move these numbers.
"""

from __future__ import annotations

import numpy as np
import pytest

from dropkit import dsp
from dropkit.sim import load_params, simulate_drop

G = 9.80665
PRE_S = 0.05
#: the shipped set as the headline numbers were computed with it (the earlier defaults)
OVERRIDES = {"ballast.pyramid": "isolated", "mat.stiffness_n_m": 2.8544e7}

#: Headline numbers (0.1 m mesh, dt 2e-5 s) and tolerances. Peak force: mesh 0.1 → 0.05 m moves
#: it 0.2 %, dt 2e-5 → 5e-6 s 0.04 % (docs/verification.md), so 1 %; the acceleration peaks are
#: band-limited maxima of a 10 kHz record, mesh-dependent by 1 % (0.1 → 0.05 m), so 2 %; the
#: bounce converges to 1e-4 relative, so 1 %.
HEADLINE = {
    False: {"peak_force_n": (125.3e3, 0.01), "first_bounce_mm": (3.29, 0.01),
            "peak_rail_m_s2": (2633.0, 0.02), "peak_sleeper_m_s2": (276.0, 0.02),
            "peak_ballast_m_s2": (69.0, 0.02), "n_impacts": (2, 0)},
    True: {"peak_force_n": (125.0e3, 0.01), "first_bounce_mm": (1.96, 0.01),
           "peak_rail_m_s2": (2638.0, 0.02), "peak_sleeper_m_s2": (276.0, 0.02),
           "peak_ballast_m_s2": (69.0, 0.02), "n_impacts": (2, 0)},
}


@pytest.fixture(scope="module")
def params():
    return load_params(overrides=OVERRIDES)


@pytest.fixture(scope="module")
def runs(params):
    """No mat and mat, 0.14 s records: first impact, first bounce and the second impact."""
    return {mat: simulate_drop(params, mat=mat, duration_s=0.14, pre_trigger_s=PRE_S)
            for mat in (False, True)}


@pytest.mark.parametrize("mat", [False, True])
def test_wheel_channels_obey_newton(runs, params, mat: bool) -> None:
    """z(t) = z₀ + v₀ t + ∬ (F/m − g) dt² over the whole record (free fall, impacts, bounce):
    double trapezoid integration of the force channel, z₀ and v₀ fitted. Tolerance 5e-5 of the
    wheel's travel (1.2 µm): the trapezoid rule's error at 10 kHz is 1.3e-5 (0.3 µm, at the
    impacts); a mass or force scale 1 % off gives 9e-3, another channel far more."""
    rec = runs[mat].recording
    z = rec.signal("wheel", quantity="displacement")
    f = rec.signal("wheel", quantity="force")
    dt = 1.0 / rec.fs_hz
    acc = f / params.wheel.mass_kg - G
    v = np.concatenate([[0.0], np.cumsum((acc[1:] + acc[:-1]) / 2) * dt])
    zz = np.concatenate([[0.0], np.cumsum((v[1:] + v[:-1]) / 2) * dt])
    t = np.arange(z.size) * dt
    basis = np.c_[np.ones_like(t), t]
    coef, *_ = np.linalg.lstsq(basis, z - zz, rcond=None)
    residual = z - zz - basis @ coef
    assert np.max(np.abs(residual)) < 5e-5 * np.ptp(z)
    # the fitted velocity at the record start is the free fall's (downward, from 25 mm)
    v_touch = -np.sqrt(2 * G * params.drop.height_m)
    assert coef[1] == pytest.approx(v_touch + G * PRE_S, rel=1e-3)


@pytest.mark.parametrize("mat", [False, True])
def test_sign_convention_at_first_contact(runs, mat: bool) -> None:
    """Motion positive up: the wheel lands on the rail and pushes it down. The first sample of
    each acceleration channel above 10 % of its peak, within 2 ms of the touch for rail and
    sleeper (the pad delays the sleeper by ≈ 0.3 ms) and 5 ms for the ballast, is negative; the
    rail's and the sleeper's largest excursions of the first impact are downward too; the
    contact force is compressive (≥ 0, up to the DAQ filter's ringing) and the wheel moves down
    at the touch."""
    sim = runs[mat]
    rec = sim.recording
    i0 = int(round(PRE_S * rec.fs_hz))
    for pos, window_s in (("rail", 0.002), ("sleeper", 0.002), ("ballast", 0.005)):
        a = rec.signal(pos)
        seg = a[i0: i0 + int(window_s * rec.fs_hz)]
        big = np.flatnonzero(np.abs(seg) > 0.1 * np.max(np.abs(a)))
        assert big.size and seg[big[0]] < 0, pos
    first = slice(i0, i0 + int(0.008 * rec.fs_hz))  # the first impact lasts ≈ 8 ms
    for pos in ("rail", "sleeper"):
        a = rec.signal(pos)[first]
        assert a[np.argmax(np.abs(a))] < 0, pos
    f = rec.signal("wheel", quantity="force")
    assert f.min() > -0.01 * f.max() and f[first].max() == pytest.approx(
        sim.impacts[0].peak_force_n, rel=0.01)
    z = rec.signal("wheel", quantity="displacement")
    assert z[i0 + 1] < z[i0 - 1]


@pytest.mark.parametrize("mat", [False, True])
def test_sleeper_below_rail_and_ballast_below_sleeper_above_the_pad_resonance(runs,
                                                                              mat: bool) -> None:
    """Energy band levels (IEC 61260-1 bands, FFT method) of the whole record: from 250 Hz
    (above the 147.5 Hz rail-on-pad resonance) to 3150 Hz the sleeper is ≥ 5 dB below the rail
    and the ballast ≥ 10 dB below the sleeper; the rail–sleeper isolation grows with frequency
    (1–3.15 kHz at least 10 dB more than 250–400 Hz). Below the resonance the two move together
    (within 15 dB at 100 Hz), so the ordering is not a constant offset."""
    rec = runs[mat].recording
    bands = dsp.third_octave_bands(100.0, 3150.0)
    lv = {p: dsp.band_levels(rec.signal(p), fs_hz=rec.fs_hz, bands=bands).level_db
          for p in ("rail", "sleeper", "ballast")}
    nominal = np.asarray(bands.nominal_hz)
    above = nominal >= 250.0
    rail_minus_sleeper = lv["rail"] - lv["sleeper"]
    assert np.all(rail_minus_sleeper[above] >= 5.0), rail_minus_sleeper
    assert np.all((lv["sleeper"] - lv["ballast"])[above] >= 10.0)
    low = (nominal >= 250.0) & (nominal <= 400.0)
    high = nominal >= 1000.0
    assert rail_minus_sleeper[high].mean() >= rail_minus_sleeper[low].mean() + 10.0
    assert abs(rail_minus_sleeper[nominal == 100.0][0]) < 15.0


@pytest.mark.parametrize("mat", [False, True])
def test_headline_numbers(runs, mat: bool) -> None:
    d = runs[mat].to_dict()
    for key, (value, rel) in HEADLINE[mat].items():
        assert d[key] == pytest.approx(value, rel=rel, abs=0), key


def test_mat_brings_the_second_impact_forward(runs) -> None:
    """With the mat the second impact comes 9.5 ms earlier (docs/decisions.md: 0.0095 s);
    tolerance 0.5 ms (5 samples at 10 kHz)."""
    dt = runs[False].impacts[1].t_s - runs[True].impacts[1].t_s
    assert dt == pytest.approx(0.0095, abs=5e-4)
