"""FFT band summation and band levels against closed forms and independent implementations."""

from __future__ import annotations

import numpy as np
import pytest

from dropkit.dsp import (
    band_energies_fft,
    band_levels,
    energy_spectral_density,
    event_window,
    third_octave_bands,
)
from dropkit.dsp.synthetic import synthetic_drop
from dropkit.errors import AnalysisError

FS = 10_000.0
BANDS = third_octave_bands(1.0, 3150.0)


def _sine(freq_hz: float, duration_s: float, rms: float = 1.0) -> np.ndarray:
    t = np.arange(int(round(duration_s * FS))) / FS
    return rms * np.sqrt(2.0) * np.sin(2 * np.pi * freq_hz * t + 0.3)


def exact_band_energy(x: np.ndarray, fs: float, f1: np.ndarray, f2: np.ndarray) -> np.ndarray:
    """Exact ``(2/fs²)∫_{f1}^{f2}|X(f)|² df`` of the DTFT, written independently of dropkit.

    ``|X(f)|² = r0 + 2Σ_{m≥1} r[m]·cos(2πfm/fs)`` with the linear autocorrelation ``r`` (numpy's
    ``correlate``), integrated term by term in closed form; Parseval gives
    ``Σ x²/fs = (2/fs²)∫_0^{fs/2}|X|² df``.
    """
    n = x.size
    r = np.correlate(x, x, "full")[n - 1:]
    m = np.arange(1, n)
    out = []
    for a, b in zip(f1, f2, strict=True):
        integral = r[0] * (b - a) + 2 * np.sum(
            r[1:] * fs / (2 * np.pi * m) * (np.sin(2 * np.pi * b * m / fs)
                                            - np.sin(2 * np.pi * a * m / fs)))
        out.append(2 / fs**2 * integral)
    return np.array(out)


@pytest.mark.parametrize("fm", [10.0, 100.0, 1000.0])
def test_sine_at_band_centre_gives_120_db_and_nothing_elsewhere(fm: float) -> None:
    """Sine of RMS 1 m/s² at an exact band centre (integer number of cycles in T = 2 s):
    energy = a_rms²·T, so L_eq = 10·lg(1/1e-12) = 120 dB exactly and L_E = 120 + 10·lg(T/1 s);
    on the unpadded FFT the tone is one bin, so the ideal band sum puts nothing in other bands.
    Tolerance 1e-9 dB: rounding only."""
    T = 2.0
    x = _sine(fm, T)
    lv = band_levels(x, fs_hz=FS, bands=BANDS, n_fft=x.size)
    i = int(np.argmin(np.abs(BANDS.nominal_hz - fm)))
    assert lv.leq_db[i] == pytest.approx(120.0, abs=1e-9)
    assert lv.level_db[i] == pytest.approx(120.0 + 10 * np.log10(T), abs=1e-9)
    others = np.delete(lv.energy_m2_s3, i)
    assert others.max() < 1e-20 * lv.energy_m2_s3[i]


def test_sine_default_padding_matches_exact_dtft_integral() -> None:
    """A 1 s tone off the padded grid: the default transform (``band_n_fft``: 17 s worth of bins,
    so 4 bins across the 0.23 Hz wide 1 Hz band) spreads its rectangular-window leakage over the
    padded bins; the band energies then agree with the exact DTFT integral (independent closed
    form above) within 0.01 dB for the tone's band and all bands 250 … 3150 Hz. Bound from the
    method: the only approximation is the linear interpolation of the cumulative energy inside
    the one cell at each edge, whose share of a band ≥ 58 Hz wide is < df/B = 1e-3."""
    x = _sine(1000.0, 1.0)
    e = band_energies_fft(x, fs_hz=FS, bands=BANDS)
    sel = slice(24, 36)  # 250 … 3150 Hz
    ex = exact_band_energy(x, FS, BANDS.lower_hz[sel], BANDS.upper_hz[sel])
    i = 30 - 24
    assert 10 * np.log10(e[sel][i] / ex[i]) == pytest.approx(0.0, abs=0.01)
    assert 10 * np.log10(e[30] / 1e-12) == pytest.approx(120.0, abs=0.01)  # leakage < 0.01 dB
    np.testing.assert_array_less(np.abs(10 * np.log10(e[sel] / ex)), 0.01)


def _noise_burst(seed: int) -> np.ndarray:
    """1 s window: 50 ms of silence, then white noise under an exp(−t/50 ms) envelope (a
    noise-like drop event, broadband unlike the damped modes)."""
    n = int(FS)
    t = np.arange(n) / FS
    env = np.where(t >= 0.05, np.exp(-(t - 0.05) / 0.05), 0.0)
    return np.random.default_rng(seed).standard_normal(n) * env


@pytest.mark.parametrize("kind", ["modes", "noise burst"])
def test_event_bands_match_exact_dtft_integral(kind: str) -> None:
    """Drop events in a 1 s window — damped modes (synthetic_drop) and a decaying noise burst:
    the default FFT band sum vs the exact DTFT band integral (closed form above) agree within
    0.01 dB (dropkit's exactness target) in every band 1 … 3150 Hz. Why it holds: the event's
    spectrum is smooth on the 1/T = 1 Hz scale and the default transform samples it every
    fs/M ≈ 0.06 Hz, so the linear interpolation of the cumulative energy inside one edge cell
    misses a negligible part of any band."""
    if kind == "modes":
        rec = synthetic_drop(duration_s=1.4)
        x = event_window(rec, onset_s=0.2, pre_s=0.05, length_s=1.0).signal("rail")
    else:
        x = _noise_burst(7)
    ex = exact_band_energy(x, FS, BANDS.lower_hz, BANDS.upper_hz)
    d = 10 * np.log10(band_energies_fft(x, fs_hz=FS, bands=BANDS) / ex)
    assert np.max(np.abs(d)) < 0.01


def test_long_record_default_is_unpadded() -> None:
    """Records longer than MIN_BINS_PER_BAND/B_min (≈ 17 s for bands from 1 Hz) are transformed
    at a fast length >= N without the 2N − 1 padding (dropkit's speed target); shorter ones
    get >= 4 bins across the narrowest band."""
    from scipy import fft as sfft

    from dropkit.dsp._bands import MIN_BINS_PER_BAND, band_n_fft

    n = 600_000
    assert band_n_fft(n, fs_hz=FS, bands=BANDS) == sfft.next_fast_len(n, real=True) < 2 * n - 1
    m = band_n_fft(10_000, fs_hz=FS, bands=BANDS)
    assert FS / m <= BANDS.bandwidth_hz[0] / MIN_BINS_PER_BAND


def test_against_plain_numpy_periodogram_loop() -> None:
    """Random signal, unpadded FFT: dropkit's cumulative partial-bin sum equals a plain loop over
    the two-sided numpy periodogram with the same cell convention (rounding tolerance 1e-9)."""
    rng = np.random.default_rng(3)
    x = rng.standard_normal(1000)
    bands = third_octave_bands(100.0, 3150.0)
    e = band_energies_fft(x, fs_hz=FS, bands=bands, n_fft=x.size)
    n = x.size
    p2 = np.abs(np.fft.fft(x)) ** 2 / FS**2  # two-sided ESD, (m/s²)²·s/Hz
    f = np.abs(np.fft.fftfreq(n, 1 / FS))
    df = FS / n
    ref = []
    for a, b in zip(bands.lower_hz, bands.upper_hz, strict=True):
        total = 0.0
        for k in range(n):
            lo, hi = f[k] - df / 2, f[k] + df / 2
            if k == n // 2:  # the Nyquist bin (−fs/2 ≡ +fs/2) ends at fs/2
                hi = FS / 2
                lo = FS / 2 - df / 2
                total += p2[k] * 2 * max(0.0, min(hi, b) - max(lo, a))
                continue
            total += p2[k] * max(0.0, min(hi, b) - max(lo, a))
        ref.append(total)
    np.testing.assert_allclose(e, ref, rtol=1e-9)


def test_parseval_esd_and_bands() -> None:
    """Parseval: Σ ESD·df = Σ x²/fs (rtol 1e-12); band energies of a signal whose content lies
    inside 1 … 3150 Hz (on-bin tones, unpadded) sum to its time-domain energy."""
    rng = np.random.default_rng(4)
    x = rng.standard_normal(4096)
    esd = energy_spectral_density(x, fs_hz=FS)
    assert np.sum(esd.values) * esd.df_hz == pytest.approx(np.sum(x**2) / FS, rel=1e-12)
    n = 20_000
    t = np.arange(n) / FS
    freqs = np.arange(3, 3000, 7.5)  # all on the 0.5 Hz grid of a 2 s record
    y = sum(np.cos(2 * np.pi * f * t + k) for k, f in enumerate(freqs))
    e = band_energies_fft(y, fs_hz=FS, bands=BANDS, n_fft=n)
    assert e.sum() == pytest.approx(np.sum(y**2) / FS, rel=1e-10)


def test_flat_multisine_band_power_is_psd_times_bandwidth() -> None:
    """A multisine with one tone on every bin of amplitude √(2·PSD·df) has a flat periodogram
    equal to PSD, so its band power is PSD × (f2 − f1) exactly (rtol 1e-9) in every band — the
    partial-bin weighting included."""
    n = 10_000
    psd = 3e-4  # (m/s²)²/Hz
    df = FS / n
    rng = np.random.default_rng(5)
    k = np.arange(1, n // 2)
    phases = rng.uniform(0, 2 * np.pi, k.size)
    amp = np.sqrt(2 * psd * df)
    spec = np.zeros(n // 2 + 1, complex)
    spec[k] = amp * n / 2 * np.exp(1j * phases)
    y = np.fft.irfft(spec, n)
    assert np.mean(y**2) == pytest.approx(psd * df * k.size, rel=1e-9)
    bands = third_octave_bands(1.0, 3150.0)
    e = band_energies_fft(y, fs_hz=FS, bands=bands, n_fft=n)
    power = e / (n / FS)
    np.testing.assert_allclose(power, psd * bands.bandwidth_hz, rtol=1e-9)


def test_white_noise_band_power_statistical() -> None:
    """Gaussian white noise of variance σ²: one-sided PSD = 2σ²/fs. The band power (default
    padding) averaged over the 16 bands 100 … 3150 Hz is within 4 standard errors of
    PSD × bandwidth; the relative standard error per band is 1/√(B·T)."""
    T = 20.0
    sigma = 2.0
    x = np.random.default_rng(6).normal(0, sigma, int(T * FS))
    bands = third_octave_bands(100.0, 3150.0)
    e = band_energies_fft(x, fs_hz=FS, bands=bands)
    ratio = e / T / (2 * sigma**2 / FS * bands.bandwidth_hz)
    se = np.sqrt(np.mean(1 / (bands.bandwidth_hz * T))) / np.sqrt(len(bands))
    assert abs(np.mean(ratio) - 1) < 4 * se


def test_scaling_by_k_shifts_levels_by_20_lg_k() -> None:
    """Levels are 10·lg of energies: scaling the signal by k adds 20·lg(k) dB in every band."""
    x = synthetic_drop().signal("sleeper")[:8000]
    a = band_levels(x, fs_hz=FS, bands=BANDS)
    b = band_levels(3.7 * x, fs_hz=FS, bands=BANDS)
    np.testing.assert_allclose(b.level_db - a.level_db, 20 * np.log10(3.7), atol=1e-9)


def test_result_carries_edges_method_and_reference() -> None:
    lv = band_levels(_sine(100.0, 1.0), fs_hz=FS, bands=BANDS)
    d = lv.to_dict()
    assert d["method"] == "fft" and d["level_reference"] == {
        "quantity": "acceleration", "value": 1e-6, "unit": "m/s²", "text": "1e-6 m/s²"}
    assert d["bands"][0] == {"nominal_hz": 1.0, "centre_hz": 1.0,
                             "lower_hz": pytest.approx(BANDS.lower_hz[0]),
                             "upper_hz": pytest.approx(BANDS.upper_hz[0])}
    assert len(d["level_db"]) == len(d["leq_db"]) == 36
    # L_E − L_eq = 10·lg(T/1 s) for the 1 s window: 0 dB
    np.testing.assert_allclose(lv.level_db, lv.leq_db)


def test_bands_above_nyquist_rejected_and_input_not_mutated() -> None:
    x = _sine(100.0, 0.5)
    before = x.copy()
    band_levels(x, fs_hz=FS, bands=BANDS)
    np.testing.assert_array_equal(x, before)
    with pytest.raises(AnalysisError, match="Nyquist"):
        band_levels(x, fs_hz=5000.0, bands=BANDS)
    with pytest.raises(AnalysisError, match="method"):
        band_levels(x, fs_hz=FS, bands=BANDS, method="magic")


@pytest.mark.parametrize(("quantity", "rms", "reference", "text"), [
    ("acceleration", 2.0, 1e-6, "1e-6 m/s²"),
    ("velocity", 3e-3, 1e-9, "1e-9 m/s"),
    ("displacement", 4e-6, 1e-12, "1e-12 m"),
    ("force", 5e3, 1e-6, "1e-6 N"),
])
def test_each_quantity_has_its_iso_1683_reference(quantity, rms, reference, text) -> None:
    """A 1 s sine of RMS ``x`` at 100 Hz: its energy ``x²·1 s`` lies within the bands
    1–3150 Hz (Parseval), so the level of the band energies' sum is ``L_E = 20·lg(x/x0)`` with
    ``x0`` the quantity's ISO 1683:2015 reference (1e-6 m/s², 1e-9 m/s, 1e-12 m, 1e-6 N), within
    0.001 dB (the share outside the bands)."""
    lv = band_levels(_sine(100.0, 1.0, rms), fs_hz=FS, bands=BANDS, quantity=quantity)
    assert (lv.quantity, lv.reference, lv.reference_text) == (quantity, reference, text)
    total_db = 10 * np.log10(np.sum(10 ** (lv.level_db / 10)))
    assert total_db == pytest.approx(20 * np.log10(rms / reference), abs=1e-3)
    assert lv.to_dict()["level_reference"]["text"] == text
    # an explicit reference overrides the standard's: re 1 N the force level is 120 dB lower
    if quantity == "force":
        re_1n = band_levels(_sine(100.0, 1.0, rms), fs_hz=FS, bands=BANDS, quantity="force",
                            reference=1.0)
        assert re_1n.reference_text == "1 N"
        np.testing.assert_allclose(lv.level_db - re_1n.level_db, 120.0, atol=1e-9)


def test_unknown_quantity_has_no_level() -> None:
    with pytest.raises(AnalysisError, match="no level reference for quantity 'voltage'"):
        band_levels(_sine(100.0, 1.0), fs_hz=FS, bands=BANDS, quantity="voltage")
