"""Broken MCAP files: truncation at arbitrary offsets, empty, CSV in disguise, random bytes,
zero-filled tail, corrupt chunk. Each must give a Recording flagged ``salvaged`` (with a
warning) or a ReaderError — never another exception.

The good file is written by :func:`dropkit.io.mcap_export.write_batched_mcap` with small chunks
(≈ 4 KiB) so that truncation points fall between and inside many chunks; the expected salvaged
samples are a prefix of the samples that went in.
"""

from __future__ import annotations

import io
import struct
import warnings
from pathlib import Path

import numpy as np
import pytest

from dropkit.errors import ReaderError
from dropkit.io import _mcap_scan as mcap_scan
from dropkit.io import mcap as reader
from dropkit.io._mcap_scan import ScanResult, scan
from dropkit.io.mcap_export import write_batched_mcap
from dropkit.recording import Channel, Recording

FS = 10_000.0


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> tuple[Path, Recording]:
    rng = np.random.default_rng(42)
    rec = Recording(rng.standard_normal((2, 6000)), FS,
                    (Channel("a", "rail"), Channel("b", "sleeper")))
    path = tmp_path_factory.mktemp("mcap") / "good.mcap"
    write_batched_mcap(rec, path, block_size=250, chunk_size=4096, compression="zstd")
    return path, rec


def _cut(src: Path, dst: Path, n: int) -> Path:
    dst.write_bytes(src.read_bytes()[:n])
    return dst


@pytest.mark.parametrize("large_chunk_bytes", [0, 1 << 40], ids=["worker", "inline"])
def test_truncated_at_many_offsets_salvaged_or_refused(good, tmp_path, monkeypatch,
                                                       large_chunk_bytes):
    """Cut at 40 offsets spread over the whole file (and a few just past the magic): every
    outcome is either a ReaderError or a salvaged prefix of the original samples — with the
    chunks inflated on the worker thread, and inline."""
    monkeypatch.setattr(mcap_scan, "LARGE_CHUNK_BYTES", large_chunk_bytes)
    path, rec = good
    size = path.stat().st_size
    offsets = sorted({*np.linspace(9, size - 1, 40).astype(int).tolist(), 8, 9, 20, 100})
    n_salvaged = 0
    for n in offsets:
        cut = _cut(path, tmp_path / f"cut{n}.mcap", n)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                got = reader.read(cut)
            except ReaderError as exc:
                assert "truncated" in str(exc) or "no messages" in str(exc), str(exc)
                continue
        if "salvaged" not in got.flags:
            # the cut fell after the DataEnd record: summary lost, every sample kept
            np.testing.assert_array_equal(got.data, rec.data)
            continue
        n_salvaged += 1
        assert any(issubclass(w.category, reader.McapSalvageWarning) for w in caught)
        assert got.meta["salvage"]["kept_bytes"] <= n
        k = got.n_samples
        assert 0 < k < rec.n_samples
        np.testing.assert_array_equal(got.data, rec.data[:, :k])
    assert n_salvaged > 20  # most cuts land inside the data section and keep something


def test_truncated_strict_is_refused(good, tmp_path):
    path, _ = good
    cut = _cut(path, tmp_path / "half.mcap", path.stat().st_size // 2)
    with pytest.raises(ReaderError, match="strict"):
        reader.read(cut, strict=True)


def test_zero_filled_tail_is_salvaged(good, tmp_path):
    """Power loss on some file systems leaves the file size updated but zeros at the end."""
    path, rec = good
    b = bytearray(path.read_bytes())
    half = len(b) // 2
    b[half:] = bytes(len(b) - half)
    p = tmp_path / "zeros.mcap"
    p.write_bytes(bytes(b))
    with pytest.warns(reader.McapSalvageWarning):
        got = reader.read(p)
    assert "salvaged" in got.flags
    np.testing.assert_array_equal(got.data, rec.data[:, : got.n_samples])


def _assert_placed(got: Recording, rec: Recording) -> None:
    """Every sample read is the one written at its device time (``write_batched_mcap`` puts
    sample 0 at t = 0), rows matched by position (a topic whose first chunk is lost comes
    later in the read); NaN only where the read says samples are missing."""
    off = round(got.meta["t0_ns"] * FS / 1e9)
    rows = [rec.positions.index(p) for p in got.positions]
    want = rec.data[rows, off : off + got.n_samples]
    ok = ~np.isnan(got.data)
    np.testing.assert_array_equal(got.data[ok], want[ok])
    assert ok.all() or {"gaps", "nan"} <= set(got.flags)


def test_corrupt_chunk_is_skipped_as_damaged(good, tmp_path):
    """Flip bytes inside a chunk past the middle: zstd or the chunk CRC catches it; the
    chunk is skipped and reported, every other sample is in place."""
    path, rec = good
    b = bytearray(path.read_bytes())
    pos = int(len(b) * 0.6)
    b[pos : pos + 16] = bytes(x ^ 0xFF for x in b[pos : pos + 16])
    p = tmp_path / "flip.mcap"
    p.write_bytes(bytes(b))
    with pytest.warns(reader.McapSalvageWarning, match="damaged MCAP chunk"):
        got = reader.read(p)
    assert {"damaged_chunks", "gaps"} <= set(got.flags) and "salvaged" not in got.flags
    assert got.n_samples == rec.n_samples
    _assert_placed(got, rec)


def test_zero_length(tmp_path):
    p = tmp_path / "empty.mcap"
    p.write_bytes(b"")
    assert reader.sniff(p) is False
    with pytest.raises(ReaderError, match="empty file"):
        reader.read(p)


def test_csv_named_mcap(tmp_path):
    p = tmp_path / "fake.mcap"
    p.write_text("time;rail;sleeper\n0.0;1.0;2.0\n0.0001;1.1;2.1\n", encoding="utf-8")
    assert reader.sniff(p) is False
    with pytest.raises(ReaderError, match="text.*CSV"):
        reader.read(p)


def test_utf16_csv_named_mcap(tmp_path):
    p = tmp_path / "fake16.mcap"
    p.write_bytes("Time;rail\n0;1\n".encode("utf-16"))
    with pytest.raises(ReaderError, match="UTF-16 text"):
        reader.read(p)


def test_random_bytes(tmp_path):
    p = tmp_path / "noise.mcap"
    p.write_bytes(np.random.default_rng(1).bytes(4096))
    assert reader.sniff(p) is False
    with pytest.raises(ReaderError, match="not an MCAP"):
        reader.read(p)


def test_magic_only_and_magic_cut(tmp_path):
    p = tmp_path / "magic.mcap"
    p.write_bytes(b"\x89MCAP0\r\n")
    assert reader.sniff(p) is True
    with pytest.raises(ReaderError, match="no complete message"):
        reader.read(p)
    p.write_bytes(b"\x89MCA")
    with pytest.raises(ReaderError, match="magic cut short"):
        reader.read(p)


def test_missing_file(tmp_path):
    with pytest.raises(ReaderError, match="no such file"):
        reader.read(tmp_path / "nope.mcap")


@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_damaged_files_never_raise_anything_but_reader_error(tmp_path, compression):
    """150 damaged copies (a flipped byte, a cut, 8 random bytes at a random place): each read
    either succeeds or raises ReaderError; a success flagged 'salvaged' is a prefix of the
    original, one flagged 'damaged_chunks' has every sample it kept in place, and an
    unflagged success equals it (chunk CRCs catch flipped sample bytes)."""
    rng = np.random.default_rng(11)
    rec = Recording(rng.standard_normal((2, 2000)), FS,
                    (Channel("a", "rail"), Channel("b", "sleeper")))
    src = write_batched_mcap(rec, tmp_path / "src.mcap", block_size=250, chunk_size=2048,
                             compression=compression)
    good = src.read_bytes()
    p = tmp_path / "damaged.mcap"
    for trial in range(150):
        b = bytearray(good)
        i = int(rng.integers(0, len(b) - 8))
        if trial % 3 == 0:
            b[i] ^= int(rng.integers(1, 256))
        elif trial % 3 == 1:
            b = b[:i]
        else:
            b[i : i + 8] = rng.bytes(8)
        p.write_bytes(bytes(b))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", reader.McapSalvageWarning)
            try:
                got = reader.read(p)
            except ReaderError:
                continue
        k = got.n_samples
        if got.data.shape[0] != 2:
            continue  # a flipped topic/metadata byte may rename or drop a channel; still clean
        if "damaged_chunks" in got.flags or "undecodable_messages" in got.flags:
            _assert_placed(got, rec)  # a damaged chunk or message: skipped, said, rest kept
        elif "salvaged" in got.flags:
            np.testing.assert_array_equal(got.data, rec.data[:, :k])
        elif "gaps" not in got.flags and "mcap_unknown_records" not in got.meta:
            # (a record header damaged into an application opcode ≥ 0x80 is skipped, as the
            # MCAP spec says, and reported in meta["mcap_unknown_records"])
            np.testing.assert_array_equal(got.data, rec.data)


def test_meta_is_json_serialisable(good, tmp_path):
    import json

    path, _ = good
    cut = _cut(path, tmp_path / "c.mcap", int(path.stat().st_size * 0.7))
    with pytest.warns(reader.McapSalvageWarning):
        rec = reader.read(cut)
    json.dumps(dict(rec.meta), allow_nan=False)


def _records(data: bytes) -> list[tuple[int, int, int]]:
    """(opcode, offset, end) of the top-level records (MCAP spec: opcode u8, length u64)."""
    out, pos = [], 8
    while pos + 9 <= len(data):
        op, n = struct.unpack_from("<BQ", data, pos)
        out.append((op, pos, pos + 9 + n))
        pos += 9 + n
    return out


@pytest.mark.parametrize("ahead", [1, 2, 4])
def test_read_ahead_never_outruns_a_bad_chunk(tmp_path, monkeypatch, ahead):
    """Chunks are inflated ahead: a chunk whose CRC then fails is reported once and skipped,
    the application record after it is counted, and the scan goes on to the end as a
    record-by-record scan does, losing only that chunk's messages."""
    monkeypatch.setattr(mcap_scan, "INFLATE_AHEAD", ahead)
    monkeypatch.setattr(mcap_scan, "LARGE_CHUNK_BYTES", 0)  # every chunk on a worker
    rng = np.random.default_rng(5)
    rec = Recording(rng.standard_normal((1, 4000)), FS, (Channel("a", "rail"),))
    path = write_batched_mcap(rec, tmp_path / "plain.mcap", block_size=250, chunk_size=4096,
                              compression="none")
    data = path.read_bytes()
    chunks = [r for r in _records(data) if r[0] == 0x06]
    _, c2, c2_end = chunks[1]
    app = struct.pack("<BQ", 0x80, 3) + b"abc"
    good = data[:c2_end] + app + data[c2_end:]
    bad = bytearray(good)
    bad[c2_end - 100] ^= 0xFF  # a sample byte of chunk 2: only its CRC can tell
    for name, body in (("good", good), ("bad", bytes(bad))):
        res = ScanResult()
        with io.BytesIO(body) as fh:
            n = sum(1 for _ in scan(fh, res))
        if name == "good":
            assert res.complete and res.unknown_records == {0x80: 1}
            assert n == 16
        else:
            assert res.complete and res.unknown_records == {0x80: 1}
            (entry,) = res.damaged
            assert entry["chunk"] == 2 and entry["offset"] == c2
            assert "CRC mismatch" in entry["reason"]
            assert res.n_chunks == len(chunks) - 1 and n == 16 - 16 // len(chunks)


def _with_chunk_usize(src: Path, dst: Path, change: int) -> tuple[Path, int]:
    """``src`` with the first chunk header's `uncompressed_size` changed by ``change``;
    (the new file, the stated size it had)."""
    data = bytearray(src.read_bytes())
    _, c1, _ = next(r for r in _records(bytes(data)) if r[0] == 0x06)
    usize_at = c1 + 9 + 16  # record header, then start and end times (u64 each)
    (usize,) = struct.unpack_from("<Q", data, usize_at)
    struct.pack_into("<Q", data, usize_at, usize + change)
    dst.write_bytes(bytes(data))
    return dst, usize


@pytest.mark.parametrize("usize_change", [+1, 1 << 33], ids=["plus1", "8GiB"])
def test_wrong_chunk_uncompressed_size_is_not_trusted(good, tmp_path, monkeypatch,
                                                      usize_change):
    """A damaged `uncompressed_size` in a chunk header that states more than the records: the
    zstd frame states its own size, which wins; no buffer of the header's size is claimed —
    8 GiB here would exhaust the machine."""
    monkeypatch.setattr(mcap_scan, "LARGE_CHUNK_BYTES", 0)  # inflated on the worker
    path, rec = good
    p, _ = _with_chunk_usize(path, tmp_path / "usize.mcap", usize_change)
    got = reader.read(p)
    np.testing.assert_array_equal(got.data, rec.data)


def test_chunk_inflating_past_its_stated_size_is_damaged(good, tmp_path):
    """A chunk header that states one byte less than its zstd frame: the chunk is skipped as
    damaged before it is inflated (the frame's stated size is more than may come), the
    reason names both sizes, and the chunks after it are read."""
    path, rec = good
    p, usize = _with_chunk_usize(path, tmp_path / "usize.mcap", -1)
    with pytest.warns(reader.McapSalvageWarning):
        got = reader.read(p)
    assert "damaged_chunks" in got.flags
    (entry,) = got.meta["damaged_chunks"]
    assert entry["chunk"] == 1
    assert f"zstd frame states {usize} B, more than the {usize - 1} B" in entry["reason"]
    k = rec.n_samples - got.n_samples
    assert 0 < k < rec.n_samples // 2
    np.testing.assert_array_equal(got.data, rec.data[:, k:])
