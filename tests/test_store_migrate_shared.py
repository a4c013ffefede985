"""``dropkit store migrate``: a folder store moved to S3 (SeaweedFS) + PostgreSQL 15, real
servers on 127.0.0.1 (``s3_server``, ``postgres`` in conftest), and a study run on an S3 store
through the command line.

Truths, all from the same test run: the folder store itself — its ``il --json`` byte for byte,
its ``query`` results, its files (what the S3 server must list afterwards) and their SHA-256
before and after (the source never changes); the target's own ``verify``; the study's JSON of
its first run against the one read back from the store.
"""

from __future__ import annotations

import hashlib
import json
import signal
import sqlite3
import subprocess
import sys
from pathlib import Path
from urllib.parse import urlsplit

import numpy as np
import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.store import Store
from dropkit.store._store import FAILPOINT_ENV
from test_store_util import child_env

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"
#: the smallest Monte Carlo the options allow: one sample, the shortest record (> the 0.1 s
#: pre-trigger) and event window
TINY_STUDY = ("--n", "1", "--duration", "0.2", "--length", "0.1")
#: the zones of a store's objects (the rest of the folder: catalog, lock, temp files)
ZONES = ("raw", "data", "results", "studies")
runner = CliRunner()


def _ok(*args: str) -> str:
    res = runner.invoke(app, list(args))
    assert res.exit_code == 0, res.output
    return res.stdout


def _files(root: Path) -> dict[str, str]:
    """Every file under ``root`` (relative path → SHA-256)."""
    return {p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def _objects(root: Path) -> dict[str, str]:
    """The objects of a folder store (:data:`ZONES`; key → SHA-256)."""
    return {k: v for k, v in _files(root).items() if k.split("/")[0] in ZONES}


def _catalog_dump(root: Path) -> list[str]:
    """Every row of a folder store's SQLite catalog as SQL text (sqlite3's own dump, through a
    read-only connection: the file's bytes change whenever SQLite checkpoints its journal, the
    rows only when something writes)."""
    con = sqlite3.connect(f"{(root / 'catalog.sqlite').resolve().as_uri()}?mode=ro", uri=True)
    try:
        return list(con.iterdump())
    finally:
        con.close()


@pytest.fixture(scope="module")
def moved(s3_server, postgres, client, tmp_path_factory) -> dict[str, object]:
    """The sample campaign in a folder store with saved results and a study, migrated to an
    S3 store with a PostgreSQL catalog; the arguments of both, the folder's outputs before the
    migration, its files before and the migration's JSON."""
    from conftest import s3_url

    root = tmp_path_factory.mktemp("migrate") / "folder"
    folder = ["--store", str(root)]
    shared = ["--store", s3_url(s3_server, "migrated"), "--catalog", postgres.new_catalog()]
    scheduler = ("--scheduler", client.scheduler.address)
    _ok("ingest", "--manifest", str(SAMPLE / "campaign.toml"), *folder)
    _ok("il", *folder, "--save")
    _ok("analyze", *folder, "--save")
    out: dict[str, object] = {
        "root": root, "folder": folder, "shared": shared, "scheduler": scheduler,
        "study": _ok("montecarlo", *folder, *TINY_STUDY, *scheduler, "--json"),
        "il": _ok("il", *folder, "--json"), "before": _objects(root),
        "catalog": _catalog_dump(root)}
    out["migrated"] = json.loads(_ok("store", "migrate", *folder, "--to-store", shared[1],
                                     "--to-catalog", shared[3], "--json"))
    return out


def test_a_folder_store_moves_to_s3_and_postgresql_with_identical_results(moved):
    root, folder, shared = moved["root"], moved["folder"], moved["shared"]
    password = urlsplit(shared[3]).password
    report = moved["migrated"]
    assert [(c["status"], c["rows"]["recordings"], c["rows"]["results"], c["rows"]["studies"])
            for c in report["campaigns"]] == [("move", 10, 3, 1)]
    # every object of the folder (nothing else in it is an object) is on the server now
    objects = set(moved["before"])
    assert report["uploaded"] == report["objects"] == len(objects) == 25
    st = Store(shared[1], catalog=shared[3], read_only=True)
    assert {k for z in ZONES for k in st.objects.list(z)} == objects
    # the bytes of what verify does not hash (it checks raw and Parquet objects, below)
    assert all(st.objects.sha256(k) == moved["before"][k] for k in objects
               if k.split("/")[0] in ("results", "studies"))
    st.close()
    # the analysis, the saved study and the store's checks read the same from the target
    assert _ok("il", *shared, "--json") == moved["il"]
    assert _ok("montecarlo", *shared, *TINY_STUDY, *moved["scheduler"], "--json") == \
        moved["study"]  # found in the store (its runtime as stored), not computed again
    verify = json.loads(_ok("verify", *shared, "--json"))
    assert verify["problems"] == [] and verify["orphans"] == [] and verify["orphan_check"]
    history = _ok("history", *shared, "--json")
    [row] = json.loads(history)
    assert (row["action"], row["detail"]["from_store"]) == ("migrate", str(root.resolve()))
    assert password not in history + json.dumps(report)
    # a second run finds the campaign there, identical: nothing is uploaded or recorded
    again = json.loads(_ok("store", "migrate", *folder, "--to-store", shared[1],
                           "--to-catalog", shared[3], "--json"))
    assert [c["status"] for c in again["campaigns"]] == ["present"] and again["uploaded"] == 0
    assert len(json.loads(_ok("history", *shared, "--json"))) == 1
    # the source was only read: the same objects with the same bytes, the same catalog rows
    assert _objects(root) == moved["before"] and _catalog_dump(root) == moved["catalog"]


QUERIES = ("SELECT * FROM recordings ORDER BY id", "SELECT * FROM results ORDER BY ALL",
           "SELECT * FROM band_levels ORDER BY ALL", "SELECT * FROM insertion_loss ORDER BY ALL")


def test_a_folder_target_gives_the_same_query_and_a_conflicting_campaign_is_refused(
        moved, tmp_path):
    folder = moved["folder"]
    target = ["--store", str(tmp_path / "copy")]
    dry = _ok("store", "migrate", *folder, "--to-store", target[1], "--dry-run")
    assert "to move (recordings 10, saved results 3, studies 1, objects 25)" in dry
    assert not (tmp_path / "copy").exists()  # a dry run writes nothing
    _ok("store", "migrate", *folder, "--to-store", target[1])
    for sql in QUERIES:
        assert _ok("query", sql, *target, "--json") == _ok("query", sql, *folder, "--json"), sql
    # the target's campaign changed: migrating the source again would mix two versions
    victim = json.loads(_ok("ls", *target, "--json"))[0]["id"]
    _ok("rm", victim, *target, "--force")
    def state() -> tuple:
        """The target's objects and catalog rows."""
        return _objects(tmp_path / "copy"), _catalog_dump(tmp_path / "copy")

    before = state()
    res = runner.invoke(app, ["store", "migrate", *folder, "--to-store", target[1]])
    assert res.exit_code == 1 and res.stderr.count("\n") == 1, res.output
    assert "holds a campaign 'synthetic-2026-03' with other content" in res.stderr
    assert state() == before


def test_a_study_runs_on_an_s3_store_and_is_read_back(s3_env, pg_catalog, client):
    """``montecarlo --store s3://…``: the study's table becomes an object of the S3 store and a
    row of its PostgreSQL catalog; the same command again reads it back (its stored runtime,
    byte for byte the first run's JSON), and so do the library and what ``report --study``
    reads (the store opened by its URL, the study's IL band)."""
    from dropkit.report.pipeline import open_store
    from dropkit.store._campaigns import store_scope
    from dropkit.store._studies import StudyStore
    from dropkit.studies.band import predicted_band

    args = ["--store", s3_env, "--catalog", pg_catalog, *TINY_STUDY, "--seed", "1",
            "--scheduler", client.scheduler.address, "--json"]
    first = _ok("montecarlo", *args)
    sid = json.loads(first)["study_id"]
    assert _ok("montecarlo", *args) == first
    with store_scope(catalog=pg_catalog):
        ss = StudyStore(s3_env)
        table, meta = ss.load(sid)
        keys = ss.objects.list("studies")
        ss.close()
        st = open_store(s3_env)
        assert st.url == s3_env
        st.close()
        band = predicted_band(s3_env, sid[:8])
    assert keys == [f"studies/{sid}.parquet"] and table.num_rows == 1 and meta["id"] == sid
    # the report's band is the study's IL read back from S3 (one sample: its p50 is that IL;
    # 1e-9 dB: the same numbers through Parquet's float64)
    doc = json.loads(first)
    assert (band.study_id, band.n) == (sid, 1)
    np.testing.assert_allclose(band.positions["rail"]["p50_db"],
                               doc["positions"]["rail"]["p50_db"], rtol=0, atol=1e-9)


def test_a_migration_killed_before_its_commit_leaves_only_orphans(moved, s3_env, pg_catalog):
    """A real ``dropkit store migrate`` SIGKILLed inside its catalog transaction, after every
    object and row: the target's catalog holds nothing (PostgreSQL dropped the transaction with
    the connection), ``verify`` lists the raw, Parquet and saved-result objects as orphans and
    ``--repair`` removes them; the same migration then completes, keeping the objects left in
    place."""
    target = ["--store", s3_env, "--catalog", pg_catalog]
    proc = subprocess.run(
        [sys.executable, "-m", "dropkit", "store", "migrate", *moved["folder"], "--to-store",
         s3_env, "--to-catalog", pg_catalog], capture_output=True, text=True, timeout=120,
        env=child_env({FAILPOINT_ENV: "migrate-before-commit"}))
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    report = json.loads(_ok("verify", *target, "--json"))
    raw_data = {k for k in moved["before"] if k.split("/")[0] in ("raw", "data", "results")}
    assert report["n_recordings"] == 0 and set(report["orphans"]) == raw_data
    repaired = json.loads(_ok("verify", *target, "--repair", "--json"))
    assert set(repaired["removed"]) == raw_data
    done = json.loads(_ok("store", "migrate", *moved["folder"], "--to-store", s3_env,
                          "--to-catalog", pg_catalog, "--json"))
    assert (done["uploaded"], done["kept"]) == (len(raw_data), 25 - len(raw_data))
    clean = json.loads(_ok("verify", *target, "--json"))
    assert clean["problems"] == [] and clean["orphans"] == [] and clean["n_recordings"] == 10


def test_a_damaged_source_object_stops_the_migration_and_leaves_the_target_clean(tmp_path):
    """A source Parquet file whose bytes no longer match its catalog hash: the migration stops
    in one line naming it, the target's catalog holds nothing and the objects this run had
    uploaded before it are removed again (folder stores: the same code path as S3)."""
    from dropkit.dsp import synthetic_drop
    from dropkit.store._files import make_writable

    src = Store(tmp_path / "src", campaign="site-a")
    ids = [src.add(synthetic_drop(seed=s), section="nomat", drop=s + 1, source_name=f"s{s}",
                   source_bytes=f"seed {s}".encode()).id for s in range(2)]
    damaged = tmp_path / "src" / src.info(ids[1]).parquet_path
    src.close()
    make_writable(damaged)
    damaged.write_bytes(damaged.read_bytes()[:-1] + b"\0")
    res = runner.invoke(app, ["store", "migrate", "--store", str(tmp_path / "src"),
                              "--to-store", str(tmp_path / "dst")])
    assert res.exit_code == 1 and res.stderr.count("\n") == 1, res.output
    assert "SHA-256 is" in res.stderr and damaged.name in res.stderr
    dst = Store(tmp_path / "dst")
    assert dst.campaigns() == [] and dst.objects.list("data") == dst.objects.list("raw") == []
    dst.close()
