"""One atomic write (:mod:`dropkit.store._files`), and it is the only one.

Truth: the file system (contents, permissions, what is left in the folder) and the source tree,
read as AST: no other module of dropkit renames, fsyncs or makes temp files by hand.
"""

from __future__ import annotations

import ast
import os
import stat
from pathlib import Path

import pytest

from dropkit.store._files import publish, write_atomic, write_temp

SRC = Path(__file__).resolve().parents[1] / "src" / "dropkit"

#: the calls that make a hand-written atomic write (module → names)
_RAW = {"os": {"replace", "rename", "fsync", "fdatasync"},
        "tempfile": {"mkstemp", "NamedTemporaryFile"},
        "shutil": {"move"}}
#: modules allowed to make them: only store/_files.py itself. The store's raw / Parquet publish
#: order (write under tmp/, fsync, take the catalog lock, rename) goes through its fsync_file and
#: publish too, so it needs no entry here.
_ALLOWED = {"store/_files.py"}


def _raw_calls(tree: ast.AST) -> list[str]:
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                and node.attr in _RAW.get(node.value.id, ()):
            found.append(f"{node.lineno}: {node.value.id}.{node.attr}")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                and node.func.attr == "rename":  # Path.rename
            found.append(f"{node.lineno}: .rename()")
        elif isinstance(node, ast.ImportFrom) and node.module in _RAW:
            found += [f"{node.lineno}: from {node.module} import {a.name}" for a in node.names
                      if a.name in _RAW[node.module]]
    return found


def test_only_store_files_writes_files_atomically_by_hand() -> None:
    found = [f"{path.relative_to(SRC).as_posix()}:{hit}"
             for path in sorted(SRC.rglob("*.py"))
             if path.relative_to(SRC).as_posix() not in _ALLOWED
             for hit in _raw_calls(ast.parse(path.read_text(encoding="utf-8")))]
    assert found == []


@pytest.mark.parametrize("line", ["os.replace(a, b)", "from os import fsync",
                                  "tempfile.NamedTemporaryFile()", "p.rename(q)"])
def test_the_check_sees_a_hand_written_write(line: str) -> None:
    """A mutant of the rule: each way of writing one's own is found."""
    assert _raw_calls(ast.parse(line)) != []


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_write_temp_then_publish_replaces_a_read_only_file(tmp_path: Path) -> None:
    final = tmp_path / "a.toml"
    final.write_bytes(b"old")
    final.chmod(0o444)
    tmp = write_temp(final, b"new")
    assert tmp.parent == tmp_path and tmp.read_bytes() == b"new" and final.read_bytes() == b"old"
    publish(tmp, final)
    assert final.read_bytes() == b"new" and sorted(tmp_path.iterdir()) == [final]
    if os.name != "nt":
        assert stat.S_IMODE(final.stat().st_mode) == 0o666 & ~_umask()


def test_write_temp_to_a_named_temp_overwrites_what_a_killed_run_left(tmp_path: Path) -> None:
    left = tmp_path / "a.toml.tmp"
    left.write_bytes(b"half a file from a killed run, longer than the new one")
    assert write_temp(tmp_path / "a.toml", b"whole", tmp=left) == left
    assert left.read_bytes() == b"whole"


@pytest.mark.parametrize("named", [False, True])
def test_a_failed_write_leaves_nothing(tmp_path: Path, named: bool) -> None:
    with pytest.raises(TypeError):
        write_temp(tmp_path / "a.bin", "not bytes",  # type: ignore[arg-type]
                   tmp=tmp_path / "a.bin.tmp" if named else None)
    with pytest.raises(TypeError):
        write_atomic(tmp_path / "b.bin", "not bytes")  # type: ignore[arg-type]
    assert list(tmp_path.iterdir()) == []
