"""The catalog on a real PostgreSQL 15 server (tests/servers.py): the same results as the
folder store, a catalog user with one schema and no other right, no password in any output,
and a stopped server reported in one line within 15 s with nothing written."""

from __future__ import annotations

import json
import time
from pathlib import Path
from urllib.parse import urlsplit

from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.report._provenance import command_line
from dropkit.store import Store
from servers import Postgres
from test_store_migrate import current  # noqa: F401 - the fixture: a folder store and its IL
from test_store_util import files_under, make_recording

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"
runner = CliRunner()


def test_sample_campaign_with_a_postgresql_catalog(current, pg_catalog, tmp_path):  # noqa: F811
    """The sample campaign ingested with the catalog on PostgreSQL: `il --json` byte-identical
    to the folder store's; `ls`/`show --json` and the catalog's rows hold no password."""
    folder_il = current[2]
    password = urlsplit(pg_catalog).password
    root = tmp_path / "store"
    args = ["--store", str(root), "--catalog", pg_catalog]
    res = runner.invoke(app, ["ingest", "--manifest", str(SAMPLE / "campaign.toml"), *args,
                              "--json"])
    assert res.exit_code == 0, res.output
    assert not (root / "catalog.sqlite").exists()
    store = Store(root, catalog=pg_catalog)
    store.add(make_recording(3), section="sim-nomat", drop=None, source_name="sim",
              source_bytes=b"simulated")
    store.close()
    il = runner.invoke(app, ["il", *args, "--json"])
    assert il.exit_code == 0, il.output
    assert il.stdout == folder_il
    listed = runner.invoke(app, ["ls", *args, "--json"])
    shown = runner.invoke(app, ["show", json.loads(listed.stdout)[0]["id"], *args, "--json"])
    assert shown.exit_code == 0, shown.output
    for out in (res.stdout, il.stdout, listed.stdout, shown.output):
        assert password not in out
    # the catalog's tables are in the role's own schema, and no row holds the password
    import psycopg

    with psycopg.connect(pg_catalog) as con:
        role = con.execute("SELECT current_user").fetchone()[0]
        schemas = {r[0] for r in con.execute(
            "SELECT DISTINCT table_schema FROM information_schema.tables WHERE table_name IN "
            "('recordings', 'campaigns', 'history', 'results', 'schema_info')")}
        assert schemas == {role}
        assert not con.execute("SELECT has_schema_privilege('public', 'CREATE')").fetchone()[0]
        dump = str(con.execute("SELECT * FROM recordings").fetchall())
        assert password not in dump and len(dump) > 1000


def test_no_password_in_messages_or_provenance(tmp_path):
    url = "postgresql://dk:s3cret-pw@127.0.0.1:1/none"
    res = runner.invoke(app, ["ls", "--store", str(tmp_path), "--catalog", url])
    assert res.exit_code == 1 and "s3cret-pw" not in res.output
    assert "postgresql://dk:***@127.0.0.1:1/none" in res.stderr
    assert "s3cret-pw" not in command_line(["dropkit", "report", "--catalog", url])


def test_a_stopped_server_is_one_line_and_writes_nothing(tmp_path):
    server = Postgres().start()
    try:
        url = server.url()
        root = tmp_path / "store"
        store = Store(root, catalog=url)
        store.add(make_recording(1), section="nomat", drop=1, source_name="a",
                  source_bytes=b"a")
        store.close()
        src = tmp_path / "drop2.csv"
        from dropkit.io._csv_export import write_dewesoft_csv

        write_dewesoft_csv(make_recording(2), src, units="m/s^2")
        before = files_under(root)
        server.stop()
        for args in (["ingest", str(src), "--section", "nomat"], ["il", "--reference", "a",
                                                                 "--treated", "b"], ["ls"]):
            t0 = time.monotonic()
            res = runner.invoke(app, [*args, "--store", str(root), "--catalog", url])
            elapsed = time.monotonic() - t0
            assert res.exit_code == 1, res.output
            lines = res.stderr.strip().splitlines()
            assert len(lines) == 1 and "cannot connect" in lines[0], res.stderr
            assert server.password not in res.output
            assert elapsed < 15
        assert files_under(root) == before  # nothing half-written
    finally:
        server.remove()


def test_a_server_that_never_answers_is_one_line_within_the_connect_timeout(tmp_path):
    """A listener that accepts and stays silent (a hung server): libpq's connect timeout ends
    the wait, one line, well under 15 s."""
    import socket
    import threading

    from dropkit.store._sqlconn import CONNECT_TIMEOUT_S

    listener = socket.create_server(("127.0.0.1", 0))
    held: list[socket.socket] = []
    threading.Thread(target=lambda: held.append(listener.accept()[0]), daemon=True).start()
    url = f"postgresql://dk:pw-silent@127.0.0.1:{listener.getsockname()[1]}/db"
    try:
        t0 = time.monotonic()
        res = runner.invoke(app, ["ls", "--store", str(tmp_path), "--catalog", url])
        elapsed = time.monotonic() - t0
    finally:
        listener.close()
        for s in held:
            s.close()
    assert res.exit_code == 1 and res.stderr.count("\n") == 1 and "pw-silent" not in res.output
    assert "cannot connect" in res.stderr
    assert CONNECT_TIMEOUT_S - 1 < elapsed < 15


def test_rm_retag_and_studies_on_postgresql(pg_catalog, tmp_path):
    """The management statements and the studies table on the server: a retag refused for a
    saved result, forced, then the campaign removed with its study and files."""
    import pytest

    from dropkit.errors import DependentsError
    from dropkit.store._campaigns import store_scope
    from dropkit.store._manage import remove_recordings, retag_recordings
    from dropkit.store._studies import StudyStore
    from dropkit.store.tables import INSERTION_LOSS

    root = tmp_path / "store"
    store = Store(root, catalog=pg_catalog, campaign="lab")
    ids = [store.add(make_recording(i), section="nomat", drop=i, source_name=f"s{i}",
                     source_bytes=f"{i}".encode()).id for i in (1, 2)]
    store.record_result(INSERTION_LOSS, root / "results" / INSERTION_LOSS / "r1.parquet",
                        recordings=ids[:1])
    with pytest.raises(DependentsError, match="1 saved result"):
        retag_recordings(store, ids[:1], section="mat", positions={"ch1": "other"})
    detail = retag_recordings(store, ids[:1], section="mat", positions={"ch1": "other"},
                              force=True)
    assert detail["results_removed"] == ["results/insertion_loss/r1.parquet"]
    moved = store.info(ids[0])
    assert moved.section == "mat" and moved.channels[0].position == "other"
    assert store.load(ids[0]).meta["section"] == "mat"

    with store_scope(catalog=pg_catalog, campaign="lab"):  # as the command line opens it
        ss = StudyStore(root)
    ss.write_part("st1", [{"sample": 0, "x": 1.0}, {"sample": 1, "x": 2.0}])
    info = ss.finalize("st1", kind="toy", spec={"n": 2}, params_hash="h", seed=0, n=2, meta={},
                       runtime_s=0.1, workers=0)
    assert ss.campaign == "lab" and [s.id for s in ss.studies()] == [info.id]
    ss.close()
    assert store.catalog.study_ids("lab") == ["st1"] and not (root / "catalog.sqlite").exists()

    remove_recordings(store, whole_campaign=True)
    assert store.campaigns() == [] and store.catalog.study_ids("lab") == []
    assert [h["action"] for h in store.catalog.history()] == ["retag", "rm"]
    assert [p for p in root.rglob("*") if p.is_file() and ".lock" not in p.name] == []
    report = store.verify()
    assert report.ok
