"""Write a :class:`Recording` as a DEWESoft-like CSV/text export (for sample data and benchmarks).

DEWESoft's "Export → Text/CSV" writes a few metadata lines, then one row of channel names and one
row of units, then one row per sample with a time column; the delimiter and decimal separator
follow the Windows regional settings (``;`` and ``,`` in much of Europe), lines end in CRLF.
:func:`write_dewesoft_csv` writes that shape::

    DEWESoft export (written by dropkit)
    Start time;2026-03-01T10:00:00+00:00
    Sample rate;10000
    Number of samples;123
    Number of channels;3

    Time;rail;sleeper;ballast
    s;g;g;g
    0;0,0123;-0,5;0,001
    0,0001;…

:func:`dropkit.io.csv.read` reads it back (round trip tested). Formatting is vectorised with
pyarrow (shortest round-trip decimal of each float64, ``significant`` digits, or ``decimals``
places) in chunks of rows on a few threads, so memory stays a few chunks.
"""

from __future__ import annotations

import codecs
import os
from collections import deque
from collections.abc import Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import numpy as np

from dropkit.errors import DropkitError
from dropkit.io import _text as text
from dropkit.recording import Recording
from dropkit.units import to_si

#: rows formatted per chunk
CHUNK_ROWS = 100_000
#: the time column is rounded to this many decimals (1 ns) so that k/fs prints short
TIME_DECIMALS = 9
#: the most significant digits :func:`round_significant` keeps: DBL_DIG (C ``<float.h>``), the
#: digits a decimal keeps through float64 and back, so the shortest repr prints no more of them
MAX_SIGNIFICANT = 15
#: powers of ten up to this exponent are exact float64 values (5**22 < 2**53)
_EXACT_POW10 = 22


def write_dewesoft_csv(rec: Recording, path: str | Path, *, units: str | Mapping[str, str] = "g",
                       delimiter: str = ";", decimal: str = ",", encoding: str = "utf-8",
                       newline: str = "\r\n", time_column: bool = True,
                       decimals: int | None = None, significant: int | None = None,
                       extra_header: Mapping[str, object] | None = None) -> Path:
    """Write ``rec`` as a DEWESoft-like text export.

    Parameters
    ----------
    rec : Recording
        Data in SI units.
    path : path-like
        Output file (overwritten).
    units : str or mapping
        Unit written for acceleration channels (``"g"``, ``"m/s^2"``, ``"mm/s^2"``, …), or a
        mapping channel name → unit. Channels of other quantities (force, displacement) are
        written in their SI unit unless the mapping names a unit for them.
    delimiter, decimal : str
        Field delimiter and decimal separator (``decimal`` must differ from ``delimiter``).
    encoding : str
        Python codec (``utf-8``, ``utf-8-sig``, ``utf-16``, ``utf-32``, ``gbk``, ``gb18030``, …);
        the BOM of a BOM-writing codec is written once, at the start.
    newline : str
        Line terminator (DEWESoft on Windows: CRLF).
    time_column : bool
        Write the ``Time`` column (s from the first sample); without it the reader takes the rate
        from the ``Sample rate`` line.
    decimals : int, optional
        Round samples to this many decimals in the written unit (None: shortest exact repr).
    significant : int, optional
        Round samples to this many significant digits (1…15, see :func:`round_significant`);
        None: the shortest decimal that reads back to the same float64 (up to 17 digits).
    extra_header : mapping, optional
        More ``key;value`` metadata lines (e.g. operator, drop height).

    Returns
    -------
    Path
        ``path``.
    """
    import pyarrow as pa
    import pyarrow.compute as pc

    if decimal == delimiter:
        raise DropkitError(f"decimal separator {decimal!r} equals the delimiter")
    if significant is not None and not 1 <= significant <= MAX_SIGNIFICANT:
        raise DropkitError(f"significant must be 1…{MAX_SIGNIFICANT} digits, got {significant}")
    path = Path(path)
    factors, unit_names = [], []
    for ch in rec.channels:
        u = units.get(ch.name) if isinstance(units, Mapping) else (
            units if ch.quantity == "acceleration" else None)
        u = u or ch.unit
        factor, si = to_si(u)
        if si != ch.unit:
            raise DropkitError(f"channel {ch.name!r} is {ch.quantity} ({ch.unit}); cannot write "
                               f"it in {u!r}")
        factors.append(factor)
        unit_names.append(u)
    header: dict[str, object] = {"Start time": rec.t0.isoformat()} if rec.t0 is not None else {}
    header |= {"Sample rate": f"{rec.fs_hz:.12g}".replace(".", decimal),
               "Number of samples": rec.n_samples, "Number of channels": len(rec.channels),
               **(extra_header or {})}
    lines = ["DEWESoft export (written by dropkit)",
             *(f"{k}{delimiter}{v}" for k, v in header.items()), "",
             delimiter.join((["Time"] if time_column else []) + list(rec.names)),
             delimiter.join((["s"] if time_column else []) + unit_names)]
    head = newline.join(lines) + newline

    try:
        codec = codecs.lookup(encoding).name
    except LookupError:
        raise DropkitError(f"unknown encoding {encoding!r} (a Python codec name)") from None
    # a BOM-writing codec (utf-8-sig, utf-16, utf-32) encodes "" as its BOM: the BOM once, then
    # the codec of that byte order without one (chunks are encoded apart)
    if bom := "".encode(codec):
        codec = dict(text.BOMS).get(bom)
        if codec is None:
            raise DropkitError(f"cannot write {encoding!r}: its BOM {bom!r} is not one of UTF-8, "
                               "-16 or -32")
    ascii_ok = "0123456789".encode(codec) == b"0123456789"

    def fmt(values: np.ndarray) -> pa.Array:
        s = pc.cast(pa.array(values), pa.string())
        return pc.replace_substring(s, ".", decimal) if decimal != "." else s

    def chunk(start: int) -> bytes:
        stop = min(start + CHUNK_ROWS, rec.n_samples)
        cols = []
        if time_column:
            cols.append(fmt(np.round(np.arange(start, stop) / rec.fs_hz, TIME_DECIMALS)))
        for k, factor in enumerate(factors):
            v = rec.data[k, start:stop] / factor
            if significant is not None:
                v = round_significant(v, significant)
            cols.append(fmt(np.round(v, decimals) if decimals is not None else v))
        rows = pc.binary_join_element_wise(*cols, delimiter)
        rows = pc.binary_join_element_wise(rows, "", newline)  # "row" + newline + ""
        block = _text_buffer(rows)
        return block if ascii_ok else block.decode("ascii").encode(codec)

    # pyarrow's kernels release the GIL: format a few chunks at once, write them in order
    affinity = getattr(os, "sched_getaffinity", None)  # Linux; elsewhere the CPU count
    workers = max(1, min(4, len(affinity(0)) if affinity else (os.cpu_count() or 1)))
    with open(path, "wb") as f, ThreadPoolExecutor(workers) as pool:
        f.write(bom + head.encode(codec))
        pending: deque[Future[bytes]] = deque()
        for start in range(0, rec.n_samples, CHUNK_ROWS):
            pending.append(pool.submit(chunk, start))
            if len(pending) > workers:
                f.write(pending.popleft().result())
        while pending:
            f.write(pending.popleft().result())
    return path


def round_significant(values: np.ndarray, digits: int) -> np.ndarray:
    """``values`` rounded to ``digits`` (≤ :data:`MAX_SIGNIFICANT`) significant decimal digits:
    each is the float64 nearest to its rounded decimal, so its shortest repr has ≤ ``digits``
    digits (``-0.45673491709999997`` → ``-0.4567349171`` at 15). Relative change ≤ 0.5·10^(1 −
    ``digits``). Zero, NaN and ±inf are kept.

    Vectorised: ``rint(v·10^k) / 10^k`` with ``k = digits − 1 − floor(log10 |v|)``; the integer
    is exact (< 10^15 < 2^53) and, for |k| ≤ 22, so is the power of ten, so the one division
    is the correctly rounded decimal (IEEE 754); the rare others (|v| < 1e-8 or > 1e37) are
    formatted by Python.
    """
    v = np.asarray(values, dtype=np.float64)
    out = v.copy()
    ok = np.isfinite(v) & (v != 0)
    with np.errstate(divide="ignore"):
        k = (digits - 1 - np.floor(np.log10(np.abs(np.where(ok, v, 1.0))))).astype(np.int64)
    up = ok & (k >= 0) & (k <= _EXACT_POW10)
    down = ok & (k < 0) & (k >= -_EXACT_POW10)
    p_up, p_down = 10.0 ** k[up], 10.0 ** -k[down]
    out[up] = np.rint(v[up] * p_up) / p_up
    out[down] = np.rint(v[down] / p_down) * p_down
    for i in np.flatnonzero(ok & ~up & ~down):
        out[i] = float(f"{v[i]:.{digits}g}")
    return out


def _text_buffer(rows: object) -> bytes:
    """The characters of a pyarrow string array, concatenated (its data buffer, no copy per row)."""
    import pyarrow as pa

    arr = rows.combine_chunks() if isinstance(rows, pa.ChunkedArray) else rows
    offsets = np.frombuffer(arr.buffers()[1], dtype=np.int32)[arr.offset:arr.offset + len(arr) + 1]
    return arr.buffers()[2].to_pybytes()[offsets[0]:offsets[-1]]
