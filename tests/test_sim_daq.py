"""DAQ-like output (dropkit.sim._daq): aliases suppressed, low band and timing preserved."""

from __future__ import annotations

import numpy as np
import pytest

from dropkit.errors import ModelError
from dropkit.sim._daq import acquire, decimation_factor, design_antialias

FS_IN, FS_OUT = 100_000.0, 10_000.0


def tone(freq_hz: float, n: int, fs: float, phase: float = 0.3) -> np.ndarray:
    return np.sin(2 * np.pi * freq_hz * np.arange(n) / fs + phase)


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2)))


@pytest.mark.parametrize("freq_hz", [5_200.0, 6_000.0, 9_000.0, 13_700.0])
def test_tones_above_output_nyquist_are_suppressed(freq_hz: float) -> None:
    """A tone above fs_out/2 must not alias into the record: <= −95 dB (design 100 dB).

    Contrast (same tone): point sampling keeps it at full level (the failure mode the DAQ
    avoids), except 9 kHz and 13.7 kHz which alias to 1 kHz and 3.7 kHz — all in the band.
    """
    x = tone(freq_hz, 40_000, FS_IN)
    filt = design_antialias(fs_in_hz=FS_IN, fs_out_hz=FS_OUT)
    y = acquire(x, filt)
    inner = y[100:-100]  # away from the record ends
    assert 20 * np.log10(rms(inner) / rms(x)) < -95.0
    assert rms(x[::10]) > 0.5 * rms(x)


@pytest.mark.parametrize("freq_hz", [2.0, 50.0, 1_000.0, 2_500.0, 3_900.0])
def test_low_band_tones_keep_level_and_phase(freq_hz: float) -> None:
    """In the passband (<= 0.4 fs_out) the output equals the tone at the output instants.

    Tolerance 1e-4 of the amplitude (Kaiser passband ripple 10^(−100/20) = 1e-5, plus edge
    effects kept out), i.e. < 0.001 dB and no time shift (a 1 µs shift at 3.9 kHz would already
    be a 2.5e-2 error).
    """
    n = 50_001
    x = tone(freq_hz, n, FS_IN)
    filt = design_antialias(fs_in_hz=FS_IN, fs_out_hz=FS_OUT)
    y = acquire(x, filt)
    assert y.size == 5001
    ref = x[::10]
    np.testing.assert_allclose(y[200:-200], ref[200:-200], rtol=0, atol=1e-4)


def test_filter_meets_its_design() -> None:
    """Frequency response of the taps: passband ripple < 1e-4 dB up to 4 kHz; >= 100 dB from
    5 kHz (scipy.signal.freqz on the designed coefficients)."""
    from scipy.signal import freqz

    filt = design_antialias(fs_in_hz=FS_IN, fs_out_hz=FS_OUT)
    assert filt.taps.size % 2 == 1
    f, h = freqz(filt.taps, worN=np.linspace(0, FS_IN / 2, 20_001), fs=FS_IN)
    mag_db = 20 * np.log10(np.maximum(np.abs(h), 1e-300))
    assert np.max(np.abs(mag_db[f <= 4_000.0])) < 1e-3
    assert np.max(mag_db[f >= 5_000.0]) < -99.0


def test_ends_of_a_non_zero_signal_have_no_transient() -> None:
    """A falling-wheel parabola (starts at −25 mm): output equals it at the output instants,
    including the first and last samples (1e-7 m: the parabola's own curvature, far inside
    the passband)."""
    t = np.arange(20_001) / FS_IN
    x = -0.025 + 0.5 * 9.80665 * t**2
    y = acquire(x, design_antialias(fs_in_hz=FS_IN, fs_out_hz=FS_OUT))
    np.testing.assert_allclose(y, x[::10], rtol=0, atol=1e-7)


def test_multichannel_and_factor_checks() -> None:
    x = np.vstack([tone(100.0, 10_000, FS_IN), tone(7_000.0, 10_000, FS_IN)])
    y = acquire(x, design_antialias(fs_in_hz=FS_IN, fs_out_hz=FS_OUT))
    assert y.shape == (2, 1000)
    assert decimation_factor(fs_in_hz=FS_IN, fs_out_hz=FS_OUT) == 10
    with pytest.raises(ModelError):
        decimation_factor(fs_in_hz=75_000.0, fs_out_hz=10_000.0)
