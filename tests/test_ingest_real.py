"""Ingest of real CSV / MCAP files (the csv and mcap readers): the sample campaign, every bad
input the ingest must refuse in one multi-file ingest, a kill in the middle of a real ingest, and
two concurrent command-line ingests."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.io._csv_export import write_dewesoft_csv
from dropkit.io.mcap_export import write_batched_mcap
from dropkit.recording import Channel, Recording
from dropkit.store import Store
from dropkit.units import STANDARD_GRAVITY_M_S2

SAMPLE_DIR = Path(__file__).parents[1] / "sample_data"
runner = CliRunner()


def _csv_by_hand(path: Path) -> tuple[str, np.ndarray]:
    """(start time, samples × channels in g) of a DEWESoft-like export, read without dropkit:
    the ``Start time`` header line, the rows after the unit row, decimal comma."""
    lines = path.read_bytes().decode("utf-8").split("\r\n")
    start = next(li.split(";")[1] for li in lines if li.startswith("Start time;"))
    first = lines.index("s;g;g;g") + 1
    rows = [li.replace(",", ".").split(";") for li in lines[first:] if li]
    return start, np.array(rows, dtype=float)[:, 1:]


def _mcap_by_hand(path: Path) -> tuple[int, dict[str, np.ndarray]]:
    """(t0 in ns, topic → samples) of a batched protobuf MCAP log, read with the mcap library
    and the schema stored in the file (mcap_protobuf), not with dropkit's reader."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    blocks: dict[str, list[tuple[int, list[float]]]] = {}
    t0 = set()  # block start time minus its offset: the recording's t0, one value
    with path.open("rb") as f:
        for _, channel, _, msg in make_reader(
                f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            blocks.setdefault(channel.topic, []).append((msg.first_sample, list(msg.samples)))
            t0.add(msg.t0_ns - round(msg.first_sample * 1e9 / msg.sample_rate_hz))
    assert len(t0) == 1
    return t0.pop(), {t: np.concatenate([b for _, b in sorted(v)]) for t, v in blocks.items()}


def test_sample_campaign_ingests_and_reads_back_its_files(tmp_path):
    """The committed campaign ingests, and the stored recordings are the committed files' samples
    as an independent reading of them gives (the CSV parsed by hand, the MCAP decoded by the mcap
    library). The generator is checked against these files in tests/test_sample_data.py, within
    physical tolerances: a re-run of the simulator is not bytewise the same on every CPU."""
    store = Store(tmp_path / "s")
    results = store.ingest_manifest(SAMPLE_DIR / "campaign.toml")
    assert [r.status for r in results] == ["ingested"] * 10, [r.error for r in results]
    assert store.sections() == ["mat", "nomat"]
    for r in results:
        assert [c.position for c in r.channels] == ["rail", "sleeper", "ballast"]
        assert r.fs_hz == 10_000.0 and r.n_samples == 17_000 and not r.salvaged
    camp = store.campaign()
    assert camp["reference_section"] == "nomat" and camp["treated_section"] == "mat"
    assert camp["wheelset_mass_kg"] == 1200 and camp["signoff"]["prepared_by"]

    by_drop = {i.drop: i for i in store.recordings(section="nomat")}
    csv_rec = store.load(by_drop[1].id)
    assert [c.unit_in for c in csv_rec.channels] == ["g"] * 3
    start, g = _csv_by_hand(SAMPLE_DIR / "nomat_drop1.csv")
    # the same decimal numbers times g: equal to the last bit or two
    np.testing.assert_allclose(csv_rec.data, g.T * STANDARD_GRAVITY_M_S2, rtol=1e-15, atol=0)
    assert csv_rec.t0 == datetime.fromisoformat(start)
    mcap_rec = store.load(by_drop[4].id)
    t0_ns, topics = _mcap_by_hand(SAMPLE_DIR / "nomat_drop4.mcap")
    np.testing.assert_array_equal(  # float64 in the file: exact
        mcap_rec.data, np.stack([topics[f"/accel/{p}"] for p in ("rail", "sleeper", "ballast")]))
    assert mcap_rec.t0 == datetime.fromtimestamp(t0_ns / 1e9, UTC)
    assert csv_rec.channels[0].sensor_range == pytest.approx(1000 * STANDARD_GRAVITY_M_S2)
    assert mcap_rec.channels[2].sensor_range == pytest.approx(50 * STANDARD_GRAVITY_M_S2)
    assert csv_rec.meta["time"] == "2026-03-01T09:10:00+00:00"

    # CSV and MCAP recordings share column names (by position): one query reads all of them
    import duckdb

    glob = str(tmp_path / "s" / "data" / "**" / "*.parquet")
    rows = duckdb.sql(f"select section, count(rail), count(ballast) from read_parquet('{glob}', "
                      "hive_partitioning=true) group by 1 order by 1").fetchall()
    assert rows == [("mat", 85_000, 85_000), ("nomat", 85_000, 85_000)]

    again = store.ingest_manifest(SAMPLE_DIR / "campaign.toml")
    assert {r.status for r in again} == {"duplicate"}
    assert store.verify().ok


def _rec(seed: int, *, n: int = 2000, fs_hz: float = 10_000.0) -> Recording:
    rng = np.random.default_rng(seed)
    chans = (Channel("ch1", "rail"), Channel("ch2", "sleeper"), Channel("ch3", "ballast"))
    return Recording(rng.normal(size=(3, n)), fs_hz, chans)


@pytest.fixture
def bad_files(tmp_path):
    """Every bad input the ingest must refuse (plus two good files), written in ``tmp_path/in``."""
    d = tmp_path / "in"
    d.mkdir()
    good = write_dewesoft_csv(_rec(1), d / "good.csv", units="g", decimals=6)
    write_batched_mcap(_rec(2), d / "good.mcap")
    lines = good.read_bytes().split(b"\r\n")
    first = next(i for i, line in enumerate(lines) if line[:1].isdigit())

    def variant(name, edit):
        rows = list(lines)
        edit(rows)
        (d / name).write_bytes(b"\r\n".join(rows))

    (d / "empty.csv").write_bytes(b"")
    (d / "header_only.csv").write_bytes(b"\r\n".join(lines[:first]) + b"\r\n")
    variant("nonnumeric.csv", lambda r: r.__setitem__(first + 5, b"0,0005;abc;0,1;0,2"))
    variant("backwards.csv", lambda r: r.__setitem__(slice(first + 5, first + 7),
                                                     [r[first + 6], r[first + 5]]))
    variant("duplicated.csv", lambda r: r.__setitem__(first + 6, r[first + 5]))
    variant("longline.csv", lambda r: r.__setitem__(first + 5, b"0,0005;" + b"7" * 3_000_000))
    (d / "binary.csv").write_bytes(random.Random(3).randbytes(20_000))
    (d / "zero.mcap").write_bytes(b"")
    (d / "unknown_encoding.csv").write_bytes("Time;钢轨\r\ns;g\r\n0;1\r\n".encode("utf-32"))
    write_dewesoft_csv(_rec(3, fs_hz=5000.0), d / "fs5k.csv", units="g", decimals=6)
    mcap = (d / "good.mcap").read_bytes()
    (d / "cut.mcap").write_bytes(mcap[: len(mcap) // 3])
    return d


BAD = ["empty.csv", "header_only.csv", "nonnumeric.csv", "backwards.csv", "duplicated.csv",
       "longline.csv", "binary.csv", "zero.mcap", "unknown_encoding.csv", "fs5k.csv", "cut.mcap"]


def _snapshot(root: Path):
    return sorted((p.relative_to(root).as_posix(), p.read_bytes()) for p in root.rglob("*")
                  if p.is_file() and not p.name.startswith("catalog.sqlite") and p.name != ".lock")


def test_every_bad_input_fails_alone_in_a_multi_file_ingest(tmp_path, bad_files):
    files = ["good.csv", *BAD, "good.mcap"]
    manifest = tmp_path / "campaign.toml"
    manifest.write_text(
        "[campaign]\nid = 'bad'\nsample_rate_hz = 10000\n" + "".join(
            f"[[recordings]]\nfile = 'in/{f}'\nsection = 'nomat'\ndrop = {i}\n"
            # the export names its columns ch1…ch3: positions from the manifest, no warning
            + ("channels = {ch1 = 'rail', ch2 = 'sleeper', ch3 = 'ballast'}\n"
               if f == "good.csv" else "")
            for i, f in enumerate(files, start=1)
        ), encoding="utf-8")
    store = tmp_path / "s"
    res = runner.invoke(app, ["ingest", "--manifest", str(manifest), "--store", str(store),
                              "--json"])
    assert res.exit_code == 1
    out = {Path(o["source"]).name: o for o in json.loads(res.stdout)}
    assert out["good.csv"]["status"] == "ingested" and out["good.mcap"]["status"] == "ingested"
    for name in BAD:
        assert out[name]["status"] == "failed", name
        err = out[name]["error"]
        assert name in err and "\n" not in err and "Traceback" not in err, err
    assert "far from the manifest's sample_rate_hz" in out["fs5k.csv"]["error"]
    assert len(res.stderr.strip().splitlines()) == len(BAD)
    assert len(Store(store).recordings()) == 2

    before = _snapshot(store)
    # fs5k.csv is only bad against the manifest's rate; as a plain FILE it is fine
    rerun = runner.invoke(app, ["ingest", *[str(bad_files / f) for f in BAD if f != "fs5k.csv"],
                                "--store", str(store), "--section", "x"])
    assert rerun.exit_code == 1
    assert _snapshot(store) == before
    assert Store(store).verify().ok and Store(store).verify().orphans == ()


def test_bad_file_subprocess_exit_code(tmp_path, bad_files):
    proc = subprocess.run(
        [sys.executable, "-m", "dropkit", "ingest", str(bad_files / "nonnumeric.csv"),
         "--store", str(tmp_path / "s"), "--section", "x"],
        capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 1
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "nonnumeric.csv:" in proc.stderr and "'abc'" in proc.stderr


def _cli(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "dropkit", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def test_kill_real_ingest_at_random_instants_then_verify(tmp_path):
    """SIGKILL `dropkit ingest` of real files at two random instants; the store stays
    consistent, every catalog row loads, the next ingest finishes the job."""
    src = tmp_path / "in"
    src.mkdir()
    files = [write_dewesoft_csv(_rec(10 + i, n=20_000), src / f"drop{i}.csv", units="g")
             for i in range(4)]
    root = tmp_path / "s"
    rnd = random.Random(7)
    for _ in range(2):
        proc = _cli("ingest", *map(str, files), "--store", str(root), "--section", "k")
        time.sleep(rnd.uniform(0.4, 1.2))
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=60)
        if root.exists() and (root / "catalog.sqlite").exists():
            store = Store(root)
            report = store.verify()
            assert report.ok, report.problems
            for info in store.recordings():
                assert store.load(info.id).n_samples == 20_000
    final = _cli("ingest", *map(str, files), "--store", str(root), "--section", "k", "--json")
    out, err = final.communicate(timeout=120)
    assert final.returncode == 0, err
    assert {o["status"] for o in json.loads(out)} <= {"ingested", "duplicate"}
    report = Store(root).verify()
    assert report.ok and report.orphans == () and report.n_recordings == 4


def test_two_concurrent_cli_ingests(tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    a = [write_dewesoft_csv(_rec(20 + i), src / f"a{i}.csv", units="g") for i in range(3)]
    b = [write_batched_mcap(_rec(30 + i), src / f"b{i}.mcap") for i in range(3)]
    shared = write_dewesoft_csv(_rec(99), src / "shared.csv", units="g")
    root = tmp_path / "s"
    procs = [_cli("ingest", *map(str, [*files, shared]), "--store", str(root), "--section", sec,
                  "--json") for files, sec in ((a, "a"), (b, "b"))]
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [e for _, e in outs]
    statuses = [o["status"] for out, _ in outs for o in json.loads(out)]
    assert statuses.count("ingested") == 7 and statuses.count("duplicate") == 1
    store = Store(root)
    assert len(store.recordings()) == 7
    assert store.verify().ok and store.verify().orphans == ()
    assert os.listdir(root / "tmp") == []


def test_verify_repair_rebuilds_damaged_parquet_from_raw(tmp_path):
    """A Parquet file deleted or corrupted after ingest is re-derived from the raw source with
    the same reader options; a generated recording (no source file) cannot be and stays listed."""
    from test_store_util import make_recording

    store = Store(tmp_path / "s")
    store.ingest_manifest(SAMPLE_DIR / "campaign.toml")
    infos = {(i.section, i.drop): i for i in store.recordings()}
    csv_info, mcap_info = infos[("nomat", 1)], infos[("mat", 4)]
    before = {k: store.load(i.id) for k, i in (("csv", csv_info), ("mcap", mcap_info))}
    sim = store.add(make_recording(1), section="sim", drop=1, source_name="p", source_bytes=b"p")
    sim_info = store.info(sim.id)

    (tmp_path / "s" / mcap_info.parquet_path).unlink()
    for info in (csv_info, sim_info):
        path = tmp_path / "s" / info.parquet_path
        os.chmod(path, 0o644)
        path.write_bytes(path.read_bytes()[:-100] + bytes(100))

    report = store.verify()
    assert {p.path for p in report.problems} == {
        csv_info.parquet_path, mcap_info.parquet_path, sim_info.parquet_path}
    repaired = store.verify(repair=True)
    assert set(repaired.rebuilt) == {csv_info.parquet_path, mcap_info.parquet_path}
    assert [p.path for p in repaired.problems] == [sim_info.parquet_path]
    assert "cannot rebuild" in repaired.problems[0].detail
    for key, info in (("csv", csv_info), ("mcap", mcap_info)):
        again = store.load(info.id)
        np.testing.assert_array_equal(again.data, before[key].data)
        assert again.channels == before[key].channels and again.t0 == before[key].t0
        assert again.meta["time"] == before[key].meta["time"]
    final = store.verify()
    assert [p.path for p in final.problems] == [sim_info.parquet_path]
