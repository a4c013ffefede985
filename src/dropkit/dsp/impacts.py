"""Impact detection in a drop record and the first-peak table (Hou et al. §3.1, Table 2).

Detection (on the rail channel, or the channel with the best signal-to-noise ratio), on the
channel high-passed at 400 Hz (causal): an impact is a sharp broadband burst whose high-frequency
part dies within milliseconds, while the slow track modes ring for tens of ms.

1. Robust noise floor from the pre-trigger part: ``σ = 1.4826·MAD`` (median absolute deviation,
   consistent with the standard deviation of Gaussian noise) of the samples before the first
   coarse trigger; the baseline is their median.
2. A peak-hold envelope ``h[n] = max_k |x[n−k]|·exp(−k/(τ·fs))`` follows the decay of the ringing.
3. Hysteresis trigger: armed, it fires at the first sample with
   ``|x| ≥ max(k_on·σ, rise·h[n−d])``, ``d`` = the onset look-back: a new impact must rise above
   the noise *and* well above the ringing of the previous one as it was just before the rise.
   It re-arms only after ``min_separation_s`` and once ``h`` has fallen below
   ``max(k_off·σ, release·peak)`` of the current impact — so one impact never triggers twice.
4. Onset: the first sample within ``onset_lookback_s`` before the trigger that rises above
   ``max(onset_k·σ, h[n−d])`` (the noise or the ringing background): the start of the rise.

Per impact and channel: the first peak — the sample of largest ``|x|`` within
``peak_window_s`` after the onset (never past the next onset) — signed and absolute, with its time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import fft as sfft

from dropkit.errors import AnalysisError, DropkitError
from dropkit.recording import Recording

#: high-pass corner of the detection signal (4th-order Butterworth: −71 dB at 51.7 Hz, −34 dB at
#: 149.3 Hz, the track resonances of Hou et al. Fig. 5), below the pinned–pinned mode (1570.8 Hz)
DEFAULT_TRIGGER_HIGHPASS_HZ: float = 400.0
#: lowest noise floor relative to the detection signal's peak (−120 dB): noiseless simulated
#: records then trigger at a meaningful level instead of on rounding residue
NOISE_FLOOR_REL: float = 1e-6
#: MAD → standard deviation for Gaussian noise (1/Φ⁻¹(3/4))
MAD_TO_SIGMA: float = 1.4826
#: trigger level in noise standard deviations (8σ: ~1e-15 false alarms per Gaussian sample)
DEFAULT_K_ON: float = 8.0
#: release level in noise standard deviations
DEFAULT_K_OFF: float = 3.0
#: a new impact must exceed the decaying envelope of the previous one by this factor (+8 dB)
DEFAULT_RISE: float = 2.5
#: re-arm once the envelope fell below this fraction of the current impact's peak (−6 dB), and
#: not before the dead time: bounces 29 ms apart (the last bounce of a 25 mm drop without mat)
#: are still resolved
DEFAULT_RELEASE: float = 0.5
#: peak-hold decay time constant, s: long against the half period of the modes the 400 Hz
#: 4th-order high-pass leaves visible (≥ 150 Hz → ≤ 3.3 ms), short against the bounce interval
#: (≥ 29 ms)
DEFAULT_HOLD_TAU_S: float = 0.01
#: shortest time between two impacts, s: a wheel bounce of h ≥ 0.5 mm lasts 2·√(2h/g) ≥ 20 ms
DEFAULT_MIN_SEPARATION_S: float = 0.02
#: first-peak search window after an onset, s: twice a quarter period of the lowest track
#: resonance (≈ 50 Hz, Hou et al. Fig. 5)
DEFAULT_PEAK_WINDOW_S: float = 0.01
#: the onset is the first sample above ``onset_k·σ`` and the background (5σ: a Gaussian noise
#: sample exceeds it with probability 6e-7, so noise never fakes an early onset)
DEFAULT_ONSET_K: float = 5.0
#: how far back from the trigger sample the onset is searched, and how long before a sample the
#: background envelope is taken, s (an impact's rise takes ≲ 1–2 ms; Hou et al. Fig. 9)
DEFAULT_ONSET_LOOKBACK_S: float = 0.003


@dataclass(frozen=True)
class ImpactPeak:
    """First peak of one impact on one channel.

    Attributes
    ----------
    channel, position : str
    peak_m_s2 : float
        Signed value at the peak, m/s².
    abs_peak_m_s2 : float
        ``|peak_m_s2|``, m/s².
    time_s : float
        Time of the peak from the recording's first sample, s.
    clipped : bool
        The channel is flagged as clipped: the peak is a lower bound.
    """

    channel: str
    position: str
    peak_m_s2: float
    abs_peak_m_s2: float
    time_s: float
    clipped: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {
            "channel": self.channel, "position": self.position, "peak_m_s2": self.peak_m_s2,
            "abs_peak_m_s2": self.abs_peak_m_s2, "time_s": self.time_s, "clipped": self.clipped,
        }


@dataclass(frozen=True)
class Impact:
    """One wheel–rail contact episode.

    Attributes
    ----------
    number : int
        1 for the first impact, 2 for the first bounce, …
    onset_s, trigger_s : float
        Onset (start of the rise) and trigger time, s from the recording's first sample.
    peaks : mapping position → ImpactPeak
        First peak per position (first acceleration channel at each position).
    """

    number: int
    onset_s: float
    trigger_s: float
    peaks: Mapping[str, ImpactPeak]

    def to_dict(self) -> dict[str, Any]:
        return {
            "number": self.number,
            "onset_s": self.onset_s,
            "trigger_s": self.trigger_s,
            "peaks": {p: v.peak_m_s2 for p, v in self.peaks.items()},
            "abs_peaks": {p: v.abs_peak_m_s2 for p, v in self.peaks.items()},
            "peak_times_s": {p: v.time_s for p, v in self.peaks.items()},
            "clipped": sorted(p for p, v in self.peaks.items() if v.clipped),
        }


@dataclass(frozen=True)
class Impacts:
    """All impacts found in one recording and how they were found.

    Attributes
    ----------
    impacts : tuple of Impact
    trigger_channel : str
        Channel the trigger ran on.
    noise_sigma_m_s2, baseline_m_s2 : float
        Robust noise standard deviation and baseline of the pre-trigger, m/s².
    threshold_on_m_s2, threshold_off_m_s2 : float
        ``k_on·σ`` and ``k_off·σ``, m/s².
    fs_hz : float
    """

    impacts: tuple[Impact, ...]
    trigger_channel: str
    noise_sigma_m_s2: float
    baseline_m_s2: float
    threshold_on_m_s2: float
    threshold_off_m_s2: float
    fs_hz: float
    settings: Mapping[str, float] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.impacts)

    @property
    def onsets_s(self) -> np.ndarray:
        return np.array([i.onset_s for i in self.impacts])

    @property
    def first_onset_s(self) -> float:
        if not self.impacts:
            raise AnalysisError(f"no impact found on channel {self.trigger_channel!r}")
        return self.impacts[0].onset_s

    def to_dict(self) -> dict[str, Any]:
        return {
            "trigger_channel": self.trigger_channel,
            "noise_sigma_m_s2": self.noise_sigma_m_s2,
            "baseline_m_s2": self.baseline_m_s2,
            "threshold_on_m_s2": self.threshold_on_m_s2,
            "threshold_off_m_s2": self.threshold_off_m_s2,
            "n_impacts": len(self.impacts),
            "impacts": [i.to_dict() for i in self.impacts],
            "settings": dict(self.settings),
        }


def robust_noise(x: np.ndarray) -> tuple[float, float]:
    """Median and ``1.4826·MAD`` of ``x`` (baseline and noise standard deviation)."""
    med = float(np.median(x))
    return med, float(MAD_TO_SIGMA * np.median(np.abs(x - med)))


def running_max(x: np.ndarray, w: int) -> np.ndarray:
    """Causal running maximum ``max(x[n−w+1 … n])`` in O(n) (van Herk / Gil–Werman blocks);
    before the start the window is truncated."""
    n = x.size
    w = max(int(w), 1)
    nb = -(-n // w)
    pad = np.full(nb * w, -np.inf)
    pad[:n] = x
    blocks = pad.reshape(nb, w)
    fwd = np.maximum.accumulate(blocks, axis=1).ravel()  # max from block start to i
    bwd = np.maximum.accumulate(blocks[:, ::-1], axis=1)[:, ::-1].ravel()  # i to block end
    out = np.empty(n)
    head = min(w - 1, n)
    out[:head] = np.maximum.accumulate(x[:head])
    i = np.arange(head, n)
    out[head:] = np.maximum(bwd[i - w + 1], fwd[i])
    return out


def _peak_hold(a: np.ndarray, tau_samples: float) -> np.ndarray:
    """``h[n] = max_k a[n−k]·exp(−k/τ)`` over a causal window of 8τ (vectorized in log space)."""
    n = np.arange(a.size)
    la = np.log(np.maximum(a, 1e-300)) + n / tau_samples
    m = running_max(la, max(int(8 * tau_samples), 1))
    return np.exp(m - n / tau_samples)


def butterworth_highpass(x: np.ndarray, *, fc_hz: float, fs_hz: float, order: int = 4
                         ) -> np.ndarray:
    """Causal digital Butterworth high-pass (bilinear transform, pre-warped corner) of ``x``.

    Applied as the exact frequency response ``H(e^{jω}) = 1/Π_k(Ω_c/(jΩ) − p_k)`` with
    ``Ω = 2·fs·tan(ω/2)`` and the normalised Butterworth poles ``p_k`` on a zero-padded FFT grid:
    the same output as running the IIR filter (its impulse response, ≈ 1 ms long at 400 Hz, is
    far shorter than the :data:`_HP_PAD` samples of padding, so nothing wraps around).
    """
    n = x.size
    m = int(sfft.next_fast_len(n + _HP_PAD, real=True))
    f = sfft.rfftfreq(m, 1.0 / fs_hz)
    om = 2.0 * fs_hz * np.tan(np.pi * np.minimum(f, fs_hz / 2.0 * (1 - 1e-12)) / fs_hz)
    om_c = 2.0 * fs_hz * np.tan(np.pi * fc_hz / fs_hz)
    k = np.arange(1, order + 1)
    poles = np.exp(1j * np.pi * (2 * k + order - 1) / (2 * order))
    with np.errstate(divide="ignore", invalid="ignore"):
        u = om_c / (1j * om)
        den = np.prod(u[:, None] - poles[None, :], axis=1)
        h = np.where(om > 0, 1.0 / den, 0.0)
    return sfft.irfft(sfft.rfft(x, m) * h, m)[:n]


#: zero padding of the FFT-applied high-pass, samples (≫ its impulse response)
_HP_PAD = 4096


def _accel_channels(rec: Recording) -> list[int]:
    return [i for i, c in enumerate(rec.channels) if c.quantity == "acceleration"]


def _channel_snr(x: np.ndarray) -> float:
    med, sig = robust_noise(x)
    return float(np.max(np.abs(x - med)) / max(sig, 1e-300))


def select_trigger_channel(rec: Recording, channel: str) -> int:
    """Row of the trigger channel: a name or position, or ``"best"`` (highest peak/σ ratio)."""
    if channel == "best":
        rows = _accel_channels(rec)
        if not rows:
            raise AnalysisError("recording has no acceleration channel to trigger on")
        return max(rows, key=lambda i: _channel_snr(rec.data[i]))
    try:
        return rec.index(channel)
    except DropkitError as exc:
        raise AnalysisError(f"no trigger channel: {exc}") from None


def detect_impacts(
    rec: Recording,
    *,
    channel: str = "rail",
    k_on: float = DEFAULT_K_ON,
    k_off: float = DEFAULT_K_OFF,
    rise: float = DEFAULT_RISE,
    release: float = DEFAULT_RELEASE,
    hold_tau_s: float = DEFAULT_HOLD_TAU_S,
    min_separation_s: float = DEFAULT_MIN_SEPARATION_S,
    peak_window_s: float = DEFAULT_PEAK_WINDOW_S,
    onset_lookback_s: float = DEFAULT_ONSET_LOOKBACK_S,
    onset_k: float = DEFAULT_ONSET_K,
    trigger_highpass_hz: float | None = DEFAULT_TRIGGER_HIGHPASS_HZ,
    noise_s: float | None = None,
) -> Impacts:
    """Find every wheel impact (first impact and bounces) in a drop record.

    Parameters
    ----------
    rec : Recording
        A drop record (accelerations in m/s²).
    channel : str
        Trigger channel name or position (default ``"rail"``), or ``"best"`` for the acceleration
        channel with the highest peak-to-noise ratio.
    k_on, k_off : float
        Trigger and release levels in noise standard deviations.
    rise, release : float
        Relative levels of the hysteresis (see module docstring).
    hold_tau_s, min_separation_s, peak_window_s, onset_lookback_s : float
        Envelope decay, dead time, first-peak window and onset look-back, s.
    onset_k : float
        Onset level in noise standard deviations.
    trigger_highpass_hz : float or None
        Corner of the causal 4th-order Butterworth high-pass applied to the trigger channel
        before detection (``None``: detect on the raw signal). Peaks are always taken from the
        raw signals.
    noise_s : float, optional
        Take the noise floor from the first ``noise_s`` seconds; default: from everything before
        the first coarse trigger (two passes).

    Returns
    -------
    Impacts
        Raises :class:`~dropkit.errors.AnalysisError` if there is no usable pre-trigger.
    """
    fs = rec.fs_hz
    row = select_trigger_channel(rec, channel)
    x = rec.data[row]
    if x.size < 16:
        raise AnalysisError(f"recording too short for impact detection ({x.size} samples)")
    # detection signal: the impact's sharp, quickly decaying high-frequency burst (causal
    # high-pass, so nothing precedes the true onset); slow track modes cannot re-trigger
    d = x - np.median(x)
    if trigger_highpass_hz is not None and trigger_highpass_hz < 0.4 * fs:
        d = butterworth_highpass(d, fc_hz=trigger_highpass_hz, fs_hz=fs)
    if noise_s is not None:
        n_pre = max(int(round(noise_s * fs)), 8)
    else:
        # pass 1: coarse floor from the whole record, first crossing of k_on·σ
        med0, sig0 = robust_noise(d)
        over = np.flatnonzero(np.abs(d - med0) >= k_on * max(sig0, 1e-300))
        first = int(over[0]) if over.size else x.size
        n_pre = max(first - int(round(onset_lookback_s * fs)) - 1, 0)
        if n_pre < 8:
            raise AnalysisError(
                f"channel {rec.channels[row].name!r}: no pre-trigger before the first impact "
                f"(first crossing at sample {first}); record the drop with a pre-trigger"
            )
    baseline = float(np.median(x[:n_pre]))
    d_base, sigma = robust_noise(d[:n_pre])
    # noiseless (simulated) records: a floor at the dynamic range of a 24-bit-class DAQ
    sigma = max(sigma, NOISE_FLOOR_REL * float(np.max(np.abs(d - d_base))),
                float(np.finfo(float).tiny))
    a = np.abs(d - d_base)
    on_abs, off_abs = k_on * sigma, k_off * sigma
    h = _peak_hold(a, hold_tau_s * fs)
    sep = int(math.ceil(min_separation_s * fs))
    look = max(int(math.ceil(onset_lookback_s * fs)), 1)
    # background envelope one look-back before each sample (before any rise of a new impact)
    h_bg = np.concatenate([np.zeros(look), h[:-look]])
    candidates = np.flatnonzero((a >= on_abs) & (a >= rise * h_bg))
    triggers: list[int] = []
    armed_from = 0
    for c in candidates:
        c = int(c)
        if c < armed_from:
            continue
        triggers.append(c)
        # re-arm after the dead time, once the envelope fell below the release level
        pk_end = min(c + int(round(peak_window_s * fs)) + 1, a.size)
        peak = float(a[c:pk_end].max())
        level = max(off_abs, release * peak)
        start = c + sep
        below = np.flatnonzero(h[start:] < level)
        armed_from = start + int(below[0]) if below.size else a.size
    onsets = []
    for c in triggers:
        lo = max(c - look, 0)
        above = np.flatnonzero(a[lo:c + 1] > max(onset_k * sigma, float(h_bg[c])))
        onsets.append(lo + int(above[0]) if above.size else c)
    impacts = []
    pw = int(round(peak_window_s * fs))
    rows = _accel_channels(rec)
    for k, (c, o) in enumerate(zip(triggers, onsets, strict=True)):
        end = min(o + pw + 1, rec.n_samples)
        if k + 1 < len(onsets):
            end = min(end, onsets[k + 1])
        peaks: dict[str, ImpactPeak] = {}
        for r in rows:
            ch = rec.channels[r]
            if ch.position in peaks:
                continue
            seg = rec.data[r, o:end] - (baseline if r == row else float(np.median(
                rec.data[r, : max(o - look, 1)])))
            j = int(np.argmax(np.abs(seg)))
            val = float(seg[j])
            peaks[ch.position] = ImpactPeak(channel=ch.name, position=ch.position,
                                            peak_m_s2=val, abs_peak_m_s2=abs(val),
                                            time_s=(o + j) / fs, clipped=ch.clipped)
        impacts.append(Impact(number=k + 1, onset_s=o / fs, trigger_s=c / fs, peaks=peaks))
    return Impacts(
        impacts=tuple(impacts),
        trigger_channel=rec.channels[row].name,
        noise_sigma_m_s2=sigma,
        baseline_m_s2=baseline,
        threshold_on_m_s2=on_abs,
        threshold_off_m_s2=off_abs,
        fs_hz=fs,
        settings={"k_on": k_on, "k_off": k_off, "rise": rise, "release": release,
                  "hold_tau_s": hold_tau_s, "min_separation_s": min_separation_s,
                  "peak_window_s": peak_window_s, "onset_lookback_s": onset_lookback_s,
                  "onset_k": onset_k, "trigger_highpass_hz": trigger_highpass_hz},
    )


# -- Table 2 ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class PeakRow:
    """First peaks of the first and second impact at one position (Hou et al. Table 2).

    ``first_m_s2`` / ``second_m_s2`` are means of ``|peak|`` over the drops that have the impact,
    m/s²; ``ratio = first/second`` (larger = better reduction, Hou et al. §3.1).
    """

    position: str
    first_m_s2: float
    second_m_s2: float | None
    ratio: float | None
    n_drops: int
    per_drop_first_m_s2: tuple[float, ...]
    per_drop_second_m_s2: tuple[float | None, ...]
    clipped: bool

    def to_dict(self) -> dict[str, Any]:
        return {
            "position": self.position, "first_m_s2": self.first_m_s2,
            "second_m_s2": self.second_m_s2, "ratio": self.ratio, "n_drops": self.n_drops,
            "per_drop_first_m_s2": list(self.per_drop_first_m_s2),
            "per_drop_second_m_s2": list(self.per_drop_second_m_s2), "clipped": self.clipped,
        }


@dataclass(frozen=True)
class PeakTable:
    """Table 2 of Hou et al. for one section: rows per position."""

    rows: Mapping[str, PeakRow]

    def to_dict(self) -> dict[str, Any]:
        return {p: r.to_dict() for p, r in self.rows.items()}


def peak_table(impacts: Sequence[Impacts]) -> PeakTable:
    """First peak of the 1st and 2nd impact and their ratio per position, over drops."""
    positions: list[str] = []
    for imp in impacts:
        for i in imp.impacts[:1]:
            positions.extend(p for p in i.peaks if p not in positions)
    rows = {}
    for p in positions:
        first, second, clipped = [], [], False
        for imp in impacts:
            if not imp.impacts or p not in imp.impacts[0].peaks:
                continue
            pk1 = imp.impacts[0].peaks[p]
            first.append(pk1.abs_peak_m_s2)
            clipped |= pk1.clipped
            if len(imp.impacts) > 1 and p in imp.impacts[1].peaks:
                second.append(imp.impacts[1].peaks[p].abs_peak_m_s2)
            else:
                second.append(None)
        f_mean = float(np.mean(first))
        s_vals = [s for s in second if s is not None]
        s_mean = float(np.mean(s_vals)) if s_vals else None
        ratio = f_mean / s_mean if s_mean else None
        rows[p] = PeakRow(position=p, first_m_s2=f_mean, second_m_s2=s_mean, ratio=ratio,
                          n_drops=len(first), per_drop_first_m_s2=tuple(first),
                          per_drop_second_m_s2=tuple(second), clipped=clipped)
    return PeakTable(rows=rows)
