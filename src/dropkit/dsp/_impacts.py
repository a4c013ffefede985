"""Impact detection in a drop record and the first-peak table (Hou et al. §3.1, Table 2).

Detection (on the rail channel, or the channel with the best signal-to-noise ratio), on the
channel high-passed at 400 Hz (causal): an impact is a sharp broadband burst whose high-frequency
part dies within milliseconds, while the slow track modes ring for tens of ms.

1. Robust noise floor from the pre-trigger part: ``σ = 1.4826·MAD`` (median absolute deviation,
   consistent with the standard deviation of Gaussian noise) of the samples before the first
   coarse trigger; the baseline is their median. ``σ`` is floored at ``NOISE_FLOOR_REL`` of the
   detection signal's peak, so noiseless (simulated) records behave like a real DAQ.
2. Background ``b[n] = max |x[n−d−w+1 … n−d]|``: the largest excursion in a window of ``w``
   (:data:`DEFAULT_BACKGROUND_S`) ending one onset look-back ``d`` before the sample — the
   ringing (or noise) *just before* a rise, not the decaying memory of an earlier, larger impact.
3. Hysteresis trigger: armed, it fires at the first sample with ``|x| ≥ max(k_on·σ, rise·b[n])``:
   a new burst must rise above the noise *and* above the ringing of the previous one. It
   re-arms once the peak-hold envelope ``h[n] = max_k |x[n−k]|·exp(−k/(τ·fs))`` has fallen below
   ``max(k_off·σ, release·peak)`` of the current burst: the dead time is the burst's own
   duration (at least ``τ·ln(1/release)`` after its peak), not a fixed time.
4. Onset: the first sample within ``onset_lookback_s`` before the trigger with
   ``|x| > max(onset_k·σ, b + q·(peak − b))`` (``b`` the background at the trigger, ``peak`` the
   burst's largest ``|x|``, ``q`` = :data:`DEFAULT_ONSET_FRACTION`): the start of the rise. The
   term relative to the burst matters for realistic data: a linear-phase anti-alias filter (the
   decimation filter of a delta-sigma DAQ, and :mod:`dropkit.sim._daq`) rings *before* the true
   onset at a level of ~1e-5…1e-2 of the peak, so a threshold at a few noise σ alone would date
   the onset up to 3 ms early on clean records.
5. Grouping into impacts from the rail acceleration alone — release, free flight, chatter — as
   described in :mod:`dropkit.dsp._flights`: a burst less than ``min_resolved_flight_s`` after
   the current contact's release is no touch, a touch after a flight below ``min_flight_m`` is
   chatter within the current impact (``n_contacts``), a longer flight starts a new impact.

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

from dropkit.dsp._flights import TouchGroup, add_touch, contact_motion
from dropkit.dsp._settings import DEFAULT_TRIGGER_CHANNEL, ImpactSettings
from dropkit.errors import AnalysisError, DropkitError
from dropkit.recording import Recording
from dropkit.units import STANDARD_GRAVITY_M_S2

#: lowest noise floor relative to the detection signal's peak (−60 dB, the usable dynamic range
#: of an accelerometer chain sized for the impact): noiseless simulated records then trigger on
#: the burst, not on the anti-alias filter's pre-ringing (≤ 1e-2 of the peak) or rounding residue
NOISE_FLOOR_REL: float = 1e-3
#: MAD → standard deviation for Gaussian noise (1/Φ⁻¹(3/4))
MAD_TO_SIGMA: float = 1.4826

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

    Examples
    --------
    >>> from dropkit.dsp import ImpactPeak
    >>> pk = ImpactPeak("rail_acc", "rail", peak_m_s2=-2960.0, abs_peak_m_s2=2960.0, time_s=0.2015)
    >>> pk.to_dict()["abs_peak_m_s2"], pk.clipped
    (2960.0, False)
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
    """One impact: a wheel–rail contact, with the chatter touches that follow it within it.

    Attributes
    ----------
    number : int
        1 for the first impact, 2 for the first bounce, …
    onset_s, trigger_s : float
        Onset (start of the rise) and trigger time, s from the recording's first sample.
    peaks : mapping position → ImpactPeak
        First peak per position (first acceleration channel at each position).
    release_s : float or None
        Estimated end of the impact's last contact (the wheel leaves the rail), s; None if the
        wheel is still on the rail at the record end.
    n_contacts : int
        Touches grouped into the impact (1 + chatter touches after flights below
        ``min_flight_m``).
    contact_onsets_s : tuple of float
        Onset of each of those touches, s.
    flight_before_m : float or None
        Estimated height of the flight that precedes the impact (max wheel rise above the
        rail), m; None for the first impact.

    Examples
    --------
    The first impact of the synthetic drop (rail amplitude 2960 m/s² at 0.2 s) and the first
    bounce, after a flight of about 8 mm:

    >>> from dropkit.dsp import detect_impacts, synthetic_drop
    >>> first, bounce = detect_impacts(synthetic_drop()).impacts[:2]
    >>> first.number, round(first.onset_s, 3), round(first.peaks["rail"].abs_peak_m_s2)
    (1, 0.2, 2961)
    >>> bounce.number, round(bounce.onset_s, 3), round(bounce.flight_before_m * 1000, 1)
    (2, 0.287, 7.8)
    """

    number: int
    onset_s: float
    trigger_s: float
    peaks: Mapping[str, ImpactPeak]
    release_s: float | None = None
    n_contacts: int = 1
    contact_onsets_s: tuple[float, ...] = ()
    flight_before_m: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "number": self.number,
            "onset_s": self.onset_s,
            "trigger_s": self.trigger_s,
            "peaks": {p: v.peak_m_s2 for p, v in self.peaks.items()},
            "abs_peaks": {p: v.abs_peak_m_s2 for p, v in self.peaks.items()},
            "peak_times_s": {p: v.time_s for p, v in self.peaks.items()},
            "clipped": sorted(p for p, v in self.peaks.items() if v.clipped),
            "release_s": self.release_s,
            "n_contacts": self.n_contacts,
            "contact_onsets_s": list(self.contact_onsets_s),
            "flight_before_m": self.flight_before_m,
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
        Robust noise standard deviation (as measured, of the high-passed detection signal) and
        baseline of the pre-trigger, m/s².
    threshold_on_m_s2, threshold_off_m_s2 : float
        ``k_on·σ`` and ``k_off·σ``, m/s², with ``σ`` floored at ``NOISE_FLOOR_REL`` of the peak.
    fs_hz : float
        Sample rate of the recording, Hz.
    settings : mapping
        The detector's parameters as used (with the ``grouping`` it applied).

    Examples
    --------
    >>> from dropkit.dsp import detect_impacts, synthetic_drop
    >>> imp = detect_impacts(synthetic_drop())
    >>> len(imp), imp.trigger_channel, imp.onsets_s.round(3)
    (4, 'rail_acc', array([0.2  , 0.287, 0.345, 0.385]))

    Both thresholds are ``k_on = 8`` and ``k_off = 3`` times one ``σ`` (here the floor,
    1e-3 of the detection signal's peak, above the 0.49 m/s² measured):

    >>> round(imp.noise_sigma_m_s2, 2), round(imp.threshold_on_m_s2 / imp.threshold_off_m_s2, 3)
    (0.49, 2.667)
    """

    impacts: tuple[Impact, ...]
    trigger_channel: str
    noise_sigma_m_s2: float
    baseline_m_s2: float
    threshold_on_m_s2: float
    threshold_off_m_s2: float
    fs_hz: float
    settings: Mapping[str, Any] = field(default_factory=dict)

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
    channel: str = DEFAULT_TRIGGER_CHANNEL,
    settings: ImpactSettings | None = None,
    **changes: Any,
) -> Impacts:
    """Find every wheel impact (first impact and bounces) in a drop record.

    Parameters
    ----------
    rec : Recording
        A drop record (accelerations in m/s²; only the trigger channel is used for detection).
    channel : str
        Trigger channel name or position (default ``"rail"``), or ``"best"`` for the acceleration
        channel with the highest peak-to-noise ratio. Grouping (module docstring, step 5) uses
        the trigger channel if it is on the rail, else the recording's first rail acceleration
        channel; without one every burst is an impact (``settings["grouping"]`` says which).
    settings : ImpactSettings, optional
        The detector's parameters (default ``ImpactSettings()``).
    **changes
        Fields of :class:`~dropkit.dsp._settings.ImpactSettings` to change (``k_on=6.0``, …).

    Returns
    -------
    Impacts
        Raises :class:`~dropkit.errors.AnalysisError` if there is no usable pre-trigger.

    Examples
    --------
    The synthetic drop has impacts at 0.2, 0.287, 0.345 and 0.385 s with rail amplitudes
    2960, 1644, 800 and 400 m/s² (plus 0.5 m/s² of noise):

    >>> from dropkit.dsp import detect_impacts, synthetic_drop
    >>> imp = detect_impacts(synthetic_drop())
    >>> imp.onsets_s.round(3)
    array([0.2  , 0.287, 0.345, 0.385])
    >>> [round(i.peaks["rail"].abs_peak_m_s2) for i in imp.impacts]
    [2961, 1642, 811, 452]
    >>> len(detect_impacts(synthetic_drop(), channel="sleeper", k_on=6.0))
    4
    """
    cfg = (settings or ImpactSettings()).replace(**changes)
    fs = rec.fs_hz
    row = select_trigger_channel(rec, channel)
    raw = rec.data[row]
    if raw.size < 16:
        raise AnalysisError(f"recording too short for impact detection ({raw.size} samples)")
    # detection signal: the impact's sharp, quickly decaying high-frequency burst; slow track
    # modes cannot re-trigger. The high-pass is causal, but the data need not be: a linear-phase
    # DAQ filter rings before the true onset (handled by the onset level, module docstring)
    detect = raw - np.median(raw)
    if cfg.trigger_highpass_hz is not None and cfg.trigger_highpass_hz < 0.4 * fs:
        detect = butterworth_highpass(detect, fc_hz=cfg.trigger_highpass_hz, fs_hz=fs)
    if cfg.noise_s is not None:
        n_pre = max(int(round(cfg.noise_s * fs)), 8)
    else:
        # pass 1: coarse floor from the whole record, first crossing of k_on·σ
        coarse_median, coarse_sigma = robust_noise(detect)
        over = np.flatnonzero(np.abs(detect - coarse_median)
                              >= cfg.k_on * max(coarse_sigma, 1e-300))
        first = int(over[0]) if over.size else raw.size
        n_pre = max(first - int(round(cfg.onset_lookback_s * fs)) - 1, 0)
        if n_pre < 8:
            raise AnalysisError(
                f"channel {rec.channels[row].name!r}: no pre-trigger before the first impact "
                f"(first crossing at sample {first}); record the drop with a pre-trigger"
            )
    baseline = float(np.median(raw[:n_pre]))
    detect_baseline, sigma_measured = robust_noise(detect[:n_pre])
    # noiseless (simulated) records: the thresholds use a floor at NOISE_FLOOR_REL of the peak
    sigma = max(sigma_measured,
                NOISE_FLOOR_REL * float(np.max(np.abs(detect - detect_baseline))),
                float(np.finfo(float).tiny))
    excursion = np.abs(detect - detect_baseline)
    on_abs, off_abs = cfg.k_on * sigma, cfg.k_off * sigma
    envelope = _peak_hold(excursion, cfg.hold_tau_s * fs)
    lookback = max(int(math.ceil(cfg.onset_lookback_s * fs)), 1)
    peak_window = int(round(cfg.peak_window_s * fs))
    # background: largest excursion in a window ending one look-back before each sample
    bg_win = running_max(excursion, max(int(round(cfg.background_s * fs)), 1))
    background = np.concatenate([np.zeros(min(lookback, excursion.size)),
                                 bg_win[:-lookback]])[:excursion.size]
    candidates = np.flatnonzero((excursion >= on_abs) & (excursion >= cfg.rise * background))
    groups: list[TouchGroup] = []
    rail_motion: np.ndarray | None = None
    rail = _rail_row(rec, row)
    min_resolved = int(round(cfg.min_resolved_flight_s * fs))
    armed_from = 0
    for trigger in candidates:
        trigger = int(trigger)
        if trigger < armed_from:
            continue
        stop = min(trigger + peak_window + 1, excursion.size)
        top = trigger + int(np.argmax(excursion[trigger:stop]))
        peak = float(excursion[top])
        # onset: first sample of the rise above the noise and q of the burst over its background
        search_from = max(trigger - lookback, 0)
        bg_here = float(background[trigger])
        level = max(cfg.onset_k * sigma, bg_here + cfg.onset_fraction * (peak - bg_here))
        above = np.flatnonzero(excursion[search_from:trigger + 1] > level)
        onset = search_from + int(above[0]) if above.size else trigger
        if rail_motion is None and rail is not None:
            rail_raw = rec.data[rail]
            rail_motion = contact_motion(rail_raw - float(np.median(rail_raw[:n_pre])), fs,
                                         cfg.contact_lowpass_hz, onset, peak_window)
        if not add_touch(groups, trigger, onset, rail_motion, fs=fs, peak_window=peak_window,
                         min_flight_m=cfg.min_flight_m, min_resolved=min_resolved,
                         gravity_m_s2=STANDARD_GRAVITY_M_S2):
            # no touch (a release or ringing in contact): no dead time beyond its own rise, so
            # a touch right after it is still seen (it must rise above it: background)
            armed_from = trigger + lookback
            continue
        # dead time = the burst's own duration: re-arm once the envelope, from the burst's
        # peak on, fell below the release level
        below = np.flatnonzero(envelope[top:] < max(off_abs, cfg.release * peak))
        armed_from = top + int(below[0]) if below.size else excursion.size
    settings_used = {k: v for k, v in cfg.to_dict().items() if k != "noise_s"}
    return Impacts(
        impacts=_impacts_of(rec, groups, trigger_row=row, trigger_baseline=baseline,
                            lookback=lookback, peak_window=peak_window),
        trigger_channel=rec.channels[row].name,
        noise_sigma_m_s2=sigma_measured,
        baseline_m_s2=baseline,
        threshold_on_m_s2=on_abs,
        threshold_off_m_s2=off_abs,
        fs_hz=fs,
        settings={**settings_used, "grouping": "burst" if rail is None else "flight"},
    )


def _impacts_of(rec: Recording, groups: Sequence[TouchGroup], *, trigger_row: int,
                trigger_baseline: float, lookback: int, peak_window: int) -> tuple[Impact, ...]:
    """One :class:`Impact` per touch group: its times and each position's peak from its onset
    to the next group's (≤ ``peak_window`` samples) less the channel's pre-onset median."""
    fs, impacts = rec.fs_hz, []
    for index, group in enumerate(groups):
        onset = group.touches[0]
        end = min(onset + peak_window + 1, rec.n_samples)
        if index + 1 < len(groups):
            end = min(end, groups[index + 1].touches[0])
        peaks: dict[str, ImpactPeak] = {}
        for ch_row in _accel_channels(rec):
            ch = rec.channels[ch_row]
            if ch.position in peaks:
                continue
            base = trigger_baseline if ch_row == trigger_row else float(
                np.median(rec.data[ch_row, : max(onset - lookback, 1)]))
            seg = rec.data[ch_row, onset:end] - base
            at = int(np.argmax(np.abs(seg)))
            value = float(seg[at])
            peaks[ch.position] = ImpactPeak(channel=ch.name, position=ch.position,
                                            peak_m_s2=value, abs_peak_m_s2=abs(value),
                                            time_s=(onset + at) / fs, clipped=ch.clipped)
        impacts.append(Impact(
            number=index + 1, onset_s=onset / fs, trigger_s=group.trigger / fs, peaks=peaks,
            release_s=None if group.release is None else group.release / fs,
            n_contacts=len(group.touches), contact_onsets_s=tuple(t / fs for t in group.touches),
            flight_before_m=group.flight_before_m))
    return tuple(impacts)


def _rail_row(rec: Recording, trigger_row: int) -> int | None:
    """Row whose motion the wheel follows: the trigger channel if it is on the rail, else the
    first rail acceleration channel, else None (no grouping by flight)."""
    rows = [r for r in _accel_channels(rec) if rec.channels[r].position == "rail"]
    if trigger_row in rows:
        return trigger_row
    return rows[0] if rows else None


# -- Table 2 ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class PeakRow:
    """First peaks of the first and second impact at one position (Hou et al. Table 2).

    Attributes
    ----------
    position : str
    first_m_s2, second_m_s2 : float
        Means of ``|peak|`` of the first and the second impact over the drops that have it,
        m/s² (``second_m_s2`` None when no drop bounced).
    ratio : float or None
        ``first/second`` (larger = better reduction, Hou et al. §3.1).
    n_drops : int
        Drops with a first impact at this position.
    per_drop_first_m_s2, per_drop_second_m_s2 : tuple of float
        The per-drop peaks, m/s² (None where a drop has no second impact).
    clipped : bool
        A first peak came from a clipped channel (a lower bound).

    Examples
    --------
    >>> from dropkit.dsp import detect_impacts, peak_table, synthetic_drop
    >>> row = peak_table([detect_impacts(synthetic_drop())]).rows["rail"]
    >>> row.n_drops, round(row.first_m_s2), round(row.second_m_s2), round(row.ratio, 2)
    (1, 2961, 1642, 1.8)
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
    """Table 2 of Hou et al. for one section: rows per position.

    Attributes
    ----------
    rows : mapping position → PeakRow
        In the order the positions appear in the first impacts.

    Examples
    --------
    >>> from dropkit.dsp import PeakTable, PeakRow
    >>> row = PeakRow("rail", 2960.0, 1644.0, 2960.0 / 1644.0, 1, (2960.0,), (1644.0,), False)
    >>> round(PeakTable({"rail": row}).to_dict()["rail"]["ratio"], 3)
    1.8
    """

    rows: Mapping[str, PeakRow]

    def to_dict(self) -> dict[str, Any]:
        return {p: r.to_dict() for p, r in self.rows.items()}


def peak_table(impacts: Sequence[Impacts]) -> PeakTable:
    """First peak of the 1st and 2nd impact and their ratio per position, over drops.

    Parameters
    ----------
    impacts : sequence of Impacts
        The impacts of each drop of a section (:func:`detect_impacts`).

    Returns
    -------
    PeakTable
        One :class:`PeakRow` per position: mean ``|peak|`` of the first and second impact,
        m/s², and their ratio (Hou et al. Table 2).

    Examples
    --------
    Two synthetic drops (noise seeds 0 and 1) of rail amplitudes 2960 and 1644 m/s²:

    >>> from dropkit.dsp import detect_impacts, peak_table, synthetic_drop
    >>> drops = [detect_impacts(synthetic_drop(seed=s, drop=s + 1)) for s in (0, 1)]
    >>> table = peak_table(drops)
    >>> list(table.rows), table.rows["rail"].n_drops
    (['rail', 'sleeper', 'ballast'], 2)
    >>> round(table.rows["rail"].first_m_s2), round(table.rows["rail"].ratio, 2)
    (2960, 1.8)
    """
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
