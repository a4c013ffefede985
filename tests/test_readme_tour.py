"""The README's five-minute tour runs as written, command by command, on a copy of the sample
campaign (a stale id prefix, a renamed option or a missing file fails here)."""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dropkit.cli import app

ROOT = Path(__file__).resolve().parents[1]


def tour_commands() -> list[list[str]]:
    """The ``dropkit`` command lines of the first ```sh block under "five-minute tour"
    (continuation lines joined, comments dropped), as argument lists."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## A five-minute tour", 1)[1]
    block = re.search(r"^```sh\n(.*?)^```", section, re.M | re.S)
    assert block, "the tour has a sh block"
    joined = block.group(1).replace("\\\n", " ")
    lines = [shlex.split(line, comments=True) for line in joined.splitlines()]
    return [words[1:] for words in lines if words and words[0] == "dropkit"]


def test_tour_has_the_whole_workflow() -> None:
    names = [c[0] for c in tour_commands()]
    assert names[:3] == ["ingest", "ls", "show"]
    assert {"analyze", "il", "simulate", "receptance", "report"} <= set(names)


def test_readme_tour_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    shutil.copytree(ROOT / "sample_data", tmp_path / "sample_data")
    shutil.copytree(ROOT / "templates", tmp_path / "templates")
    (tmp_path / "reports").mkdir()
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("DROPKIT_STORE", str(tmp_path / "store"))
    runner = CliRunner()
    for args in tour_commands():
        result = runner.invoke(app, args, catch_exceptions=False)
        assert result.exit_code == 0, f"dropkit {shlex.join(args)}:\n{result.output}"
    assert (tmp_path / "reports" / "demo-report.pdf").stat().st_size > 10_000
