"""Put MCAP message blocks on one sample grid: device time, sorting, gaps, channel alignment.

Sample time comes from the device only: a block's first sample is at its ``t0`` and sample ``k``
of the block at ``t0 + k/fs``; a per-sample message is at its own stamp. ``log_time`` (the
logger's receive time, which jitters with buffering and scheduling) is never used.

Per topic (a *track*):

* blocks are sorted by ``t0``; each block starts at grid index ``round((t0 - T0)·fs)`` where
  ``T0`` is the earliest ``t0`` of the track. The largest rounding residual is reported
  (``max_t0_residual_samples``);
* a block starting where the previous one starts, with the same samples, is a duplicate
  (re-sent message) and is dropped (counted in ``duplicates``); any other overlap is an error;
* a block starting after the previous one ends leaves a **gap**: the missing samples are filled
  with NaN (so the time base of everything after the gap stays right) and reported (count,
  where, total missing samples). ``strict=True`` refuses gaps instead;
* the NaN a track needs is bounded (:func:`gap_limit_s`: relative to the samples it holds and
  absolutely): beyond that a device clock is off (a block stamped 0 or a day late), and the
  track is refused with an error naming the topic and the jump instead of filling terabytes
  with NaN. Times beyond the int64 ns range are refused the same way (:func:`to_ns`).

Across tracks (several topics, each with its own ``T0``): the grid origin is the earliest
``T0``; each track is placed at ``round((T0_k - T0_min)·fs)`` samples — no interpolation, so a
sub-sample offset between devices stays as it was (at most half a sample, 50 µs at 10 kHz;
reported per channel as ``phase_residual_samples``). ``align="intersection"`` (default) keeps
the span where every channel has data (leading/trailing samples of the earlier/later channels are
trimmed and counted); ``align="union"`` keeps every sample and pads with NaN.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

_NS_PER_S = 1_000_000_000
_INT64_MAX = np.iinfo(np.int64).max

#: longest NaN span a topic may need, s, whatever its length — dropkit choice: an hour of NaN at
#: 10 kHz is 36 M samples (288 MB) per channel; a longer silence is a device clock fault (or two
#: recordings in one file), not a dropout
MAX_GAP_S = 3600.0
#: the NaN a topic needs may be at most this many times the duration of the samples it holds —
#: dropkit choice: a recording more than 99 % NaN is a clock fault (one block stamped a day
#: off turns 2 s of data into 864 M samples at 10 kHz), not a logger that missed messages
MAX_GAP_RATIO = 100.0
#: ... but this much NaN is always accepted, s (a short recording with a pause in it)
MIN_GAP_LIMIT_S = 60.0


class TimelineError(Exception):
    """Blocks that cannot be placed on one grid (the reader turns it into a ReaderError)."""


@dataclass
class Track:
    """One topic's blocks on its own grid (index 0 at ``t0_ns``)."""

    topic: str
    fs_hz: float
    t0_ns: int
    n_samples: int  # length of the track's grid, gaps included
    m: int  # rows (interleaved sub-channels)
    starts: np.ndarray  # grid index of each kept block, ascending
    blocks: list[np.ndarray | None] | None  # (n,) or (n, m), same order as starts
    gaps: list[tuple[int, int]] = field(default_factory=list)  # (grid index, missing samples)
    duplicates: int = 0
    max_residual: float = 0.0
    per_sample: np.ndarray | None = None  # (N, m) values for one-sample-per-message tracks
    seq: np.ndarray | None = None  # arrival number of each kept block (None: in this order)

    @property
    def missing(self) -> int:
        return sum(n for _, n in self.gaps)


class BlockStore:
    """Blocks of one topic packed into large slabs (append-only, in arrival order).

    Thousands of small per-message arrays would be as many heap allocations, each freed on its
    own; slabs hold many blocks and go as soon as their blocks have been copied into the
    output (:func:`fill`). Slabs start at 64 KiB and double up to 4 MiB, so a topic with few
    messages does not hold megabytes.
    """

    SLAB_BYTES_MIN, SLAB_BYTES_MAX = 64 << 10, 4 << 20

    def __init__(self) -> None:
        self._slabs: list[np.ndarray] = []
        self._fill = 0
        self._index: list[tuple[int, int, int]] = []  # (slab, start, n)

    def append(self, values: np.ndarray) -> None:
        n = values.shape[0]
        slab = self._slabs[-1] if self._slabs else None
        if (slab is None or slab.dtype != values.dtype or slab.shape[1:] != values.shape[1:]
                or self._fill + n > slab.shape[0]):
            size = min(self.SLAB_BYTES_MAX, self.SLAB_BYTES_MIN << len(self._slabs))
            frame = values.dtype.itemsize * int(np.prod(values.shape[1:], dtype=np.int64))
            frames = max(n, size // max(frame, 1))
            slab = np.empty((frames, *values.shape[1:]), dtype=values.dtype)
            self._slabs.append(slab)
            self._fill = 0
        slab[self._fill : self._fill + n] = values
        self._index.append((len(self._slabs) - 1, self._fill, n))
        self._fill += n

    def __len__(self) -> int:
        return len(self._index)

    def __getitem__(self, i: int) -> np.ndarray:
        k, a, n = self._index[i]
        return self._slabs[k][a : a + n]

    def lengths(self) -> np.ndarray:
        return np.fromiter((n for _, _, n in self._index), dtype=np.int64,
                           count=len(self._index))


def to_ns(values: list[Any], scale_ns: int) -> np.ndarray:
    """Times as int64 ns: integers are scaled exactly, floats rounded to the nearest ns.

    Raises
    ------
    TimelineError
        A time that is not finite or lies beyond the int64 ns range (± 292 years around
        1970): a device clock fault or a misread field, never a sample time.
    """
    if all(isinstance(v, (int, np.integer)) for v in values):
        lim = _INT64_MAX // scale_ns
        bad = next((v for v in values if not -lim <= int(v) <= lim), None)
        if bad is None:
            return np.asarray(values, dtype=np.int64) * np.int64(scale_ns)
    else:
        t = np.asarray(values, dtype=np.float64) * scale_ns
        bad_at = np.flatnonzero(~(np.abs(t) < 2.0**63))  # NaN and ±inf too
        if not bad_at.size:
            return np.rint(t).astype(np.int64)
        bad = values[int(bad_at[0])]
    raise TimelineError(f"device time {bad!r} (× {scale_ns} ns) is outside the int64 ns range "
                        "(years 1678–2262): a device clock fault or a misread time field")


def gap_limit_s(held_samples: int, fs_hz: float, max_gap_s: float | None = None) -> float:
    """The most NaN, s, a topic holding ``held_samples`` may need on its grid: ``max_gap_s``
    when given, else :data:`MAX_GAP_RATIO` times its duration, at least
    :data:`MIN_GAP_LIMIT_S` and at most :data:`MAX_GAP_S`."""
    if max_gap_s is not None:
        return float(max_gap_s)
    return min(MAX_GAP_S, max(MIN_GAP_LIMIT_S, MAX_GAP_RATIO * held_samples / fs_hz))


def _clock_jump(topic: str, what: str, jump_s: float, limit_s: float) -> TimelineError:
    return TimelineError(f"topic {topic}: {what}, {jump_s:.9g} s of missing samples — more than "
                         f"the {limit_s:g} s a recording may lack (a device clock fault, not a "
                         "dropout); check the device clock, read the topics one at a time with "
                         "the topics hint, or raise max_gap_s")


def _median_step(t: np.ndarray, lengths: np.ndarray) -> tuple[float, float] | None:
    """(median positive step between consecutive block times ``t`` in time order, median
    length of the blocks but the last in that order); None without two distinct times."""
    order = np.argsort(t, kind="stable")
    steps = np.diff(t[order])
    if not (steps > 0).any():
        return None
    return float(np.median(steps[steps > 0])), float(np.median(lengths[order][:-1]))


def choose_scale(values: list[Any], lengths: np.ndarray, fs_hz: float) -> int | None:
    """ns per unit of unsuffixed numeric ``t0`` values: the scale (1, 1e3, 1e6, 1e9) whose
    median step between consecutive blocks matches the block duration ``n/fs`` within 10 %."""
    found = _median_step(np.asarray(values, dtype=np.float64), lengths)
    if found is None:
        return None
    step, per_block = found  # in the values' unit; samples
    duration_ns = per_block / fs_hz * _NS_PER_S
    return next((scale for scale in (1, 1_000, 1_000_000, 1_000_000_000)
                 if abs(step * scale / duration_ns - 1.0) < 0.1), None)


def decide_raw_dtype(t0_ns: np.ndarray, nbytes: np.ndarray, m: int, fs_hz: float) -> str | None:
    """float32 or float64 for raw bytes without a format, from the device time steps.

    A message of ``b`` bytes holds ``b / (itemsize · m)`` frames, which last that many
    ``1/fs_hz``; the itemsize (4 or 8) whose duration matches the median step between
    consecutive ``t0`` within 5 % is the answer. None when it cannot be told (one message, or
    neither matches).
    """
    found = _median_step(t0_ns, nbytes)
    if found is None:
        return None
    step_s, per_msg = found[0] / _NS_PER_S, found[1]  # median step; median message, bytes
    for code, size in (("<f8", 8), ("<f4", 4)):
        duration_s = per_msg / (size * m) / fs_hz
        if abs(duration_s / step_s - 1.0) < 0.05:
            return code
    return None


def estimate_fs(t_ns: np.ndarray) -> float:
    """Sample rate of one-sample-per-message stamps, Hz: least-squares slope of the stamps on
    their grid indices (each step counted in whole median steps, so gaps and stamp jitter below
    half a period do not bias it). A result within
    1e-9 (relative) of a whole number of Hz is that number — the fit's rounding, not the
    device's rate, makes the difference (1e-9 of 10 kHz over 600 s is 6 µs)."""
    t = np.sort(t_ns)
    d = np.diff(t)
    d = d[d > 0]
    if d.size == 0:
        raise TimelineError("cannot estimate the sample rate: fewer than two distinct stamps")
    step = float(np.median(d))
    rel = (t - t[0]).astype(np.float64)
    # indices by accumulating each step's whole number of periods: unlike rel/step, this does
    # not drift when the median step is off by a fraction of a percent
    idx = np.concatenate(([0.0], np.cumsum(np.rint(np.diff(t) / step))))
    if idx[-1] <= 0:
        return _NS_PER_S / step
    slope = float(np.polyfit(idx, rel, 1)[0])
    fs = _NS_PER_S / slope
    return float(round(fs)) if abs(fs - round(fs)) <= 1e-9 * fs else fs


def block_lengths(blocks: BlockStore | list[np.ndarray]) -> np.ndarray:
    if isinstance(blocks, BlockStore):
        return blocks.lengths()
    return np.fromiter((b.shape[0] for b in blocks), dtype=np.int64, count=len(blocks))


def build_track(topic: str, t0_ns: np.ndarray, blocks: BlockStore | list[np.ndarray],
                fs_hz: float, m: int, seq: np.ndarray | None = None, *,
                max_gap_s: float | None = None) -> Track:
    """Sort the blocks by device time, drop re-sent duplicates, find gaps; raise on overlaps
    and on gaps longer than :func:`gap_limit_s` allows (their sum: the NaN the track needs).

    ``seq`` numbers the blocks in arrival order across topics (default: this topic's order);
    :func:`fill` copies them in that order."""
    lengths = block_lengths(blocks)
    if seq is None:
        seq = np.arange(len(lengths), dtype=np.int64)
    order = np.argsort(t0_ns, kind="stable")
    t_sorted = t0_ns[order]
    origin = int(t_sorted[0])
    limit_s = gap_limit_s(int(lengths.sum()), fs_hz, max_gap_s)
    if int(t_sorted[-1]) - origin > _INT64_MAX:  # would overflow below; far beyond any limit
        i = int(np.argmax(np.diff(t_sorted.astype(np.float64))))
        raise _clock_jump(topic, f"device time jumps from {int(t_sorted[i])} ns to "
                                 f"{int(t_sorted[i + 1])} ns",
                          (float(t_sorted[i + 1]) - float(t_sorted[i])) / _NS_PER_S, limit_s)
    pos = (t_sorted - origin).astype(np.float64) * (fs_hz / _NS_PER_S)
    starts = np.rint(pos).astype(np.int64)
    residual = float(np.max(np.abs(pos - starts))) if pos.size else 0.0
    lens = lengths[order]
    ends = starts + lens

    keep = np.ones(len(order), dtype=bool)
    duplicates = 0
    same_start = np.flatnonzero(starts[1:] == starts[:-1]) + 1
    for i in same_start:
        a, b = blocks[order[i - 1]], blocks[order[i]]
        if a.shape == b.shape and np.array_equal(a, b, equal_nan=True):
            keep[i] = False
            duplicates += 1
    if duplicates:
        order, starts, ends, t_sorted, lens = (a[keep] for a in (order, starts, ends, t_sorted,
                                                                  lens))
    prev_end = np.maximum.accumulate(ends)[:-1]
    overlap = np.flatnonzero(starts[1:] < prev_end)
    if overlap.size:
        i = int(overlap[0]) + 1
        k = int(prev_end[i - 1] - starts[i])
        if t_sorted[0] == t_sorted[-1]:
            why = "every message has the same time; is the time field filled?"
        elif int(lens.max()) == 1:
            why = ("two stamps fall on one sample slot: duplicated stamps with different "
                   f"values, or stamps jittering by more than half a period at {fs_hz:g} Hz")
        else:
            why = "time going backwards, or duplicated timestamps with different data"
        raise TimelineError(f"topic {topic}: the message at t = {int(t_sorted[i])} ns overlaps "
                            f"the previous one by {k} sample(s) ({why})")
    gap_at = np.flatnonzero(starts[1:] > ends[:-1])
    gaps = [(int(ends[i]), int(starts[i + 1] - ends[i])) for i in gap_at]
    missing = sum(n for _, n in gaps)
    if missing > limit_s * fs_hz:
        i = int(gap_at[np.argmax(starts[gap_at + 1] - ends[gap_at])])
        what = (f"device time jumps from {int(t_sorted[i])} ns to {int(t_sorted[i + 1])} ns "
                f"(between messages {i + 1} and {i + 2} of {len(t_sorted)} in time order)")
        raise _clock_jump(topic, what, missing / fs_hz, limit_s)
    per_sample = None
    sorted_blocks: list[np.ndarray] | None = [blocks[i] for i in order]
    if lens.size and int(lens.max()) == 1:
        per_sample = np.concatenate(sorted_blocks).reshape(len(order), m)  # type: ignore[arg-type]
        sorted_blocks = None
    return Track(topic=topic, fs_hz=fs_hz, t0_ns=origin, n_samples=int(ends[-1]), m=m,
                 starts=starts, blocks=sorted_blocks, seq=np.asarray(seq, dtype=np.int64)[order],
                 gaps=gaps, duplicates=duplicates, max_residual=residual, per_sample=per_sample)


@dataclass(frozen=True)
class Alignment:
    """Where each track sits on the common grid and which span is kept."""

    t0_ns: int  # time of output sample 0
    n_out: int
    offsets: tuple[int, ...]  # grid index of each track's sample 0, relative to output sample 0
    phase_residual: tuple[float, ...]  # sub-sample offset not represented, samples
    trimmed: tuple[tuple[int, int], ...]  # (leading, trailing) samples dropped per track


def align(tracks: list[Track], fs_hz: float, *, mode: str,
          max_gap_s: float | None = None) -> Alignment:
    """Common grid of several tracks (see module docstring). In ``union`` mode the NaN a
    track needs (its gaps and padding) is bounded like a track's gaps (:func:`gap_limit_s`)."""
    if mode not in ("intersection", "union"):
        raise TimelineError(f"align must be 'intersection' or 'union', not {mode!r}")
    g0 = min(t.t0_ns for t in tracks)
    pos = [(t.t0_ns - g0) * fs_hz / _NS_PER_S for t in tracks]
    offs = [int(round(p)) for p in pos]
    resid = tuple(float(p - o) for p, o in zip(pos, offs, strict=True))
    ends = [o + t.n_samples for o, t in zip(offs, tracks, strict=True)]
    if mode == "union":
        lo, hi = 0, max(ends)
        for t, o in zip(tracks, offs, strict=True):
            limit_s = gap_limit_s(t.n_samples - t.missing, fs_hz, max_gap_s)
            pad = hi - t.n_samples + t.missing
            if pad > limit_s * fs_hz:
                raise _clock_jump(t.topic, f"it starts {o / fs_hz:.9g} s after the earliest "
                                           f"topic and ends {(hi - o - t.n_samples) / fs_hz:.9g}"
                                           " s before the latest", pad / fs_hz, limit_s)
    else:
        lo, hi = max(offs), min(ends)
        if hi <= lo:
            spans = ", ".join(f"{t.topic}: {o / fs_hz:.6g}–{e / fs_hz:.6g} s"
                              for t, o, e in zip(tracks, offs, ends, strict=True))
            raise TimelineError(f"the topics do not overlap in time ({spans}); read them one at a "
                                "time with the topics hint or use align='union'")
    trimmed = tuple((max(0, lo - o), max(0, e - hi)) for o, e in zip(offs, ends, strict=True))
    t0 = g0 + int(round(lo * _NS_PER_S / fs_hz))
    return Alignment(t0, hi - lo, tuple(o - lo for o in offs), resid, trimmed)


def fill(out: np.ndarray, parts: list[tuple[int, Track, int, float]]) -> None:
    """Write each ``(row0, track, offset, factor)``: the track scaled by ``factor`` into rows
    ``row0 … row0+m-1`` of ``out``, its sample 0 at column ``offset``; NaN where it has no data.

    Blocks are copied in arrival order across all tracks (``Track.seq``) and each is let go as
    soon as it is copied, so a slab shared by several blocks is freed as the copy passes it:
    peak memory stays near the output plus the blocks not yet copied, not the output plus every
    block. Frees the blocks.
    """
    n_out = out.shape[1]
    order_parts, order_index, order_seq = [], [], []
    for k, (row0, track, offset, factor) in enumerate(parts):
        rows = out[row0 : row0 + track.m]
        # NaN outside the track's span and inside its gaps
        lo, hi = max(0, offset), min(n_out, offset + track.n_samples)
        rows[:, :lo] = np.nan
        rows[:, hi:] = np.nan
        for start, n in track.gaps:
            a, b = max(0, offset + start), min(n_out, offset + start + n)
            if b > a:
                rows[:, a:b] = np.nan
        if track.per_sample is not None:
            cols = track.starts + offset
            ok = (cols >= 0) & (cols < n_out)
            vals = track.per_sample[ok].astype(np.float64) * factor
            rows[:, cols[ok]] = vals.T
            track.per_sample = None
        elif track.blocks:
            order_parts.append(np.full(len(track.blocks), k, dtype=np.int64))
            order_index.append(np.arange(len(track.blocks), dtype=np.int64))
            order_seq.append(track.seq if track.seq is not None
                             else np.arange(len(track.blocks), dtype=np.int64))
    if not order_seq:
        return
    order = np.argsort(np.concatenate(order_seq), kind="stable")
    starts = [(p[1].starts + p[2]).tolist() for p in parts]  # output column of each block
    # a single channel's row as a 1-D view: the common case, copied without 2-D slicing
    flat = [out[row0] if track.m == 1 else None for row0, track, _, _ in parts]
    for k, i in zip(np.concatenate(order_parts)[order].tolist(),
                    np.concatenate(order_index)[order].tolist(), strict=True):
        row0, track, _, factor = parts[k]
        assert track.blocks is not None
        block = track.blocks[i]
        track.blocks[i] = None  # the last reference: its memory goes once copied
        assert block is not None
        a = starts[k][i]
        b = a + block.shape[0]
        row = flat[k]
        if row is not None and a >= 0 and b <= n_out and factor == 1.0:
            row[a:b] = block
            continue
        if b <= 0 or a >= n_out:
            continue
        src = block[max(0, -a) : block.shape[0] - max(0, b - n_out)]
        a, b = max(a, 0), min(b, n_out)
        dest = out[row0 : row0 + track.m, a:b]
        src2 = src.T if src.ndim == 2 else src[np.newaxis, :]
        if factor == 1.0:
            np.copyto(dest, src2, casting="unsafe")
        else:
            np.multiply(src2, factor, out=dest, dtype=np.float64)  # not in float32
        del src, src2
    for _, track, _, _ in parts:
        track.blocks = None
