"""Rebuild the official MCAP conformance files (github.com/foxglove/mcap, ``tests/conformance``).

The MCAP repository stores its 416 conformance ``.mcap`` files as Git LFS pointers; their
records are listed in the ``.json`` next to them. This module is a port of the generator
that made them — ``tests/conformance/scripts/generate-inputs.ts`` with
``variants/inputs.ts``, ``variants/types.ts`` and ``variants/generateTestVariants.ts`` — with
the records serialised by :mod:`mcap.records` (the ``mcap`` Python package):

* the six inputs (``NoData``, ``OneSchemalessMessage``, ``OneMessage``, ``OneAttachment``,
  ``OneMetadata``, ``TenMessages``: ten messages whose log times are out of order and repeat);
* the ten features, in the generator's order: chunked (``ch``), message index (``mx``),
  statistics (``st``), repeated schemas / channels in the summary (``rsh``, ``rch``),
  attachment / metadata / chunk indexes (``ax``, ``mdx``, ``chx``), summary offsets
  (``sum``) and padding (``pad``: three extra bytes ``01 ff ff`` at the end of every record
  that may have them — not Message, Chunk, DataEnd or Footer, nor the records inside a chunk);
* the generator's rules for which combinations exist (416 files).

``SHA256`` (``conformance_sha256.json``, made by :func:`official_digests` from the LFS
pointers) holds each official file's SHA-256: every rebuilt file is byte for byte the official
one. :func:`generate` also takes other inputs (``records``) and a chunk ``compression``
(``zstd``, ``lz4``; the official files are uncompressed), so that the same container variants
can carry messages dropkit decodes.
"""

from __future__ import annotations

import json
import struct
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Message,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

HERE = Path(__file__).parent
MAGIC = b"\x89MCAP0\r\n"
#: feature codes in the order of ``TestFeatures`` (types.ts): the combination order follows it
FEATURES = ("ch", "mx", "st", "rsh", "rch", "ax", "mdx", "chx", "sum", "pad")
_PAD = b"\x01\xff\xff"
_UNPADDED = (Message, Chunk, DataEnd, Footer)


def _ten_messages() -> list[McapRecord]:
    return [Message(channel_id=1, log_time=t, data=bytes([1, 2, 3]), publish_time=t,
                    sequence=seq)
            for seq, t in enumerate((0, 2, 1, 3, 3, 5, 4, 7, 8, 9))]


_SCHEMA = Schema(id=1, name="Example", encoding="c", data=bytes([4, 5, 6]))
_CHANNEL = Channel(id=1, topic="example", message_encoding="a", metadata={"foo": "bar"},
                   schema_id=1)
_ONE = Message(channel_id=1, log_time=2, data=bytes([1, 2, 3]), publish_time=1, sequence=10)

#: inputs.ts, in its order
INPUTS: dict[str, list[McapRecord]] = {
    "NoData": [],
    "OneSchemalessMessage": [
        Channel(id=1, topic="example", message_encoding="text", metadata={}, schema_id=0),
        _ONE,
    ],
    "OneMessage": [_SCHEMA, _CHANNEL, _ONE],
    "OneAttachment": [Attachment(log_time=2, create_time=1, name="myFile",
                                 media_type="application/octet-stream",
                                 data=bytes([1, 2, 3]))],
    "OneMetadata": [Metadata(name="myMetadata", metadata={"foo": "bar"})],
    "TenMessages": [_SCHEMA, _CHANNEL, *_ten_messages()],
}


@dataclass(frozen=True)
class Variant:
    base: str
    name: str
    features: frozenset[str]
    records: tuple[McapRecord, ...]


def _combinations(features: Sequence[str]) -> Iterator[frozenset[str]]:
    """``generateFeatureCombinations``: every subset, in the generator's order."""
    if not features:
        yield frozenset()
        return
    for rest in _combinations(features[1:]):
        yield rest
        yield rest | {features[0]}


def _valid(f: frozenset[str], records: Sequence[McapRecord]) -> bool:
    """The filters of ``generateTestVariants``: a feature needs what it indexes or repeats."""
    has = {cls: any(isinstance(r, cls) for r in records)
           for cls in (Attachment, Metadata, Schema, Channel, Message)}
    if "ax" in f and not has[Attachment] or "mdx" in f and not has[Metadata]:
        return False
    if "rsh" in f and not has[Schema] or "rch" in f and not has[Channel]:
        return False
    if not (has[Message] or has[Channel] or has[Schema]) and f & {"ch", "chx", "mx"}:
        return False
    if "sum" in f and not f & {"chx", "rsh", "rch", "mdx", "ax", "st"}:
        return False
    return not (f & {"chx", "mx"} and "ch" not in f)


def variants(inputs: dict[str, list[McapRecord]] | None = None) -> Iterator[Variant]:
    """Each valid feature combination of each input, named as the official files are."""
    for base, records in (INPUTS if inputs is None else inputs).items():
        for f in _combinations(FEATURES):
            if _valid(f, records):
                yield Variant(base, "-".join([base, *sorted(f)]), f, tuple(records))


def _serialise(record: McapRecord, pad: bool = False) -> bytes:
    b = RecordBuilder()
    record.write(b)
    raw = b.end()
    if not pad or isinstance(record, _UNPADDED):
        return raw
    return raw[:1] + struct.pack("<Q", len(raw) - 9 + len(_PAD)) + raw[9:] + _PAD


def _compress(data: bytes, compression: str) -> bytes:
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdCompressor().compress(data)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.compress(data)
    assert compression == ""
    return data


def generate(features: frozenset[str], records: Sequence[McapRecord], *,
             compression: str = "") -> bytes:
    """``generateFile`` of generate-inputs.ts: the file of one variant."""
    pad = "pad" in features
    out = bytearray(MAGIC)
    out += _serialise(Header(profile="", library=""), pad)
    chunked = "ch" in features
    use_mx = "mx" in features
    chunk = bytearray()  # records inside the chunk are never padded
    chunk_index: dict[int, list[tuple[int, int]]] = {}
    chunk_times: list[int] = []
    meta_idx: list[MetadataIndex] = []
    att_idx: list[AttachmentIndex] = []
    counts: dict[int, int] = {}
    n = {"schema": 0, "channel": 0, "attachment": 0, "metadata": 0, "message": 0}
    log_times: list[int] = []
    for r in records:
        if isinstance(r, (Schema, Channel)):
            n["schema" if isinstance(r, Schema) else "channel"] += 1
            if chunked:
                if isinstance(r, Channel) and use_mx:
                    chunk_index.setdefault(r.id, [])
                chunk += _serialise(r)
            else:
                out += _serialise(r, pad)
        elif isinstance(r, Message):
            n["message"] += 1
            counts[r.channel_id] = counts.get(r.channel_id, 0) + 1
            log_times.append(r.log_time)
            if chunked:
                if use_mx:
                    chunk_index.setdefault(r.channel_id, []).append((r.log_time, len(chunk)))
                chunk_times.append(r.log_time)
                chunk += _serialise(r)
            else:
                out += _serialise(r, pad)
        elif isinstance(r, Attachment):
            n["attachment"] += 1
            offset, raw = len(out), _serialise(r, pad)
            out += raw
            if "ax" in features:
                att_idx.append(AttachmentIndex(
                    offset=offset, length=len(raw), log_time=r.log_time,
                    create_time=r.create_time, data_size=len(r.data), name=r.name,
                    media_type=r.media_type))
        elif isinstance(r, Metadata):
            n["metadata"] += 1
            offset, raw = len(out), _serialise(r, pad)
            out += raw
            if "mdx" in features:
                meta_idx.append(MetadataIndex(offset=offset, length=len(raw), name=r.name))
    chunk_indexes: list[ChunkIndex] = []
    if chunked:
        start = len(out)
        data = _compress(bytes(chunk), compression)
        times = (min(chunk_times), max(chunk_times)) if chunk_times else (0, 0)
        raw = _serialise(Chunk(compression=compression, data=data, message_start_time=times[0],
                               message_end_time=times[1], uncompressed_crc=zlib.crc32(chunk),
                               uncompressed_size=len(chunk)))
        out += raw
        offsets, mx_len = {}, 0
        for cid, entries in chunk_index.items():
            offsets[cid] = len(out)
            rec = _serialise(MessageIndex(channel_id=cid, records=entries), pad)
            out += rec
            mx_len += len(rec)
        if "chx" in features:
            chunk_indexes.append(ChunkIndex(
                message_start_time=times[0], message_end_time=times[1], chunk_start_offset=start,
                chunk_length=len(raw), message_index_offsets=offsets,
                message_index_length=mx_len, compression=compression, compressed_size=len(data),
                uncompressed_size=len(chunk)))
    out += _serialise(DataEnd(data_section_crc=zlib.crc32(out)))
    summary_start = len(out)
    groups: list[tuple[int, int, int]] = []  # (opcode, start, length) of the summary groups

    def group(opcode: int, recs: Sequence[McapRecord]) -> None:
        g0 = len(out)
        for rec in recs:
            out.extend(_serialise(rec, pad))
        if len(out) > g0:
            groups.append((opcode, g0, len(out) - g0))

    if "rsh" in features:
        group(Opcode.SCHEMA, [r for r in records if isinstance(r, Schema)])
    if "rch" in features:
        group(Opcode.CHANNEL, [r for r in records if isinstance(r, Channel)])
    if "st" in features:
        group(Opcode.STATISTICS, [Statistics(
            message_count=n["message"], schema_count=n["schema"], channel_count=n["channel"],
            attachment_count=n["attachment"], metadata_count=n["metadata"],
            chunk_count=1 if chunked else 0,
            message_start_time=min(log_times, default=0),
            message_end_time=max(log_times, default=0), channel_message_counts=counts)])
    group(Opcode.METADATA_INDEX, meta_idx)
    group(Opcode.ATTACHMENT_INDEX, att_idx)
    group(Opcode.CHUNK_INDEX, chunk_indexes)
    has_summary = len(out) != summary_start
    offset_start = 0
    if "sum" in features:
        offset_start = len(out)
        for opcode, g0, length in groups:
            out += _serialise(SummaryOffset(group_opcode=opcode, group_start=g0,
                                            group_length=length), pad)
    footer_head = struct.pack("<BQQQ", Opcode.FOOTER, 20,
                              summary_start if has_summary else 0, offset_start)
    crc = zlib.crc32(footer_head, zlib.crc32(out[summary_start:]))
    out += footer_head + struct.pack("<I", crc)
    out += MAGIC
    return bytes(out)


def official_digests(data_dir: Path) -> dict[str, str]:
    """{variant name: SHA-256} of the official files, from the Git LFS pointers that
    ``tests/conformance/data/*/*.mcap`` are in the MCAP repository (run once to make
    ``conformance_sha256.json``)."""
    out = {}
    for p in sorted(data_dir.glob("*/*.mcap")):
        fields = dict(line.split(" ", 1) for line in p.read_text().splitlines() if line)
        out[p.stem] = fields["oid"].removeprefix("sha256:")
    return out


#: SHA-256 of each official conformance file (see :func:`official_digests`)
SHA256: dict[str, str] = json.loads((HERE / "conformance_sha256.json").read_text())
