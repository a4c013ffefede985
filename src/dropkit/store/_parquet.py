"""The canonical zone: one Parquet file per recording, readable without dropkit.

Each file is one table a folder of files can be read as (``pd.read_parquet("data")``, DuckDB's
``read_parquet('data/**/*.parquet')``): first the identity and time columns
:data:`ID_COLUMNS` — ``recording_id`` (dictionary-encoded string), ``drop`` (int32, null when
unnumbered) and ``time_s`` (float64, s from the first sample) — so the rows of different drops
can be told apart; ``campaign`` and ``section`` are the hive partition keys of the folders
``data/campaign=<id>/section=<name>/``, which both readers add as columns (a ``section`` or
``campaign`` column inside the file as well would clash with the partition's type in
pandas; the section is in the file's metadata too); then one float64 column
per channel, named by position
(:func:`column_names`: ``rail``, ``sleeper``, ``ballast``…; zstd, no dictionary), the
channel's metadata on its field, and the recording's metadata as file key-value metadata:

=================  ==========================================================================
key                value
=================  ==========================================================================
``fs_hz``          sample rate, Hz (decimal text)
``t0``             ISO 8601 UTC time of the first sample, or empty
``units``          JSON {column: SI unit of the samples}
``units_in``       JSON {column: unit of the source file}
``positions``      JSON {column: rail | sleeper | ballast | wheel | other}
``flags``          JSON list of recording flags
``source_sha256``  SHA-256 of the source bytes (the raw-zone name)
``reader``         reader that decoded the source (``csv``, ``mcap``, ``sim``, …)
``dropkit_version`` version that wrote the file
``id``, ``section``, ``drop``  catalog identity
``PANDAS_ATTRS``   JSON pandas restores as ``DataFrame.attrs`` (pandas ≥ 2.1): ``fs_hz``,
                   ``t0``, ``units``, ``positions``, ``time_column``, ``recording_id``,
                   ``section``, ``drop`` of the file
``dropkit``        JSON of everything above plus channels, meta and history (what ``load`` uses)
=================  ==========================================================================

Channel columns are built zero-copy from the rows of ``Recording.data`` (contiguous float64) and
written in row groups of :data:`ROW_GROUP_ROWS` samples; the identity and time columns are made
per row group, so writing holds no second copy of the data.
"""

from __future__ import annotations

from collections.abc import Mapping
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from dropkit.errors import StoreError
from dropkit.recording import Channel, Recording
from dropkit.store._files import GrowingFileHasher, fsync_file
from dropkit.store._jsonable import dumps, loads

#: samples per Parquet row group (8 channels × 2**20 × 8 B = 64 MiB uncompressed per group)
ROW_GROUP_ROWS = 1 << 20

#: the identity and time columns before the channels
ID_COLUMNS = ("recording_id", "drop", "time_s")
#: column names a channel never takes (``section``: the hive partition key of ``data/``)
RESERVED_COLUMNS = frozenset({*ID_COLUMNS, "section"})

#: 2: identity and time columns, PANDAS_ATTRS (files of version 1 still load)
PARQUET_FORMAT_VERSION = 2

#: zstd level: -1 (zstd's fast mode) compresses float32-origin sensor data as well as level 1
#: (≈0.57 of float64 size in our tests) and stores incompressible noise at near memcpy speed,
#: where level 1 costs ~2.5× the time for a 4 % gain. Any zstd decoder reads every level.
ZSTD_LEVEL = -1


def column_names(channels: tuple[Channel, ...]) -> list[str]:
    """Unique Parquet column names for the channels, the same across formats and files.

    An acceleration channel is named by its position (``rail``, ``sleeper``, ``ballast``,
    ``wheel``), another quantity by position and quantity (``wheel_force``), a channel at
    position ``other`` by its own name; repeats get ``_2``, ``_3``… So ``select rail from
    'data/**/*.parquet'`` works on every recording whatever the source called its columns (the
    source's channel name is kept in the field metadata, key ``name``).
    """
    names: list[str] = []
    seen: set[str] = set()
    for i, ch in enumerate(channels):
        if ch.position == "other":
            base = ch.name.strip() or f"ch{i + 1}"
        elif ch.quantity == "acceleration":
            base = ch.position
        else:
            base = f"{ch.position}_{ch.quantity}"
        name = base
        k = 2
        while name in seen or name in RESERVED_COLUMNS:
            name = f"{base}_{k}"
            k += 1
        seen.add(name)
        names.append(name)
    return names


def _column(values: np.ndarray, typ: pa.DataType) -> pa.Array:
    """An Arrow array sharing a contiguous numpy array's memory (``pa.array`` would import
    pandas to check the input type, 0.3–0.5 s of every CLI start)."""
    values = np.ascontiguousarray(values)
    return pa.Array.from_buffers(typ, len(values), [None, pa.py_buffer(values)])


def _float_column(row: np.ndarray) -> pa.Array:
    """A float64 Arrow array sharing ``row``'s memory (no copy when ``row`` is contiguous)."""
    return _column(np.asarray(row, dtype=np.float64), pa.float64())


def _id_columns(identity: Mapping[str, Any], start: int, n: int, fs_hz: float) -> list[pa.Array]:
    """``recording_id``, ``drop``, ``time_s`` for samples ``start … start + n``."""
    text = str(identity.get("id", "")).encode()
    value = pa.Array.from_buffers(pa.string(), 1, [None, pa.py_buffer(np.array(
        [0, len(text)], dtype=np.int32)), pa.py_buffer(text)])
    rec_id = pa.DictionaryArray.from_arrays(_column(np.zeros(n, dtype=np.int32), pa.int32()),
                                            value)
    drop = identity.get("drop")
    drops = (pa.nulls(n, pa.int32()) if drop is None
             else _column(np.full(n, int(drop), dtype=np.int32), pa.int32()))
    time_s = np.arange(start, start + n, dtype=np.float64) / fs_hz
    return [rec_id, drops, _float_column(time_s)]


def write_recording(rec: Recording, path: Path, *, identity: Mapping[str, Any]) -> str:
    """Write ``rec`` as Parquet to ``path`` (a temp path), fsync it and make it read-only;
    returns its SHA-256.

    Parameters
    ----------
    rec : Recording
        Samples in SI units.
    path : Path
        Destination file (overwritten).
    identity : mapping
        ``id``, ``section``, ``drop``, ``source_sha256``, ``reader``, ``dropkit_version``.

    Returns
    -------
    str
        SHA-256 (hex) of the file's bytes, hashed as they were written.
    """
    cols = column_names(rec.channels)
    id_fields = [pa.field("recording_id", pa.dictionary(pa.int32(), pa.string()), nullable=False),
                 pa.field("drop", pa.int32()),
                 pa.field("time_s", pa.float64(), nullable=False,
                          metadata={"unit": "s", "description": "time from the first sample"})]
    fields = id_fields + [
        pa.field(
            name,
            pa.float64(),
            nullable=False,
            metadata={
                "name": ch.name,
                "position": ch.position,
                "quantity": ch.quantity,
                "unit": ch.unit,
                "unit_in": ch.unit_in,
            },
        )
        for name, ch in zip(cols, rec.channels, strict=True)
    ]
    t0 = rec.t0.isoformat() if isinstance(rec.t0, datetime) else ""
    full = {
        "format_version": PARQUET_FORMAT_VERSION,
        "fs_hz": rec.fs_hz,
        "t0": t0 or None,
        "n_samples": rec.n_samples,
        "channels": [
            {**ch.to_dict(), "column": c} for c, ch in zip(cols, rec.channels, strict=True)
        ],
        "flags": list(rec.flags),
        "history": list(rec.history),
        "meta": dict(rec.meta),
        **dict(identity),
    }
    units = {c: ch.unit for c, ch in zip(cols, rec.channels, strict=True)}
    positions = {c: ch.position for c, ch in zip(cols, rec.channels, strict=True)}
    attrs = {"fs_hz": float(rec.fs_hz), "t0": t0 or None, "units": {"time_s": "s", **units},
             "positions": positions, "time_column": "time_s",
             "recording_id": identity.get("id"), "section": identity.get("section"),
             "drop": identity.get("drop")}
    kv = {
        "fs_hz": repr(float(rec.fs_hz)),
        "t0": t0,
        "units": dumps(units),
        "units_in": dumps({c: ch.unit_in for c, ch in zip(cols, rec.channels, strict=True)}),
        "positions": dumps(positions),
        "flags": dumps(list(rec.flags)),
        **{k: "" if v is None else str(v) for k, v in identity.items()},
        "PANDAS_ATTRS": dumps(attrs),
        "dropkit": dumps(full),
    }
    schema = pa.schema(fields, metadata=kv)
    channels = [_float_column(rec.data[i]) for i in range(len(cols))]
    sink = pa.OSFile(str(path), "wb")
    with sink, GrowingFileHasher(path) as hasher:
        # dictionary only for the identity strings (float samples do not repeat) and no min/max
        # statistics (no query filters on sample values; they cost ~1/3 of the write time);
        # BYTE_STREAM_SPLIT puts the bytes of equal significance together, so zstd runs ~2x
        # faster on float samples and compresses float32-origin data ~13 % better
        # (benchmarks/ingest.py)
        with pq.ParquetWriter(
            sink, schema, compression="zstd", compression_level=ZSTD_LEVEL,
            use_dictionary=["recording_id"], write_statistics=False,
            use_byte_stream_split=["time_s", *cols],
        ) as writer:
            for start in range(0, max(rec.n_samples, 1), ROW_GROUP_ROWS):
                n = min(ROW_GROUP_ROWS, rec.n_samples - start)
                arrays = [*_id_columns(identity, start, n, rec.fs_hz),
                          *(c.slice(start, n) for c in channels)]
                writer.write_table(pa.Table.from_arrays(arrays, schema=schema),
                                   row_group_size=ROW_GROUP_ROWS)
                sink.flush()
                hasher.advance(sink.tell())  # hashed while the next row group is encoded
        if not sink.closed:
            sink.close()
        fsync_file(path)
        return hasher.finish(path.stat().st_size)


def read_metadata(path: Path) -> dict[str, Any]:
    """The ``dropkit`` metadata blob of a Parquet file written by :func:`write_recording`."""
    kv = pq.read_schema(path).metadata or {}
    if b"dropkit" not in kv:
        raise StoreError(f"{path}: not a dropkit Parquet file (no 'dropkit' metadata)")
    return loads(kv[b"dropkit"])


def _float64_values(chunk: pa.Array) -> np.ndarray:
    """A float64 Arrow array as a numpy view of its value buffer.

    ``Array.to_numpy()`` imports pandas (0.3–0.5 s of every CLI start); the values of a
    null-free primitive array are its data buffer. NaN samples are values, not nulls.
    """
    if chunk.null_count or chunk.type != pa.float64():
        return chunk.to_numpy(zero_copy_only=False)
    return np.frombuffer(chunk.buffers()[1], dtype=np.float64, count=len(chunk),
                         offset=chunk.offset * 8)


def read_recording(path: Path | pa.NativeFile, *, name: str | None = None) -> Recording:
    """Load a Parquet file written by :func:`write_recording` back into a :class:`Recording`.

    ``path`` is a file, or an open Arrow file such as a ``pyarrow.BufferReader`` of an object's
    bytes; ``name`` names it in errors (default ``path``)."""
    name = name or str(path)
    try:
        table = pq.ParquetFile(path).read()  # not read_table: it imports pyarrow.dataset + pandas
    except (OSError, pa.ArrowException) as exc:
        raise StoreError(f"{name}: cannot read Parquet file: {exc}") from exc
    kv = table.schema.metadata or {}
    if b"dropkit" not in kv:
        raise StoreError(f"{name}: not a dropkit Parquet file (no 'dropkit' metadata)")
    info = loads(kv[b"dropkit"])
    chans = info["channels"]
    data = np.empty((len(chans), table.num_rows), dtype=np.float64)
    for i, ch in enumerate(chans):
        start = 0
        for chunk in table.column(ch["column"]).chunks:
            data[i, start : start + len(chunk)] = _float64_values(chunk)
            start += len(chunk)
    t0 = datetime.fromisoformat(info["t0"]) if info.get("t0") else None
    return Recording(
        data=data,
        fs_hz=float(info["fs_hz"]),
        channels=tuple(Channel.from_dict(c) for c in chans),
        t0=t0,
        meta=info.get("meta", {}),
        flags=tuple(info.get("flags", ())),
        history=tuple(info.get("history", ())),
    )
