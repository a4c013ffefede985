"""CSV / text exports of data-acquisition systems (DEWESoft, HBM catman, Excel, pandas, …).

A file is: optional metadata lines, an optional names row, an optional units row, then numeric
rows. Everything is detected from the first 64 KiB and can be forced by a hint:

- encoding (``encoding``): a BOM (UTF-8, UTF-16, UTF-32), else UTF-8, else GB18030 (which
  covers GBK), else cp1252; UTF-16 without BOM is recognised by its NUL bytes;
- delimiter (``delimiter``: ``;``, tab, ``,``) and decimal separator (``decimal``: ``.``,
  ``,``): the pair under which the longest run of rows parses as numbers with a constant field
  count (``1,5`` is a decimal comma only when the delimiter is not ``,``); LF or CRLF;
- metadata lines above the names row (``key;value``, ``key,value``, ``# key=value``,
  ``key: value``) go to ``meta["header"]`` (key → value string); lines without a key to
  ``meta["header_notes"]``;
- up to three column rows right above the data: a units row (most cells units, e.g.
  ``s;g;g;m/s^2``), the names row above it (the fullest other row), other rows (a "mode" or
  comment row) in ``meta["column_rows"]``; a unit may also sit in the name (``rail [g]``);
- the time column (``time_column`` hint: name, index, or False for none): a column named like
  time (``time``, ``t``, ``Zeit``, ``时间``, ``X_Value``, …) or with a time unit (s, ms, us), else a
  first column that increases in uniform steps (a first column of consecutive integers 0, 1, 2,
  … is a sample index unless its name or unit says time); a first column of ISO 8601 stamps
  (``2026-03-01 10:00:00.0001``, with a zone → ``t0``) or times of day is a time column too.
  ``fs_hz`` = 1 / the least-squares step over the whole column, snapped to the simplest
  rational multiple of the column's printed resolution within the fit's error (0.1 ms →
  exactly 10 kHz, :attr:`dropkit.io._text_block.TimeCheck.fs_hz`); each step must be positive and
  within 10 % of the median step, else a :class:`ReaderError` names the line;
- without a time column the sample rate comes from the header (``sample_rate``, ``Sample rate``,
  ``fs``, ``采样频率``, ``Delta_X``/``dt`` as an interval, …) or the ``fs_hz`` hint; when two
  sources give a rate they must agree within 1 %; with none, an error.

Units: a units row, else a unit in the name (:func:`dropkit.io.naming.split_unit`: ``Rail [g]``,
``rail (m/s²)``, ``a_rail/g``, ``rail_acc_g``, ``CH1_ms2``), else a ``Unit`` header line, else
the ``units`` hint, else m/s² flagged ``unit_assumed`` (never a guessed g); conversion to SI,
quantities, positions (``channel_map``, else the name), ``sensor_range_g`` and the ``channels``
hint as in :mod:`dropkit.io._channels`. A last line without a line end is flagged
``truncated_last_line`` (the file may have been cut) with a warning.

NaN policy: empty cells and ``NaN``/``nan``/``NA``/``N/A``/``null`` are kept as NaN in ``data``
(a lost sample is data the engineer should see, not a reason to lose the drop) and flagged
``"nan"`` (:func:`dropkit.io._channels.build_recording`); ``strict=True`` refuses them. NaN in
the time column is always an error (the sample instant is unknown).

Bad input raises :class:`~dropkit.errors.ReaderError` naming the file, the line and the token:
an empty file, a header without data rows, a non-numeric value, a ragged row, binary bytes, a line
longer than 1 MiB in the head or than a pyarrow block (2 MiB) among the rows (never read whole),
an undecodable or unknown encoding.

Performance: the numeric block is parsed by ``pyarrow.csv.open_csv`` (decimal comma included)
from its byte offset, one record batch at a time, straight into a preallocated float64 array
(:func:`dropkit.io._text_block.stream_columns`); GB18030/cp1252 files are not transcoded
(numeric rows are ASCII), UTF-16/32 files are transcoded by pyarrow in blocks. Peak memory is
the decoded data plus pyarrow's block buffers (``benchmarks/ingest.py`` measures it).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

from dropkit.errors import ReaderError
from dropkit.io import _text as text
from dropkit.io import _text_block as text_block
from dropkit.io._channels import agree_fs, build_recording, resolve_units, select_columns
from dropkit.io._spec import ReaderOption, ReaderSpec, non_empty_text
from dropkit.io.naming import infer_position, split_unit, uniquify
from dropkit.recording import Recording
from dropkit.units import is_known_unit, normalise_unit

_TIME_UNITS = {"s": 1.0, "sec": 1.0, "secs": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "μs": 1e-6}
_TIME_NAMES = {"time", "t", "ts", "times", "timesec", "zeit", "zeits", "时间", "xvalue",
               "timestamp", "relativetime", "elapsedtime", "timeelapsed", "sec", "seconds"}
_INDEX_NAMES = {"index", "idx", "sample", "samples", "sampleno", "samplenumber", "n", "no", "nr",
                "序号", "unnamed0"}
_RATE_KEYS = {"samplerate", "samplingrate", "samplingfrequency", "samplefrequency", "fs",
              "samplespersecond", "sps", "rate", "abtastrate", "abtastfrequenz", "采样频率",
              "采样率", "sampleratehz", "fshz", "samplingratehz", "samplingfrequencyhz",
              "datarate", "dataratehz", "scanrate", "acquisitionrate", "outputdatarate", "odr"}
_INTERVAL_KEYS = {"deltax", "dt", "sampleinterval", "samplinginterval", "timestep",
                  "timeincrement", "采样间隔", "dts"}
_UNIT_KEYS = {"unit", "units", "einheit", "单位", "yunitlabel"}
_START_KEYS = {"starttime", "start", "t0", "recordingstart", "startdatetime", "开始时间",
               "measurementstart", "triggertime"}
_UNIT_IN_NAME = re.compile(r"^(.*?)\s*[\[(]([^\[\]()]+)[\])]\s*$")


def _key(s: str) -> str:
    """Normalised header key / column name: lower case, only letters, digits and CJK."""
    return re.sub(r"[^0-9a-z\u4e00-\u9fff]", "", s.lower())


@dataclass(frozen=True)
class Layout:
    """Where things are in the head (indices into :attr:`text.Head.lines`)."""

    delimiter: str
    decimal: str
    data_line: int
    n_fields: int
    n_rows: int  # numeric rows seen in the head
    names_line: int | None
    units_line: int | None
    extra_lines: tuple[int, ...] = ()  # other column rows (e.g. a "mode" or comment row)


def _numeric(row: list[str] | None, decimal: str) -> bool:
    """A data row: numbers or NaN cells; the first cell may be a clock stamp (time column)."""
    if row is None or not any(not text.is_null(t) for t in row):
        return False
    first = 1 if row and text.clock_kind(row[0]) is not None else 0
    return all(text.is_null(t) or text.is_number(t, decimal) for t in row[first:])


def _scan(lines: Sequence[str], delimiter: str, decimal: str) -> tuple[int, int, int] | None:
    """(first data line, field count, numeric rows) of the first sustained numeric run."""
    rows = [text.split_fields(s, delimiter) if s.strip() else None for s in lines]
    for i, row in enumerate(rows):
        if not _numeric(row, decimal):
            continue
        n, filled = len(row), [r for r in rows[i:] if r is not None]
        # consecutive rows (blank lines skipped) with n fields, all numeric
        run = next((k for k, r in enumerate(filled) if len(r) != n or not _numeric(r, decimal)),
                   len(filled))
        if run >= min(3, len(filled)):
            return i, n, run
    return None


def _known_unit(cell: str) -> bool:
    return normalise_unit(cell) in _TIME_UNITS or is_known_unit(cell)


def _is_unit_row(cells: Sequence[str]) -> bool:
    """At least half of the filled cells are units (the others then fail loudly as units)."""
    filled = [c for c in cells if c and c != "-"]
    return bool(filled) and 2 * sum(map(_known_unit, filled)) >= len(filled)


def _column_row(lines: Sequence[str], idx: int, delimiter: str, decimal: str,
                n_fields: int, padded: bool) -> list[str] | None:
    """Cells of line ``idx`` when it can label ``n_fields`` columns (no number in it).

    ``padded``: the data rows end in an empty field (a trailing delimiter), which a names row
    may lack.
    """
    if idx < 0 or not lines[idx].strip():
        return None
    cells = text.split_fields(lines[idx], delimiter)
    while len(cells) > n_fields and cells[-1] == "":
        cells.pop()
    if padded and len(cells) == n_fields - 1:
        cells.append("")
    if len(cells) != n_fields or not any(cells) or any(
            text.is_number(c, decimal) or text.is_number(c, ".") for c in cells if c):
        return None
    return cells


def detect_layout(head: text.Head, path: Path, *, delimiter: str | None = None,
                  decimal: str | None = None) -> Layout:
    """Delimiter, decimal separator, data start, names and units rows of a head."""
    delims = [delimiter] if delimiter else [";", "\t", ","]
    decs = [decimal] if decimal else [".", ","]
    best: tuple[tuple[int, int, int], Layout] | None = None
    for order, (d, dec) in enumerate((d, dec) for d in delims for dec in decs):
        if d == dec:
            continue
        found = _scan(head.lines, d, dec)
        if found is None:
            continue
        i, n, run = found
        score = (run, n, -order)
        if best is None or score > best[0]:
            best = (score, Layout(d, dec, i, n, run, None, None))
    if best is None:
        if not any(s.strip() for s in head.lines):
            raise ReaderError(path, "empty file (no text)")
        if head.at_eof:
            raise ReaderError(path, "no data rows (header only)", line=len(head.lines))
        raise ReaderError(path, f"no numeric data rows in the first {len(head.lines)} lines",
                          line=len(head.lines))
    lay = best[1]
    # the column rows: up to 3 adjacent non-numeric rows right above the data
    block: list[tuple[int, list[str]]] = []
    idx = lay.data_line - 1
    while idx >= 0 and not head.lines[idx].strip():
        idx -= 1
    rows = [text.split_fields(s, lay.delimiter) for s in head.lines[lay.data_line:] if s.strip()]
    padded = all(r[-1] == "" for r in rows[:200] if len(r) == lay.n_fields)
    while idx >= 0 and len(block) < 3 and not head.lines[idx].lstrip().startswith("#"):
        cells = _column_row(head.lines, idx, lay.delimiter, lay.decimal, lay.n_fields, padded)
        if cells is None:
            break
        block.append((idx, cells))
        idx -= 1
    units_line = next((i for i, cells in block if _is_unit_row(cells)), None)
    others = [(i, cells) for i, cells in block if i != units_line]
    if units_line is not None:
        others = [(i, c) for i, c in others if i < units_line]  # names sit above units
    # the names row: the fullest of the others (ties: the lowest, next to the data)
    names_line = max(others, key=lambda ic: (sum(1 for c in ic[1] if c), ic[0]))[0] if others \
        else None
    top = min(i for i in (names_line, units_line, lay.data_line) if i is not None)
    extra = tuple(i for i, _ in block if i > top and i not in (names_line, units_line))
    return Layout(lay.delimiter, lay.decimal, lay.data_line, lay.n_fields, lay.n_rows,
                  names_line, units_line, tuple(sorted(extra)))


def parse_header(lines: Sequence[str], delimiter: str) -> tuple[dict[str, str], list[str]]:
    """Metadata lines → (key → value, lines without a key)."""
    header: dict[str, str] = {}
    notes: list[str] = []
    for line in lines:
        kv = text.parse_meta_line(line, delimiter)
        if kv is None:
            if line.strip():
                notes.append(line.strip())
            continue
        key, value = kv
        k, n = key, 2
        while k in header:
            k, n = f"{key} ({n})", n + 1
        header[k] = value
    return header, notes


def _header_items(header: Mapping[str, str]) -> list[tuple[str, str]]:
    """Header items, and ``key = value`` pairs nested in a value (``# Config: data_rate = 2000
    Hz`` → ``("Config: data_rate", "2000 Hz")``)."""
    items = []
    for key, value in header.items():
        items.append((key, value))
        sub, eq, rest = value.partition("=")
        if eq and sub.strip() and rest.strip():
            items.append((f"{key}: {sub.strip()}", rest.strip()))
    return items


def header_fs_hz(header: Mapping[str, str], decimal: str = ".") -> tuple[float, str] | None:
    """Sample rate (Hz) and the key it came from, from a rate or an interval key."""
    for key, value in _header_items(header):
        name = key.rpartition(": ")[2]
        m = _UNIT_IN_NAME.match(name)
        base, unit = (m.group(1), m.group(2)) if m else (name, "")
        k = _key(base)
        first = value.split("\t")[0].split(";")[0] if value else ""
        num = text.parse_number(f"{first} {unit}" if unit and " " not in first else first,
                                decimal)
        if num is None or not num > 0:
            continue
        if k in _RATE_KEYS:
            return num, key
        if k in _INTERVAL_KEYS:
            return 1.0 / num, key
    return None


def header_t0(header: Mapping[str, str]) -> datetime | None:
    """Start time from the header, only when it carries a time zone (``t0`` is UTC)."""
    for key, value in header.items():
        if _key(key) in _START_KEYS:
            try:
                t = datetime.fromisoformat(value.strip().replace("/", "-"))
            except ValueError:
                continue
            if t.tzinfo is not None:
                return t.astimezone(UTC)
    return None


def _name_unit(heading: str) -> tuple[str, str | None]:
    """Channel name and unit of a column heading (:func:`~dropkit.io.naming.split_unit`); a time
    unit as a suffix counts only after a time name (``time_ms``, not ``rail_ms``)."""
    name, unit = split_unit(heading, _known_unit)
    if (unit is not None and name == heading.strip() and normalise_unit(unit) in _TIME_UNITS
            and _key(name[: -len(unit)]) not in _TIME_NAMES):
        return name, None
    return name, unit


def _is_uniform_ramp(values: Sequence[float]) -> bool:
    if len(values) < 8:
        return False
    steps = [b - a for a, b in zip(values, values[1:], strict=False)]
    med = sorted(steps)[len(steps) // 2]
    return med > 0 and all(abs(s - med) <= text_block.STEP_TOLERANCE * med for s in steps)


def _to_float(tok: str, decimal: str) -> float:
    """The value of a data cell, NaN when it is empty or not a number (the stream reports it)."""
    return float(tok.replace(decimal, ".")) if text.is_number(tok, decimal) else float("nan")


def sniff(path: str | Path) -> bool:
    """True when ``path`` looks like delimited numeric text. Never raises; reads ≤ 256 KiB."""
    try:
        path = Path(path)
        raw = text.read_head(path)
        if not raw or text.looks_binary(raw):
            return False
        head = text.decode_head(path, text.detect_encoding(raw, path), max_bytes=1 << 18)
        lay = detect_layout(head, path)
    except (ReaderError, OSError, ValueError, LookupError, UnicodeError):
        return False
    return lay.n_rows >= 2 and (lay.n_fields >= 2 or lay.names_line is not None)


@text.text_reader
def read(path: Path, hints: text.TextHints, *, delimiter: str | None = None,
         decimal: str | None = None, time_column: str | int | bool | None = None,
         **_ignored: Any) -> Recording:
    """Read a CSV / text export into a :class:`Recording` (SI units); called as
    ``read(path, fs_hz=…, delimiter=…)`` (:func:`~dropkit.io._text.text_reader`).

    Parameters
    ----------
    path : Path
        The file.
    hints : TextHints
        The keywords ``fs_hz``, ``units``, ``channel_map``, ``sensor_range_g``, ``channels``,
        ``encoding`` and ``strict`` (:class:`~dropkit.io._text.TextHints`); ``fs_hz`` (Hz) is
        needed when the file has no time column and no rate in its header, else it must
        agree within 1 %.
    delimiter, decimal : str, optional
        Force the detected field delimiter, decimal separator.
    time_column : str, int or bool, optional
        Name or 0-based index of the time column, ``False`` for none, ``None`` to detect.

    Returns
    -------
    Recording
        ``data`` in SI (m/s² for acceleration), ``fs_hz`` in Hz; ``meta`` holds ``header``,
        ``encoding``, ``delimiter``, ``decimal``, ``time_column``, ``fs_source``,
        ``units_source`` and (when NaN were found) ``nan_counts``.
    """
    raw = text.read_head(path)
    if text.looks_binary(raw) and hints.encoding is None:
        what = "an MCAP file" if raw.startswith(b"\x89MCAP") else "binary data"
        raise ReaderError(path, f"{what}, not a text export (first bytes {raw[:8].hex(' ')})",
                          line=1)
    head = text.decode_head(path, text.detect_encoding(raw, path, hints.encoding))
    lay = detect_layout(head, path, delimiter=delimiter, decimal=decimal)
    d, dec = lay.delimiter, lay.decimal
    top = min(i for i in (lay.names_line, lay.units_line, lay.data_line) if i is not None)
    header, notes = parse_header(head.lines[:top], d)
    cols = _columns(head, lay)
    tc = _choose_time(path, cols, lay, time_column)
    names = cols.names
    keep = select_columns(path, hints.channels, tc.channel_columns, names, cols.raw_names)
    chan_names = [names[j] for j in keep]
    dropped = [names[j] for j in tc.channel_columns if j not in keep]

    header_unit = next((v.split(d)[0] for k, v in header.items() if _key(k) in _UNIT_KEYS and v
                        and _known_unit(v.split(d)[0])), None)
    resolved, units_source = resolve_units(
        path, chan_names, [cols.units[j] or header_unit for j in keep], hints.units,
        line=lay.units_line + 1 if lay.units_line is not None else None)

    block = text_block.stream_columns(
        path, offset=head.offsets[lay.data_line], encoding=head.encoding, delimiter=d,
        decimal=dec, n_fields=lay.n_fields, keep=keep, time_col=tc.column,
        time_scale=tc.scale, time_kind=tc.kind, first_line=lay.data_line + 1, names=names,
        est_rows=text_block.estimate_rows(head, lay.data_line))
    if block.data.shape[1] == 0:
        raise ReaderError(path, "no data rows (header only)", line=lay.data_line)

    # sample rate: time column, header, hint — every source present must agree
    sources: list[tuple[str, float]] = []
    if block.time is not None and block.time.n >= 2:
        sources.append((f"time column {names[tc.column]!r}", block.time.fs_hz))
    hdr = header_fs_hz(header, dec)
    if hdr is not None:
        sources.append((f"header {hdr[1]!r}", hdr[0]))
    counter = (f"column {names[tc.index_columns[0]]!r} counts samples (0, 1, 2, …), it is not "
               "time; " if tc.index_columns else "")
    fs_src, fs = agree_fs(path, sources, f"{counter}no time column and no sample rate in the "
                          "header; give the fs_hz hint, or name the time column (time_column)",
                          hint=hints.fs_hz,
                          advice="; if the time column is not time, read without it "
                          "(time_column=False, the time_column hint)" if block.time else "")

    meta: dict[str, Any] = {
        "header": header, "encoding": head.encoding.name, "delimiter": d, "decimal": dec,
        "time_column": names[tc.column] if tc.column is not None else None,
        "fs_source": fs_src, "units_source": units_source, "n_header_lines": lay.data_line,
    }
    if notes:
        meta["header_notes"] = notes
    if lay.extra_lines:
        meta["column_rows"] = [text.split_fields(head.lines[i], d) for i in lay.extra_lines]
    if tc.index_columns:
        meta["index_columns"] = [names[j] for j in tc.index_columns]
    t0 = header_t0(header)
    if block.time is not None and block.time.first_ns is not None:
        first = datetime(1970, 1, 1, tzinfo=UTC) + timedelta(
            microseconds=block.time.first_ns // 1000)
        if tc.kind == "datetime_tz":
            t0 = first
        elif tc.kind == "datetime":  # a wall-clock stamp without zone: kept, not taken as UTC
            meta["start_time_local"] = first.replace(tzinfo=None).isoformat()
        else:
            meta["start_time_of_day"] = first.time().isoformat()
    elif block.time is not None:
        meta["time_offset_s"] = block.time.first_s
    rec = build_recording(
        path, block.data, chan_names, resolved, block.nan_counts, fs_hz=fs, t0=t0, meta=meta,
        flags=(), channel_map=hints.channel_map, sensor_range_g=hints.sensor_range_g,
        strict=hints.strict,
        dropped=dropped)
    return text.flag_cut_last_line(rec, path, head.encoding)


@dataclass(frozen=True)
class _Columns:
    """Names and units of the n fields, which of them are used, and the head's data rows."""

    names: list[str]
    raw_names: list[str]
    units: list[str | None]
    used: list[int]
    sample: list[list[str]]


def _columns(head: text.Head, lay: Layout) -> _Columns:
    d, n = lay.delimiter, lay.n_fields

    def cells(line: int | None) -> list[str]:
        got = text.split_fields(head.lines[line], d)[:n] if line is not None else []
        return got + [""] * (n - len(got))

    raw_names, unit_cells = cells(lay.names_line), cells(lay.units_line)
    sample = [text.split_fields(s, d) for s in head.lines[lay.data_line:] if s.strip()]
    sample = [r for r in sample if len(r) == n][:200]
    # a trailing delimiter makes an empty, unnamed last column: padding, not a channel
    used = list(range(n))
    if n > 1 and not raw_names[-1] and all(text.is_null(r[-1]) for r in sample):
        used.pop()
    names, units = [], []
    for j in range(n):
        name, unit = _name_unit(raw_names[j]) if raw_names[j] else (f"ch{j + 1}", None)
        names.append(name)
        units.append(unit_cells[j] if unit_cells[j] not in ("", "-") else unit)
    return _Columns(list(uniquify(names, "_")), raw_names, units, used, sample)


@dataclass(frozen=True)
class _TimeChoice:
    column: int | None  # the time column
    kind: str | None  # clock-stamp kind of the time column (text.clock_kind), None: seconds
    scale: float  # file time unit → s
    index_columns: list[int]
    channel_columns: list[int]


def _choose_time(path: Path, cols: _Columns, lay: Layout,
                 time_column: str | int | bool | None) -> _TimeChoice:
    """The time column (by hint, clock stamps, name, unit, or a uniform ramp) and index columns."""
    names, sample, used = cols.names, cols.sample, cols.used
    tcol: int | None = None
    kinds = {text.clock_kind(r[0]) for r in sample}
    clock0 = kinds.pop() if len(kinds) == 1 else None  # column 0 holds clock stamps
    col0 = [float("nan") if clock0 else _to_float(r[0], lay.decimal) for r in sample]
    ramp0 = len(used) >= 2 and all(v == v for v in col0) and _is_uniform_ramp(col0)
    counter0 = ramp0 and all(v == int(v) for v in col0) and col0[1] - col0[0] == 1

    def timeish(j: int) -> bool:  # named like time, or in a time unit
        return _key(names[j]) in _TIME_NAMES or normalise_unit(cols.units[j] or "") in _TIME_UNITS

    # 0, 1, 2, … (a pandas index, a sample counter): a sample index, not seconds, unless its
    # name or unit says time — then the rate check against the header decides
    index_guess = 0 if counter0 and not timeish(0) else None
    if clock0 is not None:
        if time_column not in (None, 0, names[0]):
            raise ReaderError(path, f"column {names[0]!r} holds clock times ({sample[0][0]!r}): "
                              "it can only be the time column", line=lay.data_line + 1)
        tcol = 0
    elif time_column is None:
        tcol = next((j for j in used if j != index_guess and timeish(j)), None)
        generic = lay.names_line is None or (infer_position(names[0]) == "other"
                                             and _key(names[0]) not in _INDEX_NAMES)
        if tcol is None and index_guess is None and ramp0 and generic:
            tcol = 0  # a first column rising in uniform steps: time in s
    elif time_column is not False:
        if isinstance(time_column, bool) or not isinstance(time_column, (str, int)):
            raise ReaderError(path, f"time_column must be a name, an index or False, "
                              f"not {time_column!r}")
        if isinstance(time_column, int):
            if not 0 <= time_column < len(used):
                raise ReaderError(path, f"time_column {time_column} is out of range "
                                  f"(0…{len(used) - 1})")
            tcol = used[time_column]
        elif time_column in names:
            tcol = names.index(time_column)
        else:
            raise ReaderError(path, f"no column {time_column!r} (columns: {', '.join(names)})")
    index_cols = [j for j in used if j != tcol and (_key(names[j]) in _INDEX_NAMES
                                                    or j == index_guess)]
    chan_cols = [j for j in used if j != tcol and j not in index_cols]
    if not chan_cols:
        raise ReaderError(path, "no channel columns (only time/index)", line=lay.data_line + 1)
    scale = 1.0
    if tcol is not None:
        scale = _TIME_UNITS.get(normalise_unit(cols.units[tcol] or "s"), 1.0)
    return _TimeChoice(tcol, clock0, scale, index_cols, chan_cols)


def _delimiter(value: Any) -> str:
    """``tab`` (or ``\\t``) is a tab; any other non-empty string as given."""
    if value in ("tab", "\\t"):
        return "\t"
    if not isinstance(value, str) or not value:
        raise ValueError(f"expected a delimiter such as ',' ';' or 'tab', got {value!r}")
    return value


def _time_column(value: Any) -> str | int | bool | None:
    """``True`` is "detect" (left out), ``False`` none, else a column name or 0-based index."""
    if value is True:
        return None
    if value is False or (isinstance(value, int) and value >= 0) or (
            isinstance(value, str) and value.strip()):
        return value
    raise ValueError(f"expected false, a column name or a 0-based index, got {value!r}")


READER = ReaderSpec(
    "csv", sniff, read, suffixes=(".csv", ".txt", ".tsv", ".asc", ".dat"), priority=90,
    options=(text.ENCODING,
             ReaderOption("delimiter", "CSV delimiter: ',' ';' or 'tab'.", check=_delimiter),
             ReaderOption("decimal", "CSV decimal separator: '.' or ','.",
                          check=non_empty_text),
             ReaderOption("time_column", "CSV: the first column is data, not time (give --fs "
                          "or a header rate).", form="switch", check=_time_column,
                          flag="--no-time-column", switch=False)))
