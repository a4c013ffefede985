"""`dropkit ingest / ls / show / verify`: JSON shape, exit codes, one-line errors."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

import dropkit.io
import test_ingest_fake_reader as fake
from dropkit.cli import app
from dropkit.store import Store
from test_store_util import make_recording

INGEST_KEYS = {"source", "status", "error", "id", "sha256", "section", "drop", "fs_hz",
               "n_samples", "t0", "salvaged", "reader", "flags", "channels", "warnings"}
CHANNEL_KEYS = {"name", "column", "position", "quantity", "unit", "unit_in", "sensor_range",
                "clipped", "n_clipped"}
runner = CliRunner()


@pytest.fixture
def fake_reader(monkeypatch):
    monkeypatch.setattr(dropkit.io, "readers", lambda: (fake.READER,))


def _files(tmp_path):
    rng = np.random.default_rng(0)
    good = [fake.write(tmp_path / f"drop{i}.fake", rng.normal(size=(2, 200)),
                       names=["rail", "CH2"]) for i in (1, 2)]
    bad = tmp_path / "broken.fake"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)))
    return good, bad


def test_ingest_json_and_exit_code(tmp_path, fake_reader):
    (g1, g2), bad = _files(tmp_path)
    store = tmp_path / "s"
    res = runner.invoke(app, ["ingest", str(g1), str(bad), str(g2), "--store", str(store),
                              "--section", "nomat", "--drop", "1", "--map", "CH2=sleeper",
                              "--json"])
    assert res.exit_code == 1
    out = json.loads(res.stdout)
    assert [o["status"] for o in out] == ["ingested", "failed", "ingested"]
    assert [o["drop"] for o in out] == [1, 2, 3]
    for o in out:
        assert set(o) == INGEST_KEYS
    assert out[0]["channels"][1]["position"] == "sleeper"
    assert set(out[0]["channels"][0]) == CHANNEL_KEYS
    assert out[1]["error"].startswith(str(bad)) and "not a recognised recording" in out[1]["error"]
    assert res.stderr.count("\n") == 1 and "broken.fake" in res.stderr

    again = runner.invoke(app, ["ingest", str(g1), "--store", str(store), "--section", "nomat",
                                "--json"])
    assert again.exit_code == 0 and json.loads(again.stdout)[0]["status"] == "duplicate"

    table = runner.invoke(app, ["ingest", str(g2), "--store", str(store), "--section", "x"])
    assert table.exit_code == 0 and "duplicate" in table.stdout

    ls = runner.invoke(app, ["ls", "--store", str(store), "--json"])
    assert ls.exit_code == 0
    listed = json.loads(ls.stdout)
    assert len(listed) == 2 and INGEST_KEYS <= set(listed[0])
    assert {o["id"] for o in listed} == {out[0]["id"], out[2]["id"]}
    assert [o["drop"] for o in listed] == [1, 3]
    ingested = {k: v for k, v in out[0].items() if k != "source"}
    assert {k: listed[0][k] for k in ingested} == ingested

    show = runner.invoke(app, ["show", out[0]["id"][:8], "--store", str(store), "--json"])
    assert show.exit_code == 0 and json.loads(show.stdout)["meta"]["section"] == "nomat"
    text = runner.invoke(app, ["show", out[0]["id"], "--store", str(store)])
    assert text.exit_code == 0 and "sleeper" in text.stdout and out[0]["sha256"] in text.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["ingest"], "nothing to ingest"),
        (["ingest", "a.fake", "--map", "CH1"], "expected COLUMN=POSITION"),
        (["ingest", "a.fake", "--map", "CH1=head"], "position 'head' is not one of"),
        (["ingest", "a.fake", "--manifest", "c.toml"], "not both"),
        (["ingest", "--manifest", "c.toml", "--section", "x"], "apply to FILE"),
        (["ingest", "--manifest", "nope.toml"], "cannot read manifest"),
        (["ingest", "nope.fake"], "nope.fake: no such file"),
        (["ls"], "no dropkit store here"),
        (["show", "abc"], "no dropkit store here"),
    ],
)
def test_cli_errors_are_one_line(tmp_path, args, message, monkeypatch):
    monkeypatch.chdir(tmp_path)  # restored afterwards: later tests run from the repository
    res = runner.invoke(app, [*args, "--store", str(tmp_path / "s")])
    assert res.exit_code == 1
    assert message in res.stderr and res.stderr.strip().count("\n") == 0
    assert "Traceback" not in res.output


def test_verify_reports_mismatch_and_missing(tmp_path):
    root = tmp_path / "s"
    store = Store(root)
    a = store.add(make_recording(1), section="a", drop=1, source_name="a", source_bytes=b"a")
    store.add(make_recording(2), section="a", drop=2, source_name="b", source_bytes=b"b")
    ok = runner.invoke(app, ["verify", "--store", str(root), "--json"])
    assert ok.exit_code == 0 and json.loads(ok.stdout)["ok"] is True

    infos = {i.id: i for i in store.recordings()}
    pq_path = root / infos[a.id].parquet_path
    os.chmod(pq_path, 0o644)
    with open(pq_path, "r+b") as f:  # flip one byte in the middle
        f.seek(pq_path.stat().st_size // 2)
        byte = f.read(1)
        f.seek(-1, 1)
        f.write(bytes([byte[0] ^ 0xFF]))
    other = [i for i in infos.values() if i.id != a.id][0]
    (root / other.raw_path).unlink()
    bad = runner.invoke(app, ["verify", "--store", str(root), "--json"])
    assert bad.exit_code == 1
    problems = {(p["kind"], p["path"]) for p in json.loads(bad.stdout)["problems"]}
    assert problems == {("mismatch", infos[a.id].parquet_path), ("missing", other.raw_path)}
    text = runner.invoke(app, ["verify", "--store", str(root)])
    assert text.exit_code == 1 and "mismatch" in text.stdout


def _dropkit(*args, cwd):
    return subprocess.run([sys.executable, "-m", "dropkit", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=60)


def test_subprocess_exit_codes(tmp_path):
    """Exit codes of the installed entry point (the failing case: test_ingest_real)."""
    root = tmp_path / "s"
    missing = _dropkit("ingest", "nope.csv", "--store", str(root), cwd=tmp_path)
    assert missing.returncode == 1 and "Traceback" not in missing.stderr
    assert missing.stderr.strip() == "error: nope.csv: no such file"
    Store(root).add(make_recording(1), section="a", drop=1, source_name="a", source_bytes=b"a")
    env_ls = subprocess.run([sys.executable, "-m", "dropkit", "ls", "--json"], cwd=tmp_path,
                            text=True, capture_output=True, timeout=60,
                            env={**os.environ, "DROPKIT_STORE": str(root)})
    assert env_ls.returncode == 0 and json.loads(env_ls.stdout)[0]["section"] == "a"


def test_cli_section_cannot_escape_the_store(tmp_path, fake_reader):
    (g1, _), _ = _files(tmp_path)
    store = tmp_path / "deep" / "s"
    for name in ("../../x", "/abs/x", "a/b"):
        res = runner.invoke(app, ["ingest", str(g1), "--store", str(store), "--section", name])
        assert res.exit_code == 1, res.output
        assert f"section name {name!r} has '/'" in res.stderr and "never a path" in res.stderr
        assert len(res.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in (tmp_path / "deep").iterdir()) == ["s"]
    assert not (tmp_path / "x").exists() and not (tmp_path / "deep" / "x").exists()
    assert not any((store / "data").iterdir()) and Store(store).recordings() == []


def test_manifest_listing_one_file_twice_fails_at_ingest(tmp_path, fake_reader):
    """One file for two sections: an error naming both entries, exit 1, nothing stored (before,
    the second entry was a `duplicate` of the first and the section stayed empty)."""
    (g1, _), _ = _files(tmp_path)
    man = tmp_path / "c.toml"
    man.write_text(f'[[recordings]]\nfile = "{g1.name}"\nsection = "nomat"\ndrop = 1\n'
                   f'[[recordings]]\nfile = "{g1.name}"\nsection = "mat"\ndrop = 1\n')
    store = tmp_path / "s"
    res = runner.invoke(app, ["ingest", "--manifest", str(man), "--store", str(store)])
    assert res.exit_code == 1
    assert "recordings[1]" in res.stderr and "recordings[0]" in res.stderr
    assert Store(store).recordings() == []


def test_manifest_files_outside_its_folder_warn_once_and_keep_resolved_paths(tmp_path,
                                                                             fake_reader):
    (tmp_path / "shared").mkdir()
    (tmp_path / "camp").mkdir()
    rng = np.random.default_rng(0)
    for i in (1, 2):
        fake.write(tmp_path / "shared" / f"drop{i}.fake", rng.normal(size=(2, 200)),
                   names=["rail", "CH2"])
    man = tmp_path / "camp" / "c.toml"
    man.write_text('[[recordings]]\nfile = "../shared/drop1.fake"\nsection = "a"\n'
                   f'[[recordings]]\nfile = "{tmp_path / "shared" / "drop2.fake"}"\n'
                   'section = "a"\n')
    store = tmp_path / "s"
    res = runner.invoke(app, ["ingest", "--manifest", str(man), "--store", str(store)])
    assert res.exit_code == 0, res.output
    warned = [ln for ln in res.stderr.splitlines() if ln.startswith("warning:")]
    assert len(warned) == 1 and "2 file(s) outside" in warned[0]
    st = Store(store)
    metas = sorted((st.load(i.id).meta for i in st.recordings()), key=lambda m: m["source"])
    assert [m["source_path"] for m in metas] == [
        str((tmp_path / "shared" / f"drop{i}.fake").resolve()) for i in (1, 2)]
    assert metas[0]["manifest_file"] == "../shared/drop1.fake"


def test_ingest_of_a_fifo_says_it_is_not_a_regular_file(tmp_path):
    """A FIFO is refused before it is opened (opening one would block the ingest)."""
    fifo = tmp_path / "drop1.csv"
    os.mkfifo(fifo)
    res = runner.invoke(app, ["ingest", str(fifo), "--store", str(tmp_path / "s")])
    assert res.exit_code == 1
    assert res.stderr.strip() == (f"error: {fifo}: not a regular file (a FIFO (named pipe)); "
                                  "give a recording file")


def test_ingest_flags_are_the_declared_reader_options():
    """Every reader option with a flag (declared once, in dropkit.io or its reader) is an
    ``ingest`` option with its help, and no other reader flag is."""
    from dropkit.io import options

    res = runner.invoke(app, ["ingest", "--help"])
    assert res.exit_code == 0
    shown = "".join(res.stdout.split())  # help lines are wrapped (also at hyphens)
    declared = [o for o in options() if o.flag]
    assert {o.flag for o in declared} == {"--map", "--fs", "--units", "--channels", "--field",
                                          "--encoding", "--delimiter", "--decimal",
                                          "--no-time-column"}
    for opt in declared:
        assert opt.flag in shown and "".join(opt.help.split()) in shown
