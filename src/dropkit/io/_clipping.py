"""Sensor overload (clipping) detection, applied by the store's ingest.

A saturated accelerometer or ADC holds its output at the end of its range. Two signatures:

1. **At the sensor range** (when the manifest gives ``sensor_range_g``): samples whose magnitude
   reaches the range, within :data:`RANGE_REL_TOL`, in runs of at least :data:`MIN_RANGE_RUN`
   consecutive samples.
2. **Flat tops** (range unknown or not reached): runs of at least :data:`MIN_FLAT_RUN`
   consecutive samples equal (within :data:`FLAT_REL_TOL` of the peak magnitude) to the
   channel's own maximum or minimum: a band-limited signal sampled at 10 kHz does not repeat
   its extreme value several times in a row unless it was cut off. An extreme that is also
   the resting level (a one-sided signal) does not count.

The recording is kept; channels are flagged (``Channel.clipped``, ``Channel.n_clipped``) and
later stages warn.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: a sample within 0.5 % of the sensor range counts as "at the range" (DAQ full scale and the
#: sensor's nominal range differ by a calibration factor of this order)
RANGE_REL_TOL = 0.005
#: consecutive samples at the range that make a clipped run
MIN_RANGE_RUN = 2
#: consecutive samples at the file's extreme that make a flat top
MIN_FLAT_RUN = 3
#: samples within this fraction of the peak magnitude of the extreme are "equal" to it
#: (covers float32 round-trips and unit conversion; far below one LSB of a 16-bit ADC, 3e-5)
FLAT_REL_TOL = 1e-6

#: an extreme counts for flat tops only when it lies further than this fraction of the
#: peak-to-peak span from the channel's median
FAR_FROM_MEDIAN = 0.25


@dataclass(frozen=True)
class ClipResult:
    """Clipping found on one channel: ``n_clipped`` samples in clipped runs."""

    clipped: bool
    n_clipped: int
    method: str  # "range", "flat-top" or "none"


def _run_samples(mask: np.ndarray, min_run: int) -> int:
    """Number of True samples in runs of at least ``min_run`` consecutive True values."""
    idx = np.flatnonzero(mask)  # usually a handful of samples: work on their indices
    if idx.size < min_run:
        return 0
    breaks = np.flatnonzero(np.diff(idx) != 1)
    starts = np.concatenate(([0], breaks + 1))
    stops = np.concatenate((breaks + 1, [idx.size]))
    lengths = stops - starts
    return int(lengths[lengths >= min_run].sum())


def detect_clipping(x: np.ndarray, *, sensor_range: float | None) -> ClipResult:
    """Detect sensor overload on one channel.

    Parameters
    ----------
    x : ndarray, shape (n_samples,)
        Samples in the channel's SI unit (e.g. m/s²). NaNs are ignored.
    sensor_range : float or None
        Full-scale range in the same unit (e.g. 1000 g = 9806.65 m/s²), or None when unknown.

    Returns
    -------
    ClipResult
        ``n_clipped`` counts the samples in the runs found (both polarities).
    """
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return ClipResult(False, 0, "none")
    hi, lo = float(x.max()), float(x.min())
    if not (np.isfinite(hi) and np.isfinite(lo)):  # rare: NaN/inf present (max/min propagate)
        finite = np.isfinite(x)
        if not finite.any():
            return ClipResult(False, 0, "none")
        fill = float(np.median(x[finite]))
        x = np.where(finite, x, fill)  # a fill value inside the range breaks no run it is not in
        hi, lo = float(x.max()), float(x.min())
    if sensor_range is not None and sensor_range > 0:
        threshold = sensor_range * (1.0 - RANGE_REL_TOL)
        if max(hi, -lo) >= threshold:
            n = _run_samples(x >= threshold, MIN_RANGE_RUN)
            n += _run_samples(x <= -threshold, MIN_RANGE_RUN)
            if n:
                return ClipResult(True, n, "range")
    if hi == lo:  # a constant channel (dead or disconnected sensor) is not clipped
        return ClipResult(False, 0, "none")
    tol = FLAT_REL_TOL * max(abs(hi), abs(lo))
    n_hi = _run_samples(x >= hi - tol, MIN_FLAT_RUN)
    n_lo = _run_samples(x <= lo + tol, MIN_FLAT_RUN)
    if n_hi or n_lo:
        # an extreme that is also the resting level (a one-sided signal such as a contact force
        # that is zero between impacts) is not a flat top: only extremes far from the median
        median, far = float(np.median(x)), FAR_FROM_MEDIAN * (hi - lo)
        n = (n_hi if hi - median > far else 0) + (n_lo if median - lo > far else 0)
        if n:
            return ClipResult(True, n, "flat-top")
    return ClipResult(False, 0, "none")
