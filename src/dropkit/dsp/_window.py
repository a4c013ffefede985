"""The event window used for spectra, and the equal-length noise window for SNR.

Every compared recording is cut with the *same* :class:`WindowSpec` — a fixed pre-trigger before
the first onset and a fixed length — so windows of unequal length (which bias an insertion loss by
``10·lg`` of the length ratio) cannot occur: :func:`event_window` always returns
``round(length_s·fs)`` samples, zero-padding (and flagging ``"padded"``) past the record's end.
The DC offset is the mean of the pre-trigger samples, removed from the whole window.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dropkit.errors import AnalysisError
from dropkit.recording import Recording

#: pre-trigger kept before the first onset, s (enough for the DC estimate: 500 samples at 10 kHz)
DEFAULT_PRE_S: float = 0.05
#: window length, s: the whole event — four bounces of a 25 mm drop take ≈ 0.3 s
#: (Hou et al. Fig. 8) and the track rings down well within the rest
DEFAULT_LENGTH_S: float = 1.0
#: gap between the noise window and the event window's pre-trigger, s
DEFAULT_NOISE_GUARD_S: float = 0.01


@dataclass(frozen=True)
class WindowSpec:
    """How event windows are cut: the same for every compared recording.

    Attributes
    ----------
    pre_s : float
        Pre-trigger before the first onset, s (> 0: the DC estimate comes from it).
    length_s : float
        Window length including the pre-trigger, s.

    Examples
    --------
    >>> from dropkit.dsp import WindowSpec
    >>> spec = WindowSpec()
    >>> spec, spec.n_samples(10_000.0)
    (WindowSpec(pre_s=0.05, length_s=1.0), 10000)
    >>> WindowSpec(pre_s=0.1, length_s=0.05)
    Traceback (most recent call last):
    ...
    dropkit.errors.AnalysisError: window length 0.05 s must exceed the pre-trigger 0.1 s
    """

    pre_s: float = DEFAULT_PRE_S
    length_s: float = DEFAULT_LENGTH_S

    def __post_init__(self) -> None:
        if not self.pre_s > 0:
            raise AnalysisError(f"pre-trigger must be positive (the DC estimate), got {self.pre_s}")
        if not self.length_s > self.pre_s:
            raise AnalysisError(
                f"window length {self.length_s} s must exceed the pre-trigger {self.pre_s} s"
            )

    def n_samples(self, fs_hz: float) -> int:
        return int(round(self.length_s * fs_hz))

    def to_dict(self) -> dict[str, Any]:
        return {"pre_s": self.pre_s, "length_s": self.length_s}


def event_window(rec: Recording, *, onset_s: float, pre_s: float, length_s: float) -> Recording:
    """Cut the event window: ``pre_s`` before ``onset_s``, ``length_s`` long, DC removed.

    Parameters
    ----------
    rec : Recording
        The drop record.
    onset_s : float
        First impact onset, s from the first sample.
    pre_s, length_s : float
        Pre-trigger and total window length, s (same for every compared recording).

    Returns
    -------
    Recording
        ``round(length_s·fs)`` samples per channel, each channel minus the mean of its
        pre-trigger samples; where the window reaches before the record's start or past its end,
        zeros (flag ``"padded"``; the onset stays ``pre_s`` into the window).
        ``meta["window"]`` records start, onset, lengths and the DC removed.

    Examples
    --------
    The synthetic drop's first impact is at 0.2 s; a 1 s window at 10 kHz starts 0.05 s
    before it:

    >>> from dropkit.dsp import event_window, synthetic_drop
    >>> rec = synthetic_drop()
    >>> win = event_window(rec, onset_s=0.2, pre_s=0.05, length_s=1.0)
    >>> win.n_samples, win.meta["window"]["start_s"], win.meta["window"]["n_padded"]
    (10000, 0.15, 0)
    """
    spec = WindowSpec(pre_s=pre_s, length_s=length_s)
    fs = rec.fs_hz
    n = spec.n_samples(fs)
    onset = int(round(onset_s * fs))
    n_pre = int(round(pre_s * fs))
    if n_pre < 1:
        raise AnalysisError(f"pre-trigger of {pre_s} s holds no sample at {fs} Hz")
    if onset < 1:
        raise AnalysisError(
            f"{rec!r}: no pre-trigger before the onset at {onset_s:.4f} s (the DC estimate "
            "needs at least one sample)")
    start = onset - n_pre
    lead = max(-start, 0)  # samples missing before the record's start: zeros
    src0 = max(start, 0)
    stop = min(start + n, rec.n_samples)
    dc = rec.data[:, src0:onset].mean(axis=1)
    data = np.zeros((rec.data.shape[0], n))
    data[:, lead:lead + stop - src0] = rec.data[:, src0:stop] - dc[:, None]
    flags = rec.flags
    n_padded = n - (stop - src0)
    if n_padded:
        flags = (*flags, "padded")
    meta = dict(rec.meta)
    meta["window"] = {
        "start_s": start / fs, "onset_s": onset / fs, "pre_s": pre_s, "length_s": length_s,
        "n_samples": n, "n_padded": n_padded, "n_padded_before": lead,
        "dc_removed_m_s2": [float(v) for v in dc],
    }
    return rec.replace(
        data=data, meta=meta, flags=flags,
        step=f"event_window(onset_s={onset / fs:.6f}, pre_s={pre_s}, length_s={length_s})",
    )


def noise_window(rec: Recording, *, onset_s: float, length_s: float,
                 guard_s: float = DEFAULT_NOISE_GUARD_S) -> Recording:
    """The pre-trigger noise: at most ``length_s`` of samples ending ``guard_s`` before the onset.

    Parameters
    ----------
    rec : Recording
    onset_s : float
        First impact onset, s.
    length_s : float
        The event window's length, s (the noise estimate is meant to be equally long).
    guard_s : float
        Gap before the onset, s.

    Returns
    -------
    Recording
        Each channel minus its own mean. May be *shorter* than ``length_s`` when the record has
        less pre-trigger; the SNR then compares energies per second
        (:func:`dropkit.dsp._quality.band_snr` says so).

    Examples
    --------
    The synthetic drop has 0.2 s of pre-trigger: the noise window ends 0.01 s before the
    onset, so it is 0.19 s long (1900 samples at 10 kHz), shorter than the 1 s asked for:

    >>> from dropkit.dsp import noise_window, synthetic_drop
    >>> noise = noise_window(synthetic_drop(), onset_s=0.2, length_s=1.0)
    >>> noise.n_samples, round(noise.duration_s, 3)
    (1900, 0.19)
    """
    fs = rec.fs_hz
    end = int(round((onset_s - guard_s) * fs))
    n = int(round(length_s * fs))
    if end < 16:
        raise AnalysisError(f"{rec!r}: no pre-trigger noise before the onset at {onset_s:.4f} s")
    begin = max(0, end - n)
    seg = rec.data[:, begin:end]
    data = seg - seg.mean(axis=1, keepdims=True)
    meta = dict(rec.meta)
    meta["window"] = {"start_s": begin / fs, "length_s": (end - begin) / fs, "kind": "noise"}
    return rec.replace(data=data, meta=meta,
                       step=f"noise_window(start_s={begin / fs:.6f}, n={end - begin})")


def fill_nan(rec: Recording) -> Recording:
    """Linearly interpolate NaN samples (per channel) so a few dropped samples don't lose a drop.

    Parameters
    ----------
    rec : Recording
        A record that may hold NaN samples (dropped samples of a logger).

    Returns
    -------
    Recording
        ``rec`` itself when it has no NaN; otherwise a new Recording flagged ``"nan_filled"``
        (with the number of filled samples per channel in ``meta["nan_filled"]``). A channel
        that is entirely NaN raises :class:`~dropkit.errors.AnalysisError`.

    Examples
    --------
    >>> import numpy as np
    >>> from dropkit import Channel, Recording
    >>> from dropkit.dsp import fill_nan
    >>> rec = Recording(np.array([[0.0, np.nan, 2.0, 3.0]]), fs_hz=1000.0,
    ...                 channels=(Channel("a1", "rail"),))
    >>> filled = fill_nan(rec)
    >>> filled.data[0].tolist(), filled.flags, filled.meta["nan_filled"]
    ([0.0, 1.0, 2.0, 3.0], ('nan_filled',), {'a1': 1})
    >>> fill_nan(filled) is filled
    True
    """
    bad = ~np.isfinite(rec.data)
    if not bad.any():
        return rec
    data = np.array(rec.data, copy=True)
    counts = {}
    idx = np.arange(rec.n_samples)
    for i, ch in enumerate(rec.channels):
        b = bad[i]
        if not b.any():
            continue
        if b.all():
            raise AnalysisError(f"{rec!r}: channel {ch.name!r} has no finite sample")
        data[i, b] = np.interp(idx[b], idx[~b], data[i, ~b])
        counts[ch.name] = int(b.sum())
    meta = {**rec.meta, "nan_filled": counts}
    return rec.replace(data=data, meta=meta, flags=(*rec.flags, "nan_filled"),
                       step=f"fill_nan({sum(counts.values())} samples)")
