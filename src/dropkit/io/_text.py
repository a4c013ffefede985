"""The head and the tokens of a text export (:mod:`dropkit.io.csv`, :mod:`dropkit.io.lvm`).

- :func:`read_head`, :func:`looks_binary`, :func:`detect_encoding` (BOM, then UTF-8, GB18030,
  cp1252), :func:`decode_head`: the first bytes, the encoding, the first lines with offsets;
- :func:`split_fields`, :func:`is_null`, :func:`is_number`, :func:`parse_number`,
  :func:`clock_kind`, :func:`parse_meta_line`: tokens and metadata lines;
- :func:`flag_cut_last_line`: a last line without a line end is warned about and flagged;
- :class:`TextHints`, :func:`text_reader`: the hints both readers take, and what they check
  first (an empty file; an :class:`OSError` becomes a ReaderError naming the file).

The numeric block below the head is streamed by :mod:`dropkit.io._text_block`. Lines are
numbered from 1, as an editor shows them.
"""

from __future__ import annotations

import codecs
import csv
import functools
import inspect
import re
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

from dropkit.errors import ReaderError
from dropkit.io._channels import ReaderWarning
from dropkit.io._spec import ReaderOption, non_empty_text
from dropkit.recording import Recording

#: a line of the head longer than this is refused: no data-acquisition export writes one, and a
#: binary file or a file without newlines is never read whole (rows:
#: :func:`dropkit.io._text_block.find_problem`)
MAX_LINE_BYTES = 1 << 20
#: bytes read first to find the layout; doubled up to :data:`MAX_HEAD_BYTES` for a long header
HEAD_BYTES = 1 << 16
MAX_HEAD_BYTES = 1 << 22
#: cells read as NaN (empty cells and the usual spellings of "not a number")
NULL_VALUES = ("", "NaN", "nan", "NAN", "-nan", "-NaN", "NA", "N/A", "n/a", "null", "NULL", "#N/A")
_NULL_SET = frozenset(NULL_VALUES)
#: tried in this order when a file has no BOM and no ``encoding`` hint
AUTO_ENCODINGS = ("utf-8", "gb18030", "cp1252")

#: byte-order marks and the codec of the text after each (tried in this order)
BOMS: tuple[tuple[bytes, str], ...] = (
    (codecs.BOM_UTF32_LE, "utf-32-le"),
    (codecs.BOM_UTF32_BE, "utf-32-be"),
    (codecs.BOM_UTF8, "utf-8"),
    (codecs.BOM_UTF16_LE, "utf-16-le"),
    (codecs.BOM_UTF16_BE, "utf-16-be"),
)
_ASCII_PROBE = "0123456789.,;\t\r\n+-eE Nna"
#: recording flag: the file's last line has no line end, so its last row may be cut short
TRUNCATED_LAST_LINE = "truncated_last_line"


@dataclass(frozen=True)
class TextEncoding:
    """How a text file is encoded.

    ``codec`` is a Python codec name that does not expect a BOM; ``bom_len`` bytes are skipped
    first. ``ascii_compatible`` says that ASCII characters are single bytes with their ASCII
    values (UTF-8, GB18030, cp1252, …), so the numeric block can be parsed without transcoding.
    """

    codec: str
    bom_len: int = 0

    @property
    def ascii_compatible(self) -> bool:
        try:
            return _ASCII_PROBE.encode(self.codec) == _ASCII_PROBE.encode("ascii")
        except (UnicodeError, LookupError):
            return False

    @property
    def name(self) -> str:
        return f"{self.codec}-bom" if self.bom_len else self.codec


@dataclass(frozen=True)
class Head:
    """The first complete lines of a file, decoded, with the byte offset where each one starts."""

    encoding: TextEncoding
    lines: tuple[str, ...]  # without line terminators
    offsets: tuple[int, ...]  # byte offset of each line; offsets[-1] = end of the last line
    at_eof: bool  # the head holds the whole file
    file_size: int


@dataclass(frozen=True)
class TextHints:
    """The hints both text readers take, declared once: the common hints of :mod:`dropkit.io`
    (``fs_hz`` in Hz, ``units``, ``channel_map``, ``sensor_range_g``, ``channels``), the
    text's ``encoding`` (a Python codec name; None: detected) and ``strict`` (refuse NaN
    values instead of flagging them)."""

    fs_hz: float | None = None
    units: str | None = None
    channel_map: Mapping[str, str] | None = None
    sensor_range_g: Mapping[str, float] | None = None
    channels: str | Sequence[str] | None = None
    encoding: str | None = None
    strict: bool = False


_HINT_NAMES = tuple(f.name for f in fields(TextHints))


def text_reader(read: Callable[..., Recording]) -> Callable[..., Recording]:
    """The reader ``read(path, *, fs_hz=None, …, strict=False, <options>, **_ignored)`` made of
    ``read(path, hints, *, <options>)``: the :class:`TextHints` keywords arrive as ``hints``,
    ``path`` as a :class:`~pathlib.Path`; an empty file is refused and an :class:`OSError`
    becomes a ReaderError naming the file."""

    @functools.wraps(read)
    def reader(path: str | Path, **given: Any) -> Recording:
        path = Path(path)
        hints = TextHints(**{k: given.pop(k) for k in _HINT_NAMES if k in given})
        try:
            if path.stat().st_size == 0:
                raise ReaderError(path, "empty file")
            return read(path, hints, **given)
        except OSError as exc:
            raise ReaderError(path, f"cannot read: {exc.strerror or exc}") from None

    sig = inspect.signature(read)
    own = [p for p in sig.parameters.values() if p.kind is p.KEYWORD_ONLY]
    common = [inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=f.default,
                                annotation=f.type) for f in fields(TextHints)]
    rest = inspect.Parameter("_ignored", inspect.Parameter.VAR_KEYWORD, annotation="Any")
    reader.__signature__ = sig.replace(  # type: ignore[attr-defined]
        parameters=[inspect.Parameter("path", inspect.Parameter.POSITIONAL_OR_KEYWORD,
                                      annotation="str | Path"), *common, *own, rest])
    return reader


def read_head(path: Path, n_bytes: int = HEAD_BYTES) -> bytes:
    with open(path, "rb") as f:
        return f.read(n_bytes)


def looks_binary(raw: bytes) -> bool:
    """True when ``raw`` has NUL bytes that are not UTF-16/32 padding, or many control bytes."""
    if raw[:4] == b"\x89MCA" or raw.startswith(tuple(b for b, _ in BOMS)):
        return raw[:4] == b"\x89MCA"
    if b"\x00" in raw and _utf16_without_bom(raw) is None:
        return True
    sample = raw[:4096]
    ctrl = sum(1 for b in sample if b < 32 and b not in (9, 10, 13, 12))
    return ctrl > max(2, len(sample) // 100)


def _utf16_without_bom(raw: bytes) -> str | None:
    """``utf-16-le``/``-be`` when every other byte is NUL (ASCII text in UTF-16), else None."""
    sample = raw[: 4096 - 4096 % 2]
    if len(sample) < 4:
        return None
    even, odd = sample[0::2], sample[1::2]
    if odd.count(0) > 0.9 * len(odd) and even.count(0) == 0:
        return "utf-16-le"
    if even.count(0) > 0.9 * len(even) and odd.count(0) == 0:
        return "utf-16-be"
    return None


def _paired_high_bytes(raw: bytes) -> bool:
    """Every run of bytes ≥ 0x80 has even length, as Chinese text in GBK/GB18030 has.

    cp1252 text such as ``m/s²]`` or ``µm`` has single high bytes that GB18030 would otherwise
    swallow into a bogus ideograph together with the next ASCII byte.
    """
    return all(len(run) % 2 == 0 for run in re.findall(rb"[\x80-\xff]+", raw))


def detect_encoding(raw: bytes, path: Path, hint: str | None = None) -> TextEncoding:
    """Encoding of a file starting with ``raw``; ``hint`` (any Python codec name) wins.

    Raises
    ------
    ReaderError
        An unknown ``hint``, or bytes that no candidate encoding decodes.
    """
    bom = next(((b, c) for b, c in BOMS if raw.startswith(b)), None)
    if hint is not None:
        try:
            codec = codecs.lookup(hint).name
        except LookupError:
            raise ReaderError(path, f"unknown encoding {hint!r} (a Python codec name)") from None
        reads_bom = codec in ("utf-8-sig", "utf-16", "utf-32")  # these take the BOM's order
        if reads_bom and bom is None:
            return TextEncoding("utf-8" if codec == "utf-8-sig"
                                else (_utf16_without_bom(raw) or f"{codec}-le"))
        if bom is not None and (reads_bom or bom[1] == codec):
            return TextEncoding(bom[1], len(bom[0]))
        return TextEncoding(codec)
    if bom is not None:
        return TextEncoding(bom[1], len(bom[0]))
    if utf16 := _utf16_without_bom(raw):
        return TextEncoding(utf16)
    cut = raw.rfind(b"\n") + 1 if len(raw) >= HEAD_BYTES else len(raw)
    sample = raw[: cut or len(raw)]
    for codec in AUTO_ENCODINGS:
        if codec == "gb18030" and not _paired_high_bytes(sample):
            continue
        try:
            sample.decode(codec)
        except UnicodeDecodeError:
            continue
        return TextEncoding(codec)
    raise ReaderError(path, "unknown encoding: not UTF-8, UTF-16/32 (BOM), GB18030 or cp1252; "
                      "pass the encoding hint")


def decode_head(path: Path, encoding: TextEncoding, *, max_bytes: int = MAX_HEAD_BYTES,
                min_lines: int = 64) -> Head:
    """Decode the first complete lines of ``path`` (at least ``min_lines`` when the file has them).

    Reads :data:`HEAD_BYTES` and doubles up to ``max_bytes``; refuses a first line longer than
    :data:`MAX_LINE_BYTES` without reading further.
    """
    size = path.stat().st_size
    n = HEAD_BYTES
    while True:
        with open(path, "rb") as f:
            raw = f.read(n)
        at_eof = len(raw) >= size
        dec = codecs.getincrementaldecoder(encoding.codec)(errors="strict")
        try:
            text = dec.decode(raw[encoding.bom_len:], final=at_eof)
        except UnicodeDecodeError as exc:
            pos = encoding.bom_len + exc.start
            line = raw[:pos].count(b"\n") + 1
            raise ReaderError(
                path, f"cannot decode byte 0x{raw[pos]:02x} at offset {pos} as {encoding.codec} "
                "(pass the encoding hint)", line=line) from None
        if not at_eof:
            # a line still open after MAX_LINE_BYTES is refused, measured but never held
            start = raw.rfind(b"\n") + 1
            if len(raw) - start > MAX_LINE_BYTES:
                raise _long_line(path, start, raw.count(b"\n") + 1, MAX_LINE_BYTES)
            cut = text.rfind("\n")
            if cut >= 0:
                text = text[: cut + 1]
        if at_eof or n >= max_bytes or text.count("\n") >= min_lines:
            break
        n *= 2
    parts = text.removesuffix("\n").split("\n") if text else []
    lines, offsets, pos = [], [], encoding.bom_len
    for k, part in enumerate(parts):
        if len(part) > MAX_LINE_BYTES:
            raise _long_line(path, pos, k + 1, MAX_LINE_BYTES)
        offsets.append(pos)
        pos += len((part + "\n").encode(encoding.codec))
        lines.append(part[:-1] if part.endswith("\r") else part)
    offsets.append(min(pos, size))
    return Head(encoding, tuple(lines), tuple(offsets), at_eof, size)


def line_bytes(path: Path, start: int, *, chunk: int = 1 << 20) -> int:
    """Bytes of the line that starts at byte ``start`` (without its line end), read ``chunk``
    bytes at a time: memory stays one chunk however long the line is."""
    n = 0
    with open(path, "rb") as f:
        f.seek(start)
        while buf := f.read(chunk):
            end = buf.find(b"\n")
            if end >= 0:
                return n + end - (1 if end and buf[end - 1] == 13 else 0)
            n += len(buf)
    return n


def _long_line(path: Path, start: int, line: int, limit: int) -> ReaderError:
    return ReaderError(path, f"line of {line_bytes(path, start)} bytes, longer than the limit of "
                       f"{limit} bytes; not a data-acquisition text export", line=line)


# -- tokens ------------------------------------------------------------------------------------
_NUM = r"[+-]?(?:\d+(?:{d}\d*)?|{d}\d+)(?:[eE][+-]?\d+)?|[+-]?inf(?:inity)?"
_NUMBER_RE = {d: re.compile(_NUM.format(d=re.escape(d)), re.IGNORECASE) for d in ".,"}
_ISO_STAMP = r"\d{4}-\d{2}-\d{2}[T ]\d{2}:\d{2}:\d{2}(?:\.\d+)?"
#: clock-time tokens a time column may hold instead of seconds (parsed by pyarrow as such)
_CLOCK_RE = {
    "datetime": re.compile(_ISO_STAMP),
    "datetime_tz": re.compile(_ISO_STAMP + r"(?:Z|[+-]\d{2}:?\d{2})"),
    "time": re.compile(r"\d{1,2}:\d{2}:\d{2}(?:\.\d+)?"),
}


def clock_kind(token: str) -> str | None:
    """``"datetime"``, ``"datetime_tz"`` (ISO 8601 with a zone), ``"time"`` (of day) or None."""
    return next((kind for kind, rx in _CLOCK_RE.items() if rx.fullmatch(token)), None)


def split_fields(line: str, delimiter: str) -> list[str]:
    """Fields of ``line``, quotes removed, whitespace stripped."""
    fields = (next(csv.reader([line], delimiter=delimiter), []) if '"' in line
              else line.split(delimiter))
    return [f.strip() for f in fields]


def is_null(token: str) -> bool:
    return token in _NULL_SET


def is_number(token: str, decimal: str) -> bool:
    """True for a float literal with decimal separator ``decimal`` (``.`` or ``,``)."""
    return _NUMBER_RE[decimal].fullmatch(token) is not None


def parse_number(token: str, decimal: str = ".") -> float | None:
    """A number from a header value: ``10000``, ``10.000`` (decimal comma file), ``10,000``,
    ``2,5 kHz``, ``1.0E-4``, ``100 us`` → scaled to Hz or s.

    ``decimal`` is the file's decimal separator: the other mark is a thousands separator. In a
    ``.`` file a lone ``,`` is a thousands separator only in the ``1,000`` pattern, else a
    decimal comma (DAQ headers are often localised while the data are not).
    Returns None when ``token`` does not start with a number.
    """
    m = re.match(r"\s*([+-]?(?:\d[\d.,]*)?\d(?:[eE][+-]?\d+)?|[+-]?[.,]\d+)\s*(\S*)", token)
    if not m:
        return None
    num = m.group(1)
    if decimal == ",":
        num = num.replace(".", "").replace(",", ".")
    elif "," in num and "." in num:
        num = num.replace(",", "")
    elif "," in num:
        thousands = re.fullmatch(r"[+-]?\d{1,3}(?:,\d{3})+", num) is not None
        num = num.replace(",", "" if thousands else ".")
    try:
        value = float(num)
    except ValueError:
        return None
    unit = m.group(2).lower()
    if unit in ("khz", "mhz"):
        return value * {"khz": 1e3, "mhz": 1e6}[unit]
    return value / {"ms": 1e3, "us": 1e6, "µs": 1e6, "μs": 1e6}.get(unit, 1.0)


def parse_meta_line(line: str, delimiter: str) -> tuple[str, str] | None:
    """``(key, value)`` of one metadata line, or None for a line that has no key.

    Understands ``key<delimiter>value[<delimiter>…]``, ``# key=value``, ``key: value`` and
    ``key,value`` / ``key;value`` / ``key<TAB>value`` whatever the data delimiter is. Several
    values are kept joined by the delimiter (e.g. LVM per-channel rows).
    """
    s = line.strip().lstrip("#%").strip().removeprefix("//").strip()
    if not s:
        return None
    seps = [c for c in dict.fromkeys((delimiter, "\t", ";", ",", "=", ":")) if c in s]
    if not seps:
        return None
    sep = min(seps, key=s.index)  # the earliest separator splits key from value
    if sep in "\t;,":
        fields = split_fields(s, sep)
        key, values = fields[0], fields[1:]
        while values and values[-1] == "":
            values.pop()
        value = sep.join(values)
    else:
        key, value = (p.strip().strip('"') for p in s.split(sep, 1))
    return (key, value) if key else None


def flag_cut_last_line(rec: Recording, path: Path, encoding: TextEncoding) -> Recording:
    """``rec`` with the flag :data:`TRUNCATED_LAST_LINE`, and a :class:`ReaderWarning`, when the
    file's last line has no line end; else ``rec``.

    Every writer dropkit knows ends each row with a line end; a file cut while it was written
    (a full disk, a logger switched off) ends mid-row, and a row cut inside a number
    (``0,019;0,6`` for ``0,019;0,625``) still parses. The row is kept (nothing lost) and flagged.
    Called on the finished recording, so a file the reader refuses gets no such warning.
    """
    size = path.stat().st_size
    n = min(size - encoding.bom_len, 4096)
    if n <= 0:
        return rec
    with open(path, "rb") as f:
        f.seek(size - n)
        raw = f.read(n)
    if raw.endswith("\n".encode(encoding.codec)):
        return rec
    last = raw.decode(encoding.codec, errors="replace").rsplit("\n", 1)[-1].strip()
    if not last:
        return rec
    warnings.warn(ReaderWarning(
        f"{path.name}: the last line ({last[:60]!r}) has no line end: the file may have been "
        f"cut while it was written and that row be incomplete (flag {TRUNCATED_LAST_LINE})"),
        stacklevel=2)
    return replace(rec, flags=(*rec.flags, TRUNCATED_LAST_LINE))


#: the ``encoding`` option both text readers take (one declaration, shared)
ENCODING = ReaderOption("encoding", "Text encoding of CSV/LVM (e.g. gb18030).",
                        check=non_empty_text)
