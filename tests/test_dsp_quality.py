"""Band reliability from a confidence bound on the noise, on drops whose true band SNR is known.

Truth: a one-pole impulse response ``x[n] = A·aⁿ`` (``a = exp(−1/(τ·fs))``), whose band energy
has the closed form ``E = (A²/(π·fs))·[F(ω)]``, ``F(ω) = 2/(1−a²)·arctan((1+a)/(1−a)·tan(ω/2))``
(Parseval on ``|X(e^{jω})|² = A²/(1 − 2a·cos ω + a²)``), plus Gaussian noise of a known
one-sided PSD ``S(f)`` synthesised in the frequency domain (white: ``2σ²/fs``; pink: ``c/f``),
whose expected band energy over the 1 s event window is ``∫ S df``. True SNR =
signal / noise band energy in the event window.
"""

from __future__ import annotations

import json
from collections.abc import Callable

import numpy as np
import pytest
from scipy import integrate, stats

from dropkit.dsp import analyze_recordings
from dropkit.dsp._bands import band_energies_fft
from dropkit.dsp._campaign import default_bands
from dropkit.dsp._quality import (
    REASON_NOISE_SHORT,
    REASON_SNR_LOW,
    chi2_upper_factor,
    mean_removal_gain,
    noise_spectrum,
)
from dropkit.recording import Channel, Recording

FS = 10_000.0
BANDS = default_bands(FS)
#: event window after the onset (WindowSpec default: 0.05 s before + 0.95 s after), s
AFTER_ONSET_S = 0.95
#: white noise σ, m/s² (an IEPE chain at 10 kHz)
SIGMA = 0.5
N_DROPS = 3


def one_pole_band_energy(amp: float, tau_s: float) -> np.ndarray:
    """Closed-form band energies of ``amp·aⁿ`` (module docstring), (m/s²)²·s."""
    a = np.exp(-1.0 / (tau_s * FS))

    def prim(f: np.ndarray) -> np.ndarray:
        return 2.0 / (1 - a * a) * np.arctan((1 + a) / (1 - a) * np.tan(np.pi * f / FS))

    return amp**2 / (np.pi * FS) * (prim(BANDS.upper_hz) - prim(BANDS.lower_hz))


def shaped_noise(n: int, psd: Callable[[np.ndarray], np.ndarray], rng: np.random.Generator
                 ) -> np.ndarray:
    """Gaussian noise with one-sided PSD ``psd(f)`` (m/s²)²/Hz: ``E|X_k|² = S(f_k)·fs·n/2``."""
    f = np.fft.rfftfreq(n, 1.0 / FS)
    s = np.zeros_like(f)
    s[1:] = psd(f[1:])
    spec = np.sqrt(s * FS * n / 4.0) * (rng.normal(size=f.size) + 1j * rng.normal(size=f.size))
    spec[0] = 0.0
    return np.fft.irfft(spec, n)


#: (PSD, its band integral, τ, A): white noise against a 20 ms decay (SNR 50 dB below 8 Hz,
#: falling 20 dB/decade to 2.6 dB at 3150 Hz); pink noise against a 0.5 ms decay (SNR 3.9 dB at
#: 1 Hz rising 10 dB/decade to 26 dB near 300 Hz, 20 dB at 3150 Hz)
NOISES = {
    "white": (lambda f: np.full_like(f, 2 * SIGMA**2 / FS),
              lambda lo, hi: 2 * SIGMA**2 / FS * (hi - lo), 0.02,
              float(np.sqrt(1e5 * SIGMA**2 / (0.02**2 * FS)))),
    "pink": (lambda f: 1e-3 / f, lambda lo, hi: 1e-3 * np.log(hi / lo), 0.0005,
             float(np.sqrt(1e-3 / 0.0005**2))),
}


def true_snr_db(kind: str) -> np.ndarray:
    _, band_int, tau, amp = NOISES[kind]
    noise = band_int(BANDS.lower_hz, BANDS.upper_hz) * (AFTER_ONSET_S + 0.05)
    return 10 * np.log10(one_pole_band_energy(amp, tau) / noise)


def drops(kind: str, pre_s: float, *, tail_s: float, seed: int) -> list[Recording]:
    """``N_DROPS`` records: ``pre_s`` of noise, the impulse response, ``tail_s`` of quiet tail."""
    psd, _, tau, amp = NOISES[kind]
    rng = np.random.default_rng(seed)
    n0 = int(round(pre_s * FS))
    n = n0 + int(round((AFTER_ONSET_S + tail_s) * FS))
    out = []
    for d in range(1, N_DROPS + 1):
        x = shaped_noise(n, psd, rng)
        x[n0:] += amp * np.exp(-np.arange(n - n0) / (tau * FS))
        out.append(Recording(data=x[None, :], fs_hz=FS,
                             channels=(Channel("rail_acc", position="rail"),),
                             meta={"section": "s", "drop": d, "id": f"s-{d}"}))
    return out


def _check(reliable: np.ndarray, true: np.ndarray, where: str, bands: np.ndarray | None = None
           ) -> None:
    """No band (of ``bands``, default all) with true SNR >= 20 dB rejected, none <= 5 dB
    accepted."""
    sel = np.ones(len(BANDS), bool) if bands is None else bands
    nom = BANDS.nominal_hz
    rejected = nom[sel & (true >= 20.0) & ~reliable]
    accepted = nom[sel & (true <= 5.0) & reliable]
    assert rejected.size == 0, f"{where}: true SNR >= 20 dB rejected at {rejected} Hz"
    assert accepted.size == 0, f"{where}: true SNR <= 5 dB accepted at {accepted} Hz"


def test_truth_spans_both_sides_of_the_rule() -> None:
    """Guard: both noise cases hold bands above 20 dB and below 5 dB true SNR (the white case
    at high frequency, the pink case at low frequency) — and the closed form equals the band
    energy the FFT band summation measures on the noiseless impulse response (0.05 dB)."""
    for kind in NOISES:
        t = true_snr_db(kind)
        assert np.sum(t >= 20) >= 10 and np.sum(t <= 5) >= 2
    _, _, tau, amp = NOISES["white"]
    x = amp * np.exp(-np.arange(int(AFTER_ONSET_S * FS)) / (tau * FS))
    got = band_energies_fft(x, fs_hz=FS, bands=BANDS)
    np.testing.assert_allclose(10 * np.log10(got / one_pole_band_energy(amp, tau)), 0,
                               atol=0.05)


@pytest.mark.parametrize("kind", ["white", "pink"])
@pytest.mark.parametrize("pre_s", [0.1, 0.5, 2.0])
def test_reliability_follows_the_true_snr(kind: str, pre_s: float) -> None:
    """Drops with a 0.1, 0.5 or 2 s pre-trigger and a 1 s quiet tail: per drop and per section,
    no band with a true SNR >= 20 dB is rejected and no band with a true SNR <= 5 dB accepted.
    (The former rule B·T_noise >= 2 rejected every band below 100 Hz at 0.1 s.)"""
    true = true_snr_db(kind)
    sa = analyze_recordings(drops(kind, pre_s, tail_s=1.0, seed=1), section="s")
    _check(sa.positions["rail"].reliable, true, "section")
    for r in sa.recordings:
        _check(r.snr["rail"].reliable, true, r.id)


def test_short_pretrigger_without_tail_says_why_and_how_long() -> None:
    """0.1 s pre-trigger and no tail: wherever the pooled noise estimate has ν ≥ 2 (from 5 Hz
    up) every band with a true SNR >= 20 dB is accepted (40–125 Hz included) and none <= 5 dB;
    the lowest bands, whose noise a 0.09 s stretch cannot resolve (ν < 2), are rejected with
    REASON_NOISE_SHORT and the pre-trigger that would bound them; recorded with 1.5× that
    length, they pass."""
    true = true_snr_db("white")
    nom = BANDS.nominal_hz
    pa = analyze_recordings(drops("white", 0.1, tail_s=0.0, seed=2), section="s"
                            ).positions["rail"]
    resolved = pa.snr.noise_dof >= 2
    assert np.all(resolved[nom >= 5])
    _check(pa.reliable, true, "section", bands=resolved)
    assert not np.any(pa.reliable & (true <= 5))
    assert np.all(pa.reliable[(nom >= 40) & (nom <= 125)])
    low = np.flatnonzero(~pa.reliable & (true >= 20))
    assert low.size and not np.any(resolved[low])
    assert all(pa.reasons[i] == REASON_NOISE_SHORT for i in low)
    req = pa.snr.required_pre_trigger_s[low]
    assert np.all(req > 0.1) and np.all(req < 2.0)
    # the weak high bands: the SNR itself is below 10 dB, no pre-trigger helps
    weak = np.flatnonzero(true <= 5)
    assert all(pa.reasons[i] == REASON_SNR_LOW for i in weak)
    assert np.all(np.isnan(pa.snr.required_pre_trigger_s[weak]))
    longer = analyze_recordings(drops("white", 1.5 * float(req.max()), tail_s=0.0, seed=3),
                                section="s").positions["rail"]
    assert np.all(longer.reliable[low])
    # the report's fields: same names as before plus the reason and the length, JSON-safe
    d = json.loads(json.dumps(
        analyze_recordings(drops("white", 0.1, tail_s=0.0, seed=2), section="s").to_dict(),
        allow_nan=False))["positions"]["rail"]
    assert {"snr_db", "reliable", "snr_threshold_db", "snr_low_db", "reliability_reason",
            "required_pre_trigger_s", "noise_dof"} <= set(d)
    assert d["reliability_reason"][int(low[0])] == REASON_NOISE_SHORT


def test_upper_factor_closed_form_and_coverage() -> None:
    """ν = 2: the band power is exponential, P(χ²₂ ≤ q) = 1 − exp(−q/2), so the 95 % factor is
    2/(−2·ln 0.95) = 19.50. Pooled white-noise estimates from 0.09 s stretches: the bound holds
    the true band power in 95 % (≥ 91 % over 400 trials) wherever ν ≥ 2, and the estimate is
    unbiased: its mean over the trials is within 3 standard errors ``√(2/ν)/√400`` of the truth
    wherever ν ≥ 1 (the mean removal would bias the bands near 1/T low without the gain)."""
    assert float(chi2_upper_factor(np.array(2.0))) == pytest.approx(-1 / np.log(0.95), rel=1e-9)
    assert float(chi2_upper_factor(np.array(1e6))) == pytest.approx(1.0, abs=0.01)
    rng = np.random.default_rng(4)
    n = 900
    true = 2 * SIGMA**2 / FS * BANDS.bandwidth_hz
    covered = np.zeros(len(BANDS))
    mean = np.zeros(len(BANDS))
    m = 400
    for _ in range(m):
        x = rng.normal(0.0, SIGMA, n)
        x -= x.mean()
        ns = noise_spectrum([band_energies_fft(x, fs_hz=FS, bands=BANDS)], [n / FS],
                            bands=BANDS)
        covered += ns.upper_m2_s4 >= true
        mean += ns.power_m2_s4 / true / m
    ok = ns.dof >= 2
    assert ok.sum() > 20
    assert np.all(covered[ok] / m >= 0.91)
    sel = ns.dof >= 1
    assert np.all(np.abs(mean[sel] - 1.0) <= 3 * np.sqrt(2 / ns.dof[sel] / m))


def test_mean_removal_gain_against_quadrature() -> None:
    """``1 − mean of sinc²(π f T)`` over the band, against scipy quadrature of the integrand."""
    for t in (0.09, 0.5, 2.0):
        g = mean_removal_gain(BANDS.lower_hz, BANDS.upper_hz, t)
        ref = [1 - integrate.quad(lambda f, t=t: np.sinc(f * t) ** 2, lo, hi, limit=500)[0]
               / (hi - lo) for lo, hi in zip(BANDS.lower_hz, BANDS.upper_hz, strict=True)]
        np.testing.assert_allclose(g, ref, atol=1e-9)


def test_a_ringing_tail_is_not_taken_for_noise() -> None:
    """A tail that still holds a 50 Hz tone (40 dB over the noise in its band) is left out of
    the bands it is loud in and used elsewhere; the pre-trigger decides there."""
    rng = np.random.default_rng(5)
    pre = rng.normal(0.0, SIGMA, 5000)
    tail = rng.normal(0.0, SIGMA, 10_000) + 10.0 * np.sin(2 * np.pi * 50.0 * np.arange(10_000)
                                                          / FS)
    e = [band_energies_fft(v - v.mean(), fs_hz=FS, bands=BANDS) for v in (pre, tail)]
    ns = noise_spectrum([e[0]], [0.5], bands=BANDS, tail_energy=[e[1]], tail_duration_s=[1.0])
    nom = BANDS.nominal_hz
    near = (nom >= 31.5) & (nom <= 80)
    assert np.all(ns.tail_dof[near] == 0) and np.all(ns.tail_dof[nom >= 500] > 0)
    true = 2 * SIGMA**2 / FS * BANDS.bandwidth_hz
    assert np.all(ns.power_m2_s4[near] < 5 * true[near])
    # the ν of the pre-trigger alone follows χ²: its 5 % quantile bounds the estimate's scatter
    assert np.all(ns.dof[near] > stats.chi2.ppf(0.05, 2.0))


def test_snr_and_bound_closed_form() -> None:
    """Pre-trigger energies equal to their expectation for a white density ``d`` give the
    pooled power ``d·B`` exactly; an event 1000× the noise in its window then has SNR 30 dB, and
    the bound is ``10·lg((1000 − q_ev·f)/f)`` (−inf where negative) with
    ``f = ν/χ²_{0.05}(ν)`` (noise) and ``q_ev = χ²_{0.95}(ν_ev)/ν_ev``, ``ν_ev = 2·B·1 s`` (the
    event window's own noise).
    A 0.5 s stretch for a 1 s window is flagged ``noise_scaled``."""
    from dropkit.dsp._quality import snr_bound

    d, t = 1e-6, 0.5
    g = mean_removal_gain(BANDS.lower_hz, BANDS.upper_hz, t)
    ns = noise_spectrum([d * BANDS.bandwidth_hz * t * g], [t], bands=BANDS)
    np.testing.assert_allclose(ns.power_m2_s4, d * BANDS.bandwidth_hz, rtol=1e-12)
    s = snr_bound(1000 * d * BANDS.bandwidth_hz, ns, event_duration_s=1.0)
    np.testing.assert_allclose(s.snr_db, 30.0, atol=1e-9)
    f = ns.dof / stats.chi2.ppf(0.05, ns.dof)
    nu_ev = 2 * BANDS.bandwidth_hz
    q_ev = stats.chi2.ppf(0.95, nu_ev) / nu_ev
    sig = 1000 - q_ev * f
    assert sig[0] < 0 and s.snr_low_db[0] == -np.inf  # 1 Hz: no signal bound at all
    np.testing.assert_allclose(s.snr_low_db[1:], 10 * np.log10(sig[1:] / f[1:]), atol=1e-9)
    assert s.noise_scaled and s.noise_duration_s == pytest.approx(0.5)
    assert s.reliable.tolist() == (s.snr_low_db >= 10).tolist()
