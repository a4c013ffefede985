"""The shipped tree speaks of the project alone: no tracker numbers, team or reviewer names.

A source is a paper, a standard, a textbook or "dropkit choice" with the reason — never a tracker
number or a reviewer. The grep covers the whole tree: code, tests, benchmarks, templates,
documentation, README, sample data and build files (every text file under them; this file is
the one exception, its examples are the leaks it looks for).
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: what is searched: folders (recursively) and single files, relative to the repository root
SCANNED = ("src", "tests", "benchmarks", "templates", "docs", "sample_data", "README.md",
           "mkdocs.yml", "pyproject.toml", "Makefile", ".ci")
#: the file whose examples are leaks on purpose
SELF = Path(__file__).resolve()
#: suffixes of the text files searched (binary MCAP / Parquet files are skipped)
TEXT_SUFFIXES = {".py", ".md", ".toml", ".typ", ".json", ".csv", ".txt", ".yml", ".yaml",
                 ".proto", ".cfg", ".ini"}
#: one pattern per kind of leak (case-insensitive)
PATTERNS = {
    "tracker number": re.compile(r"\bissues?[ #-]*\d+", re.IGNORECASE),
    "'the issue'": re.compile(r"\bthe issue\b", re.IGNORECASE),
    "team": re.compile(r"\bteams?\b", re.IGNORECASE),
    "reviewer": re.compile(r"\breviewers?\b", re.IGNORECASE),
    "helper": re.compile(r"\bhelpers?\b", re.IGNORECASE),
}
#: PENDING, to be emptied when their owners' branches land: files still carrying leaks, fixed on
#: another branch. Each must still have a hit (``test_pending_list_is_current``), so the list
#: cannot go stale; every other file must have none.
PENDING: frozenset[str] = frozenset()


def _files() -> list[Path]:
    out: list[Path] = []
    for name in SCANNED:
        path = ROOT / name
        if path.is_file():
            out.append(path)
        elif path.is_dir():
            out.extend(p for p in sorted(path.rglob("*")) if p.is_file()
                       and (p.suffix in TEXT_SUFFIXES or p.name == "run")
                       and "__pycache__" not in p.parts)
    return [p for p in out if p.resolve() != SELF]


def _hits(path: Path) -> list[str]:
    text = path.read_text(encoding="utf-8", errors="replace")
    hits = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        for kind, pattern in PATTERNS.items():
            if pattern.search(line):
                hits.append(f"{path.relative_to(ROOT).as_posix()}:{lineno}: {kind}: {line.strip()}")
    return hits


def test_patterns_catch_the_leaks_they_name() -> None:
    """The patterns themselves: each known form is caught, ordinary words are not."""
    leaks = ["completed by issue 4", "(Issue 3)", "issue-4 inputs", "team simfreq's modes",
             "the DSP team", "the reviewer found", "see helper sim-stack", "what the issue asks"]
    fine = ["a McapSalvageWarning is issued", "Issued: 2026-03-20", "report.issue_date",
            "teammate", "reviewed"]
    for text in leaks:
        assert any(p.search(text) for p in PATTERNS.values()), text
    for text in fine:
        assert not any(p.search(text) for p in PATTERNS.values()), text


def test_tree_has_no_leaks() -> None:
    files = _files()
    assert any(p.suffix == ".py" for p in files) and any(p.suffix == ".md" for p in files)
    assert ROOT / "tests" / "test_docs.py" in files and ROOT / "Makefile" in files
    hits = [h for p in files if p.relative_to(ROOT).as_posix() not in PENDING for h in _hits(p)]
    assert not hits, "\n".join(hits)


def test_pending_list_is_current() -> None:
    """Every PENDING file still has a hit; once fixed, it must leave the list (and be scanned)."""
    for name in sorted(PENDING):
        path = ROOT / name
        assert path.is_file() and _hits(path), f"{name} is clean now: remove it from PENDING"
