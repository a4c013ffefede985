"""Write a :class:`~dropkit.recording.Recording` as a batched MCAP log (sample data, benchmarks).

One MCAP channel per recording channel, topic ``/<quantity>/<position>`` (``/accel/rail``; the
channel name replaces the position when positions repeat or are ``other``), channel metadata
``{"position", "name", "quantity", "unit"}``. Each message holds ``block_size`` consecutive
samples with their device start time ``t0_ns``, ``sample_rate_hz`` and ``unit`` — the layout of
``dropkit_sample_block.proto`` (protobuf) or the same keys in JSON. ``log_time`` is set to the
time the block's last sample was taken (what a logger receiving whole blocks would write).
"""

from __future__ import annotations

import json
import re
from collections import Counter
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from dropkit.errors import DropkitError
from dropkit.io._mcap_fields import datetime_ns
from dropkit.recording import Recording
from dropkit.units import to_si

_QUANTITY_PREFIX = {
    "acceleration": "accel", "velocity": "vel", "displacement": "disp", "force": "force",
}
_NS_PER_S = 1_000_000_000
BLOCK_TYPE = "dropkit.io.SampleBlock"

#: JSON Schema of the JSON encoding (same fields as the protobuf message)
JSON_SCHEMA: dict[str, Any] = {
    "title": BLOCK_TYPE,
    "type": "object",
    "properties": {
        "t0_ns": {"type": "integer", "description": "device time of samples[0], ns (UTC)"},
        "sample_rate_hz": {"type": "number"},
        "unit": {"type": "string"},
        "samples": {"type": "array", "items": {"type": "number"}},
        "channel_name": {"type": "string"},
        "first_sample": {"type": "integer"},
    },
    "required": ["t0_ns", "sample_rate_hz", "unit", "samples"],
}


@cache
def block_message_class() -> type:
    """The protobuf class of ``dropkit.io.SampleBlock``, built from a descriptor in code."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fdp = descriptor_pb2.FileDescriptorProto(name="dropkit/io/dropkit_sample_block.proto",
                                             package="dropkit.io", syntax="proto3")
    msg = fdp.message_type.add(name="SampleBlock")
    f = descriptor_pb2.FieldDescriptorProto
    for name, number, ftype, label in (
        ("t0_ns", 1, f.TYPE_INT64, f.LABEL_OPTIONAL),
        ("sample_rate_hz", 2, f.TYPE_DOUBLE, f.LABEL_OPTIONAL),
        ("unit", 3, f.TYPE_STRING, f.LABEL_OPTIONAL),
        ("samples", 4, f.TYPE_DOUBLE, f.LABEL_REPEATED),
        ("channel_name", 5, f.TYPE_STRING, f.LABEL_OPTIONAL),
        ("first_sample", 6, f.TYPE_UINT64, f.LABEL_OPTIONAL),
    ):
        msg.field.add(name=name, number=number, type=ftype, label=label)
    pool = descriptor_pool.DescriptorPool()
    pool.Add(fdp)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(BLOCK_TYPE))


def _varint(n: int) -> bytes:
    """The base-128 varint of a non-negative integer (Protocol Buffers, "Encoding")."""
    out = bytearray()
    while n > 0x7F:
        out.append((n & 0x7F) | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


def _packed_doubles(values: np.ndarray) -> bytes:
    """Field 4 (``samples``) as packed little-endian doubles, protobuf wire type 2 (the
    layout the message classes write, without a Python float per sample)."""
    payload = np.ascontiguousarray(values, dtype="<f8").tobytes()
    return b"\x22" + _varint(len(payload)) + payload  # tag = (4 << 3) | 2


def topics_for(rec: Recording) -> list[str]:
    """Topic of each channel: ``/accel/rail``, or ``/accel/<name>`` when that is ambiguous."""
    pos_count = Counter((c.quantity, c.position) for c in rec.channels)
    topics: list[str] = []
    for c in rec.channels:
        unique = c.position != "other" and pos_count[(c.quantity, c.position)] == 1
        leaf = c.position if unique else re.sub(r"[^0-9A-Za-z_\-]+", "_", c.name).strip("_")
        topic = f"/{_QUANTITY_PREFIX[c.quantity]}/{leaf or 'ch'}"
        while topic in topics:
            topic += "_"
        topics.append(topic)
    return topics


def write_batched_mcap(rec: Recording, path: str | Path, *, encoding: str = "protobuf",
                       block_size: int = 1000, units: str | None = None,
                       t0_ns: int | None = None, compression: str = "zstd",
                       chunk_size: int = 1024 * 1024) -> Path:
    """Write ``rec`` to ``path`` as an MCAP of batched sample blocks; returns ``path``.

    Parameters
    ----------
    rec : Recording
        Samples in SI units.
    path : path-like
        Output file (overwritten).
    encoding : {"protobuf", "json"}
        Message encoding; protobuf uses ``dropkit.io.SampleBlock`` (packed doubles).
    block_size : int
        Samples per message (the last message of a channel may be shorter).
    units : str, optional
        Write channels whose SI unit matches this unit's in it (e.g. ``"g"`` for
        accelerations); other channels and the default stay SI.
    t0_ns : int, optional
        Device time of the first sample, ns since the epoch; default ``rec.t0`` (else 0).
    compression : {"zstd", "lz4", "none"}
        Chunk compression.
    chunk_size : int
        Target chunk size, bytes.
    """
    from mcap.writer import CompressionType, Writer

    if encoding not in ("protobuf", "json"):
        raise DropkitError(f"encoding must be 'protobuf' or 'json', not {encoding!r}")
    if block_size < 1:
        raise DropkitError(f"block_size must be >= 1, got {block_size}")
    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE}.get(compression)
    if comp is None:
        raise DropkitError(f"compression must be zstd, lz4 or none, not {compression!r}")
    if t0_ns is None:
        t0_ns = 0 if rec.t0 is None else datetime_ns(rec.t0)
    path = Path(path)
    fs = float(rec.fs_hz)
    topics = topics_for(rec)
    # channels whose SI unit is that of ``units`` are written in it, the others in SI
    factor, si = to_si(units) if units is not None else (1.0, None)
    scales = [1.0 / factor if c.unit == si else 1.0 for c in rec.channels]
    unit_names = [units if c.unit == si else c.unit for c in rec.channels]

    with open(path, "wb") as fh:
        writer = Writer(fh, chunk_size=chunk_size, compression=comp)
        writer.start(profile="", library="dropkit.io.mcap_export")
        if encoding == "protobuf":
            from mcap_protobuf.schema import build_file_descriptor_set

            cls = block_message_class()
            schema_id = writer.register_schema(BLOCK_TYPE, "protobuf",
                                               build_file_descriptor_set(cls).SerializeToString())
        else:
            schema_id = writer.register_schema(BLOCK_TYPE, "jsonschema",
                                               json.dumps(JSON_SCHEMA).encode())
        ids = [writer.register_channel(topic=topic, message_encoding=encoding, schema_id=schema_id,
                                       metadata={"position": c.position, "name": c.name,
                                                 "quantity": c.quantity, "unit": unit})
               for topic, c, unit in zip(topics, rec.channels, unit_names, strict=True)]
        writer.add_metadata("dropkit", {
            "fs_hz": repr(fs), "n_channels": str(len(rec.channels)),
            "n_samples": str(rec.n_samples), "writer": "dropkit.io.mcap_export",
        })
        seq = 0
        for start in range(0, rec.n_samples, block_size):
            stop = min(start + block_size, rec.n_samples)
            b_t0 = t0_ns + round(start * _NS_PER_S / fs)
            log_time = t0_ns + round((stop - 1) * _NS_PER_S / fs)
            for k, c in enumerate(rec.channels):
                block = rec.data[k, start:stop]
                if scales[k] != 1.0:
                    block = block * scales[k]
                head = {"t0_ns": b_t0, "sample_rate_hz": fs, "unit": unit_names[k],
                        "channel_name": c.name, "first_sample": start}
                if encoding == "protobuf":
                    data = cls(**head).SerializeToString() + _packed_doubles(block)
                else:
                    data = json.dumps({**head, "samples": block.tolist()}, allow_nan=True).encode()
                writer.add_message(ids[k], log_time=log_time, data=data,
                                   publish_time=b_t0, sequence=seq)
                seq += 1
        writer.finish()
    return path

