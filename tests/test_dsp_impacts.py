"""Impact detection, first peaks and Table 2 on synthetic damped-sine impact trains with noise."""

from __future__ import annotations

import numpy as np
import pytest

from dropkit.dsp import detect_impacts, peak_table
from dropkit.dsp.synthetic import damped_modes, synthetic_drop
from dropkit.errors import AnalysisError
from dropkit.recording import Channel, Recording

ONSETS = (0.2, 0.287, 0.345, 0.385)
AMPS = (2960.0, 1644.0, 800.0, 400.0)


def test_four_impacts_onsets_within_1_ms() -> None:
    """The synthetic drop has impacts at the known ONSETS (the generator's input); every one is
    found once, with onset error <= 1 ms (dropkit choice), also for the 4th, small impact riding
    on the third's ringing."""
    rec = synthetic_drop(onsets_s=ONSETS, amplitudes_m_s2=AMPS, noise_m_s2=0.5, seed=1)
    imp = detect_impacts(rec)
    assert len(imp) == 4
    np.testing.assert_allclose(imp.onsets_s, ONSETS, atol=1e-3)
    assert imp.trigger_channel == "rail_acc"
    # robust noise floor: σ of the pre-trigger noise (0.5 m/s²) within 10 % (2000 samples)
    assert imp.noise_sigma_m_s2 == pytest.approx(0.5, rel=0.1)


def test_first_peaks_match_the_noiseless_signal() -> None:
    """First peak per impact and position = the largest |a| of the *noiseless* generator output
    in the same 10 ms after the true onset (computed here from `damped_modes`, independent of the
    detector); tolerance 3·σ_noise (noise on the peak sample), and the peak time within 0.2 ms."""
    kw = dict(onsets_s=ONSETS, amplitudes_m_s2=AMPS, seed=2)
    clean = synthetic_drop(noise_m_s2=0.0, **kw)
    noisy = synthetic_drop(noise_m_s2=0.5, **kw)
    imp = detect_impacts(noisy)
    fs = clean.fs_hz
    for k, t0 in enumerate(ONSETS):
        lo = int(round(t0 * fs))
        hi = min(lo + int(0.01 * fs) + 1, int(round(ONSETS[k + 1] * fs)) if k + 1 < 4 else 10**9)
        for pos in ("rail", "sleeper", "ballast"):
            seg = clean.signal(pos)[lo:hi]
            j = int(np.argmax(np.abs(seg)))
            pk = imp.impacts[k].peaks[pos]
            assert pk.peak_m_s2 == pytest.approx(seg[j], abs=1.5)
            assert pk.abs_peak_m_s2 == pytest.approx(abs(seg[j]), abs=1.5)
            assert pk.time_s == pytest.approx((lo + j) / fs, abs=2e-4)
    # the generator scales the first impact's rail peak to its amplitude (2960 m/s², Table 2)
    assert imp.impacts[0].peaks["rail"].abs_peak_m_s2 == pytest.approx(2960.0, rel=0.01)


def test_single_long_ringing_impact_triggers_once() -> None:
    """One impact whose lightly damped ringing (ζ = 0.005 at 150 Hz: decays over ~0.2 s and beats
    with a 1 kHz mode) stays far above the noise for the whole record: exactly one impact."""
    modes = ((150.0, 0.005, 0.6), (1000.0, 0.01, 0.4))
    rec = synthetic_drop(onsets_s=(0.1,), amplitudes_m_s2=(1000.0,), modes=modes, seed=3)
    imp = detect_impacts(rec)
    assert len(imp) == 1
    assert imp.impacts[0].onset_s == pytest.approx(0.1, abs=1e-3)


def test_best_snr_channel_and_missing_rail() -> None:
    """Without a rail channel the trigger falls back to the channel with the best peak/noise
    ratio when asked for "best"; asking for a missing channel is a clear error."""
    rec = synthetic_drop(gains={"sleeper": 0.03, "ballast": 0.012},
                         noise_m_s2={"sleeper": 0.05, "ballast": 0.5}, seed=4)
    imp = detect_impacts(rec, channel="best")
    assert imp.trigger_channel == "sleeper_acc"
    assert len(imp) == 4
    with pytest.raises(AnalysisError, match="rail"):
        detect_impacts(rec, channel="rail")


def test_no_pretrigger_is_an_error() -> None:
    rec = synthetic_drop(onsets_s=(0.0002,), amplitudes_m_s2=(1000.0,), seed=5)
    with pytest.raises(AnalysisError, match="pre-trigger"):
        detect_impacts(rec)


def test_noise_only_gives_no_impact() -> None:
    """Gaussian noise: 8σ trigger, P(|x| > 8σ) ≈ 1e-15 per sample — no impact in 15 000 samples."""
    rng = np.random.default_rng(6)
    rec = Recording(data=rng.normal(0, 1, (1, 15_000)), fs_hz=10_000.0,
                    channels=(Channel("r", position="rail"),))
    imp = detect_impacts(rec, noise_s=0.5)
    assert len(imp) == 0
    with pytest.raises(AnalysisError):
        _ = imp.first_onset_s


def test_peak_table_ratios() -> None:
    """Table 2: mean |first peak| of impacts 1 and 2 and their ratio, per position. With the
    generator's amplitudes 2960 and 1644 m/s² (Hou et al. Table 2, no mat) the rail ratio is
    2960/1644 = 1.80 within the noise (1 %)."""
    drops = [detect_impacts(synthetic_drop(onsets_s=ONSETS, amplitudes_m_s2=AMPS, seed=s))
             for s in range(3)]
    table = peak_table(drops)
    rail = table.rows["rail"]
    assert rail.n_drops == 3
    assert rail.first_m_s2 == pytest.approx(2960.0, rel=0.01)
    assert rail.ratio == pytest.approx(2960.0 / 1644.0, rel=0.01)
    assert set(table.rows) == {"rail", "sleeper", "ballast"}
    d = table.to_dict()
    assert d["rail"]["ratio"] == pytest.approx(rail.ratio)


def test_damped_modes_is_causal_and_unit_peak_scaled() -> None:
    """Generator sanity (used as truth above): zero before t = 0, the weighted modes after."""
    t = np.array([-0.01, 0.0, 0.001])
    y = damped_modes(t, ((100.0, 0.0, 1.0),))
    np.testing.assert_allclose(y, [0.0, 0.0, np.sin(2 * np.pi * 0.1)], atol=1e-12)


def test_highpass_and_running_max_against_scipy() -> None:
    """The detector's parts against independent implementations: the FFT-applied Butterworth
    high-pass equals scipy's causal ``sosfilt(butter(4, 400 Hz, "highpass"))`` (rounding, 1e-12
    relative), and the O(n) running maximum equals ``scipy.ndimage.maximum_filter1d`` with a
    causal origin (exactly)."""
    from scipy import signal as ssig
    from scipy.ndimage import maximum_filter1d

    from dropkit.dsp._impacts import butterworth_highpass, running_max

    x = np.random.default_rng(9).standard_normal(12_345)
    ref = ssig.sosfilt(ssig.butter(4, 400.0, "highpass", fs=10_000.0, output="sos"), x)
    got = butterworth_highpass(x, fc_hz=400.0, fs_hz=10_000.0)
    np.testing.assert_allclose(got, ref, atol=1e-12 * np.max(np.abs(ref)))
    for w in (1, 2, 7, 800, 20_000):
        r = running_max(x, w)
        head = min(w - 1, x.size)
        np.testing.assert_array_equal(r[:head], np.maximum.accumulate(x[:head]))
        if w <= x.size:
            m = maximum_filter1d(x, size=w, origin=(w - 1) // 2, mode="nearest")
            np.testing.assert_array_equal(r[w - 1:], m[w - 1:])


def test_clipped_channel_is_flagged_per_impact_in_the_analysis_json() -> None:
    """A clipped sleeper channel (the store's ingest sets Channel.clipped): every impact of the
    recording's analysis dict lists "sleeper" as clipped (the peak is a lower bound), and the
    issue's fields onset_s / peaks stay."""
    import dataclasses

    from dropkit.dsp import analyze_recordings

    rec = synthetic_drop(onsets_s=ONSETS, amplitudes_m_s2=AMPS, seed=7)
    chans = tuple(dataclasses.replace(c, clipped=True, n_clipped=3) if c.position == "sleeper"
                  else c for c in rec.channels)
    rec = dataclasses.replace(rec, channels=chans)
    sa = analyze_recordings([rec], section="s")
    imps = sa.recordings[0].to_dict()["impacts"]
    assert len(imps) == 4
    for i in imps:
        assert i["clipped"] == ["sleeper"]
        assert set(i["peaks"]) == {"rail", "sleeper", "ballast"} and "onset_s" in i


def test_flight_height_against_the_closed_form() -> None:
    """The free-flight boundary-value problem ``gap'' = −g − a``, ``gap(0) = gap(T) = 0``:
    a rail at rest gives ``g·T²/8``; a rail accelerating as ``a = k·t`` gives
    ``gap = −g t²/2 − k t³/6 + (g T/2 + k T²/6) t`` (maximised here on a fine grid). A rail
    offset or velocity changes nothing (only the acceleration enters)."""
    from dropkit.dsp._flights import flight_height_m

    g, fs, T = 9.80665, 10_000.0, 0.02
    t = np.arange(int(T * fs) + 1) / fs
    assert flight_height_m(np.zeros_like(t), fs) == pytest.approx(g * T**2 / 8, rel=1e-9)
    k = 2000.0  # m/s³
    tt = np.linspace(0.0, T, 200_001)
    ref = np.max(-g * tt**2 / 2 - k * tt**3 / 6 + (g * T / 2 + k * T**2 / 6) * tt)
    assert flight_height_m(k * t, fs) == pytest.approx(ref, rel=1e-4)
    # a rail falling faster than g during the whole interval: the wheel never rises above it
    assert flight_height_m(np.full_like(t, -2 * g), fs) == 0.0
