"""Library messages name options by their library names ("the fs_hz hint", "the store option");
the command line shows the flag instead (:func:`dropkit.cli.app.worded`)."""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.cli.app import worded

SRC = Path(__file__).resolve().parents[1] / "src" / "dropkit"
#: a CLI flag inside a string: ``--fs``, ``--no-time-column`` (not ``x--y`` or ``---``)
FLAG = re.compile(r"(?<![\w-])--[a-z]")
#: the library packages whose messages are checked (others still word a flag or two:
#: store/_results.py ``verify --repair``, studies/spec.py ``--target``, studies/_calibrate.py)
CHECKED = ("io", "dsp", "sim", "report", "ingest.py", "recording.py", "errors.py")


def _message_strings(tree: ast.AST) -> list[tuple[int, str]]:
    """String pieces of every ``raise`` and every ``warn(...)`` call of a module."""
    found = []
    for node in ast.walk(tree):
        is_warn = isinstance(node, ast.Call) and getattr(
            node.func, "attr", getattr(node.func, "id", "")) == "warn"
        if isinstance(node, ast.Raise) or is_warn:
            found += [(n.lineno, n.value) for n in ast.walk(node)
                      if isinstance(n, ast.Constant) and isinstance(n.value, str)]
    return found


def test_library_messages_name_no_cli_flag() -> None:
    paths = [p for name in CHECKED for p in ([SRC / name] if name.endswith(".py")
                                               else sorted((SRC / name).rglob("*.py")))]
    bad = [f"{p.relative_to(SRC)}:{line}: {text!r}" for p in paths
           for line, text in _message_strings(ast.parse(p.read_text(encoding="utf-8")))
           if FLAG.search(text)]
    assert bad == []


def test_the_cli_words_a_hint_or_an_option_as_its_flag() -> None:
    assert worded("give the fs_hz hint (or the time_column hint)") == (
        "give --fs (or --no-time-column)")
    assert worded("give the store option or set DROPKIT_STORE") == (
        "give --store or set DROPKIT_STORE")
    assert worded("give both the predicted_reference option and the predicted_treated option") == (
        "give both --predicted-reference and --predicted-treated")
    # no flag for it: the library words stay
    assert worded("choose with the topics hint; the nonesuch option") == (
        "choose with the topics hint; the nonesuch option")


def test_an_error_and_a_warning_of_ingest_name_the_flags(tmp_path: Path) -> None:
    """A file the library refuses naming the fs_hz hint, a record without positions: the CLI
    user reads ``--fs`` and ``--map``."""
    src = tmp_path / "bare.csv"
    src.write_text("a [g],b [g]\n" + "".join(f"{k},{-k}\n" for k in range(50)), encoding="utf-8")
    run = CliRunner().invoke(app, ["ingest", str(src), "--store", str(tmp_path / "s"),
                                   "--no-time-column"])
    assert run.exit_code == 1 and "give --fs" in run.stderr and "fs_hz hint" not in run.stderr
    run = CliRunner().invoke(app, ["ingest", str(src), "--store", str(tmp_path / "s"),
                                   "--no-time-column", "--fs", "1000", "--json"])
    (warning,) = [w for w in json.loads(run.stdout)[0]["warnings"] if "position" in w]
    assert re.search(r"--map NAME=POSITION \(e\.g\. --map \w+=rail\)", warning)
    assert "channel_map hint" not in warning


def test_a_report_option_error_names_the_flag(tmp_path: Path) -> None:
    base = ["report", "--store", str(tmp_path / "none"), "--out", str(tmp_path / "r.pdf")]
    run = CliRunner().invoke(app, [*base, "--date", "24.12.2026"])
    assert run.exit_code == 1
    assert run.stderr.strip() == "error: --date '24.12.2026' is not a date YYYY-MM-DD"
    run = CliRunner().invoke(app, base)
    assert run.exit_code == 1 and "(give --store or set DROPKIT_STORE)" in run.stderr
