"""The container scanner against the official MCAP conformance files and their variants.

``tests/data/mcap/conformance.py`` rebuilds the 416 official files (foxglove/mcap
``tests/conformance``) from the generator's rules; the first test proves them byte for byte
the official ones (SHA-256 of the official LFS objects). On each, the scanner must yield exactly
the messages the generator put in (messages outside chunks included) and dropkit must read or
cleanly refuse it. The same container variants — plus zstd and lz4 chunks, and the ``mcap``
Python writer's own options — then carry JSON sample blocks, and dropkit must read every
sample exactly.
"""

from __future__ import annotations

import hashlib
import io
import itertools
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, IndexType, Writer

from dropkit.errors import ReaderError
from dropkit.io import mcap as reader
from dropkit.io._mcap_scan import ScanResult, scan

sys.path.insert(0, str(Path(__file__).parent / "data" / "mcap"))
import conformance  # noqa: E402

FS = 10_000.0
NS = 1_000_000_000
T0_NS = 1_772_323_200_000_000_000  # 2026-03-01T00:00:00Z
BLOCK = 100


def test_rebuilt_files_are_the_official_ones():
    """416 variants, named as the official files, each with the official file's SHA-256."""
    found = {v.name: hashlib.sha256(conformance.generate(v.features, v.records)).hexdigest()
             for v in conformance.variants()}
    assert len(found) == 416
    assert found == conformance.SHA256


def _scan(data: bytes) -> tuple[list[tuple[int, int, int, bytes]], ScanResult]:
    res = ScanResult()
    with io.BytesIO(data) as fh:
        got = [(m.channel_id, m.sequence, m.log_time, bytes(m.data)) for m in scan(fh, res)]
    return got, res


@pytest.mark.parametrize("base", list(conformance.INPUTS))
def test_scanner_reads_every_official_file(tmp_path, base):
    """Every message the generator wrote, in file order (inside or outside the chunk, with
    or without indexes, padding, summary), no damage, the metadata record read; dropkit
    refuses the files cleanly (encodings 'a'/'text' are not sample data, or no messages)."""
    for v in (v for v in conformance.variants() if v.base == base):
        data = conformance.generate(v.features, v.records)
        got, res = _scan(data)
        want = [(r.channel_id, r.sequence, r.log_time, r.data) for r in v.records
                if isinstance(r, Message)]
        assert got == want, v.name
        assert res.complete and not res.damaged and res.stop_reason is None, v.name
        assert res.metadata == {r.name: r.metadata for r in v.records
                                if isinstance(r, Metadata)}, v.name
        assert {c.id: c.topic for c in res.channels.values()} == {
            r.id: r.topic for r in v.records if isinstance(r, Channel)}, v.name
        path = tmp_path / f"{v.name}.mcap"
        path.write_bytes(data)
        with pytest.raises(ReaderError, match="not supported|no messages|no recognised"):
            reader.read(path)


def _blocks_input(rng: np.random.Generator) -> tuple[dict[str, list], np.ndarray]:
    """An input like TenMessages with every record type: a JSON-schema'd channel of ten
    blocks of 100 samples (written out of device-time order, with the official repeated and
    unordered log times), an attachment and a metadata record between them."""
    x = rng.standard_normal(10 * BLOCK)
    order = [0, 2, 1, 3, 5, 4, 6, 8, 7, 9]
    log = (0, 2, 1, 3, 3, 5, 4, 7, 8, 9)
    msgs = [Message(channel_id=1, sequence=i, log_time=log[i], publish_time=log[i],
                    data=json.dumps({"t0_ns": T0_NS + k * BLOCK * NS // int(FS),
                                     "sample_rate_hz": FS, "unit": "m/s^2",
                                     "samples": x[k * BLOCK : (k + 1) * BLOCK].tolist()}).encode())
            for i, k in enumerate(order)]
    records = [
        Schema(id=1, name="acme.Block", encoding="jsonschema", data=b"{}"),
        Channel(id=1, topic="/accel/rail", message_encoding="json",
                metadata={"position": "rail"}, schema_id=1),
        *msgs[:4],
        Attachment(log_time=2, create_time=1, name="calibration.txt", media_type="text/plain",
                   data=b"sensitivity 10.2 mV/g"),
        *msgs[4:7],
        Metadata(name="rig", metadata={"drop_height_mm": "25"}),
        *msgs[7:],
    ]
    return {"Blocks": records}, x


@pytest.mark.parametrize("compression", ["", "zstd", "lz4"])
def test_every_container_variant_reads_samples_exactly(tmp_path, compression):
    """All feature combinations the generator's rules allow for an input with every record
    type (chunked or not, message/chunk/attachment/metadata indexes, statistics, repeated
    schemas and channels, summary offsets, padding), with uncompressed, zstd and lz4 chunks:
    every sample in place, no flag."""
    inputs, x = _blocks_input(np.random.default_rng(2026))
    n = 0
    for v in conformance.variants(inputs):
        if compression and "ch" not in v.features:
            continue  # compression applies to chunks only
        path = tmp_path / f"{v.name}.mcap"
        path.write_bytes(conformance.generate(v.features, v.records, compression=compression))
        rec = reader.read(path)
        np.testing.assert_array_equal(rec.data[0], x, err_msg=v.name)
        assert rec.flags == () and rec.meta["t0_ns"] == T0_NS, v.name
        assert rec.meta["mcap_metadata"] == {"rig": {"drop_height_mm": "25"}}, v.name
        n += 1
    # 634 combinations pass the generator's rules for this input, 508 of them chunked
    assert n == (508 if compression else 634)


@pytest.mark.parametrize(("chunking", "compression", "index_types", "summary"), [
    (c, comp, idx, s)
    for c, comp, idx, s in itertools.product(
        (True, False), (CompressionType.ZSTD, CompressionType.LZ4, CompressionType.NONE),
        (IndexType.ALL, IndexType.NONE), (True, False))
    if c or comp == CompressionType.NONE
])
def test_python_writer_options_read_exactly(tmp_path, chunking, compression, index_types,
                                            summary):
    """The ``mcap`` Python writer's own options (chunking, compression, indexes, statistics,
    summary offsets, repeated schemas/channels), small chunks so that there are many, with
    an attachment and metadata: two topics read exactly."""
    rng = np.random.default_rng(5)
    x = rng.standard_normal((2, 30 * BLOCK))
    path = tmp_path / "w.mcap"
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=4096, compression=compression, index_types=index_types,
                   repeat_channels=summary, repeat_schemas=summary, use_chunking=chunking,
                   use_statistics=summary, use_summary_offsets=summary)
        w.start()
        sid = w.register_schema("acme.Block", "jsonschema", b"{}")
        cids = [w.register_channel(t, "json", sid) for t in ("/accel/rail", "/accel/sleeper")]
        for k in range(30):
            if k == 10:
                w.add_attachment(create_time=1, log_time=2, name="a.bin",
                                 media_type="application/octet-stream", data=b"\x00" * 64)
                w.add_metadata("rig", {"drop_height_mm": "25"})
            for cid, row in zip(cids, x, strict=True):
                t0 = T0_NS + k * BLOCK * NS // int(FS)
                msg = {"t0_ns": t0, "sample_rate_hz": FS, "unit": "m/s^2",
                       "samples": row[k * BLOCK : (k + 1) * BLOCK].tolist()}
                w.add_message(cid, log_time=t0, data=json.dumps(msg).encode(), publish_time=t0)
        w.finish()
    rec = reader.read(path)
    assert rec.names == ("/accel/rail", "/accel/sleeper") and rec.flags == ()
    np.testing.assert_array_equal(rec.data, x)
    assert rec.meta["mcap_metadata"] == {"rig": {"drop_height_mm": "25"}}
