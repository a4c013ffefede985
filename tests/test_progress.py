"""One progress bar (:mod:`dropkit._progress`), and it is the only one.

Truth: what rich draws on a console that records (a terminal of its own), and the source tree,
read as AST: no other module of dropkit constructs ``rich.progress.Progress``.
"""

from __future__ import annotations

import ast
import io
from pathlib import Path

import pytest
from rich.console import Console

from dropkit._progress import progress_bar
from dropkit.studies._engine import progress_bar as study_bar

SRC = Path(__file__).resolve().parents[1] / "src" / "dropkit"


def _progress_uses(tree: ast.AST) -> list[str]:
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module == "rich.progress":
            found += [f"{node.lineno}: import {a.name}" for a in node.names
                      if a.name == "Progress"]
        elif isinstance(node, ast.Attribute) and node.attr == "Progress":
            found.append(f"{node.lineno}: .Progress")
    return found


def test_only_one_module_builds_a_rich_progress() -> None:
    found = [f"{path.relative_to(SRC).as_posix()}:{hit}" for path in sorted(SRC.rglob("*.py"))
             if path.relative_to(SRC).as_posix() != "_progress.py"
             for hit in _progress_uses(ast.parse(path.read_text(encoding="utf-8")))]
    assert found == []


@pytest.mark.parametrize("line", ["from rich.progress import Progress, BarColumn",
                                  "import rich.progress\nrich.progress.Progress()"])
def test_the_check_sees_another_progress(line: str) -> None:
    assert _progress_uses(ast.parse(line)) != []


def _console() -> tuple[Console, io.StringIO]:
    out = io.StringIO()
    return Console(file=out, force_terminal=True, width=100, color_system=None), out


def test_the_bar_counts_what_was_done_and_what_is_added() -> None:
    from rich.progress import MofNCompleteColumn, TextColumn

    console, out = _console()
    with progress_bar("items", 5, TextColumn("{task.description}"), MofNCompleteColumn(),
                      console=console, completed=1) as update:
        update(advance=2)
    drawn = out.getvalue()
    assert "items" in drawn and "3/5" in drawn  # 1 done before + 2


def test_a_disabled_bar_draws_nothing() -> None:
    console, out = _console()
    with progress_bar("items", 5, console=console, enabled=False) as update:
        update(advance=2)
    with study_bar(5, enabled=False, console=console) as advance:
        advance(2)
    assert out.getvalue() == ""


def test_the_study_bar_counts_samples() -> None:
    console, out = _console()
    with study_bar(4, done=1, console=console) as advance:
        advance(2)
    drawn = out.getvalue()
    assert "samples" in drawn and "3/4" in drawn
