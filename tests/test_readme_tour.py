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


def tour_claim(pattern: str) -> re.Match[str]:
    """The first match of ``pattern`` in the tour's sh block (its comments state results)."""
    section = (ROOT / "README.md").read_text(encoding="utf-8").split("## A five-minute tour", 1)[1]
    m = re.search(pattern, section.split("```", 2)[1])
    assert m, f"the tour states {pattern!r}"
    return m


def _n_recordings(runner: CliRunner) -> int:
    import json

    res = runner.invoke(app, ["ls", "--json"], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    return len(json.loads(res.stdout))


def test_readme_tour_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every command exits 0; the numbers the tour's comments state are what the commands give:
    the recordings ``ls`` lists after the ingest and after the whole tour (what ``make demo``
    runs: the ingest plus the two simulated sections), and the receptance peaks (printed to
    0.1 Hz: within 0.05 Hz of ``dropkit receptance --json``)."""
    import json

    shutil.copytree(ROOT / "sample_data", tmp_path / "sample_data")
    shutil.copytree(ROOT / "templates", tmp_path / "templates")
    (tmp_path / "reports").mkdir()
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("DROPKIT_STORE", str(tmp_path / "store"))
    runner = CliRunner()
    counts = {}
    for args in tour_commands():
        result = runner.invoke(app, args, catch_exceptions=False)
        assert result.exit_code == 0, f"dropkit {shlex.join(args)}:\n{result.output}"
        if args[0] == "ls":
            counts["ingest"] = _n_recordings(runner)
        if args[0] == "receptance":
            peaks = json.loads(runner.invoke(app, [*args, "--json"]).stdout)["peaks_hz"]
    assert (tmp_path / "reports" / "demo-report.pdf").stat().st_size > 10_000
    claim = tour_claim(r"# (\d+) recordings[^\n]*?\((\d+) after `make demo`")
    assert counts["ingest"] == int(claim.group(1))
    assert _n_recordings(runner) == int(claim.group(2))
    stated = tour_claim(r"receptance peaks: ([\d., ]+) Hz").group(1)
    got = [float(v) for v in stated.split(", ")]
    assert got == pytest.approx(peaks[:len(got)], abs=0.05)
