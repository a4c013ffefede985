"""Several campaigns in one store: each read works on one, named or the store's only one, and a
second campaign never changes the first one's results."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.errors import CampaignError
from dropkit.store import Store
from test_store_util import make_recording

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"
SAMPLE_ID = "synthetic-2026-03"
runner = CliRunner()


def second_campaign(folder: Path, campaign_id: str = "site-b-2026") -> Path:
    """A campaign of 3 + 3 drops with the same section names as the sample one, its sections
    swapped (the sample's mat drops as its ``nomat``), so its insertion loss is the sample's
    negated: a result that mixed the two would show it."""
    folder.mkdir(parents=True, exist_ok=True)
    entries = []
    for section, source in (("nomat", "mat"), ("mat", "nomat")):
        for drop in (1, 2, 3):
            text = (SAMPLE / f"{source}_drop{drop}.csv").read_bytes()
            name = f"{section}_b{drop}.csv"
            (folder / name).write_bytes(text.replace(b"(written by dropkit)",
                                                     b"(written by dropkit, site B)", 1))
            entries.append(f'[[recordings]]\nfile = "{name}"\nsection = "{section}"\n'
                           f'drop = {drop}\nunits = "g"\n'
                           'channels = { ch1 = "rail", ch2 = "sleeper", ch3 = "ballast" }\n')
    manifest = folder / "campaign.toml"
    manifest.write_text(
        f'[campaign]\nid = "{campaign_id}"\nreference_section = "nomat"\n'
        'treated_section = "mat"\n[sections.nomat]\nhas_mat = false\n[sections.mat]\n'
        'has_mat = true\n\n' + "\n".join(entries), encoding="utf-8")
    return manifest


def _cli(*args: str) -> object:
    return runner.invoke(app, list(args), catch_exceptions=False)


@pytest.fixture(scope="module")
def sample_store(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("alone") / "store"
    res = _cli("ingest", "--manifest", str(SAMPLE / "campaign.toml"), "--store", str(root))
    assert res.exit_code == 0, res.output
    return root


def test_a_second_campaign_never_changes_the_first_ones_il(sample_store, tmp_path):
    alone = _cli("il", "--store", str(sample_store), "--json")
    assert alone.exit_code == 0, alone.output
    both = tmp_path / "both"
    shutil.copytree(sample_store, both)
    res = _cli("ingest", "--manifest", str(second_campaign(tmp_path / "b")), "--store", str(both))
    assert res.exit_code == 0, res.output

    refused = _cli("il", "--store", str(both), "--json")
    assert refused.exit_code == 1 and refused.stdout == ""
    lines = refused.stderr.strip().splitlines()
    assert len(lines) == 1 and f"2 campaigns (site-b-2026, {SAMPLE_ID})" in lines[0]
    assert "--campaign" in lines[0]

    first = _cli("il", "--store", str(both), "--json", "--campaign", "synth")
    assert first.exit_code == 0, first.output
    assert first.stdout == alone.stdout  # byte-identical
    second = json.loads(_cli("il", "--store", str(both), "--json", "--campaign",
                             "site-b").stdout)
    assert second["n_drops"] == {"nomat": 3, "mat": 3}
    a = json.loads(alone.stdout)
    assert a["n_drops"] == {"nomat": 5, "mat": 5}


@pytest.mark.parametrize("command", [
    ["ls"], ["analyze"], ["export", "--out", "x"], ["report", "--out", "r.pdf"],
    ["calibrate", "--workers", "0"],
    ["montecarlo", "--n", "2"], ["sweep", "--param", "pad.stiffness_n_m=1e8:2e8:2"],
    ["simulate", "--duration", "0.5"]])
def test_every_reading_command_refuses_two_campaigns_unnamed(command, sample_store, tmp_path):
    root = tmp_path / "store"
    shutil.copytree(sample_store, root)
    store = Store(root, campaign="other")
    store.add(make_recording(1), section="nomat", drop=1, source_name="x", source_bytes=b"x")
    store.close()
    res = _cli(*command, "--store", str(root))
    assert res.exit_code == 1
    assert res.stderr.count("\n") == 1 and "2 campaigns (other, synthetic-2026-03)" in res.stderr


def test_ls_and_show_of_one_campaign(sample_store, tmp_path):
    root = tmp_path / "store"
    shutil.copytree(sample_store, root)
    _cli("ingest", "--manifest", str(second_campaign(tmp_path / "b")), "--store", str(root))
    listed = json.loads(_cli("ls", "--store", str(root), "--json", "--campaign", "site").stdout)
    assert len(listed) == 6 and {r["campaign"] for r in listed} == {"site-b-2026"}
    assert len(json.loads(_cli("ls", "--store", str(root), "--json", "--campaign",
                               SAMPLE_ID).stdout)) == 10
    shown = _cli("show", listed[0]["id"], "--store", str(root), "--json")  # an id is unique
    assert json.loads(shown.stdout)["campaign"] == "site-b-2026"
    wrong = _cli("show", listed[0]["id"], "--store", str(root), "--campaign", SAMPLE_ID)
    assert wrong.exit_code == 1 and "no recording" in wrong.stderr
    none = _cli("ls", "--store", str(root), "--campaign", "nope")
    assert none.exit_code == 1 and "no campaign 'nope'" in none.stderr


def test_files_without_a_manifest_go_to_the_only_or_the_default_campaign(tmp_path):
    store = Store(tmp_path / "s")
    store.add(make_recording(1), section="a", drop=1, source_name="x", source_bytes=b"x")
    assert store.campaigns() == ["default"] and store.campaign_id == "default"
    assert store.campaign() is None  # no manifest: no manifest data
    other = Store(tmp_path / "s", campaign="lab-2")
    res = other.add(make_recording(2), section="a", drop=1, source_name="y", source_bytes=b"y")
    assert other.info(res.id).campaign_id == "lab-2"
    # the same bytes in another campaign are a recording of that campaign, in one only once
    again = other.add(make_recording(1), section="a", drop=1, source_name="x",
                      source_bytes=b"x")
    assert again.status == "ingested" and other.add(
        make_recording(1), section="a", drop=1, source_name="x",
        source_bytes=b"x").status == "duplicate"
    with pytest.raises(CampaignError, match=r"2 campaigns \(default, lab-2\): name the one"):
        Store(tmp_path / "s").add(make_recording(3), section="a", drop=2, source_name="z",
                                  source_bytes=b"z")
    assert [r.drop for r in Store(tmp_path / "s", campaign="lab").recordings()] == [1, 1]
