"""Event and noise windows (equal lengths, DC removal) and the ESD / Welch PSD conventions."""

from __future__ import annotations

import numpy as np
import pytest

from dropkit.dsp import (
    WindowSpec,
    energy_spectral_density,
    event_window,
    noise_window,
    welch_psd,
)
from dropkit.dsp.synthetic import synthetic_drop
from dropkit.errors import AnalysisError
from dropkit.recording import Channel, Recording

FS = 10_000.0


def _rec(x: np.ndarray) -> Recording:
    return Recording(data=x[None, :], fs_hz=FS, channels=(Channel("r", position="rail"),))


def test_window_length_fixed_and_dc_from_pretrigger() -> None:
    """The window has round(length·fs) samples whatever the onset; the DC removed is the mean of
    the pre-trigger samples only (a 2.5 m/s² offset plus an event after the onset)."""
    x = np.full(30_000, 2.5)
    x[12_000:12_100] += 100.0
    rec = _rec(x)
    for onset in (0.8, 1.2, 1.9):
        w = event_window(rec, onset_s=onset, pre_s=0.05, length_s=0.5)
        assert w.n_samples == 5000
    w = event_window(rec, onset_s=1.2, pre_s=0.05, length_s=0.5)
    assert np.all(w.signal("rail")[:500] == 0.0)
    assert w.signal("rail")[500] == pytest.approx(100.0)
    assert w.meta["window"]["dc_removed_m_s2"] == [pytest.approx(2.5)]
    assert w.history[-1].startswith("event_window(")
    # the input is untouched
    assert rec.signal("rail")[0] == 2.5 and rec.history == ()


def test_window_past_record_end_is_zero_padded_and_flagged() -> None:
    rec = _rec(np.ones(10_000))
    w = event_window(rec, onset_s=0.9, pre_s=0.05, length_s=0.5)
    assert w.n_samples == 5000 and "padded" in w.flags
    assert w.meta["window"]["n_padded"] == 5000 - 1500
    assert np.all(w.signal("rail")[1500:] == 0.0)


def test_window_with_short_pretrigger_is_front_padded() -> None:
    """Only 0.01 s before the onset for a 0.05 s pre-trigger: 400 leading zeros, the onset still
    at 0.05 s into the window, the same length; DC from the 100 available samples."""
    x = np.full(10_000, 3.0)
    x[100:] += 1.0
    w = event_window(_rec(x), onset_s=0.01, pre_s=0.05, length_s=0.5)
    assert w.n_samples == 5000 and "padded" in w.flags
    assert w.meta["window"]["n_padded_before"] == 400
    assert np.all(w.signal("rail")[:500] == 0.0) and w.signal("rail")[500] == pytest.approx(1.0)


def test_window_needs_pretrigger() -> None:
    rec = _rec(np.ones(10_000))
    with pytest.raises(AnalysisError, match="pre-trigger"):
        event_window(rec, onset_s=0.0, pre_s=0.05, length_s=0.5)
    with pytest.raises(AnalysisError):
        WindowSpec(pre_s=0.0, length_s=1.0)
    with pytest.raises(AnalysisError):
        WindowSpec(pre_s=0.5, length_s=0.4)


def test_window_settings_fill_the_defaults_and_check() -> None:
    """``AnalysisSettings.replace(pre_s=…, length_s=…)`` (``--pre`` / ``--length`` given or
    not): None takes the default window's value; the window still checks its length."""
    from dropkit.dsp import AnalysisSettings
    from dropkit.dsp._window import DEFAULT_LENGTH_S, DEFAULT_PRE_S

    def window(pre_s: float | None, length_s: float | None) -> WindowSpec:
        return AnalysisSettings().replace(pre_s=pre_s, length_s=length_s).window

    assert window(None, None) == WindowSpec(pre_s=DEFAULT_PRE_S, length_s=DEFAULT_LENGTH_S)
    assert window(0.1, None) == WindowSpec(pre_s=0.1, length_s=DEFAULT_LENGTH_S)
    assert window(None, 0.3) == WindowSpec(pre_s=DEFAULT_PRE_S, length_s=0.3)
    with pytest.raises(AnalysisError, match="must exceed"):
        window(None, 0.01)


def test_noise_window_is_before_the_onset_and_possibly_shorter() -> None:
    rec = synthetic_drop(onsets_s=(0.2,), amplitudes_m_s2=(1000.0,))
    nw = noise_window(rec, onset_s=0.2, length_s=1.0)
    # 0.2 s of pre-trigger minus the 10 ms guard: shorter than the 1 s window
    assert nw.n_samples == 1900
    assert np.max(np.abs(nw.signal("rail"))) < 5.0  # noise only (σ = 0.5 m/s²)


def test_esd_units_and_parseval() -> None:
    """ESD of a 1 s sine of RMS 1: Σ ESD·df = energy = 1 (m/s²)²·s (Parseval, rtol 1e-12);
    the peak sits at the tone frequency; units in the name."""
    t = np.arange(10_000) / FS
    x = np.sqrt(2) * np.sin(2 * np.pi * 250.0 * t)
    esd = energy_spectral_density(x, fs_hz=FS)
    assert esd.unit == "(m/s^2)^2 s/Hz" and esd.kind == "esd" and esd.window == "rectangular"
    assert np.sum(esd.values) * esd.df_hz == pytest.approx(1.0, rel=1e-12)
    assert esd.freq_hz[np.argmax(esd.values)] == pytest.approx(250.0)
    assert esd.n_fft >= 2 * x.size - 1


def test_welch_psd_of_white_noise() -> None:
    """White noise σ² = 4: one-sided PSD = 2σ²/fs = 8e-4 (m/s²)²/Hz. The mean over all interior
    bins of a 20 s Welch estimate (0.1 s Hann segments, 50 % overlap: ~400 averages per bin,
    ~500 bins) is within 2 %; ∫PSD df = mean square within 2 %."""
    x = np.random.default_rng(8).normal(0, 2.0, int(20 * FS))
    psd = welch_psd(x, fs_hz=FS, segment_s=0.1)
    assert psd.unit == "(m/s^2)^2/Hz" and psd.window == "hann"
    assert np.mean(psd.values[1:-1]) == pytest.approx(8e-4, rel=0.02)
    assert np.sum(psd.values) * psd.df_hz == pytest.approx(np.mean(x**2), rel=0.02)
    with pytest.raises(AnalysisError):
        welch_psd(x, fs_hz=FS, segment_s=0.0)


def test_nan_samples_are_interpolated_and_flagged() -> None:
    """A few NaN samples (kept by the store) are filled linearly, flagged, and the drop analysed;
    the filled values are the straight line between the neighbours."""
    from dropkit.dsp import analyze_recordings
    from dropkit.dsp._window import fill_nan

    rec = synthetic_drop(section="s", drop=1)
    data = np.array(rec.data, copy=True)
    data[0, 5000:5003] = np.nan
    bad = rec.replace(data=data, step="drop samples")
    filled = fill_nan(bad)
    assert "nan_filled" in filled.flags and filled.meta["nan_filled"] == {"rail_acc": 3}
    np.testing.assert_allclose(filled.data[0, 5001], (data[0, 4999] + data[0, 5003]) / 2)
    assert fill_nan(rec) is rec
    sa = analyze_recordings([bad], section="s")
    assert "nan_filled" in sa.recordings[0].flags
    assert "nan_filled" in sa.recordings[0].levels["rail"].flags
