"""Decompression bombs in MCAP chunks: a chunk inflates to at most the size its header states and
at most the per-chunk limit (:func:`dropkit.io._mcap_inflate.chunk_limit`); more is a damaged chunk,
flagged at once, with bounded memory. The bombs (2 GiB of zeros in a zstd or lz4 frame of
a few kB to 9 MB) are generated here, inserted before the second chunk of a good file, and read in
a subprocess whose peak resident memory is measured (and whose address space is capped, so
that a reader without the bound fails fast instead of exhausting the machine)."""

from __future__ import annotations

import hashlib
import json
import os
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dropkit.errors import ReaderError
from dropkit.io import _mcap_inflate as mcap_inflate
from dropkit.io import mcap as reader
from dropkit.io.mcap_export import write_batched_mcap
from dropkit.recording import Channel, Recording

FS = 10_000.0
BOMB_BYTES = 2 << 30  # zeros in the bomb frame
TIB = 1 << 40
ENV = "DROPKIT_MCAP_MAX_CHUNK_BYTES"
#: peak resident memory of the reading process beyond what the bomb chunk may inflate to (the
#: smaller of its stated size and the limit): Python with numpy and dropkit reading the good
#: 0.1 MB file peaks at about 45 MB
RSS_SLACK_BYTES = 150_000_000
#: address space of the reading process (1.5 GiB): a reader that inflates a bomb whole fails
#: here at once instead of exhausting the machine
ADDRESS_SPACE_BYTES = 3 << 29

READ = r"""
import hashlib, json, resource, sys, warnings
resource.setrlimit(resource.RLIMIT_AS, (int(sys.argv[2]), int(sys.argv[2])))
from dropkit.io import mcap
warnings.simplefilter("ignore")
rec = mcap.read(sys.argv[1])
# peak resident memory of this process image (ru_maxrss would keep the forking parent's)
with open("/proc/self/status") as fh:
    hwm = next(int(line.split()[1]) for line in fh if line.startswith("VmHWM:"))
print(json.dumps({"flags": list(rec.flags), "damaged": rec.meta.get("damaged_chunks", []),
                  "sha": hashlib.sha256(rec.data.tobytes()).hexdigest(), "rss": hwm * 1024}))
"""


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> tuple[Path, Recording]:
    rng = np.random.default_rng(7)
    rec = Recording(rng.standard_normal((2, 6000)), FS,
                    (Channel("a", "rail"), Channel("b", "sleeper")))
    path = tmp_path_factory.mktemp("mcap") / "good.mcap"
    write_batched_mcap(rec, path, block_size=250, chunk_size=4096, compression="zstd")
    return path, rec


def _records(data: bytes) -> list[tuple[int, int, int]]:
    """(opcode, offset, end) of the top-level records after the magic."""
    out, pos = [], 8
    while pos + 9 <= len(data):
        op, n = struct.unpack_from("<BQ", data, pos)
        out.append((op, pos, pos + 9 + n))
        pos += 9 + n
    return out


def _chunk(compression: str, records: bytes, usize: int, crc: int = 0,
           times: tuple[int, int] = (0, 0)) -> bytes:
    """A Chunk record (MCAP spec, "Chunk") holding ``records`` as they are given."""
    name = compression.encode()
    body = (struct.pack("<QQQI", *times, usize, crc) + struct.pack("<I", len(name)) + name
            + struct.pack("<Q", len(records)) + records)
    return struct.pack("<BQ", 0x06, len(body)) + body


def _second_chunk(data: bytes) -> tuple[int, int]:
    """(offset, end) of the second chunk (the first holds the schema and channel records)."""
    return [(pos, end) for op, pos, end in _records(data) if op == 0x06][1]


def _with_chunk(good: Path, dst: Path, chunk: bytes, *, replace: bool = False) -> Path:
    """``good`` with ``chunk`` before its second chunk (or in its place), ending at its
    DataEnd record (no summary: the chunk offsets it indexes would be wrong)."""
    data = good.read_bytes()
    c2, c2_end = _second_chunk(data)
    data_end = next(end for op, _, end in _records(data) if op == 0x0F)
    dst.write_bytes(data[:c2] + chunk + data[c2_end if replace else c2 : data_end])
    return dst


def _zeros_zstd(n: int, *, state_size: bool) -> bytes:
    import zstandard

    cctx = zstandard.ZstdCompressor(write_content_size=state_size)
    obj = cctx.compressobj(size=n if state_size else -1)
    block = bytes(1 << 20)
    return b"".join(obj.compress(block) for _ in range(n // len(block))) + obj.flush()


def _zeros_lz4(n: int, *, state_size: bool) -> bytes:
    import lz4.frame

    comp = lz4.frame.LZ4FrameCompressor()
    block = bytes(1 << 20)
    parts = [comp.begin(source_size=n if state_size else 0)]
    parts += [comp.compress(block) for _ in range(n // len(block))]
    return b"".join(parts) + comp.flush()


def _read_in_subprocess(path: Path) -> dict:
    src = Path(reader.__file__).parents[2]
    env = dict(os.environ, PYTHONPATH=str(src))
    env.pop(ENV, None)
    out = subprocess.run([sys.executable, "-c", READ, str(path), str(ADDRESS_SPACE_BYTES)],
                         env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def _sha(rec: Recording) -> str:
    return hashlib.sha256(rec.data.tobytes()).hexdigest()


@pytest.mark.parametrize(("compression", "state_size", "usize", "reason"), [
    ("zstd", True, 1000, f"zstd frame states {BOMB_BYTES} B, more than the 1000 B its chunk "
                         "header states"),
    ("zstd", False, 1000, "zstd data inflates to more than the 1000 B its chunk header states"),
    ("zstd", False, TIB, f"zstd data inflates to more than the limit of {256 << 20} B per chunk "
                         f"(its header states {TIB} B"),
    ("lz4", False, 1000, "lz4 data inflates to more than the 1000 B its chunk header states"),
    ("lz4", True, 1000, f"lz4 frame states {BOMB_BYTES} B, more than the 1000 B its chunk "
                        "header states"),
    ("lz4", False, TIB, "lz4 data inflates to more than the limit of 566362816 B per chunk"),
], ids=["zstd-stated-1kB", "zstd-1kB", "zstd-1TiB", "lz4-1kB", "lz4-stated-1kB", "lz4-1TiB"])
def test_decompression_bomb_is_a_damaged_chunk_in_bounded_memory(good, tmp_path, compression,
                                                                  state_size, usize, reason):
    """2 GiB of zeros in a chunk whose header states ``usize``: that chunk is flagged damaged
    with a reason naming the sizes, every other sample is read, and the reading process
    peaks below :data:`RSS_SLACK_BYTES` plus what the chunk may inflate to — inflation stops
    at the stated size (1000 B) or, for a header claiming 1 TiB, at the default limit (256 MiB
    for the 64 kB zstd frame, 64 × 8.8 MB for the lz4 one, which holds 2 GiB in 8.8 MB)."""
    path, rec = good
    make = _zeros_zstd if compression == "zstd" else _zeros_lz4
    bomb = make(BOMB_BYTES, state_size=state_size)
    bombed = _with_chunk(path, tmp_path / "bomb.mcap", _chunk(compression, bomb, usize))
    got = _read_in_subprocess(bombed)
    assert "damaged_chunks" in got["flags"]
    (entry,) = got["damaged"]
    assert entry["chunk"] == 2
    assert reason in entry["reason"]
    assert got["sha"] == _sha(rec)
    bound = RSS_SLACK_BYTES + min(usize, max(256 << 20, 64 * len(bomb)))
    assert got["rss"] < bound, f"peak RSS {got['rss'] / 1e6:.0f} MB, bound {bound / 1e6:.0f} MB"


def _second_chunk_records(good: Path) -> tuple[bytes, int, tuple[int, int]]:
    """(uncompressed records, CRC, message time range) of the good file's second chunk."""
    import zstandard

    data = good.read_bytes()
    c2, _ = _second_chunk(data)
    t0, t1, usize, crc, clen = struct.unpack_from("<QQQII", data, c2 + 9)
    pos = c2 + 9 + 32 + clen
    (rlen,) = struct.unpack_from("<Q", data, pos)
    records = zstandard.ZstdDecompressor().decompress(data[pos + 8 : pos + 8 + rlen])
    assert len(records) == usize
    return records, crc, (t0, t1)


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_frame_without_its_size_under_a_header_claiming_1tib_is_read(good, tmp_path,
                                                                      compression):
    """A frame that does not state its size, in a chunk whose header claims 1 TiB: the
    records are as long as they inflate (their CRC checks them); no buffer of the header's
    size is claimed (a 1 TiB buffer fails, and the chunk was lost)."""
    import lz4.frame
    import zstandard

    path, rec = good
    records, crc, times = _second_chunk_records(path)
    frame = (zstandard.ZstdCompressor(write_content_size=False).compress(records)
             if compression == "zstd" else lz4.frame.compress(records, store_size=False))
    p = _with_chunk(path, tmp_path / "claim.mcap", _chunk(compression, frame, TIB, crc, times),
                    replace=True)
    got = reader.read(p)
    assert "damaged_chunks" not in got.flags
    np.testing.assert_array_equal(got.data, rec.data)


def test_chunk_limit_default_and_setting(good, monkeypatch):
    """The default limit is the larger of 256 MiB and 64 × the compressed size; the keyword
    and the environment variable set it: chunks inflating to more are damaged (here all of
    them: nothing is left, the file is refused) and the reason names the limit."""
    assert mcap_inflate.chunk_limit(1000) == 256 << 20
    assert mcap_inflate.chunk_limit(10 << 20) == 640 << 20
    assert mcap_inflate.chunk_limit(10 << 20, 4096) == 4096
    path, rec = good
    data = path.read_bytes()
    usizes = [struct.unpack_from("<Q", data, pos + 9 + 16)[0]
              for op, pos, _ in _records(data) if op == 0x06]
    np.testing.assert_array_equal(reader.read(path, max_chunk_bytes=max(usizes)).data, rec.data)
    small = min(usizes) - 1
    for how in ("keyword", "environment"):
        with pytest.raises(ReaderError, match=rf"no readable message: damaged MCAP — chunk 1 "
                                              rf".* more than the limit of {small} B per chunk"):
            if how == "keyword":
                reader.read(path, max_chunk_bytes=small)
            else:
                monkeypatch.setenv(ENV, str(small))
                reader.read(path)


@pytest.mark.parametrize("value", ["lots", "0", "-5"])
def test_bad_chunk_limit_setting_is_a_reader_error(good, monkeypatch, value):
    path, _ = good
    monkeypatch.setenv(ENV, value)
    with pytest.raises(ReaderError, match=f"{ENV}='{value}' is not a "
                                          "positive whole number of bytes"):
        reader.read(path)
    monkeypatch.delenv(ENV)
    with pytest.raises(ReaderError, match="max_chunk_bytes must be a positive whole number"):
        reader.read(path, max_chunk_bytes=int(value) if value != "lots" else 1.5e9)
