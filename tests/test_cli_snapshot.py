"""The commands' help and the demo report's words stay as they were unless a change means it.

Compared against the snapshots in ``tests/data/cli_snapshot`` (written by its ``make.py``):
every command's ``--help``, and the text of the report ``make demo`` writes. The comparison is
of words, not layout: white space is folded (a library's line wrapping may differ), and in the
report every number is masked (``#``), because simulated levels differ in their last digits
between CPUs (BLAS kernels) while the report's structure, headings, captions and sentences must
not change.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SNAPSHOTS = ROOT / "tests" / "data" / "cli_snapshot"

#: the commands whose help is compared ("" = the top level)
COMMANDS = ("", "ingest", "ls", "show", "verify", "rm", "retag", "history", "analyze", "il",
            "query", "simulate", "receptance", "calibrate", "montecarlo", "sweep",
            "sensitivity", "report",
            "export", "store", "store migrate")

#: a number as the report prints it (sign, digits, decimal point, exponent)
_NUMBER = re.compile(r"[−+-]?\d[\d.,]*(?:[eE][−+-]?\d+)?")


def _dropkit(*args: str, cwd: Path | None = None) -> str:
    env = {**os.environ, "COLUMNS": "100", "NO_COLOR": "1", "TERM": "dumb",
           "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-m", "dropkit", *args], capture_output=True,
                          text=True, env=env, cwd=cwd, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def _words(text: str) -> str:
    return " ".join(text.split()) + "\n"


def help_text(command: str) -> str:
    """``dropkit COMMAND --help`` with white space folded (``COMMAND``: words, e.g. a group's
    ``store migrate``)."""
    return _words(_dropkit(*command.split(), "--help"))


def snapshot_name(command: str) -> str:
    """The snapshot file of ``command``'s help (``help_store_migrate.txt``)."""
    return f"help_{command.replace(' ', '_') or 'dropkit'}.txt"


def demo_report_text(work: Path) -> str:
    """The words of the report the Makefile's ``demo`` target writes, numbers masked."""
    import pdfplumber

    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    store = str(work / "store")
    _dropkit("ingest", "--manifest", str(ROOT / "sample_data" / "campaign.toml"),
             "--store", store)
    for flag in ("--no-mat", "--mat"):
        _dropkit("simulate", "--store", store, flag, "--duration", "1.3")
    pdf = work / "demo-report.pdf"
    _dropkit("report", "--store", store, "--predicted-reference", "sim-nomat",
             "--predicted-treated", "sim-mat", "--criteria", str(ROOT / "templates/criteria.toml"),
             "--out", str(pdf), "--date", "2026-03-20", "--status", "draft")
    with pdfplumber.open(pdf) as doc:
        text = "\n".join(page.extract_text() or "" for page in doc.pages)
    shutil.rmtree(work, ignore_errors=True)
    return _words(_NUMBER.sub("#", _unplaced(text, work)))


def _unplaced(text: str, work: Path) -> str:
    """``text`` without what depends on where and when it ran: a path or an option wrapped at a
    ``/`` or ``-`` is joined again, the folders and the git commit are named, not spelled."""
    text = re.sub(r"([/-])\n", r"\1", text)
    text = text.replace(str(work), "<work>").replace(str(ROOT), "<checkout>")
    return re.sub(r"\b[0-9a-f]{40}(?:-dirty)?\b", "<commit>", text)


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: c or "dropkit")
def test_help_is_unchanged(command: str) -> None:
    expected = (SNAPSHOTS / snapshot_name(command)).read_text(encoding="utf-8")
    assert help_text(command) == expected


def test_demo_report_words_are_unchanged(tmp_path: Path) -> None:
    expected = (SNAPSHOTS / "demo_report.txt").read_text(encoding="utf-8")
    assert demo_report_text(tmp_path / "demo") == expected


def test_masking_keeps_words_and_hides_numbers() -> None:
    """The mask hides a value's digits, not the words around it (a changed word still fails)."""
    masked = _words(_NUMBER.sub("#", "IL at 63 Hz:  −12.4 dB\n(n = 5)"))
    assert masked == "IL at # Hz: # dB (n = #)\n"
