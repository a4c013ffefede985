"""`dropkit rm` and `dropkit retag`: round trips back to the same results, the history of every
change, and a refusal to touch what a saved result depends on unless forced."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.store import Store
from test_store_campaigns import SAMPLE, SAMPLE_ID, second_campaign
from test_store_util import files_under, make_recording

runner = CliRunner()


def _cli(*args: str):  # noqa: ANN202 - click's Result
    return runner.invoke(app, list(args), catch_exceptions=False)


@pytest.fixture(scope="module")
def sample(tmp_path_factory) -> tuple[Path, str]:
    """The sample campaign's store and its `il --json`."""
    root = tmp_path_factory.mktemp("manage") / "store"
    assert _cli("ingest", "--manifest", str(SAMPLE / "campaign.toml"), "--store",
                str(root)).exit_code == 0
    il = _cli("il", "--store", str(root), "--json")
    assert il.exit_code == 0
    return root, il.stdout


@pytest.fixture
def store(sample, tmp_path) -> Path:
    root = tmp_path / "store"
    shutil.copytree(sample[0], root)
    return root


def _ingest_again(root: Path) -> list[str]:
    res = _cli("ingest", "--manifest", str(SAMPLE / "campaign.toml"), "--store", str(root),
               "--json")
    assert res.exit_code == 0, res.output
    return [r["status"] for r in json.loads(res.stdout)]


def test_rm_a_recording_and_a_section_then_ingest_again(sample, store):
    st = Store(store)
    victim = st.recordings(section="nomat")[1]
    files = files_under(store)
    res = _cli("rm", victim.id[:8], "--store", str(store), "--json")
    assert res.exit_code == 0, res.output
    assert [r["id"] for r in json.loads(res.stdout)["recordings"]] == [victim.id]
    assert len(st.recordings()) == 9
    assert files - files_under(store) == {victim.parquet_path, victim.raw_path}
    report = st.verify()
    assert report.ok and report.orphans == ()

    assert _cli("rm", "--section", "mat", "--store", str(store)).exit_code == 0
    assert st.sections() == ["nomat"]
    assert sorted(_ingest_again(store)) == ["duplicate"] * 4 + ["ingested"] * 6
    assert _cli("il", "--store", str(store), "--json").stdout == sample[1]  # as before
    history = json.loads(_cli("history", "--store", str(store), "--json").stdout)
    assert [(h["action"], h["target"]) for h in history] == [
        ("rm", victim.id), ("rm", "section mat")]
    table = _cli("history", "--store", str(store)).stdout
    assert "section mat" in table and "# 2 changes" in table
    assert history[0]["detail"]["recordings"][0]["sha256"] == victim.sha256
    assert len(history[1]["detail"]["recordings"]) == 5


def test_rm_a_whole_campaign_leaves_the_other_one(sample, store, tmp_path):
    assert _cli("ingest", "--manifest", str(second_campaign(tmp_path / "b")), "--store",
                str(store)).exit_code == 0
    first = Store(store, campaign=SAMPLE_ID).recordings()[0]
    for campaign in ("site-b-2026", SAMPLE_ID):  # the same bytes in both: the raw copy stays
        Store(store, campaign=campaign).add(make_recording(1), section="x", drop=1,
                                            source_name="y", source_bytes=b"y")
    refused = _cli("rm", "--whole-campaign", "--store", str(store))
    assert refused.exit_code == 1 and "--campaign" in refused.stderr
    assert _cli("rm", "--whole-campaign", "--campaign", "site-b", "--store",
                str(store)).exit_code == 0
    st = Store(store)
    assert st.campaigns() == [SAMPLE_ID] and len(st.recordings()) == 11
    assert st.info(first.id).sha256 == first.sha256
    assert _cli("il", "--store", str(store), "--json").stdout == sample[1]
    report = st.verify()
    assert report.ok and report.orphans == ()


def test_retag_there_and_back(sample, store):
    st = Store(store)
    rec = st.recordings(section="mat")[0]
    res = _cli("retag", rec.id, "--section", "spare", "--drop", "9", "--position",
               "ch1=other", "--store", str(store), "--json")
    assert res.exit_code == 0, res.output
    moved = st.info(rec.id)
    assert (moved.section, moved.drop) == ("spare", 9)
    assert [c.position for c in moved.channels] == ["other", "sleeper", "ballast"]
    assert st.load(rec.id).meta["section"] == "spare"
    assert moved.parquet_path != rec.parquet_path and not (store / rec.parquet_path).exists()
    # a rebuild from the raw source keeps the new tags
    (store / moved.parquet_path).unlink()
    assert st.verify(repair=True).ok
    assert [c.position for c in st.load(rec.id).channels] == ["other", "sleeper", "ballast"]

    taken = _cli("retag", rec.id, "--section", "mat", "--drop", "2", "--store", str(store))
    assert taken.exit_code == 1 and "drop 2 of section 'mat' is recording" in taken.stderr
    back = _cli("retag", rec.id, "--section", "mat", "--drop", str(rec.drop), "--position",
                "other=rail", "--store", str(store))
    assert back.exit_code == 0, back.output
    again = st.info(rec.id)
    assert (again.section, again.drop, again.channels) == (rec.section, rec.drop, rec.channels)
    assert _cli("il", "--store", str(store), "--json").stdout == sample[1]
    assert [h["action"] for h in st.catalog.history()] == ["retag", "retag"]
    assert st.catalog.history()[0]["detail"]["recordings"][0]["from"]["section"] == "mat"
    assert st.verify().ok and st.verify().orphans == ()


def test_a_saved_result_protects_its_recordings_unless_forced(store):
    assert _cli("il", "--store", str(store), "--save").exit_code == 0
    st = Store(store)
    [saved] = st.catalog.results()
    rec = st.recordings(section="nomat")[0]
    before = files_under(store)
    for args in (["rm", rec.id], ["rm", "--section", "nomat"], ["retag", rec.id, "--drop",
                                                                 "7"]):
        res = _cli(*args, "--store", str(store))
        assert res.exit_code == 1 and res.stderr.count("\n") == 1
        assert "1 saved result(s) depend" in res.stderr and "--force" in res.stderr
        assert saved["path"] in res.stderr
    assert files_under(store) == before and st.catalog.history() == []
    # a recording the result did not use is free to go
    extra = st.add(make_recording(5), section="nomat", drop=None, source_name="x",
                   source_bytes=b"x")
    assert _cli("rm", extra.id, "--store", str(store)).exit_code == 0
    forced = _cli("rm", rec.id, "--store", str(store), "--force", "--json")
    assert forced.exit_code == 0
    assert json.loads(forced.stdout)["results_removed"] == [saved["path"]]
    assert not (store / saved["path"]).exists() and st.catalog.results() == []


def test_a_saved_result_without_its_row_is_an_orphan_and_repair_removes_it(store):
    """A crash between a result table's object and its catalog row (`il --save`) leaves an
    orphan that verify lists and --repair removes; saved tables with their rows stay."""
    assert _cli("il", "--store", str(store), "--save", "--json").exit_code == 0
    saved = sorted(p.relative_to(store).as_posix() for p in (store / "results").rglob("*.parquet"))
    assert saved and Store(store).verify().orphans == ()
    stray = store / "results" / "insertion_loss" / "0123456789abcdef.parquet"
    shutil.copyfile(store / saved[0], stray)
    assert Store(store).verify().orphans == ("results/insertion_loss/0123456789abcdef.parquet",)
    res = _cli("verify", "--store", str(store), "--repair", "--json")
    assert res.exit_code == 0, res.output
    assert not stray.exists()
    assert sorted(p.relative_to(store).as_posix()
                  for p in (store / "results").rglob("*.parquet")) == saved
    assert Store(store).verify().orphans == ()
