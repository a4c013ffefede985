"""Store round trip, duplicates, queries, the Parquet zone read without dropkit, sanitization."""

from __future__ import annotations

import hashlib
import json
import os

import numpy as np
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest

from dropkit.errors import StoreError
from dropkit.recording import Channel, Recording
from dropkit.store import Store
from dropkit.store._parquet import _float_column, column_names
from dropkit.store._sanitize import path_component
from test_store_util import files_under, make_recording


def test_add_load_round_trip_is_bit_exact(tmp_path):
    """Parquet float64 columns are lossless: loaded samples equal the added ones exactly."""
    store = Store(tmp_path / "s")
    rec = make_recording(1)
    res = store.add(rec, section="nomat", drop=1, source_name="sim", source_bytes=b"p=1")
    assert res.status == "ingested"
    loaded = store.load(res.id)
    np.testing.assert_array_equal(loaded.data, rec.data)
    assert loaded.fs_hz == rec.fs_hz
    assert loaded.channels == rec.channels
    for key, value in {"id": res.id, "section": "nomat", "drop": 1, "source": "sim",
                       "reader": "test"}.items():
        assert loaded.meta[key] == value
    assert loaded.meta["sha256"] == res.sha256
    assert (tmp_path / "s" / "raw" / res.sha256[:2] / res.sha256).read_bytes() == b"p=1"


def test_sha256_of_source_bytes(tmp_path):
    """The source hash is SHA-256 of the bytes (hashlib, the reference implementation)."""
    import hashlib

    store = Store(tmp_path)
    res = store.add(make_recording(1), section="a", drop=1, source_name="x", source_bytes=b"xyz")
    assert res.sha256 == hashlib.sha256(b"xyz").hexdigest()
    assert res.id == res.sha256[:12]


def test_same_bytes_are_a_duplicate_and_change_nothing(tmp_path):
    store = Store(tmp_path)
    first = store.add(make_recording(1), section="a", drop=1, source_name="x", source_bytes=b"1")
    before = files_under(tmp_path)
    again = store.add(make_recording(2), section="b", drop=9, source_name="y", source_bytes=b"1")
    assert again.status == "duplicate" and again.id == first.id and again.section == "a"
    assert len(store.recordings()) == 1
    assert files_under(tmp_path) == before


def test_recordings_sorted_and_filtered(tmp_path):
    store = Store(tmp_path)
    for sec, drop in (("nomat", 2), ("mat", 1), ("nomat", 1), ("mat", None)):
        rec = make_recording(drop or 0)
        if sec == "mat" and drop is None:
            rec = rec.select(["rail"])
        store.add(rec, section=sec, drop=drop, source_name=f"{sec}{drop}",
                  source_bytes=f"{sec}{drop}".encode())
    got = [(r.section, r.drop) for r in store.recordings()]
    assert got == [("mat", 1), ("mat", None), ("nomat", 1), ("nomat", 2)]
    assert [r.drop for r in store.recordings(section="nomat")] == [1, 2]
    assert [(r.section, r.drop) for r in store.recordings(position="ballast")] == [
        ("mat", 1), ("nomat", 1), ("nomat", 2)]
    assert store.sections() == ["mat", "nomat"]
    assert store.campaign() is None


def test_load_by_prefix_and_unknown_id(tmp_path):
    store = Store(tmp_path)
    res = store.add(make_recording(1), section="a", drop=1, source_name="x", source_bytes=b"1")
    assert store.load(res.id[:6]).meta["id"] == res.id
    with pytest.raises(StoreError, match="no recording"):
        store.load("zzzz")


def test_parquet_readable_by_pandas_pyarrow_and_duckdb(tmp_path):
    """Other tools read the canonical zone directly, with the hive ``section`` partition."""
    import duckdb
    import pandas as pd

    store = Store(tmp_path)
    recs = {s: make_recording(s) for s in (1, 2)}
    ids = {}
    for s, rec in recs.items():
        ids[s] = store.add(rec, section=f"sec{s}", drop=s, source_name=f"s{s}",
                           source_bytes=str(s).encode()).id
    info = store.recordings(section="sec1")[0]
    path = tmp_path / info.parquet_path
    df = pd.read_parquet(path)
    np.testing.assert_array_equal(df["rail"].to_numpy(), recs[1].data[0])

    dset = ds.dataset(tmp_path / "data", format="parquet", partitioning="hive")
    table = dset.to_table()
    assert table.num_rows == 2 * recs[1].n_samples
    assert set(table.column("section").to_pylist()) == {"sec1", "sec2"}

    glob = str(tmp_path / "data" / "**" / "*.parquet")
    n, total = duckdb.sql(
        f"select count(*), sum(sleeper) from read_parquet('{glob}', hive_partitioning=true) "
        "where section = 'sec2'"
    ).fetchall()[0]
    assert n == recs[2].n_samples
    assert total == pytest.approx(float(np.sum(recs[2].data[1])), rel=1e-12, abs=1e-9)

    kv = pq.read_schema(path).metadata
    assert float(kv[b"fs_hz"]) == 10_000.0
    assert json.loads(kv[b"positions"]) == {"rail": "rail", "sleeper": "sleeper",
                                            "ballast": "ballast"}
    assert json.loads(kv[b"units"])["rail"] == "m/s^2"
    assert pq.read_schema(path).field("rail").metadata[b"name"] == b"ch1"
    assert kv[b"source_sha256"].decode() == info.sha256
    assert kv[b"reader"] == b"test"
    assert b"dropkit_version" in kv and b"t0" in kv and b"flags" in kv and b"units_in" in kv
    assert pq.ParquetFile(path).metadata.row_group(0).column(0).compression == "ZSTD"


def test_float_column_is_zero_copy():
    """A row of a C-ordered float64 array becomes an Arrow array on the same memory."""
    data = np.arange(12.0).reshape(3, 4)
    arr = _float_column(data[1])
    assert arr.buffers()[1].address == data[1].ctypes.data
    assert arr.to_pylist() == [4.0, 5.0, 6.0, 7.0]
    assert arr.type == pa.float64()


def test_column_names_by_position_unique_and_not_section():
    chans = (Channel("a"), Channel("a"), Channel("section"), Channel(""), Channel("x", "rail"),
             Channel("y", "rail"), Channel("F", "wheel", "force", "N"))
    assert column_names(chans) == ["a", "a_2", "section_2", "ch4", "rail", "rail_2",
                                   "wheel_force"]


@pytest.mark.parametrize(
    "name", ["../../x", "..", ".", "/etc/passwd", "a/../../b", "..\\..\\x", "x\x00y", ".hidden",
             "钢轨 section", "%2E%2E"]
)
def test_hostile_section_names_stay_inside_the_store(tmp_path, name):
    root = tmp_path / "store"
    store = Store(root)
    before = set(os.listdir(tmp_path))
    res = store.add(make_recording(3), section=name, drop=1, source_name="../../evil",
                    source_bytes=name.encode())
    assert set(os.listdir(tmp_path)) == before == {"store"}
    info = store.recordings()[0]
    assert info.section == name
    pq_path = (root / info.parquet_path).resolve()
    assert pq_path.is_relative_to((root / "data").resolve()) and pq_path.is_file()
    assert pq_path.relative_to((root / "data").resolve()).parts[:1] == ("campaign=default",)
    assert len(pq_path.relative_to((root / "data").resolve()).parts) == 3
    assert store.load(res.id).meta["section"] == name
    # the campaign is a partition too: a hostile campaign id stays inside data/ as well
    other = Store(root, campaign=name).add(make_recording(4), section="x", drop=1,
                                           source_name="y", source_bytes=b"y")
    other_path = (root / store.info(other.id).parquet_path).resolve()
    assert other_path.relative_to((root / "data").resolve()).parts == (
        f"campaign={path_component(name)}", "section=x", f"{other.id}.parquet")
    assert set(os.listdir(tmp_path)) == {"store"}
    comp = path_component(name)
    assert "/" not in comp and not comp.startswith(".")


def test_section_name_checks():
    with pytest.raises(StoreError):
        path_component("")
    with pytest.raises(StoreError):
        path_component("x" * 101)
    assert path_component("sim-nomat") == "sim-nomat"


def test_nan_samples_are_kept(tmp_path):
    """NaN is accepted and stored as NaN (the reader flags it; DSP decides)."""
    rec = make_recording(4)
    data = rec.data.copy()
    data[0, 10] = np.nan
    rec = Recording(data, rec.fs_hz, rec.channels, flags=("nan",), meta=rec.meta)
    store = Store(tmp_path)
    res = store.add(rec, section="a", drop=1, source_name="n", source_bytes=b"n")
    back = store.load(res.id)
    assert np.isnan(back.data[0, 10]) and back.flags == ("nan",)
    assert store.verify().ok


def test_t0_and_meta_survive(tmp_path):
    from datetime import UTC, datetime

    t0 = datetime(2026, 3, 1, 10, 30, 0, 123456, tzinfo=UTC)
    rec = make_recording(5).replace(t0=t0, meta={"reader": "sim", "mass_kg": 1200.0})
    store = Store(tmp_path)
    res = store.add(rec, section="a", drop=1, source_name="p", source_bytes=b"p")
    back = store.load(res.id)
    assert back.t0 == t0
    assert back.meta["mass_kg"] == 1200.0 and back.meta["reader"] == "sim"
    assert store.recordings()[0].t0 == t0


def test_simulated_recording_with_force_and_displacement(tmp_path):
    """A simulator Recording (wheel force / displacement, one-sided signals) is stored as is:
    no clipping flagged on a contact force that rests at zero between impacts."""
    n = 5000
    t = np.arange(n) / 10_000.0
    force_n = np.where((t > 0.1) & (t < 0.102), 1e5 * np.sin(np.pi * (t - 0.1) / 0.002), 0.0)
    disp_m = -0.025 + 0.025 * np.minimum(t / 0.07, 1.0) ** 2
    rec = Recording(
        np.vstack([force_n, disp_m, make_recording(9, n_samples=n).data[0]]), 10_000.0,
        (Channel("F", "wheel", "force", "N"), Channel("z", "wheel", "displacement", "m"),
         Channel("a", "rail")),
        meta={"reader": "sim", "params": {"mass_kg": 1200.0}}, flags=("simulated",),
    )
    store = Store(tmp_path)
    res = store.add(rec, section="sim-nomat", drop=1, source_name="params.json",
                    source_bytes=b'{"mass_kg":1200.0}')
    assert [c.clipped for c in res.channels] == [False, False, False]
    back = store.load(res.id)
    assert back.flags == ("simulated",) and back.meta["params"] == {"mass_kg": 1200.0}
    assert back.channel("F", quantity=None).unit == "N"
    np.testing.assert_array_equal(back.signal("wheel", quantity="force"), force_n)
    assert [i.id for i in store.recordings(position="wheel")] == [res.id]


def test_metadata_of_any_type_never_fails_an_ingest(tmp_path):
    from datetime import date

    rec = make_recording(6).replace(meta={"reader": "x", "gain": np.float32(2.5), "when":
                                          date(2026, 3, 1), "nan": float("nan"), "id": b"\x01"})
    res = Store(tmp_path).add(rec, section="a", drop=1, source_name="m", source_bytes=b"m")
    meta = Store(tmp_path).load(res.id).meta
    assert meta["gain"] == 2.5 and meta["when"] == "2026-03-01" and meta["nan"] is None
    assert meta["id"] == res.id  # the store's identity wins over a reader's key


def test_growing_file_hasher_matches_hashlib(tmp_path):
    """Hashed range by range while the file grows (ranges of any size, some across the 4 MiB
    read buffer): the digest is hashlib's of the finished file."""
    from dropkit.store._files import BLOCK_BYTES, GrowingFileHasher

    path = tmp_path / "growing.bin"
    rng = np.random.default_rng(2)
    pieces = [rng.bytes(int(n)) for n in (0, 1, 4095, BLOCK_BYTES + 7, 12, 3 * BLOCK_BYTES)]
    with open(path, "wb", buffering=0) as f, GrowingFileHasher(path) as hasher:
        for piece in pieces:
            f.write(piece)
            hasher.advance(f.tell())
        f.write(b"tail")
        digest = hasher.finish(f.tell())
    assert digest == hashlib.sha256(b"".join(pieces) + b"tail").hexdigest()


def test_parquet_sha256_is_the_file_hash(tmp_path, monkeypatch):
    """Several row groups, each hashed while the next one is encoded."""
    import dropkit.store._parquet as parquet

    monkeypatch.setattr(parquet, "ROW_GROUP_ROWS", 40_000)
    store = Store(tmp_path / "s")
    rec = make_recording(7, n_samples=300_000)
    res = store.add(rec, section="a", drop=1, source_name="x", source_bytes=b"x")
    info = store.catalog.get(res.id)
    pq_file = tmp_path / "s" / info.parquet_path
    assert pq.ParquetFile(pq_file).num_row_groups == 8
    assert info.parquet_sha256 == hashlib.sha256(pq_file.read_bytes()).hexdigest()
