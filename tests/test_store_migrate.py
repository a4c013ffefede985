"""A store written before campaigns were first-class (catalog schema version 1) is migrated on
open: every recording keeps its files and gets a campaign, and its results do not change."""

from __future__ import annotations

import json
import shutil
import sqlite3
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.store import Store
from dropkit.store import _schema as schema
from test_store_util import make_recording

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"
V1_SQL = Path(__file__).parent / "data" / "catalog_v1.sql"
runner = CliRunner()
#: the columns of each version-1 table (its DDL in tests/data/catalog_v1.sql)
V1_TABLES = ("campaigns", "sections", "recordings", "channels", "flags")


def as_version_1(root: Path, *, loose: set[str]) -> None:
    """Rewrite the store's catalog as version 1 would have held it: the v1 tables, the same
    rows, no campaign on the recordings in ``loose`` (those version 1 stored without one)."""
    new = sqlite3.connect(root / "catalog.sqlite")
    old_path = root / "catalog-v1.sqlite"
    old = sqlite3.connect(old_path)
    old.executescript(V1_SQL.read_text(encoding="utf-8"))
    old.execute("INSERT INTO schema_info VALUES ('version', '1')")
    for table in V1_TABLES:
        cols = [r[1] for r in old.execute(f"PRAGMA table_info({table})")]
        rows = new.execute(f"SELECT {', '.join(cols)} FROM {table}").fetchall()
        old.executemany(f"INSERT INTO {table} VALUES ({', '.join('?' for _ in cols)})", rows)
    old.execute(f"UPDATE recordings SET campaign_id = NULL WHERE id IN "
                f"({', '.join('?' for _ in loose)})", tuple(loose))
    old.execute("DELETE FROM campaigns WHERE id = 'default'")
    old.execute("INSERT INTO studies VALUES ('st1', 'montecarlo', '{}', 'h', 0, 2, "
                "'studies/st1.parquet', 'x', '0', 1.0, 1, '2026-03-01T00:00:00+00:00')")
    old.commit()
    old.close()
    new.close()
    for suffix in ("", "-wal", "-shm"):
        (root / f"catalog.sqlite{suffix}").unlink(missing_ok=True)
    old_path.rename(root / "catalog.sqlite")


def _il(root: Path, *args: str) -> str:
    res = runner.invoke(app, ["il", "--store", str(root), "--json", *args])
    assert res.exit_code == 0, res.output
    return res.stdout


@pytest.fixture(scope="module")
def current(tmp_path_factory) -> tuple[Path, str, str]:
    """The sample campaign and one recording added without a manifest, by the current code;
    its IL JSON."""
    root = tmp_path_factory.mktemp("current") / "store"
    res = runner.invoke(app, ["ingest", "--manifest", str(SAMPLE / "campaign.toml"),
                              "--store", str(root)])
    assert res.exit_code == 0, res.output
    store = Store(root)
    loose = store.add(make_recording(3), section="sim-nomat", drop=None, source_name="sim",
                      source_bytes=b"simulated").id
    store.close()
    return root, loose, _il(root)


def test_a_version_1_store_is_migrated_on_open(current, tmp_path):
    src, loose, il_json = current
    root = tmp_path / "store"
    shutil.copytree(src, root)
    as_version_1(root, loose={loose})
    con = sqlite3.connect(root / "catalog.sqlite")
    assert con.execute("SELECT value FROM schema_info").fetchone() == ("1",)
    assert con.execute("SELECT count(*) FROM recordings WHERE campaign_id IS NULL"
                       ).fetchone() == (1,)
    con.close()

    assert _il(root) == il_json  # migrated by the first open: the same result
    con = sqlite3.connect(root / "catalog.sqlite")
    assert con.execute("SELECT value FROM schema_info").fetchone() == (str(schema.LATEST),)
    assert con.execute("SELECT DISTINCT campaign_id FROM recordings").fetchall() == [
        ("synthetic-2026-03",)]  # the only campaign gets the recording without one
    assert con.execute("PRAGMA foreign_key_check").fetchall() == []
    con.close()
    store = Store(root)
    assert store.campaigns() == ["synthetic-2026-03"]
    assert len(store.recordings()) == 11 and store.info(loose).section == "sim-nomat"
    assert store.verify().ok
    assert store.catalog.study_ids("synthetic-2026-03") == ["st1"]  # studies: a campaign too
    # the new rules hold on the migrated tables: a source once per campaign
    again = store.add(make_recording(3), section="sim-nomat", drop=None, source_name="sim",
                      source_bytes=b"simulated")
    assert again.status == "duplicate" and again.id == loose


def test_a_version_1_store_without_campaigns_gets_the_default_one(tmp_path):
    root = tmp_path / "store"
    store = Store(root)
    ids = {store.add(make_recording(i), section="a", drop=i, source_name=f"s{i}",
                     source_bytes=f"{i}".encode()).id for i in (1, 2)}
    store.close()
    as_version_1(root, loose=ids)
    store = Store(root)
    assert store.campaigns() == ["default"]
    assert {i.id for i in store.recordings()} == ids
    assert json.loads(store.catalog._con.execute(
        "SELECT data_json FROM campaigns").fetchone()[0]) == {"id": "default"}
