"""Store.ingest / ingest_manifest on files, through the real ``dropkit.io.read`` dispatch with
the test reader of ``test_ingest_fake_reader`` (format-independent store behaviour)."""

from __future__ import annotations

import numpy as np
import pytest

import dropkit.io
import test_ingest_fake_reader as fake
from dropkit.errors import ReaderError
from dropkit.store import Store
from dropkit.units import STANDARD_GRAVITY_M_S2
from test_store_util import files_under

NAMES = ["rail_acc", "sleeper_acc", "ballast_acc"]


@pytest.fixture
def fake_reader(monkeypatch):
    monkeypatch.setattr(dropkit.io, "readers", lambda: (fake.READER,))


def _data(seed: int, n: int = 1000) -> np.ndarray:
    return np.random.default_rng(seed).normal(scale=[[10.0], [1.0], [0.1]], size=(3, n))


def _snapshot(root):
    """Everything observable in a store: its files' bytes (catalog excluded) and its rows."""
    files = {p: (root / p).read_bytes() for p in files_under(root)
             if not p.startswith("catalog.sqlite") and p != ".lock"}
    return files, [r.to_dict() for r in Store(root).recordings()]


def test_ingest_file_round_trip_and_duplicate(tmp_path, fake_reader):
    src = fake.write(tmp_path / "nomat_drop3.fake", _data(1), names=NAMES, units="g")
    store = Store(tmp_path / "s")
    res = store.ingest(src, section="nomat")
    assert res.status == "ingested" and res.drop == 3 and res.reader == "fake"
    assert [c.position for c in res.channels] == ["rail", "sleeper", "ballast"]
    assert [c.unit_in for c in res.channels] == ["g"] * 3
    info = store.recordings()[0]
    assert (tmp_path / "s" / info.raw_path).read_bytes() == src.read_bytes()
    rec = store.load(res.id)
    # the test reader parses repr() floats exactly; g → m/s² by 9.80665 (units.py)
    np.testing.assert_allclose(rec.data, _data(1) * STANDARD_GRAVITY_M_S2, rtol=1e-15)
    assert rec.meta["source"] == "nomat_drop3.fake" and rec.meta["reader"] == "fake"

    copy = tmp_path / "renamed.fake"
    copy.write_bytes(src.read_bytes())
    dup = store.ingest(copy, section="mat", drop=1)
    assert dup.status == "duplicate" and dup.id == res.id and dup.section == "nomat"

    fake.write(src, _data(2), names=NAMES)  # same name, new bytes → a new recording
    new = store.ingest(src, section="nomat")
    assert new.status == "ingested" and new.id != res.id
    assert len(store.recordings()) == 2


@pytest.mark.parametrize(
    ("content", "problem"),
    [(b"", "not a recognised recording"), (b"\x00\xff" * 500, "not a recognised recording"),
     (b"FAKEREC\nfs_hz=1\nnames=a\nunits=g\n", "header only"),
     (b"FAKEREC\nfs_hz=1\nnames=a\nunits=g\n1\n2\nx\n", ":7: non-numeric")],
    ids=["empty", "binary", "header-only", "bad-token"],
)
def test_bad_file_leaves_store_exactly_as_it_was(tmp_path, fake_reader, content, problem):
    store = Store(tmp_path / "s")
    store.ingest(fake.write(tmp_path / "ok.fake", _data(1), names=NAMES), section="a", drop=1)
    before = _snapshot(tmp_path / "s")
    bad = tmp_path / "bad.fake"
    bad.write_bytes(content)
    with pytest.raises(ReaderError, match=problem) as info:
        store.ingest(bad, section="a", drop=2)
    assert str(bad) in str(info.value)
    assert _snapshot(tmp_path / "s") == before
    assert not any((tmp_path / "s" / "tmp").iterdir())


MANIFEST = """
[campaign]
id = "test-campaign"
sample_rate_hz = 10000
reference_section = "nomat"
treated_section = "mat"
operator = "A. Tester"
wheelset_mass_kg = 1200

[sections.nomat]
label = "no mat"
has_mat = false

[sections.mat]
label = "mat"
has_mat = true

[[recordings]]
file = "d/n1.fake"
section = "nomat"
drop = 1
channels = { rail_acc = "ballast", ballast_acc = "rail" }   # cables swapped in the field
sensor_range_g = { rail_acc = 1.0 }
start_time = 2026-03-01T09:00:00Z

[[recordings]]
file = "d/n2.fake"
section = "nomat"
drop = 2

[[recordings]]
file = "d/missing.fake"
section = "mat"
drop = 1

[[recordings]]
file = "d/m2.fake"
section = "mat"
drop = 2
"""


def test_manifest_ingest(tmp_path, fake_reader):
    (tmp_path / "d").mkdir()
    clipped = _data(1)
    g = STANDARD_GRAVITY_M_S2
    sine = 2 * g * np.sin(2 * np.pi * 50.0 * np.arange(clipped.shape[1]) / 10_000.0)
    clipped[0] = np.clip(sine, -g, g)  # a 2 g sine on a ±1 g sensor
    fake.write(tmp_path / "d" / "n1.fake", clipped, names=NAMES)
    fake.write(tmp_path / "d" / "n2.fake", _data(2), names=NAMES)
    fake.write(tmp_path / "d" / "m2.fake", _data(3), names=NAMES, fs_hz=5000.0)
    (tmp_path / "campaign.toml").write_text(MANIFEST, encoding="utf-8")
    store = Store(tmp_path / "s")
    seen = []
    results = store.ingest_manifest(tmp_path / "campaign.toml", progress=seen.append)
    assert seen == results
    assert [r.status for r in results] == ["ingested", "ingested", "failed", "failed"]
    assert "missing.fake: no such file" in results[2].error
    assert "m2.fake" in results[3].error and "5000 Hz is far from" in results[3].error

    r1 = results[0]
    assert [(c.name, c.position) for c in r1.channels] == [
        ("rail_acc", "ballast"), ("sleeper_acc", "sleeper"), ("ballast_acc", "rail")]
    # clipped samples: those of the uncut sine at or beyond the range, within the 0.5 % tolerance
    assert r1.channels[0].clipped and r1.channels[0].n_clipped == int(
        np.sum(np.abs(sine) >= g * (1 - 0.005)))
    rec = store.load(r1.id)
    assert rec.meta["start_time"] == "2026-03-01T09:00:00+00:00"
    assert rec.meta["campaign"] == "test-campaign"
    camp = store.campaign()
    assert camp["reference_section"] == "nomat" and camp["treated_section"] == "mat"
    assert camp["operator"] == "A. Tester" and camp["sections"]["mat"]["has_mat"] is True
    assert store.verify().ok and store.verify().orphans == ()

    again = store.ingest_manifest(tmp_path / "campaign.toml")
    assert [r.status for r in again] == ["duplicate", "duplicate", "failed", "failed"]


@pytest.mark.parametrize("keep_mtime", [False, True], ids=["mtime-moves", "mtime-restored"])
def test_source_rewritten_while_ingested_is_refused(tmp_path, monkeypatch, keep_mtime):
    """A logger patching the file in place (same size) while it is read: refused, store as it
    was — also when the mtime is put back (coarse-mtime file systems): the ctime still moves."""
    import os

    src = fake.write(tmp_path / "d1.fake", _data(1), names=NAMES)
    store = Store(tmp_path / "s")
    store.ingest(fake.write(tmp_path / "ok.fake", _data(2), names=NAMES), section="a", drop=1)
    before = _snapshot(tmp_path / "s")
    real_read = dropkit.io.read

    def read_then_patch(path, **hints):
        rec = real_read(path, **hints)
        st = os.stat(path)
        with open(path, "r+b") as f:
            f.seek(st.st_size - 8)
            f.write(b"00000000")
        if keep_mtime:
            os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
        return rec

    monkeypatch.setattr(dropkit.io, "readers", lambda: (fake.READER,))
    monkeypatch.setattr(dropkit.io, "read", read_then_patch)
    with pytest.raises(ReaderError, match="changed while it was being ingested"):
        store.ingest(src, section="a", drop=2)
    assert _snapshot(tmp_path / "s") == before
    assert store.verify().ok
