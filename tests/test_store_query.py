"""`dropkit query`: read-only SQL across the campaigns of a store, over views of the catalog
and of the results `analyze --save` / `il --save` wrote; compared with each campaign's own
`il --json` / `analyze --json`, and every writing statement refused with nothing written."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from urllib.parse import urlsplit

import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.store import Store
from test_store_campaigns import SAMPLE_ID, second_campaign
from test_store_util import make_recording

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
SITE_B = "site-b-2026"
runner = CliRunner()


def _cli(*args: str) -> object:
    return runner.invoke(app, list(args), catch_exceptions=False)


def _ok(*args: str) -> str:
    res = _cli(*args)
    assert res.exit_code == 0, res.output
    return res.stdout


def _query(root: Path, sql: str, *extra: str) -> list[dict]:
    return json.loads(_ok("query", sql, "--store", str(root), "--json", *extra))


def _site_b(folder: Path) -> Path:
    """The second campaign, its mat section described as a soft mat on a ballasted deck."""
    manifest = second_campaign(folder, SITE_B)
    text = manifest.read_text(encoding="utf-8").replace(
        "[sections.mat]\nhas_mat = true\n",
        '[sections.mat]\nhas_mat = true\nmat_bedding_modulus_n_m3 = 2.0e7\n'
        'substructure = "ballast on deck"\n', 1)
    manifest.write_text(text.replace('treated_section = "mat"\n',
                                     'treated_section = "mat"\nsite = "B"\n'
                                     'source = "site B logger"\n', 1),
                        encoding="utf-8")
    return manifest


def two_campaigns(work: Path, *store: str, analyze: tuple[str, ...] = (SAMPLE_ID, SITE_B)
                  ) -> dict:
    """The sample campaign and the second one ingested into the store ``store`` names
    (``--store …`` and maybe ``--catalog …``), `il --save` run in each and `analyze --save`
    in those of ``analyze``; each campaign's own `il --json` and `analyze --json`."""
    out: dict = {"il": {}, "analyze": {}}
    for manifest in (SAMPLE / "campaign.toml", _site_b(work / "b")):
        _ok("ingest", "--manifest", str(manifest), *store)
    for campaign in (SAMPLE_ID, SITE_B):
        scope = (*store, "--campaign", campaign)
        out["il"][campaign] = json.loads(_ok("il", *scope, "--save", "--json"))
        if campaign in analyze:
            out["analyze"][campaign] = json.loads(_ok("analyze", *scope, "--save", "--json"))
    return out


@pytest.fixture(scope="module")
def two(tmp_path_factory) -> dict:
    """A store of two campaigns, `il --save` and `analyze --save` run in each
    (:func:`two_campaigns`)."""
    work = tmp_path_factory.mktemp("query")
    root = work / "store"
    return {"root": root, **two_campaigns(work, "--store", str(root))}


def _band(il_json: dict, nominal_hz: float) -> int:
    return [b["nominal_hz"] for b in il_json["bands"]].index(nominal_hz)


def test_cross_campaign_63_hz_il_equals_each_campaigns_il_json(two):
    rows = _query(two["root"], "select campaign, section, reference, position, value, low_db, "
                               "high_db from insertion_loss where nominal_hz = 63 "
                               "order by campaign, position")
    assert {r["campaign"] for r in rows} == {SAMPLE_ID, SITE_B}
    assert len(rows) == 6
    for r in rows:
        own = two["il"][r["campaign"]]
        k = _band(own, 63.0)
        assert (r["section"], r["reference"]) == (own["treated"], own["reference"])
        for col, key in (("value", "il_db"), ("low_db", "low_db"), ("high_db", "high_db")):
            assert r[col] == pytest.approx(own["positions"][r["position"]][key][k], abs=1e-9)
    # the second campaign swapped its sections: its IL is of the opposite sign
    by = {(r["campaign"], r["position"]): r["value"] for r in rows}
    assert by[(SAMPLE_ID, "rail")] > 0 > by[(SITE_B, "rail")]


def test_band_levels_equal_each_campaigns_analyze_json(two):
    rows = _query(two["root"], "select campaign, recording_id, section, drop, position, value "
                               "from band_levels where nominal_hz = 63")
    assert len(rows) == (10 + 6) * 3
    for campaign in (SAMPLE_ID, SITE_B):
        own = two["analyze"][campaign]
        k = [b["nominal_hz"] for b in own["bands"]].index(63.0)
        mine = {(r["recording_id"], r["position"]): r for r in rows if r["campaign"] == campaign}
        assert len(mine) == len(own["recordings"]) * 3
        for rec in own["recordings"]:
            for position, lv in rec["positions"].items():
                r = mine[(rec["id"], position)]
                assert (r["section"], r["drop"]) == (rec["section"], rec["drop"])
                assert r["value"] == pytest.approx(lv["level_db"][k], abs=1e-9)


def test_a_mat_property_query_across_campaigns(two):
    """"The 63 Hz IL of every mat softer than 0.03 N/mm³ (3e7 N/m³) on ballast over a deck"."""
    rows = _query(two["root"], """
        select il.campaign, il.position, il.value, s.mat_bedding_modulus_n_m3
        from insertion_loss il join sections s using (campaign, section)
        where il.nominal_hz = 63 and s.mat_bedding_modulus_n_m3 < 3e7
          and s.substructure = 'ballast on deck' order by il.position""")
    assert [r["position"] for r in rows] == ["ballast", "rail", "sleeper"]
    assert {r["campaign"] for r in rows} == {SITE_B}
    k = _band(two["il"][SITE_B], 63.0)
    assert rows[1]["value"] == pytest.approx(
        two["il"][SITE_B]["positions"]["rail"]["il_db"][k], abs=1e-9)


def test_the_views_and_their_columns(two):
    root = two["root"]

    def columns(view: str) -> list[str]:
        return [r["column_name"] for r in _query(root, f"describe {view}")]

    assert columns("recordings")[:12] == [
        "campaign", "id", "section", "drop", "source", "sha256", "fs_hz", "n_samples",
        "duration_s", "t0", "positions", "channels"]
    # the section's and the campaign's manifest fields follow
    assert {"has_mat", "label", "mat_bedding_modulus_n_m3", "site", "wheelset_mass_kg"} <= set(
        columns("recordings"))
    assert columns("insertion_loss")[:6] == ["campaign", "section", "reference", "position",
                                             "nominal_hz", "value"]
    assert {"il_db", "low_db", "high_db", "reliable", "analysis_id"} <= set(
        columns("insertion_loss"))
    assert columns("band_levels")[:6] == ["campaign", "section", "drop", "position",
                                          "nominal_hz", "value"]
    assert columns("sections")[:4] == ["campaign", "section", "label", "has_mat"]
    counts = _query(root, "select campaign, count(*) as n, sum(duration_s) as s, "
                          "list(distinct section order by section) as sections "
                          "from recordings group by campaign order by campaign")
    assert [(c["campaign"], c["n"], c["sections"]) for c in counts] == [
        (SITE_B, 6, ["mat", "nomat"]), (SAMPLE_ID, 10, ["mat", "nomat"])]
    store = Store.existing(root, read_only=True, campaign=SITE_B)
    assert counts[0]["s"] == pytest.approx(sum(i.duration_s for i in store.recordings()))
    store.close()
    saved = _query(root, "select campaign, kind, count(*) as n from results group by all "
                         "order by all")
    assert [(r["campaign"], r["kind"], r["n"]) for r in saved] == [
        (SITE_B, "band_levels", 2), (SITE_B, "insertion_loss", 1),
        (SAMPLE_ID, "band_levels", 2), (SAMPLE_ID, "insertion_loss", 1)]
    # a manifest field named like a recording's column does not replace it
    sources = _query(root, "select r.source as file, c.source as logger from recordings r "
                           f"join campaigns c using (campaign) where campaign = '{SITE_B}' "
                           "order by file limit 1")
    assert sources == [{"file": "mat_b1.csv", "logger": "site B logger"}]
    chans = _query(root, "select count(*) as n from channels c join recordings r on "
                         "r.id = c.recording_id where c.position = 'rail'")
    assert chans == [{"n": 16}]


def _snapshot(folder: Path) -> tuple[dict[str, tuple[int, int]], list[str]]:
    """Every file of the store but the catalog's (size, mtime), and the catalog's rows (SQLite
    may fold its journal into the file when another connection closes)."""
    import sqlite3

    files = {p.relative_to(folder).as_posix(): (p.stat().st_size, p.stat().st_mtime_ns)
             for p in sorted(folder.rglob("*"))
             if p.is_file() and not p.name.startswith("catalog.sqlite")}
    con = sqlite3.connect(f"file:{folder / 'catalog.sqlite'}?mode=ro", uri=True)
    try:
        return files, list(con.iterdump())
    finally:
        con.close()


@pytest.mark.parametrize("sql", [
    "COPY (SELECT * FROM recordings) TO '{out}/x.csv'",
    "CREATE TABLE t AS SELECT 1",
    "ATTACH '{out}/x.duckdb' AS x",
    "DELETE FROM recordings",
    "INSTALL httpfs",
    "SET enable_external_access = true",
    "SELECT * FROM read_csv('{root}/catalog.sqlite')",
    "SELECT count(*) FROM read_parquet('{root}/data/**/*.parquet')",
    "SELECT * FROM read_text('{root}/../b/campaign.toml')",
    "SELECT 1; COPY (SELECT 1) TO '{out}/y.csv'",
    "SELEC campaign FROM recordings",
])
def test_writing_and_reading_other_files_is_refused_in_one_line(two, sql, tmp_path,
                                                                 monkeypatch):
    root = two["root"]
    out = tmp_path / "out"
    out.mkdir()
    monkeypatch.chdir(out)
    before = _snapshot(root)
    res = _cli("query", sql.format(out=out, root=root), "--store", str(root))
    assert res.exit_code == 1 and res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert list(out.iterdir()) == [] and _snapshot(root) == before


def test_a_syntax_error_is_duckdbs_message_in_one_line(two):
    import duckdb

    sql = "SELECT campaign FROM recordings WHERE"
    with pytest.raises(duckdb.ParserException) as own:
        duckdb.connect().execute(sql)
    res = _cli("query", sql, "--store", str(two["root"]))
    assert res.exit_code == 1 and res.stdout == ""
    assert res.stderr == f"error: {str(own.value).splitlines()[0]}\n"
    assert "syntax error" in res.stderr


def test_plain_table_and_csv(two, tmp_path):
    sql = ("select campaign, position, value from insertion_loss where nominal_hz = 63 "
           "order by campaign, position")
    rows = _query(two["root"], sql)
    plain = _ok("--plain", "query", sql, "--store", str(two["root"])).splitlines()
    assert plain[:2] == ["# 6 rows", "campaign\tposition\tvalue"]
    # the plain table prints every float exactly (its shortest repr)
    assert [float(line.split("\t")[2]) for line in plain[2:]] == [r["value"] for r in rows]
    csv_file = tmp_path / "il63.csv"
    _ok("query", sql, "--store", str(two["root"]), "--csv", str(csv_file))
    import pandas as pd

    frame = pd.read_csv(csv_file)
    assert list(frame.columns) == ["campaign", "position", "value"]
    assert frame["value"].tolist() == [r["value"] for r in rows]


def test_a_store_without_saved_results(tmp_path):
    root = tmp_path / "store"
    store = Store(root, campaign="c1")
    store.add(make_recording(1), section="nomat", drop=1, source_name="a", source_bytes=b"a")
    store.close()
    assert _query(root, "select count(*) as n from insertion_loss") == [{"n": 0}]
    assert _query(root, "select campaign, section, drop from recordings") == [
        {"campaign": "c1", "section": "nomat", "drop": 1}]
    # JSON values: DECIMAL a number, NaN and NULL null, a time ISO 8601
    assert _query(root, "select 1.5 as d, 'nan'::double as n, null as z, "
                        "timestamp '2026-03-01 09:10:00' as t") == [
        {"d": 1.5, "n": None, "z": None, "t": "2026-03-01T09:10:00"}]


def test_a_postgresql_catalog(pg_catalog, tmp_path):
    """Catalog rows come through the catalog API: a PostgreSQL catalog of two campaigns gives
    every campaign's recordings, and no password appears in any output."""
    password = urlsplit(pg_catalog).password
    root = tmp_path / "store"
    for seed, campaign in ((1, "site-a"), (2, "site-b"), (3, "site-b")):
        store = Store(root, catalog=pg_catalog, campaign=campaign)
        store.add(make_recording(seed), section="nomat", drop=seed, source_name=f"s{seed}",
                  source_bytes=f"seed {seed}".encode())
        store.close()
    assert not (root / "catalog.sqlite").exists()
    args = ("--store", str(root), "--catalog", pg_catalog)
    rows = _query(root, "select campaign, drop from recordings order by drop", *args[2:])
    assert rows == [{"campaign": "site-a", "drop": 1}, {"campaign": "site-b", "drop": 2},
                    {"campaign": "site-b", "drop": 3}]
    every = _cli("query", "select * from recordings, campaigns, sections", *args, "--json")
    refused = _cli("query", "ATTACH 'x'", *args)
    assert every.exit_code == 0 and refused.exit_code == 1
    for text in (every.stdout, every.stderr, refused.stdout, refused.stderr):
        assert password not in text


def test_a_query_leaves_pandas_importable(tmp_path):
    """Values reach DuckDB with pandas hidden from it (a query does not import pandas);
    afterwards pandas imports and DuckDB converts to it as usual."""
    root = tmp_path / "store"
    store = Store(root, campaign="c1")
    store.add(make_recording(1), section="nomat", drop=1, source_name="a", source_bytes=b"a")
    store.close()
    script = (
        "import sys; from dropkit.store import Store; from dropkit.store._query import run_query\n"
        f"st = Store.existing({str(root)!r}, read_only=True)\n"
        "r = run_query(st, 'select campaign, drop from recordings'); st.close()\n"
        "before = 'pandas' in sys.modules\n"
        "import duckdb, pandas\n"
        "df = duckdb.sql('select 2 as d').df()\n"
        "print(before, r.records(), df['d'].tolist(), type(df).__module__.split('.')[0])\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         check=True, env={**os.environ, "PYTHONPATH": str(ROOT / "src")})
    assert out.stdout.split() == ["False", "[{'campaign':", "'c1',", "'drop':", "1}]", "[2]",
                                  "pandas"]


def test_manifest_values_keep_their_types_and_text(tmp_path):
    """Catalog values reach DuckDB as parameters (one JSON text per table): integers beyond
    2**53, floats exactly, text with quotes and non-ASCII letters, a key with a double quote,
    nested tables and lists as JSON text, mixed types as text, a key missing in a campaign
    as NULL."""
    root = tmp_path / "store"
    values = {"n_big": 2**62 + 1, "x": 0.1 + 0.2, "who": "O'Brien \"Ü\" ; drop table x",
              'odd"key': True, "nested": {"a": [1, 2]}, "mixed": 1}
    for cid, extra in (("c1", values), ("c2", {"mixed": "one", "x": 3})):
        store = Store(root, campaign=cid)
        store.add(make_recording(len(cid) + len(extra)), section="nomat", drop=1,
                  source_name=cid, source_bytes=cid.encode())
        with store.catalog.transaction():
            store.catalog.upsert_campaign(cid, data={"id": cid, **extra}, sections={},
                                          manifest_sha256="0" * 64, manifest_source="m",
                                          now="2026-03-01T00:00:00+00:00")
        store.close()
    described = {r["column_name"]: r["column_type"] for r in _query(root, "describe campaigns")}
    assert described == {"campaign": "VARCHAR", "n_big": "BIGINT", "x": "DOUBLE",
                         "who": "VARCHAR", 'odd"key': "BOOLEAN", "nested": "VARCHAR",
                         "mixed": "VARCHAR"}
    rows = _query(root, "select * from campaigns order by campaign")
    assert rows == [{"campaign": "c1", "n_big": 2**62 + 1, "x": 0.1 + 0.2, "who": values["who"],
                     'odd"key': True, "nested": '{"a":[1,2]}', "mixed": "1"},
                    {"campaign": "c2", "n_big": None, "x": 3.0, "who": None, 'odd"key': None,
                     "nested": None, "mixed": "one"}]
    store = Store.existing(root, read_only=True, campaign="c1")
    (info,) = store.recordings()
    store.close()
    (rec,) = _query(root, "select fs_hz, n_samples, t0, positions from recordings "
                          "where campaign = 'c1'")
    assert rec == {"fs_hz": info.fs_hz, "n_samples": info.n_samples,
                   "t0": None if info.t0 is None else info.t0.replace(tzinfo=None).isoformat(),
                   "positions": list(info.positions)}


def test_only_the_views_a_statement_names_are_built(two, monkeypatch):
    """A query of saved results does not read the catalog's recordings; a view named in a way
    the word match misses, or a look at the database's catalog, still sees every view."""
    from dropkit.store._catalog import Catalog
    from dropkit.store._query import VIEWS, run_query

    store = Store.existing(two["root"], read_only=True)
    try:
        sql = "select count(*) as n from insertion_loss where nominal_hz = 63"
        full = run_query(store, sql).records()
        monkeypatch.setattr(Catalog, "recordings", lambda *a, **k: pytest.fail("read"))
        assert run_query(store, sql).records() == full == [{"n": 6}]
        monkeypatch.undo()
        hidden = run_query(store, "select count(*) as n from insertion_loss, "
                                  "query_table('band_' || 'levels') b "
                                  "where insertion_loss.nominal_hz = 63 and b.nominal_hz = 63")
        assert hidden.records() == [{"n": 6 * (10 + 6) * 3}]
        shown = run_query(store, "show tables").records()
        assert sorted(r["name"] for r in shown if not r["name"].startswith("_")) == sorted(
            VIEWS)
    finally:
        store.close()
