"""Class-1 filter bank: IEC 61260-1:2014 Table 1 mask, effective bandwidth, sine levels, stability,
and acoustic-toolbox's Butterworth filter bank as an independent reference."""

from __future__ import annotations

import numpy as np
import pytest

from dropkit.dsp import ThirdOctaveFilterBank, band_levels, third_octave_bands
from dropkit.dsp.iec61260 import EFFECTIVE_BANDWIDTH_LIMIT_DB, G, relative_attenuation_limits

FS = 10_000.0
BANDS = third_octave_bands(1.0, 3150.0)


@pytest.fixture(scope="module")
def bank() -> ThirdOctaveFilterBank:
    return ThirdOctaveFilterBank(BANDS, fs_hz=FS)


def _grid(fm: float) -> np.ndarray:
    """Frequencies from G^-5·fm to just below Nyquist (log spaced) plus Table 1's breakpoints."""
    return np.geomspace(max(fm / G**5, 1e-3), FS / 2 * 0.9999, 6000)


def test_class1_relative_attenuation_every_band(bank: ThirdOctaveFilterBank) -> None:
    """Relative attenuation ΔA(f) = A(f) − A(fm) of the whole multirate chain (aliasing included,
    see power_response) lies within the class-1 limits of Table 1 at every frequency up to the
    Nyquist frequency, for all 36 bands 1 … 3150 Hz at fs = 10 kHz (the standard's own
    tolerance; no extra margin)."""
    for i, fm in enumerate(BANDS.centre_hz):
        f = _grid(fm)
        p = bank.power_response(np.concatenate([[fm], f]), only=i)[0]
        delta_a = -10 * np.log10(p[1:] / p[0])
        lo, hi = relative_attenuation_limits(f / fm, filter_class=1)
        assert np.all(delta_a >= lo - 1e-9), f"band {BANDS.nominal_hz[i]} Hz below the minimum"
        assert np.all(delta_a <= hi + 1e-9), f"band {BANDS.nominal_hz[i]} Hz above the maximum"


def test_effective_bandwidth_within_class1(bank: ThirdOctaveFilterBank) -> None:
    """IEC 61260-1:2014 5.12: ΔB = 10·lg(B_e/B_r) within ±0.4 dB (class 1), with
    B_e = ∫|H|²/|H(fm)|² df (integrated numerically, trapezoid on 6000 log points; outside the
    grid ΔA ≥ 70 dB contributes < 0.001 dB). The analog order-4 Butterworth value is
    10·lg((π/8)/sin(π/8)) = +0.11 dB."""
    for i, fm in enumerate(BANDS.centre_hz):
        f = _grid(fm)
        p = bank.power_response(np.concatenate([[fm], f]), only=i)[0]
        be = np.trapezoid(p[1:] / p[0], f)
        db = 10 * np.log10(be / BANDS.bandwidth_hz[i])
        assert abs(db) <= EFFECTIVE_BANDWIDTH_LIMIT_DB[1], BANDS.nominal_hz[i]


def test_sine_at_centre_120_db_and_neighbours_attenuated(bank: ThirdOctaveFilterBank) -> None:
    """Sine of RMS 1 m/s² at the exact 1 kHz and 100 Hz centres, 10 s: the band's L_eq is 120 dB
    within the class-1 pass-band tolerance at fm (±0.4 dB, Table 1 at Ω = 1; we get ~0.01 dB);
    the adjacent bands see the tone at Ω = G^(±1/3), where Table 1 requires ≥ 16.6·… dB — i.e. at
    least the class-1 minimum there, interpolated by relative_attenuation_limits."""
    T = 10.0
    t = np.arange(int(T * FS)) / FS
    for fm in (1000.0, 100.0):
        x = np.sqrt(2) * np.sin(2 * np.pi * fm * t)
        lv = band_levels(x, fs_hz=FS, bands=BANDS, method="filterbank")
        i = int(np.argmin(np.abs(BANDS.centre_hz - fm)))
        # 0.05 dB: tighter than the class-1 ±0.4 dB (so that one is implied); the design's
        # pass-band at fm is flat (Butterworth) apart from the decimators' 0.005 dB ripples
        assert lv.leq_db[i] == pytest.approx(120.0, abs=0.05)
        for j in (i - 1, i + 1):
            omega = fm / BANDS.centre_hz[j]
            lo, _ = relative_attenuation_limits(np.array([omega]))
            assert 120.0 - lv.leq_db[j] >= lo[0]


def test_one_hz_band_is_stable_and_decays(bank: ThirdOctaveFilterBank) -> None:
    """The 1 Hz band runs at 4.88 Hz (multirate): its filter poles lie inside the unit circle with
    margin, and the impulse response of the whole chain is finite and dies away."""
    from scipy import signal as ssig

    assert bank.rates_hz[0] == pytest.approx(FS / 2**11)
    _, p, _ = ssig.sos2zpk(bank._bands[0].sos)
    assert np.max(np.abs(p)) < 0.99
    one = ThirdOctaveFilterBank(third_octave_bands(1.0, 1.0), fs_hz=FS)
    x = np.zeros(int(60 * FS))
    x[0] = FS
    y = one.filter(x)[0]
    assert np.all(np.isfinite(y))
    assert np.max(np.abs(y[-20:])) < 1e-6 * np.max(np.abs(y))


def test_time_domain_filtering_matches_frequency_response(bank: ThirdOctaveFilterBank) -> None:
    """Parseval through a filter: for an energy signal the band energy is ∫ ESD(f)·|H(f)|² df.
    The time-domain multirate filtering (with ringing flushed) must agree with the ESD of the event
    weighted by the chain's power response (aliasing ≤ −80 dB, flush to ≈ −100 dB): 0.02 dB in the
    bands ≥ 4 Hz whose response is resolved by the 0.125 Hz grid of the padded ESD."""
    from dropkit.dsp import energy_spectral_density
    from dropkit.dsp.synthetic import synthetic_drop

    x = synthetic_drop(duration_s=1.25).signal("rail")[1500:11500]
    esd = energy_spectral_density(x, fs_hz=FS, n_fft=8 * x.size)
    e_time = bank.band_energies(x)
    for i in np.flatnonzero(BANDS.nominal_hz >= 4):
        p = bank.power_response(esd.freq_hz, only=i)[0]
        e_freq = np.sum(esd.values * p) * esd.df_hz
        assert 10 * np.log10(e_time[i] / e_freq) == pytest.approx(0.0, abs=0.02), i


def test_against_acoustic_toolbox_filterbank() -> None:
    """acoustic-toolbox's `bandpass_frequencies` (Butterworth, `order=8` → scipy order 4, full
    rate, same exact IEC edges) on the same white-noise burst (4 s): per-band energies agree
    with ours within 0.1 dB for 20 … 2500 Hz. Both are order-4 Butterworth band-passes with −3 dB
    at the same edges, so only the bilinear warping at different rates (ours multirate, theirs
    at fs) and our
    decimators' ripple (≤ 0.005 dB per stage) differ; 0.1 dB covers the measured ≤ 0.04 dB."""
    from acoustic_toolbox.signal import OctaveBand, bandpass_frequencies

    rng = np.random.default_rng(11)
    # 4 s of noise then 2 s of silence, so both filter chains' delays and ringing are inside
    x = np.concatenate([rng.standard_normal(int(4 * FS)), np.zeros(int(2 * FS))])
    bands = third_octave_bands(20.0, 2500.0)
    ours = ThirdOctaveFilterBank(bands, fs_hz=FS).band_energies(x, flush=False)
    ref_bands = OctaveBand(center=bands.centre_hz, fraction=3)
    np.testing.assert_allclose(ref_bands.lower, bands.lower_hz, rtol=1e-9)
    _, y = bandpass_frequencies(x, FS, ref_bands, order=8)
    theirs = np.sum(y**2, axis=1) / FS
    d = 10 * np.log10(ours / theirs)
    assert np.max(np.abs(d)) < 0.1


def test_running_leq_of_a_switched_tone() -> None:
    """Tone of RMS 1 m/s² at 100 Hz for 2 s, then silence: the 100 Hz band's running L_eq over
    0.5 s windows is 120 dB (class-1 pass band ±0.4 dB; we expect ≤ 0.05 dB) once the window is
    inside the tone, and drops by far more than 40 dB within 1 s after the tone stops."""
    bands = third_octave_bands(80.0, 125.0)
    fb = ThirdOctaveFilterBank(bands, fs_hz=FS)
    t = np.arange(int(4 * FS)) / FS
    x = np.where(t < 2.0, np.sqrt(2) * np.sin(2 * np.pi * 100.0 * t), 0.0)
    rl = fb.running_leq(x, window_s=0.5, step_s=0.25)
    i = 1  # 100 Hz
    inside = (rl.time_s >= 1.0) & (rl.time_s <= 2.0)
    np.testing.assert_allclose(rl.leq_db[i, inside], 120.0, atol=0.05)
    assert np.all(rl.leq_db[i, rl.time_s >= 3.5] < 80.0)
    assert rl.leq_db.shape == (3, rl.time_s.size)


def test_metadata_matches_the_design(bank: ThirdOctaveFilterBank) -> None:
    """The stored method description states the order actually designed: every band filter has
    2·BAND_ORDER poles (scipy's band-pass doubles the prototype order), and the description
    names that order and pole count."""
    from scipy import signal as ssig

    from dropkit.dsp._filterbank import BAND_ORDER
    from dropkit.dsp._levels import METHOD_DESCRIPTIONS

    for b in bank._bands:
        _, p, _ = ssig.sos2zpk(b.sos)
        assert p.size == 2 * BAND_ORDER
    desc = METHOD_DESCRIPTIONS["filterbank"]
    assert f"order-{BAND_ORDER} " in desc and f"({2 * BAND_ORDER}-pole)" in desc


def test_fft_and_filter_bank_agree_on_a_drop_event() -> None:
    """The two band methods give the same results where both apply. One impact of
    heavily damped modes (ζ = 0.3 at 50, 400, 1500 Hz: a spectrum smooth across every band and
    its filter's skirts), 1 s window, every band 1 … 3150 Hz: filter bank − FFT sum within
    0.4 dB. Source of the tolerance: IEC 61260-1:2014 5.12 allows a class-1 filter's effective
    bandwidth to differ from the ideal band by ±0.4 dB, which is the whole difference for a
    spectrum flat across the filter (ours: +0.11 dB, order-4 Butterworth); and the bank reads
    *more* than the ideal sum on average (B_e > B_r). Lightly damped resonances next to a band
    edge are where the methods legitimately differ (the skirts pick up the neighbour's peak)."""
    from dropkit.dsp import event_window
    from dropkit.dsp.synthetic import synthetic_drop

    modes = ((50.0, 0.3, 1.0), (400.0, 0.3, 0.5), (1500.0, 0.3, 0.3))
    rec = synthetic_drop(duration_s=1.4, onsets_s=(0.2,), amplitudes_m_s2=(2960.0,),
                         modes=modes, noise_m_s2=0.0)
    x = event_window(rec, onset_s=0.2, pre_s=0.05, length_s=1.0).signal("rail")
    fft = band_levels(x, fs_hz=FS, bands=BANDS).level_db
    fb = band_levels(x, fs_hz=FS, bands=BANDS, method="filterbank").level_db
    d = fb - fft
    np.testing.assert_array_less(np.abs(d), 0.4)
    assert 0 < np.mean(d) < 0.4
