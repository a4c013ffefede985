"""NI LabVIEW Measurement files (``.lvm``, writer versions 1 and 2).

Layout (NI, "Specification for the LabVIEW Measurement File (.lvm)"): a file header that starts
with ``LabVIEW Measurement`` and ends with ``***End_of_Header***`` (tags ``Separator`` Tab|Comma,
``Decimal_Separator`` (LVM 2.0), ``X_Columns`` No|One|Multi, ``Date``, ``Time``, …), then one or
more segments, each a segment header (``Channels``, ``Samples``, ``Y_Unit_Label``, ``X0``,
``Delta_X`` — one value per channel) ending with ``***End_of_Header***``, a column-names row
(``X_Value  name…  Comment``) and the numeric rows.

What the reader does:

- ``fs_hz`` = 1 / ``Delta_X`` (all channels must agree); when the file has an ``X_Value`` column
  (``X_Columns`` One/Multi) its steps are checked like a CSV time column (positive, within 10 % of
  the median step) and its rate must agree with ``Delta_X`` within 1 %. Without ``Delta_X`` the X
  column, else the ``fs_hz`` hint, gives the rate;
- channel names from the ``X_Value`` row; units from ``Y_Unit_Label`` (else the ``units`` hint,
  else m/s², flagged ``unit_assumed``), converted to SI. The segment-header values stand in the
  columns of the data they describe (the tag takes the first column), so with ``X_Columns``
  Multi (``X_Value  a  X_Value  b``) the label of channel ``b`` is the fourth cell, not the
  second. A channel in N, V, °C, MPa, … keeps its quantity (force, voltage, temperature,
  pressure); ``channels`` (names) reads only those channels; positions from ``channel_map`` or
  the names;
- several segments with the same channels and ``Delta_X`` are concatenated in file order; when
  their ``X0`` show a jump the recording gets the flag ``"gaps"``; ``segment=N`` (0-based) reads
  one segment only. ``meta["segments"]`` lists each segment's ``x0`` and row count. A segment
  header after the first needs the ``Channels`` tag (required by the specification): its line
  is where the rows before it end;
- header tags go to ``meta["header"]`` (file header) and ``meta["segment_header"]`` (first
  segment); ``Date``/``Time`` are local time without a zone and do not set ``t0``; with
  ``Time_Pref`` Absolute the X values are seconds since 1904-01-01 00:00 UTC, and the first one
  gives ``t0``;
- NaN policy and error reporting as :mod:`dropkit.io.csv` (empty cells are NaN and flagged
  ``"nan"``; ``strict=True`` refuses them). The file must be in an ASCII-compatible encoding
  (LabVIEW writes the system code page).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from dropkit.errors import ReaderError
from dropkit.io import _text as text
from dropkit.io import _text_block as text_block
from dropkit.io._channels import agree_fs, build_recording, resolve_units, select_columns
from dropkit.io._spec import ReaderSpec
from dropkit.recording import Recording

MAGIC = "LabVIEW Measurement"
END_OF_HEADER = b"***End_of_Header***"
#: LabVIEW time stamps count seconds from this instant (NI, "How LabVIEW stores time stamps")
LABVIEW_EPOCH = datetime(1904, 1, 1, tzinfo=UTC)


@dataclass(frozen=True)
class _Segment:
    header: dict[str, list[str]]
    header_line: int  # line number of the segment's closing marker
    names: list[str]
    data_offset: int
    data_end: int
    data_line: int
    n_fields: int  # fields per data row (≥ len(names): a trailing separator or comment adds one)


def sniff(path: str | Path) -> bool:
    """True when ``path`` starts with the ``LabVIEW Measurement`` tag. Never raises."""
    try:
        raw = text.read_head(Path(path), 4096)
    except OSError:
        return False
    return raw.removeprefix(b"\xef\xbb\xbf").lstrip().startswith(MAGIC.encode())


def _markers(f: BinaryIO) -> list[tuple[int, int]]:
    """(byte offset, line number) of every ``***End_of_Header***`` that starts a line (each
    follows a newline: the file starts with :data:`MAGIC`), read 1 MiB at a time.

    Plain reads, no memory map: a logger may rewrite the file while it is read, and a map of a
    file that shrinks kills the process (SIGBUS) where a read just returns less.
    """
    needle = b"\n" + END_OF_HEADER
    found: list[tuple[int, int]] = []
    base, line, tail = 0, 1, b""  # file offset of tail + chunk, line number there
    f.seek(0)
    while chunk := f.read(1 << 20):
        buf, start = tail + chunk, 0
        while (i := buf.find(needle, start)) >= 0:
            line += buf.count(b"\n", start, i + 1)
            start = i + 1
            found.append((base + start, line))
        keep = max(start, len(buf) - len(needle) + 1)  # a marker may straddle the next chunk
        line += buf.count(b"\n", start, keep)
        base, tail = base + keep, buf[keep:]
    return found


def _line(f: BinaryIO, offset: int) -> bytes:
    """The line that starts at ``offset`` with its newline (at most
    :data:`~dropkit.io._text.MAX_LINE_BYTES`)."""
    f.seek(offset)
    return f.readline(text.MAX_LINE_BYTES)


def _read_range(f: BinaryIO, start: int, end: int) -> bytes:
    f.seek(start)
    return f.read(max(0, end - start))


def _tags(block: str, sep: str) -> dict[str, list[str]]:
    tags: dict[str, list[str]] = {}
    for line in block.splitlines():
        fields = [f.strip() for f in line.split(sep)]
        while fields and fields[-1] == "":
            fields.pop()
        if fields and fields[0] and fields[0] != MAGIC:
            tags.setdefault(fields[0], fields[1:])
    return tags


def _number(token: str, decimal: str, path: Path, line: int, what: str) -> float:
    try:
        return float(token.replace(decimal, "."))
    except ValueError:
        raise ReaderError(path, f"{what}: not a number {token!r}", line=line) from None


@text.text_reader
def read(path: Path, hints: text.TextHints, *, segment: int | None = None,
         **_ignored: Any) -> Recording:
    """Read an ``.lvm`` file into a :class:`Recording` (SI units); called as
    ``read(path, fs_hz=…, segment=…)`` (:func:`~dropkit.io._text.text_reader`).

    ``hints`` are the keywords of :class:`~dropkit.io._text.TextHints`: ``fs_hz`` (Hz) is needed
    when the file has neither ``Delta_X`` nor an X column, else it must agree; ``units``
    applies to channels without ``Y_Unit_Label`` (default m/s²); the ``encoding`` must be
    ASCII-compatible. ``segment`` reads only that segment (0-based); default all segments,
    concatenated.
    """
    size = path.stat().st_size
    raw = text.read_head(path)
    enc = text.detect_encoding(raw, path, hints.encoding)
    if not enc.ascii_compatible:
        raise ReaderError(path, f"LVM in {enc.codec} is not supported (LabVIEW writes an "
                          "ASCII-compatible code page)")
    if not raw[enc.bom_len:].lstrip().startswith(MAGIC.encode()):
        raise ReaderError(path, f"not an LVM file (no {MAGIC!r} tag)", line=1)

    def decode(b: bytes, line: int) -> str:
        try:
            return b.decode(enc.codec)
        except UnicodeDecodeError as exc:
            raise ReaderError(path, f"cannot decode byte 0x{b[exc.start]:02x} as {enc.codec}",
                              line=line + b[:exc.start].count(b"\n")) from None

    with open(path, "rb") as f:
        marks = _markers(f)
        if not marks:
            raise ReaderError(path, "no ***End_of_Header*** (truncated header?)")
        file_block = decode(_read_range(f, enc.bom_len, marks[0][0]), 1)
        m = re.search(r"^Separator[\t,;]\s*(\w+)", file_block, re.MULTILINE)
        sep = {"comma": ",", "semicolon": ";"}.get(m.group(1).lower() if m else "tab", "\t")
        file_tags = _tags(file_block, sep)
        decimal = (file_tags.get("Decimal_Separator") or ["."])[0] or "."
        if decimal not in (".", ","):
            raise ReaderError(path, f"Decimal_Separator {decimal!r} is not '.' or ','")
        x_columns = (file_tags.get("X_Columns") or ["One"])[0].lower()

        segments = _segments(path, f, size, marks, sep, decode)
    if not segments:
        raise ReaderError(path, "no data rows (header only)", line=marks[-1][1])
    if segment is not None:
        if not 0 <= segment < len(segments):
            raise ReaderError(path, f"segment {segment} does not exist (file has "
                              f"{len(segments)})")
        segments = [segments[segment]]
    first = segments[0]
    for s in segments[1:]:
        if s.names != first.names or s.header.get("Delta_X") != first.header.get("Delta_X"):
            raise ReaderError(path, "segments differ in channels or Delta_X; read one with the "
                              "segment hint", line=s.header_line)

    names = first.names
    x_idx = [j for j, nm in enumerate(names) if nm == "X_Value"]
    all_idx = [j for j, nm in enumerate(names) if nm != "X_Value"]
    if not all_idx:
        raise ReaderError(path, "no channels in the X_Value row", line=first.data_line - 1)
    chan_idx = select_columns(path, hints.channels, all_idx, names)
    chan_names = [names[j] for j in chan_idx]
    dropped = [names[j] for j in all_idx if j not in chan_idx]
    has_x = bool(x_idx) and x_columns != "no"

    # units (Y_Unit_Label, one per channel)
    labels = _per_channel(first.header.get("Y_Unit_Label", []), all_idx, chan_idx)
    resolved, units_source = resolve_units(
        path, chan_names, labels, hints.units, line=first.header_line,
        what="Y_Unit_Label of channel")

    blocks = [text_block.stream_columns(
        path, offset=s.data_offset, encoding=enc, delimiter=sep, decimal=decimal,
        n_fields=s.n_fields, keep=chan_idx, time_col=x_idx[0] if has_x else None, time_scale=1.0,
        first_line=s.data_line, names=names, length=s.data_end - s.data_offset,
        est_rows=(s.data_end - s.data_offset) // max(1, first.n_fields) + 16) for s in segments]
    n_rows = [b.data.shape[1] for b in blocks]
    if sum(n_rows) == 0:
        raise ReaderError(path, "no data rows (header only)", line=first.data_line)
    data = blocks[0].data if len(blocks) == 1 else np.concatenate([b.data for b in blocks], axis=1)

    # sample rate: Delta_X, X column, hint — all present must agree
    sources: list[tuple[str, float]] = []
    vals = {_number(v, decimal, path, first.header_line, "Delta_X")
            for v in first.header.get("Delta_X", []) if v}
    if len(vals) > 1:
        raise ReaderError(path, f"channels have different Delta_X {sorted(vals)}; dropkit "
                          "needs one sample rate per recording", line=first.header_line)
    if vals:
        d0 = vals.pop()
        if not d0 > 0:
            raise ReaderError(path, f"Delta_X must be positive, got {d0}", line=first.header_line)
        sources.append(("Delta_X", 1.0 / d0))
    tb = blocks[0].time
    if tb is not None and tb.n >= 2:
        sources.append(("X_Value column", tb.fs_hz))
    fs_src, fs = agree_fs(path, sources, "no Delta_X, no X_Value column: give the fs_hz hint",
                          hint=hints.fs_hz)

    # segment continuity from X0 (or the X column)
    seg_info, flags, expected = [], [], None
    for s, b, n in zip(segments, blocks, n_rows, strict=True):
        x0s = s.header.get("X0", [])
        x0 = (b.time.first_s if b.time is not None else
              _number(x0s[0], decimal, path, s.header_line, "X0") if x0s and x0s[0] else None)
        seg_info.append({"x0": x0, "n": n})
        if expected is not None and x0 is not None and abs(x0 - expected) > 0.5 / fs:
            flags.append("gaps")
        expected = None if x0 is None else x0 + n / fs

    t0 = None
    if (file_tags.get("Time_Pref") or [""])[0].lower() == "absolute" and seg_info[0]["x0"]:
        # absolute X values count seconds since 1904-01-01 00:00 UTC (the LabVIEW epoch)
        t0 = LABVIEW_EPOCH + timedelta(seconds=seg_info[0]["x0"])
    meta: dict[str, Any] = {
        "header": {k: "\t".join(v) for k, v in file_tags.items()},
        "segment_header": {k: "\t".join(v) for k, v in first.header.items()},
        "segments": seg_info, "encoding": enc.name, "delimiter": sep, "decimal": decimal,
        "fs_source": fs_src, "units_source": units_source,
    }
    rec = build_recording(
        path, data, chan_names, resolved,
        [sum(b.nan_counts[k] for b in blocks) for k in range(len(chan_names))], fs_hz=fs,
        t0=t0, meta=meta, flags=flags, channel_map=hints.channel_map,
        sensor_range_g=hints.sensor_range_g, strict=hints.strict, dropped=dropped)
    return text.flag_cut_last_line(rec, path, enc)


def _segments(path: Path, f: BinaryIO, size: int, marks: Sequence[tuple[int, int]], sep: str,
              decode: Any) -> list[_Segment]:
    """The segments after the file header: header tags, names row, byte range of the rows."""
    out: list[_Segment] = []
    # with segment headers: marks[1:] close them; without ("No headers"): data follow marks[0]
    closing = list(marks[1:]) if len(marks) > 1 else [marks[0]]
    hdr_start = marks[0][0] + len(_line(f, marks[0][0]))
    for i, (off, line) in enumerate(closing):
        header: dict[str, list[str]] = {}
        if len(marks) > 1:
            seg_bytes = _read_range(f, hdr_start, off)  # the lines before the marker's
            seg_text = decode(seg_bytes, line - seg_bytes.count(b"\n"))
            lines = seg_text.splitlines()
            start = next((k for k, ln in enumerate(lines) if ln.startswith("Channels")), 0)
            header = _tags("\n".join(lines[start:]), sep)
        names_off = off + len(_line(f, off))
        names_row = _line(f, names_off)
        names_end = names_off + len(names_row)
        names = [c.strip() for c in decode(names_row, line + 1).rstrip("\r\n").split(sep)]
        if names and names[0] == "X_Value":
            data_off, data_line = names_end, line + 2
        else:  # no names row: generic names from the first data row
            data_off, data_line = names_off, line + 1
            names = ["X_Value"] + [f"ch{j}" for j in range(1, len(names))]
        while names and names[-1] in ("", "Comment"):
            names.pop()
        names = [nm or f"ch{j}" for j, nm in enumerate(names)]
        if i + 1 < len(closing):  # the rows end where the next segment header starts
            window_start = max(data_off, closing[i + 1][0] - (1 << 16))
            window = _read_range(f, window_start, closing[i + 1][0])
            k = window.rfind(b"\nChannels")
            if k < 0:  # the specification puts it before the tags with a value per channel
                raise ReaderError(path, f"segment {i + 2} has no Channels tag (NI's LVM "
                                  f"specification requires one): where the rows of segment "
                                  f"{i + 1} end is unknown", line=closing[i + 1][1])
            end = window_start + k + 1
        else:
            end = size
        hdr_start = end
        if end > data_off:
            first_row = _line(f, data_off)
            n_fields = len(decode(first_row, data_line).rstrip("\r\n").split(sep))
            out.append(_Segment(header, line, names, data_off, end, data_line,
                                max(n_fields, len(names))))
    return out


def _per_channel(values: Sequence[str], all_idx: Sequence[int],
                 chan_idx: Sequence[int]) -> list[str | None]:
    """The segment-header value of each channel in ``chan_idx`` (data column indices).

    NI's writer puts a channel's value in the channel's own column, the tag in column 0 (the
    first X_Value column): value ``values[j - 1]`` for the channel in column ``j`` — with
    ``X_Columns`` Multi every other cell is empty. A header with one value per channel and no
    such gaps (other writers) is read in channel order.
    """
    aligned = len(values) >= max(all_idx) or any(v == "" for v in values)
    out: list[str | None] = []
    for j in chan_idx:
        k = j - 1 if aligned else all_idx.index(j)
        out.append(values[k] if 0 <= k < len(values) and values[k] else None)
    return out


READER = ReaderSpec("lvm", sniff, read, suffixes=(".lvm",), priority=20,
                    options=(text.ENCODING,))
