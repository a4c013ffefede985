"""Record-level scan of an MCAP file that survives truncation and damage.

Why dropkit keeps its own scanner instead of the readers of the ``mcap`` package, for
correctness: the indexed ``SeekingReader`` needs the summary section at the end of the file
and raises ``KeyError`` on 112 of the 416 valid files of the official conformance suite, and
the streaming readers stop with an exception at the first incomplete or damaged record,
losing the messages already read and everything after a damaged chunk. A field logger that
loses power leaves exactly such a file: the magic, the header, complete chunks, then a chunk
cut somewhere, and no summary or footer. :func:`scan` walks the data section record by record
(MCAP spec, "Records"), parses the records with :mod:`mcap.records`, reads every message in
and outside chunks, and tells the caller in :class:`ScanResult` what it skipped, where and
why. ``tests/test_io_mcap_conformance.py`` holds it to the official conformance files.

Truncation: the scan stops cleanly at the first record that is incomplete; the messages of
every complete record before it are kept. A chunk is compressed and CRC-checked as a whole,
so a cut chunk is dropped entirely — its first messages could be decompressed, but not
verified. Messages written outside chunks (an unchunked file) are kept up to the last
complete one.

Damage: a chunk whose records do not match its CRC, whose compression is unknown or whose data
does not inflate or parse is skipped and listed in ``ScanResult.damaged``; its record length
still frames it, so the scan goes on after it. So is a chunk whose data inflates to more than
its header states or than the chunk limit (:func:`dropkit.io._mcap_inflate.chunk_limit`):
inflation stops there, so a decompression bomb costs no more memory than a genuine chunk may. A
damaged record header (an invalid opcode, a length running past the file) ends the scan like a
cut — unless the summary section (checked against its CRC where it has one) has a chunk index:
then the scan resynchronises at the next indexed chunk and lists the skipped span, and an
invalid header at an indexed chunk (or, when the summary passed its CRC, one that disagrees with
its entry) is read with the index's length (its records still pass their CRC). Records with
reserved opcodes (0x00, 0x10–0x7F: zero-filled tails, damaged headers) count as damaged headers;
application records (0x80–0xFF) are skipped as the MCAP spec says and counted in
``unknown_records``.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections import Counter, deque
from collections.abc import Callable, Generator, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO, NamedTuple

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, Header, Metadata, Schema

from dropkit.io._mcap_inflate import inflate_chunk, max_chunk_bytes_from_env

#: the 8 bytes every MCAP file starts (and ends) with (MCAP spec, "Magic")
MAGIC = b"\x89MCAP0\r\n"

_RECORD_HEAD = struct.Struct("<BQ")  # opcode u8, record length u64
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel_id u16, sequence u32, log_time, publish_time u64
_MESSAGE_HEAD_SIZE = _MESSAGE_HEAD.size  # 22 bytes
_KNOWN_OPCODES = frozenset(int(op) for op in Opcode)

_FOOTER = struct.Struct("<BQQQI")  # opcode, length (20), summary start, offsets start, crc
#: what a damaged record raises while it is parsed (ends the scan like a truncation)
_RECORD_ERRORS = (McapError, struct.error, UnicodeDecodeError, ValueError, EOFError,
                  OverflowError, MemoryError)
#: pseudo-opcode of a span the scan skipped to the next indexed chunk (body: its damage entry)
_DAMAGED = -1
#: chunks of at least this many (compressed) bytes are inflated on a worker thread, smaller
#: ones on the caller's thread
LARGE_CHUNK_BYTES = 64 << 10
#: chunks inflating on worker threads while the caller works through the one before them;
#: with two, the workers took the caller's core on a 2-core machine (ingest 4 % slower)
INFLATE_AHEAD = 1


class RawMessage(NamedTuple):
    """One Message record: ``log_time`` is kept for provenance only, never used as sample time.

    ``data`` is a view into the record or into its inflated chunk.
    """

    channel_id: int
    sequence: int
    log_time: int
    data: memoryview


@dataclass
class ScanResult:
    """What the scan found besides the messages (filled while :func:`scan` runs).

    ``complete`` is True when the data section ended with its DataEnd record; otherwise
    ``stop_reason`` and ``stop_offset`` (bytes from the file start) tell where and why reading
    stopped, and ``last_good_offset`` is the end of the last record whose messages were kept.
    """

    header: dict[str, str] = field(default_factory=dict)
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    complete: bool = False
    stop_reason: str | None = None
    stop_offset: int | None = None
    last_good_offset: int = 0
    n_chunks: int = 0
    n_messages: int = 0
    file_size: int = 0
    unknown_records: Counter[int] = field(default_factory=Counter)  # opcode ≥ 0x80 → count
    #: chunks skipped as damaged, in file order: ``chunk`` (1-based number in the file),
    #: ``offset`` and ``bytes`` of the skipped span, ``reason``, the chunk's ``log_time_ns``
    #: range when its header was readable, ``channels`` when the chunk index lists them and
    #: ``resumed_at`` when reading went on at the next chunk the summary's index lists
    damaged: list[dict[str, Any]] = field(default_factory=list)


class NotMcapError(Exception):
    """The file does not start with the MCAP magic (the reader turns it into a ReaderError)."""


def has_magic(path: Path) -> bool:
    """True when ``path`` starts with the MCAP magic; never raises."""
    try:
        with open(path, "rb") as fh:
            return fh.read(len(MAGIC)) == MAGIC
    except (OSError, ValueError):
        return False


def _parse(cls: Any, body: bytes) -> Any:
    return cls.read(ReadDataStream(io.BytesIO(body)))


class _ChunkIndexes(dict[int, ChunkIndex]):
    """Chunk indexes by chunk offset; ``verified``: the summary passed its CRC."""

    verified = False


def _summary_chunks(fh: BinaryIO, size: int, result: ScanResult) -> _ChunkIndexes:
    """Chunk indexes of the summary section by chunk offset (MCAP spec, "Footer", "Summary
    Section"); its schemas and channels go to ``result`` (records in the data section, read
    later, take their place). Empty when the file has no footer or summary, or when either
    is damaged (a summary CRC mismatch, a record that does not parse): the scan then relies
    on the data section alone."""
    none = _ChunkIndexes()
    tail = _FOOTER.size + len(MAGIC)
    if size < len(MAGIC) + tail:
        return none
    fh.seek(size - tail)
    raw = fh.read(tail)
    if raw[_FOOTER.size :] != MAGIC:
        return none
    opcode, length, start, _offsets, crc = _FOOTER.unpack_from(raw)
    if opcode != Opcode.FOOTER or length != 20 or not len(MAGIC) <= start < size - tail:
        return none
    fh.seek(start)
    body = fh.read(size - tail - start)
    if crc != 0 and zlib.crc32(raw[: _FOOTER.size - 4], zlib.crc32(body)) != crc:
        return none
    chunks: dict[int, ChunkIndex] = {}
    found = ScanResult()  # schemas and channels, kept only when the whole summary parses
    pos = 0
    try:
        while pos < len(body):
            op, n = _RECORD_HEAD.unpack_from(body, pos)
            rec = body[pos + _RECORD_HEAD.size : pos + _RECORD_HEAD.size + n]
            if len(rec) != n:
                return none
            if op == Opcode.CHUNK_INDEX:
                index = _parse(ChunkIndex, rec)
                chunks[index.chunk_start_offset] = index
            elif op in (Opcode.SCHEMA, Opcode.CHANNEL):
                _other_record(op, rec, found)
            pos += _RECORD_HEAD.size + n
    except _RECORD_ERRORS:
        return none
    result.schemas.update(found.schemas)
    result.channels.update(found.channels)
    out = _ChunkIndexes((k, chunks[k]) for k in sorted(chunks))
    out.verified = crc != 0
    return out


def scan(fh: BinaryIO, result: ScanResult, *, validate_crcs: bool = True,
         wanted: Callable[[int], bool] | None = None,
         max_chunk_bytes: int | None = None) -> Iterator[RawMessage]:
    """Yield the Message records of an open MCAP file in file order, filling ``result``.

    Chunks are decompressed (and CRC-checked) ahead on worker threads (:data:`INFLATE_AHEAD`),
    so that the next chunks inflate while the caller works through the messages of this one;
    zstd and zlib release the GIL. What the scan reports is what a record-by-record scan
    would, in file order.

    Parameters
    ----------
    fh : binary file
        Positioned anywhere; the scan starts at byte 0.
    result : ScanResult
        Receives schemas, channels, metadata and, at the end, how the scan stopped.
    validate_crcs : bool
        Check the CRC-32 of each chunk's uncompressed records when the writer stored one; a
        chunk that does not match is skipped and listed in ``result.damaged``.
    wanted : callable, optional
        ``wanted(channel_id)``; messages of other channels are skipped before copying.
    max_chunk_bytes : int, optional
        Most bytes one chunk's records may inflate to (default
        :data:`~dropkit.io._mcap_inflate.MAX_CHUNK_ENV` when set, else
        :func:`~dropkit.io._mcap_inflate.chunk_limit`'s rule); inflation stops there, or at the
        size the chunk header states when that is less, and the chunk is listed in
        ``result.damaged``.

    Raises
    ------
    NotMcapError
        The file does not start with the MCAP magic.
    ValueError
        :data:`~dropkit.io._mcap_inflate.MAX_CHUNK_ENV` is set to something other than a
        positive integer.
    """
    if max_chunk_bytes is None:
        max_chunk_bytes = max_chunk_bytes_from_env()
    fh.seek(0, io.SEEK_END)
    size = fh.tell()
    result.file_size = size
    fh.seek(0)
    if fh.read(len(MAGIC)) != MAGIC:
        raise NotMcapError
    result.last_good_offset = len(MAGIC)
    index = _summary_chunks(fh, size, result)
    fh.seek(len(MAGIC))
    with ThreadPoolExecutor(max_workers=INFLATE_AHEAD, thread_name_prefix="mcap-inflate") as pool:
        # records in file order, each with the application records counted just before it;
        # up to INFLATE_AHEAD chunks wait here while they inflate
        queue: deque[tuple[int, int, int, Any, dict[int, int]]] = deque()
        unknown: Counter[int] = Counter()  # application records since the last record yielded
        for rec in _records(fh, result, size, pool, (validate_crcs, max_chunk_bytes), unknown,
                            index):
            queue.append((*rec, dict(unknown)))
            unknown.clear()
            while queue and (rec[0] != Opcode.CHUNK or len(queue) > INFLATE_AHEAD):
                if not (yield from _use(queue.popleft(), result, wanted)):
                    return
        while queue:
            if not (yield from _use(queue.popleft(), result, wanted)):
                return
        result.unknown_records.update(unknown)


def _use(item: tuple[int, int, int, Any, dict[int, int]], result: ScanResult,
         wanted: Callable[[int], bool] | None) -> Generator[RawMessage, None, bool]:
    """Yield the messages of one record (everything before it was good); False when the scan
    stops at it."""
    opcode, offset, end, body, unknown_before = item
    result.unknown_records.update(unknown_before)
    if opcode == Opcode.CHUNK:
        return (yield from _chunk_messages_of(offset, end, body, result, wanted))
    if opcode == _DAMAGED:
        result.damaged.append(body)
        result.last_good_offset = end
        return True
    try:
        if opcode == Opcode.MESSAGE:
            if len(body) < _MESSAGE_HEAD_SIZE:
                raise ValueError(f"message record of {len(body)} bytes is shorter than its header")
            channel_id, sequence, log_time, _publish = _MESSAGE_HEAD.unpack_from(body, 0)
            msg = RawMessage(channel_id, sequence, log_time, memoryview(body)[_MESSAGE_HEAD_SIZE:])
            result.last_good_offset = end
            if wanted is None or wanted(msg.channel_id):
                result.n_messages += 1
                yield msg
        else:
            _other_record(opcode, body, result)
            result.last_good_offset = end
    except _RECORD_ERRORS as exc:
        _stop(result, f"corrupt {Opcode(opcode).name} record ({type(exc).__name__}: {exc})",
              offset)
        return False
    return True


def _stop(result: ScanResult, reason: str, at: int) -> None:
    result.stop_reason = reason
    result.stop_offset = at
    result.complete = False


@dataclass(frozen=True)
class _PendingChunk:
    """A chunk being inflated, with what a damage report says about it."""

    number: int  # 1-based, in file order
    inflated: Future
    log_time_ns: tuple[int, int] | None  # message_start_time, message_end_time of its header
    channels: tuple[int, ...] | None  # channel ids with messages in it, per the chunk index


def _records(fh: BinaryIO, result: ScanResult, size: int, pool: ThreadPoolExecutor,
             inflate_args: tuple[bool, int | None], unknown: Counter[int],
             index: _ChunkIndexes) -> Iterator[tuple[int, int, int, Any]]:
    """(opcode, offset, end, body) of the records the scan uses, in file order; a chunk's body
    is a :class:`_PendingChunk`. Application records (0x80–0xFF) are counted in ``unknown``
    (the scan adds them to ``result`` in file order, once it has used the records before
    them); DataEnd ends the iteration with ``complete``.

    A cut or invalid record (a damaged opcode or length) ends the iteration with
    ``result.stop_reason`` set — unless the summary's chunk ``index`` lists a chunk after it:
    then a :data:`_DAMAGED` item reports the skipped span and reading goes on at that chunk.
    Where the index lists a chunk, its length wins over a record header that is not a chunk's
    or runs past the file — and over any other chunk length when the summary passed its CRC
    (an unverified index must not override a good header)."""
    offset = len(MAGIC)
    # compressed-chunk buffers in rotation: the workers inflate INFLATE_AHEAD of them while the
    # next chunk is read into the last (the scan uses a chunk before it reads the one after)
    bufs = [bytearray() for _ in range(INFLATE_AHEAD + 1)]
    starts = list(index)  # ascending
    n_chunks = 0
    while True:
        head = fh.read(_RECORD_HEAD.size)
        if len(head) == 0:
            _stop(result, "file ends without the DataEnd record (logging interrupted?)", offset)
            return
        problem = None
        body_start = offset + _RECORD_HEAD.size
        if len(head) < _RECORD_HEAD.size:
            problem = f"record header cut after {len(head)} of 9 bytes"
        else:
            opcode, length = _RECORD_HEAD.unpack(head)
            known = index.get(offset)
            if known is not None:
                want = known.chunk_length - _RECORD_HEAD.size
                header_ok = opcode == Opcode.CHUNK and length <= size - body_start
                if (header_ok and index.verified or not header_ok) and (
                        want <= size - body_start and (opcode, length) != (Opcode.CHUNK, want)):
                    opcode, length = Opcode.CHUNK, want
            if opcode not in _KNOWN_OPCODES and opcode < 0x80:
                # 0x00 and 0x10–0x7F are reserved, never written: corrupt or zero-filled data
                problem = f"invalid record opcode 0x{opcode:02x} (corrupt or zero-filled data)"
            elif length > size - body_start:
                name = Opcode(opcode).name if opcode in _KNOWN_OPCODES else hex(opcode)
                problem = f"{name} record of {length} bytes cut after {size - body_start} bytes"
        if problem is not None:
            later = next((k for k in starts if k > offset), None)
            if later is None:
                _stop(result, problem, offset)
                return
            inside = [i for i, k in enumerate(starts) if k <= offset < k + index[k].chunk_length]
            yield _DAMAGED, offset, later, {
                "chunk": inside[0] + 1 if inside else None, "offset": offset,
                "bytes": later - offset, "reason": problem, "resumed_at": later,
            }
            n_chunks = starts.index(later)
            offset = later
            fh.seek(later)
            continue
        end = body_start + length
        if opcode == Opcode.DATA_END or opcode == Opcode.FOOTER:
            result.complete = True
            result.last_good_offset = end
            return
        if opcode == Opcode.CHUNK:
            k = n_chunks % len(bufs)
            n_chunks += 1
            if len(bufs[k]) < length:
                bufs[k] = bytearray(length)
            got = fh.readinto(memoryview(bufs[k])[:length])
            if got != length:
                _stop(result, f"CHUNK record of {length} bytes cut after {got} bytes", offset)
                return
            chunk = memoryview(bufs[k])[:length]
            if length >= LARGE_CHUNK_BYTES:
                inflated: Future = pool.submit(inflate_chunk, chunk, *inflate_args)
            else:  # a thread hand-off and a mapping cost more than a small chunk's inflation
                inflated = Future()
                try:
                    inflated.set_result(inflate_chunk(chunk, *inflate_args))
                except Exception as exc:  # noqa: BLE001 - raised again by .result(), as a worker's
                    inflated.set_exception(exc)
            known = index.get(offset)
            body: Any = _PendingChunk(
                n_chunks, inflated, struct.unpack_from("<QQ", chunk) if length >= 16 else None,
                tuple(known.message_index_offsets) if known is not None else None)
        elif opcode in (Opcode.MESSAGE, Opcode.SCHEMA, Opcode.CHANNEL, Opcode.HEADER,
                        Opcode.METADATA):
            body = fh.read(length)
        else:  # indexes, attachments, statistics, application records 0x80–0xFF (skipped)
            if opcode >= 0x80:
                unknown[opcode] += 1
            fh.seek(length, io.SEEK_CUR)
            offset = end
            result.last_good_offset = end
            continue
        yield opcode, offset, end, body
        offset = end


def _chunk_messages_of(offset: int, end: int, chunk: _PendingChunk, result: ScanResult,
                       wanted: Callable[[int], bool] | None) -> Generator[RawMessage, None, bool]:
    """Yield the messages of an inflated chunk. A damaged one (CRC mismatch, unknown
    compression, data that does not inflate or parse) is skipped and reported in
    ``result.damaged``: its record length framed it, so the scan goes on after it."""
    try:
        records, crc_problem = chunk.inflated.result()
        if crc_problem is not None:
            raise McapError(crc_problem)
        messages = _chunk_messages(records, result, wanted)
    except _RECORD_ERRORS as exc:
        reason = str(exc) if isinstance(exc, McapError) else f"{type(exc).__name__}: {exc}"
        entry: dict[str, Any] = {"chunk": chunk.number, "offset": offset, "bytes": end - offset,
                                 "reason": reason}
        if chunk.log_time_ns is not None:
            entry["log_time_ns"] = list(chunk.log_time_ns)
        if chunk.channels is not None:
            entry["channels"] = list(chunk.channels)
        result.damaged.append(entry)
        result.last_good_offset = max(result.last_good_offset, end)
        return True
    result.n_chunks += 1
    result.n_messages += len(messages)
    result.last_good_offset = max(result.last_good_offset, end)
    yield from messages
    return True


def _chunk_messages(records: bytes, result: ScanResult,
                    wanted: Callable[[int], bool] | None) -> list[RawMessage]:
    """Messages of one decompressed chunk; schemas and channels inside it go to ``result``."""
    view = memoryview(records)
    pos = 0
    n = len(records)
    unpack_head = _RECORD_HEAD.unpack_from
    unpack_msg = _MESSAGE_HEAD.unpack_from
    message_op = int(Opcode.MESSAGE)
    found: list[RawMessage] = []
    while pos < n:
        if n - pos < _RECORD_HEAD.size:
            raise ValueError("chunk records end inside a record header")
        opcode, length = unpack_head(view, pos)
        start = pos + _RECORD_HEAD.size
        stop_at = start + length
        if stop_at > n:
            raise ValueError("chunk record runs past the end of its chunk")
        if opcode == message_op:
            if length < _MESSAGE_HEAD_SIZE:
                raise ValueError("message record shorter than its header")
            channel_id, sequence, log_time, _ = unpack_msg(view, start)
            if wanted is None or wanted(channel_id):
                found.append(RawMessage(channel_id, sequence, log_time,
                                        view[start + _MESSAGE_HEAD_SIZE : stop_at]))
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            _other_record(opcode, bytes(view[start:stop_at]), result)
        pos = stop_at
    return found


def _other_record(opcode: int, body: bytes, result: ScanResult) -> None:
    if opcode == Opcode.SCHEMA:
        schema = _parse(Schema, body)
        result.schemas[schema.id] = schema
    elif opcode == Opcode.CHANNEL:
        channel = _parse(Channel, body)
        result.channels[channel.id] = channel
    elif opcode == Opcode.HEADER:
        header = _parse(Header, body)
        result.header = {"profile": header.profile, "library": header.library}
    elif opcode == Opcode.METADATA:
        meta = _parse(Metadata, body)
        result.metadata[meta.name] = dict(meta.metadata)
