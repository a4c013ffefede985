"""MCAP files with faults that must never shorten or distort the data silently: messages that
do not decode, device clocks far off, damaged chunks. Files are written with ``mcap.writer``
from samples drawn here; the expectations are those samples, placed by their device time."""

from __future__ import annotations

import json
import struct
import warnings
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType, IndexType, Writer

from dropkit.errors import ReaderError
from dropkit.io import mcap as reader

FS = 10_000.0
NS = 1_000_000_000
T0_NS = 1_772_323_200_000_000_000  # 2026-03-01T00:00:00Z
BLOCK = 500  # samples per message: 50 ms at 10 kHz
TOPICS = ("/accel/rail", "/accel/sleeper", "/accel/ballast")


def _signals(n: int = 20_000) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(12)
    return {t: rng.standard_normal(n) for t in TOPICS}


def _message(x: np.ndarray, k: int, t0_ns: int) -> bytes:
    seg = x[k * BLOCK : (k + 1) * BLOCK]
    return json.dumps({"t0_ns": t0_ns + round(k * BLOCK * NS / FS), "sample_rate_hz": FS,
                       "unit": "m/s^2", "samples": seg.tolist()}).encode()


def _write(path: Path, signals: dict[str, np.ndarray], *, cut: dict[str, set[int]] | None = None,
           t0_ns: dict[tuple[str, int], int] | None = None, chunk_size: int = 64 << 10,
           compression: CompressionType = CompressionType.ZSTD,
           index_types: IndexType = IndexType.ALL) -> Path:
    """Blocks of every topic interleaved in time order, as a logger writes them. ``cut``:
    message numbers (0-based, per topic) written cut to half their bytes, like a logger that
    lost the start of its buffer (the chunk CRCs are those of the bytes written, so valid);
    ``t0_ns``: device time of a block, overriding the regular one."""
    cut, t0_ns = cut or {}, t0_ns or {}
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=chunk_size, compression=compression, index_types=index_types)
        w.start()
        sid = w.register_schema("acme.Block", "jsonschema", b"{}")
        cids = {t: w.register_channel(t, "json", sid) for t in signals}
        n_blocks = next(iter(signals.values())).size // BLOCK
        for k in range(n_blocks):
            for t, x in signals.items():
                data = _message(x, k, T0_NS)
                if (t, k) in t0_ns:
                    msg = json.loads(data)
                    msg["t0_ns"] = t0_ns[(t, k)]
                    data = json.dumps(msg).encode()
                if k in cut.get(t, ()):
                    data = data[: len(data) // 2]
                log = T0_NS + (k + 1) * round(BLOCK * NS / FS)
                w.add_message(cids[t], log_time=log, data=data, publish_time=log)
        w.finish()
    return path


def _read(path: Path, **hints):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rec = reader.read(path, **hints)
    return rec, [str(w.message) for w in caught if issubclass(w.category,
                                                              reader.McapSalvageWarning)]


# -- messages that do not decode -------------------------------------------------------------
def test_cut_first_message_skips_the_message_not_the_topic(tmp_path):
    """The sleeper's first message is cut (JSON ends mid-array). Its 500 samples are lost,
    nothing else: the other topics lose only the 500 samples before the sleeper's first
    readable block to the intersection alignment, so 19 500 of 20 000 samples remain, every
    value in place. (Before, the topic was skipped, re-created by its next message and its
    later chunks filtered out: 2 000 samples and no flag.)"""
    x = _signals()
    path = _write(tmp_path / "cut_first.mcap", x, cut={"/accel/sleeper": {0}})
    rec, notes = _read(path)
    assert rec.n_samples == 20_000 - BLOCK
    for t in TOPICS:
        np.testing.assert_array_equal(rec.data[rec.names.index(t)], x[t][BLOCK:])
    assert "undecodable_messages" in rec.flags
    bad = rec.meta["undecodable_messages"]
    assert list(bad) == ["/accel/sleeper"] and bad["/accel/sleeper"]["count"] == 1
    assert bad["/accel/sleeper"]["messages"] == [1]
    assert "JSONDecodeError" in bad["/accel/sleeper"]["first_reason"]
    assert rec.meta["alignment"]["channels"]["/accel/rail"]["trimmed_leading"] == BLOCK
    assert "skipped_topics" not in rec.meta
    assert any("/accel/sleeper" in n and "do not decode" in n for n in notes)
    with pytest.raises(ReaderError, match="strict.*/accel/sleeper"):
        reader.read(path, strict=True)


def test_cut_message_inside_the_record_is_a_flagged_gap(tmp_path):
    """Message 10 of the ballast (samples 5 000–5 499) is cut: NaN exactly there, flagged
    both as a gap and as an undecodable message; everything else is the samples written."""
    x = _signals()
    path = _write(tmp_path / "cut_mid.mcap", x, cut={"/accel/ballast": {10}})
    rec, _ = _read(path)
    assert rec.n_samples == 20_000
    expect = x["/accel/ballast"].copy()
    expect[10 * BLOCK : 11 * BLOCK] = np.nan
    np.testing.assert_array_equal(rec.data[rec.names.index("/accel/ballast")], expect)
    np.testing.assert_array_equal(rec.data[rec.names.index("/accel/rail")], x["/accel/rail"])
    assert {"gaps", "undecodable_messages"} <= set(rec.flags)
    assert rec.meta["undecodable_messages"]["/accel/ballast"]["messages"] == [11]
    assert rec.meta["gaps"]["total_missing_samples"] == BLOCK


def test_topic_whose_messages_never_decode_is_dropped_whole(tmp_path):
    """Every rail message is cut: the topic is skipped once, consistently (no message of it
    comes back later), said in ``skipped_topics``, and the other two keep all their samples."""
    x = _signals(8000)
    path = _write(tmp_path / "all_cut.mcap", x, cut={"/accel/rail": set(range(16))})
    rec, _ = _read(path)
    assert rec.names == ("/accel/sleeper", "/accel/ballast")
    assert rec.n_samples == 8000
    np.testing.assert_array_equal(rec.data, np.stack([x["/accel/sleeper"],
                                                      x["/accel/ballast"]]))
    (skip,) = rec.meta["skipped_topics"]
    assert skip["topic"] == "/accel/rail" and "cannot decode json" in skip["reason"]


# -- device clocks far off -------------------------------------------------------------------
DAY_NS = 86_400 * NS


@pytest.mark.parametrize(("block_t0", "jump"), [
    (0, "from 0 ns to 1772323200000000000 ns"),  # a block stamped at the epoch
    (T0_NS + 5 * 50_000_000 + DAY_NS, "from 1772323200350000000 ns to 1772409600250000000"),
], ids=["epoch", "day"])
def test_block_far_off_is_refused_naming_topic_and_jump(tmp_path, block_t0, jump):
    """One sleeper block stamped far off: filling the jump would take 124 TiB (t0 = 0) or
    864 M mostly-NaN samples (6.8 GB, a day); it is refused with a ReaderError naming the
    topic and the jump, before any large allocation. An explicit ``max_gap_s`` admits a
    known pause instead (here 2 s of NaN for a block stamped 2 s late)."""
    x = _signals(4000)
    path = _write(tmp_path / "clock.mcap", x, t0_ns={("/accel/sleeper", 5): block_t0})
    with pytest.raises(ReaderError, match=rf"/accel/sleeper: device time jumps {jump}.*"
                                          "clock fault"):
        reader.read(path)
    late = _write(tmp_path / "late.mcap", x,
                  t0_ns={("/accel/sleeper", 7): T0_NS + 7 * 50_000_000 + 2 * NS})
    with pytest.raises(ReaderError, match=r"/accel/sleeper: .*, 2 s of missing.*than the 1 s"):
        reader.read(late, max_gap_s=1.0)
    rec = reader.read(late, max_gap_s=3.0, align="union")
    sleeper = rec.data[rec.names.index("/accel/sleeper")]
    np.testing.assert_array_equal(sleeper[:3500], np.r_[x["/accel/sleeper"][:3500]])
    assert np.isnan(sleeper[3500 + BLOCK : 3500 + BLOCK + 20_000 - BLOCK]).all()
    assert "gaps" in rec.flags


def test_default_gap_limit_relative_and_absolute():
    """The default limit: 100 × the topic's duration, at least 60 s, at most 1 h."""
    from dropkit.io import _mcap_timeline as tl

    assert tl.gap_limit_s(20_000, FS) == 200.0      # 2 s of data: 200 s
    assert tl.gap_limit_s(1000, FS) == 60.0         # 0.1 s of data: the 60 s floor
    assert tl.gap_limit_s(36_000_000, FS) == 3600.0  # 1 h of data: the 1 h ceiling
    assert tl.gap_limit_s(10, FS, max_gap_s=5.0) == 5.0


def test_topics_a_day_apart_refused_in_union(tmp_path):
    """The ballast logger's clock is a day ahead: in union mode its padding would be a day of
    NaN; refused naming the topic. (Intersection already refuses topics that never overlap.)"""
    x = _signals(2000)
    shifted = {("/accel/ballast", k): T0_NS + DAY_NS + k * 50_000_000 for k in range(4)}
    path = _write(tmp_path / "apart.mcap", x, t0_ns=shifted)
    with pytest.raises(ReaderError, match=r"topic /accel/\w+: it starts .*clock fault"):
        reader.read(path, align="union")
    with pytest.raises(ReaderError, match="do not overlap"):
        reader.read(path)


@pytest.mark.parametrize("t0", [2**63, 2**64 + 5, -(2**63) - 1, 1e300, "nan"])
def test_t0_beyond_int64_ns_is_a_reader_error(tmp_path, t0):
    """A ``t0_ns`` beyond int64 (a garbled clock field) raised OverflowError; a float beyond
    range or NaN became a wrapped time. Each is a ReaderError naming the topic."""
    x = _signals(2000)
    path = tmp_path / "big.mcap"
    with open(path, "wb") as fh:  # block 1 with the raw value (json.dumps writes NaN as NaN)
        w = Writer(fh, chunk_size=1 << 16, compression=CompressionType.NONE)
        w.start()
        cid = w.register_channel("/accel/rail", "json", 0)
        for k in range(4):
            msg = json.loads(_message(x["/accel/rail"], k, T0_NS))
            if k == 1:
                msg["t0_ns"] = float("nan") if t0 == "nan" else t0
            w.add_message(cid, log_time=k, data=json.dumps(msg).encode(), publish_time=k)
        w.finish()
    with pytest.raises(ReaderError, match=r"/accel/rail.*(int64 ns range|not a number)"):
        reader.read(path)


def test_timestamp_composite_beyond_int64_is_a_reader_error(tmp_path):
    """A ``{sec, nanosec}`` stamp with ``sec`` near 2**63 (ROS 2 IMU with a garbled clock):
    the integer ns do not fit int64."""
    x = _signals(500)["/accel/rail"]
    path = tmp_path / "stamp.mcap"
    with open(path, "wb") as fh:
        w = Writer(fh, compression=CompressionType.NONE)
        w.start()
        cid = w.register_channel("/accel/rail", "json", 0)
        for k in range(3):
            sec = 2**62 if k == 1 else T0_NS // NS + k
            msg = {"timestamp": {"sec": sec, "nanosec": 0}, "sample_rate_hz": 1.0,
                   "unit": "m/s^2", "samples": [float(x[k])]}
            w.add_message(cid, log_time=k, data=json.dumps(msg).encode(), publish_time=k)
        w.finish()
    with pytest.raises(ReaderError, match=r"/accel/rail.*int64 ns range"):
        reader.read(path)


# -- damaged chunks --------------------------------------------------------------------------
def _top_records(data: bytes) -> list[tuple[int, int, int]]:
    """(opcode, offset, end) of the top-level records up to DataEnd (MCAP spec: opcode u8,
    length u64)."""
    out, pos = [], 8
    while pos + 9 <= len(data):
        op, n = struct.unpack_from("<BQ", data, pos)
        out.append((op, pos, pos + 9 + n))
        if op == 0x0F:  # DataEnd
            break
        pos += 9 + n
    return out


def _chunk_blocks(data: bytes, offset: int) -> list[tuple[int, int]]:
    """(channel id, first sample index) of each message in the chunk at ``offset``, from the
    JSON ``t0_ns`` of the message itself (records inflated with ``zstandard`` if need be)."""
    pos = offset + 9 + 8 + 8 + 8 + 4
    (clen,) = struct.unpack_from("<I", data, pos)
    compression = data[pos + 4 : pos + 4 + clen]
    pos += 4 + clen
    (rlen,) = struct.unpack_from("<Q", data, pos)
    records = data[pos + 8 : pos + 8 + rlen]
    if compression == b"zstd":
        import zstandard

        records = zstandard.ZstdDecompressor().decompress(records)
    out, pos = [], 0
    while pos < len(records):
        op, n = struct.unpack_from("<BQ", records, pos)
        if op == 0x05:  # Message: channel u16, sequence u32, log_time u64, publish_time u64
            (cid,) = struct.unpack_from("<H", records, pos + 9)
            t0 = json.loads(records[pos + 9 + 22 : pos + 9 + n])["t0_ns"]
            out.append((cid, round((t0 - T0_NS) * FS / NS)))
        pos += 9 + n
    return out


def _three_chunks(path: Path, compression: CompressionType = CompressionType.NONE,
                  index_types: IndexType = IndexType.ALL
                  ) -> tuple[dict[str, np.ndarray], list[tuple[int, int, int]]]:
    """Three topics of 4 000 samples in exactly three chunks (uncompressed by default, so a
    flipped sample byte is caught by the chunk CRC alone)."""
    x = _signals(4000)
    _write(path, x, chunk_size=90_000, compression=compression, index_types=index_types)
    chunks = [r for r in _top_records(path.read_bytes()) if r[0] == 0x06]
    assert len(chunks) == 3
    return x, chunks


def _expect_without(x: dict[str, np.ndarray], lost: list[tuple[int, int]]) -> np.ndarray:
    """The written samples with the blocks of a lost chunk NaN (channel ids 1, 2, 3 are the
    topics in TOPICS order, as registered)."""
    out = np.stack([x[t] for t in TOPICS])
    for cid, start in lost:
        out[cid - 1, start : start + BLOCK] = np.nan
    return out


@pytest.mark.parametrize("damage", ["crc", "compression"])
def test_damaged_middle_chunk_is_a_flagged_gap_and_the_last_chunk_is_kept(tmp_path, damage):
    """Chunk 2 of 3 with a flipped sample byte (valid framing, CRC mismatch) or an unknown
    compression name (``zstd`` → ``brot``): it is skipped and reported as damaged (flag, meta
    naming chunk 2 and the reason, a warning), its samples are a NaN gap, and chunk 3 is read
    exactly. Before, the file was 'truncated' at chunk 2 and chunk 3 was dropped."""
    path = tmp_path / "three.mcap"
    x, chunks = _three_chunks(path, CompressionType.NONE if damage == "crc"
                              else CompressionType.ZSTD)
    data = bytearray(path.read_bytes())
    _, c2, c2_end = chunks[1]
    lost = _chunk_blocks(bytes(data), c2)
    assert len({cid for cid, _ in lost}) == 3  # chunk 2 holds blocks of every topic
    if damage == "crc":
        data[c2_end - 50] ^= 0x01  # a digit of the last sample of chunk 2
        reason = "CRC mismatch"
    else:
        at = bytes(data).index(b"zstd", c2)
        data[at : at + 4] = b"brot"
        reason = "unsupported chunk compression 'brot'"
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    rec, notes = _read(bad)
    assert rec.names == TOPICS and rec.n_samples == 4000
    np.testing.assert_array_equal(rec.data, _expect_without(x, lost))
    assert {"damaged_chunks", "gaps"} <= set(rec.flags) and "salvaged" not in rec.flags
    (entry,) = rec.meta["damaged_chunks"]
    assert entry["chunk"] == 2 and entry["offset"] == c2 and reason in entry["reason"]
    assert entry["topics"] == sorted(TOPICS)
    assert any("chunk 2 at byte" in n and reason in n for n in notes)
    with pytest.raises(ReaderError, match="strict.*chunk 2"):
        reader.read(bad, strict=True)


@pytest.mark.parametrize("where", ["chunk_opcode", "chunk_length", "message_index"])
def test_damaged_record_header_resynchronised_from_the_chunk_index(tmp_path, where):
    """A damaged record header in the data section (chunk 2's opcode or length, or the
    opcode of the message index after it): the summary's chunk index, CRC-checked, still
    knows where chunk 2 and chunk 3 start and how long they are. Chunk 2's own header is
    replaced by its index entry (its records then pass their CRC: every sample kept); a
    damaged record between chunks is skipped to chunk 3 and reported. Without a chunk
    index, reading stops at the damage as for a truncated file (chunk 1 kept)."""
    path = tmp_path / "three.mcap"
    x, chunks = _three_chunks(path)
    data = bytearray(path.read_bytes())
    _, c2, c2_end = chunks[1]
    if where == "chunk_opcode":
        at = c2
        data[at] = 0x00
    elif where == "chunk_length":
        at = c2
        data[c2 + 1 : c2 + 9] = b"\xff" * 8
    else:
        at = c2_end
        assert data[at] == 0x07  # MessageIndex
        data[at] = 0x00
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    rec, notes = _read(bad)
    np.testing.assert_array_equal(rec.data, np.stack([x[t] for t in TOPICS]))
    assert "salvaged" not in rec.flags and "gaps" not in rec.flags
    if where == "message_index":
        (entry,) = rec.meta["damaged_chunks"]
        assert entry["offset"] == at and entry["resumed_at"] == chunks[2][1]
        assert entry["chunk"] is None and "invalid record opcode 0x00" in entry["reason"]
        assert any(f"resumed at byte {chunks[2][1]}" in n for n in notes)
    else:
        assert "damaged_chunks" not in rec.flags
    # the same damage without a chunk index: stops there, like a cut (chunk 1 kept)
    path = tmp_path / "noindex.mcap"
    x, chunks = _three_chunks(path, index_types=IndexType.NONE)
    data = bytearray(path.read_bytes())
    data[chunks[1][1]] = 0x00
    path.write_bytes(bytes(data))
    rec, notes = _read(path)
    assert "salvaged" in rec.flags and rec.meta["salvage"]["stop_offset"] == chunks[1][1]


@pytest.mark.parametrize("summary_crc", ["zeroed", "kept"])
def test_unverified_chunk_index_never_overrides_a_good_header(tmp_path, summary_crc):
    """Chunk 2's entry in the chunk index says a wrong length. With the summary CRC zeroed
    (a writer that stores none) the index is unverified and the good chunk header wins: every
    sample read, no flag. With the CRC kept, the mismatch is caught and the index ignored."""
    path = tmp_path / "three.mcap"
    x, chunks = _three_chunks(path)
    data = bytearray(path.read_bytes())
    (summary_start,) = struct.unpack_from("<Q", data, len(data) - 8 - 20)
    pos = summary_start
    while data[pos] != 0x02:  # Footer
        op, n = struct.unpack_from("<BQ", data, pos)
        if op == 0x08 and struct.unpack_from("<Q", data, pos + 9 + 16)[0] == chunks[1][1]:
            length_at = pos + 9 + 24  # start, end, chunk_start_offset, then chunk_length
            (length,) = struct.unpack_from("<Q", data, length_at)
            struct.pack_into("<Q", data, length_at, length + 7)
        pos += 9 + n
    if summary_crc == "zeroed":
        struct.pack_into("<I", data, len(data) - 8 - 4, 0)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    rec, notes = _read(bad)
    np.testing.assert_array_equal(rec.data, np.stack([x[t] for t in TOPICS]))
    assert rec.flags == () and notes == []
