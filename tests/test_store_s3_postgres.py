"""The whole shared store: objects on S3 (SeaweedFS) and the catalog on PostgreSQL 15, both
real servers on 127.0.0.1 (``s3_server`` and ``postgres`` in conftest, tests/servers.py).

Truths: the folder store (SQLite catalog) run on the same files in the same test — the IL JSON
byte for byte; the objects listed on the server itself after ``rm``, ``retag`` and a study;
a real ``dropkit ingest`` SIGKILLed before its commit (its advisory lock must be gone with its
connection, its objects listed as orphans and removed).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path
from urllib.parse import urlsplit

import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.store import Store
from dropkit.store._campaigns import store_scope
from dropkit.store._store import FAILPOINT_ENV
from test_store_campaigns import SAMPLE_ID, second_campaign
from test_store_util import child_env

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"
runner = CliRunner()


def _cli(*args: str):  # noqa: ANN202 - click's Result
    return runner.invoke(app, list(args))


def _keys(st: Store, prefix: str) -> set[str]:
    """The keys under ``prefix`` as the S3 server lists them."""
    return set(st.objects.list(prefix))


@pytest.fixture(scope="module")
def sample(s3_server, postgres, tmp_path_factory) -> dict[str, object]:
    """The sample campaign ingested into a folder store and into an S3 store with a PostgreSQL
    catalog: the arguments of each and their ``il --json``."""
    from conftest import s3_url

    folder = ["--store", str(tmp_path_factory.mktemp("folder") / "store")]
    shared = ["--store", s3_url(s3_server, "pg-sample"), "--catalog", postgres.new_catalog()]
    out: dict[str, object] = {"folder": folder, "shared": shared}
    for kind, args in (("folder", folder), ("shared", shared)):
        res = _cli("ingest", "--manifest", str(SAMPLE / "campaign.toml"), *args, "--json")
        assert res.exit_code == 0, res.output
        assert {r["status"] for r in json.loads(res.stdout)} == {"ingested"}
        il = _cli("il", *args, "--json")
        assert il.exit_code == 0, il.output
        out[f"il_{kind}"] = il.stdout
    return out


def test_s3_store_with_a_postgresql_catalog_gives_the_folder_store_il(sample, tmp_path):
    assert sample["il_shared"] == sample["il_folder"]
    assert json.loads(sample["il_shared"])["n_drops"] == {"nomat": 5, "mat": 5}
    args = sample["shared"]
    password = urlsplit(args[3]).password
    listed = _cli("ls", *args, "--json")
    assert listed.exit_code == 0 and len(json.loads(listed.stdout)) == 10
    assert password not in listed.stdout + sample["il_shared"]
    st = Store(args[1], catalog=args[3], read_only=True)
    assert len(_keys(st, "data")) == 10 and len(_keys(st, "raw")) == 11  # + the manifest
    st.close()


@pytest.fixture
def fresh(s3_env, pg_catalog) -> list[str]:
    """The arguments of an empty S3 store of this test's own with a fresh PostgreSQL catalog."""
    return ["--store", s3_env, "--catalog", pg_catalog]


def test_campaigns_retag_and_rm_on_s3_with_a_postgresql_catalog(sample, fresh, tmp_path):
    for manifest in (SAMPLE / "campaign.toml", second_campaign(tmp_path / "b")):
        res = _cli("ingest", "--manifest", str(manifest), *fresh)
        assert res.exit_code == 0, res.output
    unnamed = _cli("il", *fresh)
    assert unnamed.exit_code == 1 and "--campaign" in unnamed.stderr
    assert unnamed.stderr.count("\n") == 1
    # a second campaign never changes the first one's result
    il = _cli("il", *fresh, "--campaign", SAMPLE_ID, "--json")
    assert il.stdout == sample["il_folder"]

    st = Store(fresh[1], catalog=fresh[3], campaign=SAMPLE_ID)
    rec = st.recordings(section="mat")[0]
    res = _cli("retag", rec.id, "--section", "spare", "--drop", "9", *fresh, "--campaign",
               SAMPLE_ID)
    assert res.exit_code == 0, res.output
    moved = st.info(rec.id)
    assert moved.section == "spare" and moved.parquet_path != rec.parquet_path
    assert not st.objects.exists(rec.parquet_path) and st.objects.exists(moved.parquet_path)
    assert st.load(rec.id).meta["section"] == "spare"
    back = _cli("retag", rec.id, "--section", "mat", "--drop", str(rec.drop), *fresh,
                "--campaign", SAMPLE_ID)
    assert back.exit_code == 0, back.output

    # a saved result (an object on S3, a row in the catalog) protects its recordings
    assert _cli("il", *fresh, "--campaign", SAMPLE_ID, "--save").exit_code == 0
    [saved] = st.catalog.results()
    assert st.objects.exists(saved["path"])
    victim = st.recordings(section="nomat")[0]
    refused = _cli("rm", victim.id, *fresh, "--campaign", SAMPLE_ID)
    assert refused.exit_code == 1 and "--force" in refused.stderr
    assert st.objects.exists(victim.parquet_path)
    forced = _cli("rm", victim.id, *fresh, "--campaign", SAMPLE_ID, "--force", "--json")
    assert forced.exit_code == 0, forced.output
    assert json.loads(forced.stdout)["results_removed"] == [saved["path"]]
    for key in (victim.parquet_path, victim.raw_path, saved["path"]):
        assert not st.objects.exists(key), key

    b = Store(fresh[1], catalog=fresh[3], campaign="site-b-2026")
    b_keys = {k for i in b.recordings() for k in (i.parquet_path, i.raw_path)}
    assert len(b_keys) == 12 and all(st.objects.exists(k) for k in b_keys)
    gone = _cli("rm", "--whole-campaign", *fresh, "--campaign", "site-b")
    assert gone.exit_code == 0, gone.output
    assert not any(st.objects.exists(k) for k in b_keys)
    assert st.campaigns() == [SAMPLE_ID] and len(st.recordings()) == 9
    history = json.loads(_cli("history", *fresh, "--json").stdout)
    assert [h["action"] for h in history] == ["retag", "retag", "rm", "rm"]
    report = st.verify()
    assert report.ok and report.orphans == () and report.orphan_check
    st.close()
    b.close()


def test_verify_orphans_under_the_postgresql_advisory_lock(fresh):
    """Orphans are listed and removed only while no writer of the catalog holds the store lock
    (a PostgreSQL advisory lock, held shared by writers on any host): a writer busy in another
    session hides them; a writer SIGKILLed before its commit leaves no lock behind (the server
    drops it with the connection), and its objects are the orphans ``--repair`` removes."""
    src = str(SAMPLE / "nomat_drop1.csv")
    proc = subprocess.run([sys.executable, "-m", "dropkit", "ingest", src, *fresh, "--section",
                           "nomat"], capture_output=True, text=True, timeout=120,
                          env=child_env({FAILPOINT_ENV: "before-commit"}))
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    writer = Store(fresh[1], catalog=fresh[3])
    checker = Store(fresh[1], catalog=fresh[3])
    with writer.writing():
        busy = checker.verify()
    assert not busy.orphan_check and busy.orphans == ()
    report = json.loads(_cli("verify", *fresh, "--json").stdout)
    assert report["orphan_check"] and report["n_recordings"] == 0
    orphans = set(report["orphans"])
    assert {o.split("/")[0] for o in orphans} == {"raw", "data"}
    assert orphans == _keys(checker, "raw") | _keys(checker, "data")
    repaired = _cli("verify", *fresh, "--repair", "--json")
    assert repaired.exit_code == 0 and set(json.loads(repaired.stdout)["removed"]) == orphans
    assert _keys(checker, "raw") | _keys(checker, "data") == set()
    res = _cli("ingest", src, *fresh, "--section", "nomat", "--json")
    assert res.exit_code == 0 and json.loads(res.stdout)[0]["status"] == "ingested"
    assert checker.verify().ok
    writer.close()
    checker.close()


def test_studies_on_s3_with_a_postgresql_catalog(fresh, tmp_path, monkeypatch):
    """A study's table is an object of the S3 store, catalogued in the PostgreSQL catalog of
    the store's campaign (nothing written to a local folder), and goes with its campaign."""
    from dropkit.sim import load_params
    from dropkit.store._studies import StudyStore
    from dropkit.studies import SweepSpec, parse_range
    from dropkit.studies._run import store_study
    from dropkit.studies._tasks import sweep_chunk

    res = _cli("ingest", str(SAMPLE / "nomat_drop1.csv"), *fresh, "--section", "nomat",
               "--campaign", "studies-on-s3")
    assert res.exit_code == 0, res.output
    monkeypatch.chdir(tmp_path)
    spec = SweepSpec(params=(parse_range("pad.stiffness_n_m=1e8:1e8:1"),))
    rows, _ = sweep_chunk([0], spec=spec, params=load_params(None))
    with store_scope(catalog=fresh[3], campaign="studies-on-s3"):
        sid = store_study(fresh[1], spec, load_params(None), rows)
        ss = StudyStore(fresh[1])
        [info] = ss.studies()
        table, meta = ss.load(sid)
        ss.close()
    assert (info.id, info.kind, info.n, table.num_rows) == (sid, "sweep", 1, 1)
    assert meta["id"] == sid and list(tmp_path.iterdir()) == []
    st = Store(fresh[1], catalog=fresh[3])
    assert _keys(st, "studies") == {f"studies/{sid}.parquet"}  # the parts are gone
    res = _cli("rm", "--whole-campaign", *fresh, "--campaign", "studies-on-s3", "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["studies_removed"] == [f"studies/{sid}.parquet"]
    assert _keys(st, "studies") == set()
    st.close()
