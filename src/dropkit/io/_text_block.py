"""The numeric block of a text export (:mod:`dropkit.io.csv`, :mod:`dropkit.io.lvm`).

- :func:`stream_columns`: the numeric block parsed by ``pyarrow.csv.open_csv`` straight into a
  preallocated (channels × samples) float64 array (:func:`estimate_rows` sizes it), the time
  column checked on the fly and its step fitted (:class:`TimeCheck`); when pyarrow refuses
  the block, :func:`find_problem` names the line and token (a bounded line scan);
- :func:`time_resolution`: the last printed digit of the time column.

The head, the encoding and the tokens are :mod:`dropkit.io._text`'s. Lines are numbered from 1,
as an editor shows them.
"""

from __future__ import annotations

import io
import itertools
import math
import re
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from dropkit.errors import ReaderError
from dropkit.io._text import (
    NULL_VALUES,
    Head,
    TextEncoding,
    clock_kind,
    is_null,
    is_number,
    split_fields,
)

#: pyarrow block size: larger than :data:`~dropkit.io._text.MAX_LINE_BYTES` so that every
#: acceptable line fits one block; small enough to keep the streaming reader's buffers a few MB
BLOCK_SIZE = 2 << 20

#: largest denominator d of a time step (p/d) · resolution that a fitted step snaps to
#: (dropkit choice: 1000 covers the steps of the usual rates — 1/3 ms at 3 kHz, 10⁷/441 ns
#: at 44.1 kHz — and the smallest denominator within the error is taken)
MAX_SNAP_DENOMINATOR = 1000


@dataclass(frozen=True)
class TimeCheck:
    """What :func:`stream_columns` learnt from the time column (seconds).

    ``step_s`` is the least-squares slope of the times over the sample index (the whole
    column), ``step_err_s`` a bound of its error: the rounding of printed times (± half the
    ``resolution_s``, the column's last printed digit) carried through the fit, plus three
    standard errors of the slope (jitter).
    """

    first_s: float
    last_s: float
    n: int
    step_s: float
    step_err_s: float = 0.0
    resolution_s: Fraction | None = None
    first_ns: int | None = None  # clock time columns: the first stamp, ns (epoch or midnight)

    @property
    def fs_hz(self) -> float:
        """Sample rate, Hz: 1 / step, the step snapped to the simplest rational multiple
        (p/d) · ``resolution_s`` (d ≤ :data:`MAX_SNAP_DENOMINATOR`) within ``step_err_s``, so
        files of one campaign printed with the same resolution get the same rate whatever
        their length (0.1 ms → exactly 10000 Hz); else 1 / ``step_s``."""
        return snapped_rate_hz(self.step_s, self.step_err_s, self.resolution_s)


def snapped_rate_hz(step_s: float, err_s: float, resolution_s: Fraction | None) -> float:
    """1 / step (Hz), the step snapped as :attr:`TimeCheck.fs_hz` says."""
    if resolution_s is None or not step_s > 0:
        return 1.0 / step_s
    v, tol = step_s / float(resolution_s), err_s / float(resolution_s)
    for d in range(1, MAX_SNAP_DENOMINATOR + 1):
        p = round(v * d)
        if p > 0 and abs(p / d - v) <= tol:
            return float(1 / (Fraction(p, d) * resolution_s))
    return 1.0 / step_s


class _StepFit:
    """Least-squares fit t_k = t_0 + step · k over a column streamed in batches.

    Sums are of the residuals r = t − t_first − step0 · k about a provisional step (the first
    batch's median step), which stay small, so no precision is lost to cancellation; the sums
    of k are closed forms."""

    def __init__(self, t_first: float, step0: float) -> None:
        self.t_first, self.step0 = t_first, step0
        self.n = 0
        self.sr = self.skr = self.srr = 0.0
        self.t_max = abs(t_first)

    def add(self, t: np.ndarray) -> None:
        k = np.arange(self.n, self.n + t.size, dtype=np.float64)
        r = (t - self.t_first) - self.step0 * k
        self.sr += float(r.sum())
        self.skr += float(k @ r)
        self.srr += float(r @ r)
        self.t_max = max(self.t_max, float(np.abs(t).max()))
        self.n += t.size

    def step(self, resolution_s: Fraction | None) -> tuple[float, float]:
        """(step, error bound), s."""
        n = self.n
        if n < 2:
            return self.step0, 0.0
        skk = n * (n * n - 1) / 12.0  # Σ (k − k̄)²
        skr = self.skr - (n - 1) / 2.0 * self.sr
        slope = skr / skk
        ssr = max(self.srr - self.sr ** 2 / n - slope * skr, 0.0)
        stderr = math.sqrt(ssr / (n - 2) / skk) if n > 2 else 0.0
        # a time off by ≤ e moves the slope by ≤ e · Σ|k − k̄| / Σ(k − k̄)², Σ|k − k̄| = ⌊n²/4⌋
        e = float(resolution_s or 0) / 2 + 4 * np.finfo(float).eps * self.t_max
        return self.step0 + slope, e * (n * n // 4) / skk + 3.0 * stderr


@dataclass(frozen=True)
class Block:
    """Parsed numeric block: ``data`` (len(keep) × n, float64, file units), NaN counts, time."""

    data: np.ndarray
    nan_counts: tuple[int, ...]
    time: TimeCheck | None


#: a time step further than this from the median step is "non-uniform sampling" (a missing sample
#: doubles the step; time printed with a few decimals moves it by far less than 10 %)
STEP_TOLERANCE = 0.10


class _Span(io.RawIOBase):
    """The next ``length`` bytes of the open file ``f``, read on demand (never copied whole)."""

    def __init__(self, f: BinaryIO, length: int) -> None:
        self._f, self._left = f, length

    def readable(self) -> bool:
        return True

    def readinto(self, buf: Any) -> int:
        n = self._f.readinto(memoryview(buf)[:max(self._left, 0)])
        self._left -= n
        return n


def _span(f: BinaryIO, offset: int, length: int | None) -> BinaryIO:
    """``f`` from byte ``offset`` on: ``length`` bytes, else to the end."""
    f.seek(offset)
    return f if length is None else io.BufferedReader(_Span(f, length))


def _data_lines(path: Path, *, offset: int, encoding: TextEncoding, first_line: int,
                length: int | None = None) -> Iterator[tuple[int, str]]:
    """(line number, text) of each non-blank line from byte ``offset`` (``length`` bytes, else
    to the end), read a buffer at a time. Raises ReaderError for a line longer than
    2 · :data:`BLOCK_SIZE` (pyarrow reads no such line: a row it reads spans two blocks at most)."""
    limit = 2 * BLOCK_SIZE
    with open(path, "rb") as raw:
        lines = io.TextIOWrapper(_span(raw, offset, length), encoding=encoding.codec,
                                 errors="replace", newline="\n")
        # readline's limit counts characters with the line end: "+ 2" reads a line of `limit`
        # characters with its "\r\n" (with less, the "\n" would come back as a line of its own
        # and shift the numbers); text still longer than `limit` is a longer line
        for line_no, line in enumerate(iter(lambda: lines.readline(limit + 2), ""), first_line):
            text = line.removesuffix("\n").removesuffix("\r")
            if len(text) > limit:  # measured to its end a readline at a time, never held
                n = len(text.encode(encoding.codec))
                while line and not line.endswith("\n"):
                    line = lines.readline(limit)
                    n += len(line.removesuffix("\n").removesuffix("\r").encode(encoding.codec))
                raise _row_too_long(path, n, line_no)
            if text:  # pyarrow skips empty lines only (a line of spaces is a row)
                yield line_no, text


def _row_too_long(path: Path, n_bytes: int, line: int) -> ReaderError:
    return ReaderError(path, f"line of {n_bytes} bytes, longer than the limit of {BLOCK_SIZE} "
                       "bytes for a data row (one pyarrow block)", line=line)


def find_problem(path: Path, exc: Exception, *, offset: int, encoding: TextEncoding,
                 delimiter: str, decimal: str, n_fields: int, first_line: int,
                 names: Sequence[str], length: int | None = None,
                 clock_col: int | None = None) -> ReaderError:
    """The error for a numeric block pyarrow refused (``exc``): the first line it cannot take,
    with the offending token.

    pyarrow refuses a row that spans more than two of its blocks ("straddling object"), which
    only a line longer than :data:`BLOCK_SIZE` can; other long lines it read are no problem.
    """
    straddles = "straddl" in str(exc)
    for line_no, text in _data_lines(path, offset=offset, encoding=encoding,
                                     first_line=first_line, length=length):
        if straddles and len(text) > BLOCK_SIZE:
            return _row_too_long(path, len(text.encode(encoding.codec)), line_no)
        fields = split_fields(text, delimiter)
        if len(fields) != n_fields:
            return ReaderError(path, f"ragged row: {len(fields)} fields where the header has "
                               f"{n_fields} (delimiter {delimiter!r})", line=line_no)
        for j, tok in enumerate(fields):
            if not (is_null(tok) or is_number(tok, decimal)
                    or (j == clock_col and clock_kind(tok) is not None)):
                col = names[j] if j < len(names) else f"#{j + 1}"
                return ReaderError(path, f"non-numeric value {tok[:40]!r} in column {col!r}",
                                   line=line_no)
    return ReaderError(path, f"cannot parse the numeric block: {exc}", line=first_line)


def estimate_rows(head: Head, data_line: int) -> int:
    """An upper bound of the number of data rows: bytes left / shortest sampled row, + margin."""
    sample = [head.offsets[i + 1] - head.offsets[i] for i in range(data_line, len(head.lines))]
    shortest = max(1, min(sample) if sample else 2)
    return int((head.file_size - head.offsets[data_line]) / shortest * 1.02) + 1024


def stream_columns(path: Path, *, offset: int, encoding: TextEncoding, delimiter: str,
                   decimal: str, n_fields: int, keep: Sequence[int], time_col: int | None,
                   time_scale: float, first_line: int, names: Sequence[str], est_rows: int,
                   length: int | None = None, time_kind: str | None = None) -> Block:
    """Parse the numeric block from byte ``offset`` with ``pyarrow.csv.open_csv``.

    Columns ``keep`` go row by row into one preallocated float64 array (no full-size table is
    ever held: each record batch is copied and dropped). ``time_col`` (times ``time_scale`` → s)
    is checked batch by batch: no NaN, strictly increasing, steps within
    :data:`STEP_TOLERANCE` of the median step. ``time_kind`` (see :func:`clock_kind`) says that
    the time column holds clock stamps rather than numbers.
    """
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.csv as pcsv

    cols = [f"c{j}" for j in range(n_fields)]
    wanted = sorted(set(keep) | ({time_col} if time_col is not None else set()))
    read_opts = pcsv.ReadOptions(column_names=cols, block_size=BLOCK_SIZE, use_threads=True,
                                 encoding="utf8" if encoding.ascii_compatible else encoding.codec)
    parse_opts = pcsv.ParseOptions(delimiter=delimiter, quote_char='"', ignore_empty_lines=True,
                                   newlines_in_values=False)
    types = {cols[j]: pa.float64() for j in wanted}
    if time_col is not None and time_kind is not None:
        types[cols[time_col]] = {"datetime": pa.timestamp("ns"), "time": pa.time64("ns"),
                                 "datetime_tz": pa.timestamp("ns", tz="UTC")}[time_kind]
    conv_opts = pcsv.ConvertOptions(
        column_types=types, include_columns=[cols[j] for j in wanted], decimal_point=decimal,
        null_values=list(NULL_VALUES), strings_can_be_null=False, quoted_strings_can_be_null=True)

    def where(row: int) -> int:
        """Line number of data row ``row`` (0-based, blank lines skipped)."""
        lines = _data_lines(path, offset=offset, encoding=encoding, first_line=first_line)
        return next((n for k, (n, _) in enumerate(lines) if k == row), first_line + row)

    cap = max(est_rows, 16)
    try:  # untouched pages cost nothing, but a strict overcommit policy may refuse the size
        out = np.empty((len(keep), cap))
    except MemoryError:
        cap = max(cap // 4, 16)  # grown below if the rows keep coming
        out = np.empty((len(keep), cap))
    nan_counts = [0] * len(keep)
    pos = 0
    t_first = t_prev = step = first_ns = None
    fit: _StepFit | None = None
    with open(path, "rb") as raw:
        try:
            for batch in pcsv.open_csv(_span(raw, offset, length), read_options=read_opts,
                                       parse_options=parse_opts, convert_options=conv_opts):
                m = batch.num_rows
                if pos + m > cap:  # the estimate was short: grow (one copy, rare)
                    cap = int((pos + m) * 1.5)
                    grown = np.empty((len(keep), cap))
                    grown[:, :pos] = out[:, :pos]
                    out = grown
                for k, j in enumerate(keep):
                    col = batch.column(cols[j])
                    if col.null_count:
                        nan_counts[k] += col.null_count
                        col = pc.fill_null(col, np.nan)
                    out[k, pos:pos + m] = col.to_numpy()
                if time_col is not None and m:
                    tcol = batch.column(cols[time_col])
                    if tcol.null_count:
                        bad = int(np.flatnonzero(tcol.is_null().to_numpy(zero_copy_only=False))[0])
                        raise ReaderError(path, "empty or NaN time value", line=where(pos + bad))
                    if time_kind is None:
                        t = tcol.to_numpy() * time_scale
                    else:
                        ns = tcol.cast(pa.int64()).to_numpy()
                        first_ns = int(ns[0]) if first_ns is None else first_ns
                        t = (ns - first_ns) * 1e-9
                    if t_first is None:
                        t_first = float(t[0])
                        d0 = np.diff(t)
                        step = float(np.median(d0)) if d0.size else None
                        fit = _StepFit(t_first, step or 0.0)
                    fit.add(t)
                    tt = t if t_prev is None else np.concatenate(([t_prev], t))
                    steps = np.diff(tt)
                    _check_steps(path, tt, steps, step, pos if t_prev is not None else pos + 1,
                                 where)
                    if step is None and steps.size:
                        step = float(steps[0])
                    t_prev = float(t[-1])
                pos += m
                del batch
        except (pa.ArrowException, UnicodeError) as exc:
            raise find_problem(path, exc, offset=offset, encoding=encoding, delimiter=delimiter,
                               decimal=decimal, n_fields=n_fields, first_line=first_line,
                               names=names, length=length,
                               clock_col=time_col if time_kind is not None else None) from None
    time = None
    if time_col is not None and t_first is not None:
        resolution = time_resolution(path, offset=offset, encoding=encoding, delimiter=delimiter,
                                     time_col=time_col, time_scale=time_scale,
                                     time_kind=time_kind, length=length)
        step_s, err_s = fit.step(resolution)
        time = TimeCheck(first_s=t_first, last_s=float(t_prev), n=pos, step_s=step_s,
                         step_err_s=err_s, resolution_s=resolution, first_ns=first_ns)
    return Block(data=out[:, :pos], nan_counts=tuple(nan_counts), time=time)


_NUMBER_PARTS = re.compile(r"[+-]?\d*(?:[.,](\d*))?(?:[eE]([+-]?\d+))?")
_CLOCK_FRACTION = re.compile(r":\d{2}[.,](\d+)")
#: data rows whose time tokens give the column's resolution (its finest printed digit)
RESOLUTION_ROWS = 200


def time_resolution(path: Path, *, offset: int, encoding: TextEncoding, delimiter: str,
                    time_col: int, time_scale: float, time_kind: str | None,
                    length: int | None = None) -> Fraction | None:
    """The time column's resolution, s: its last printed digit over the first
    :data:`RESOLUTION_ROWS` rows (``0.1`` ms → 1e-4 s, ``1.25E-4`` → 1e-6 s); None when the
    tokens show none (the rate is then not snapped)."""
    places: list[int] = []
    try:
        for _, line in itertools.islice(_data_lines(path, offset=offset, encoding=encoding,
                                                    first_line=1, length=length),
                                        RESOLUTION_ROWS):
            fields = split_fields(line, delimiter)
            tok = fields[time_col] if time_col < len(fields) else ""
            if time_kind is not None:
                m = _CLOCK_FRACTION.search(tok)
                places.append(len(m.group(1)) if m else 0)
            elif (m := _NUMBER_PARTS.fullmatch(tok)) and any(c.isdigit() for c in tok):
                places.append(len(m.group(1) or "") - int(m.group(2) or 0))
    except ReaderError:
        return None
    if not places:
        return None
    scale = Fraction(1) if time_kind is not None else Fraction(repr(time_scale))
    return scale / Fraction(10) ** max(places)


_TIME_ADVICE = ("; if the time column is only rounded, read without it: time_column=False "
                "with fs_hz")


def _check_steps(path: Path, tt: np.ndarray, steps: np.ndarray, step: float | None,
                 first_row: int, where: Callable[[int], int]) -> None:
    """Raise on a time step ≤ 0 or off the median ``step``.

    ``steps = diff(tt)``; ``steps[i]`` leads to the time ``tt[i + 1]`` of row ``first_row + i``.
    """
    if not steps.size:
        return
    bad = np.flatnonzero(steps <= 0)
    if step is not None and step > 0:
        off = np.flatnonzero(np.abs(steps - step) > STEP_TOLERANCE * step)
    else:
        off = np.empty(0, dtype=np.int64)
    # a step ≤ 0 right after a long one is rows out of order: report it as going backwards
    if bad.size and (not off.size or bad[0] <= off[0] + 1):
        i = int(bad[0])
        row = first_row + i
        if steps[i] == 0:
            msg = f"duplicated timestamp {tt[i + 1]:.9g} s{_TIME_ADVICE}"
        else:
            msg = f"time goes backwards: {tt[i + 1]:.9g} s after {tt[i]:.9g} s"
        raise ReaderError(path, msg, line=where(row))
    if off.size:
        i = int(off[0])
        raise ReaderError(
            path, f"non-uniform sampling: time step {steps[i]:.6g} s where the file's step is "
            f"{step:.6g} s (a gap or jitter beyond {STEP_TOLERANCE:.0%}){_TIME_ADVICE}",
            line=where(first_row + i))
