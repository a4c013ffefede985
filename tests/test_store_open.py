"""A store SQL and pandas users can open: every Parquet file carries its recording's identity and
time, pandas attrs carry fs_hz / t0 / units, the catalog names each channel's column, and
``analyze --save`` / ``il --save`` write result tables DuckDB reads."""

from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
from datetime import UTC, datetime
from pathlib import Path

import duckdb
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.store import Store
from test_report_support import campaign_store
from test_store_util import make_recording

RUN = CliRunner()
WINDOW = ["--pre", "0.05", "--length", "0.3"]


@pytest.fixture(scope="module")
def store(tmp_path_factory):  # noqa: ANN001, ANN201
    root = tmp_path_factory.mktemp("open") / "store"
    st = Store(root)
    for s in (1, 2, 3):
        rec = make_recording(s).replace(t0=datetime(2026, 3, 1, 9, s, tzinfo=UTC))
        st.add(rec, section="nomat" if s < 3 else "mat", drop=s, source_name=f"s{s}",
               source_bytes=str(s).encode())
    return st


def test_folder_read_tells_the_drops_apart(store: Store) -> None:
    """pd.read_parquet("data"): per row the recording id, drop, section (hive partition) and
    time from the first sample, s = sample index / fs_hz; rows of one recording are exactly its
    samples."""
    df = pd.read_parquet(store.root / "data")
    assert {"recording_id", "section", "drop", "time_s", "rail", "sleeper", "ballast"} <= set(
        df.columns)
    infos = store.recordings()
    assert len(df) == sum(i.n_samples for i in infos)
    for info in infos:
        rows = df[df.recording_id == info.id]
        assert set(rows["drop"]) == {info.drop} and set(rows["section"]) == {info.section}
        np.testing.assert_array_equal(rows.time_s.to_numpy(),
                                      np.arange(info.n_samples) / info.fs_hz)
        np.testing.assert_array_equal(rows.rail.to_numpy(), store.load(info.id).signal("rail"))


def test_pandas_attrs_and_duckdb(store: Store) -> None:
    info = store.recordings(section="mat")[0]
    df = pd.read_parquet(store.root / info.parquet_path)
    assert df.attrs["fs_hz"] == 10_000.0
    assert df.attrs["t0"] == "2026-03-01T09:03:00+00:00"
    assert df.attrs["units"] == {"time_s": "s", "rail": "m/s^2", "sleeper": "m/s^2",
                                 "ballast": "m/s^2"}
    assert df.attrs["recording_id"] == info.id and df.attrs["drop"] == 3
    glob = str(store.root / "data" / "**" / "*.parquet")
    rows = duckdb.sql(f"select section, drop, count(*), max(time_s) from read_parquet('{glob}')"
                      " group by all order by drop").fetchall()
    assert rows == [("nomat", 1, 2000, pytest.approx(0.1999)),
                    ("nomat", 2, 2000, pytest.approx(0.1999)),
                    ("mat", 3, 2000, pytest.approx(0.1999))]


def test_catalog_names_the_parquet_column(store: Store, tmp_path: Path) -> None:
    con = sqlite3.connect(store.root / "catalog.sqlite")
    info = store.recordings()[0]
    cols = [r[0] for r in con.execute("select parquet_column from channels where recording_id"
                                      " = ? order by idx", (info.id,))]
    assert cols == ["rail", "sleeper", "ballast"]
    assert set(cols) <= set(pq.read_schema(store.root / info.parquet_path).names)
    assert [c["column"] for c in info.to_dict()["channels"]] == cols
    # a catalog written before the column existed gets it on opening, filled by the same rule
    root = tmp_path / "old"
    Store(root).add(make_recording(9), section="a", drop=1, source_name="x", source_bytes=b"x")
    old = sqlite3.connect(root / "catalog.sqlite")
    old.execute("alter table channels drop column parquet_column")
    old.commit()
    old.close()
    Store(root)
    cols = [r[0] for r in sqlite3.connect(root / "catalog.sqlite").execute(
        "select parquet_column from channels order by idx")]
    assert cols == ["rail", "sleeper", "ballast"]


def test_writing_a_recording_does_not_import_pandas(tmp_path: Path) -> None:
    """The identity columns are built without pa.array (which imports pandas, ~0.5 s)."""
    code = ("import sys; sys.path.insert(0, 'tests'); from test_store_util import "
            "make_recording; from dropkit.store import Store; "
            f"Store({str(tmp_path / 's')!r}).add(make_recording(1), section='a', drop=None, "
            "source_name='x', source_bytes=b'x'); print('pandas' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1], timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


def test_saved_results_read_by_duckdb(tmp_path: Path) -> None:
    """`il --save` and `analyze --save` write Parquet tables equal to `il --json` and to the
    per-drop levels; a second save of the same analysis replaces its file."""
    root = tmp_path / "st"
    campaign_store(root, n_drops=2, duration_s=0.5, sections=("nomat", "mat"))
    args = ["--store", str(root), "--reference", "nomat", "--treated", "mat", *WINDOW]
    res = RUN.invoke(app, ["il", *args, "--json", "--save"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert RUN.invoke(app, ["il", *args, "--save"]).exit_code == 0
    files = sorted((root / "results" / "insertion_loss").glob("*.parquet"))
    assert len(files) == 1
    glob = str(root / "results" / "insertion_loss" / "*.parquet")
    got = duckdb.sql(f"select position, nominal_hz, il_db, reliable, n_reference from "
                     f"'{glob}' order by position, nominal_hz").fetchall()
    assert len(got) == len(d["positions"]) * len(d["bands"])
    for pos, f, il, ok, n in got:
        i = [b["nominal_hz"] for b in d["bands"]].index(f)
        want = d["positions"][pos]["il_db"][i]
        assert (il is None or np.isnan(il)) if want is None else il == pytest.approx(want,
                                                                                   abs=1e-12)
        assert ok == d["positions"][pos]["reliable"][i] and n == 2
    res = RUN.invoke(app, ["analyze", "--store", str(root), "--save", *WINDOW])
    assert res.exit_code == 0, res.output
    lv = duckdb.sql(f"select section, drop, recording_id, position, level_db from "
                    f"'{root / 'results' / 'band_levels' / '*.parquet'}'").df()
    st = Store.existing(root)
    assert len(lv) == 4 * 3 * len(d["bands"])  # 4 drops × 3 positions × bands
    from dropkit import dsp

    a = dsp.analyze_section(st, "mat", window=dsp.WindowSpec(pre_s=0.05, length_s=0.3))
    r0 = a.recordings[0]
    mine = lv[(lv.recording_id == r0.id) & (lv.position == "sleeper")]
    np.testing.assert_allclose(mine.level_db.to_numpy(), r0.levels["sleeper"].level_db,
                               rtol=0, atol=1e-12)
    assert st.verify().ok


def _duckdb_sections(root: Path) -> list[tuple]:
    return duckdb.sql(f"select campaign, section, count(distinct recording_id) from "
                      f"read_parquet('{root}/data/**/*.parquet', hive_partitioning=true) "
                      "group by all order by all").fetchall()


def test_parquet_partitioned_by_campaign_and_section_and_an_older_store_keeps_its_layout(
        tmp_path):
    """A new store: ``data/campaign=<id>/section=<name>/``, DuckDB reads both hive keys. A store
    written before campaigns (its files ``data/section=<name>/``, here moved there as that
    dropkit wrote them) stays readable where its files are and adds new ones in its own layout,
    so DuckDB's hive reading (one partition depth) still works on it."""
    new = tmp_path / "new"
    st = Store(new, campaign="site-a")
    st.add(make_recording(1), section="nomat", drop=1, source_name="a", source_bytes=b"a")
    assert st.by_campaign and st.recordings()[0].parquet_path.startswith(
        "data/campaign=site-a/section=nomat/")
    assert [r[1:] for r in _duckdb_sections(new)] == [("nomat", 1)]
    assert {r[0] for r in _duckdb_sections(new)} == {"site-a"}
    st.close()

    old = tmp_path / "old"
    st = Store(old)
    info = st.info(st.add(make_recording(2), section="nomat", drop=1, source_name="b",
                          source_bytes=b"b").id)
    legacy = f"data/section=nomat/{info.id}.parquet"
    (old / "data" / "section=nomat").mkdir()
    (old / info.parquet_path).rename(old / legacy)
    with st.catalog.transaction() as con:
        con.execute("UPDATE recordings SET parquet_path = ? WHERE id = ?", (legacy, info.id))
    st.close()
    st = Store(old)
    assert not st.by_campaign
    added = st.add(make_recording(3), section="mat", drop=1, source_name="c", source_bytes=b"c")
    assert st.info(added.id).parquet_path == f"data/section=mat/{added.id}.parquet"
    assert st.load(info.id).meta["section"] == "nomat" and st.verify().ok
    got = duckdb.sql(f"select section, count(*) > 0 from read_parquet('{old}/data/**/*.parquet', "
                     "hive_partitioning=true) group by all order by all").fetchall()
    assert got == [("mat", True), ("nomat", True)]
    st.close()
