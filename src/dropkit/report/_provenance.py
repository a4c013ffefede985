"""Provenance of a report: input files with SHA-256, versions, git commit, command, store."""

from __future__ import annotations

import functools
import hashlib
import platform
import shlex
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from dropkit.store._redaction import redact

#: the packages whose versions the report lists (the ones that shape its numbers and output)
DEPENDENCIES: tuple[str, ...] = (
    "numpy", "scipy", "pandas", "pyarrow", "matplotlib", "typst", "mcap", "typer", "rich",
)


@dataclass(frozen=True)
class InputFile:
    """One input: ``path`` as recorded by the store (or simulator), its SHA-256, section, drop."""

    path: str
    sha256: str
    section: str
    drop: int | None

    def to_dict(self) -> dict[str, Any]:
        return {"path": self.path, "sha256": self.sha256, "section": self.section,
                "drop": self.drop}


def sha256_file(path: Path, *, chunk: int = 1 << 20) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with Path(path).open("rb") as fh:
        while block := fh.read(chunk):
            h.update(block)
    return h.hexdigest()


#: time one ``git`` call may take, s (a loaded machine is slow to start a process)
GIT_TIMEOUT_S = 30.0


def git_commit(where: Path | None = None) -> str | None:
    """HEAD commit of the git checkout holding ``where`` (default: the dropkit source), with
    ``-dirty`` when tracked files differ; ``None`` outside a checkout or without git.

    Asked once per process and folder (dropkit choice): the code that runs was imported when
    the process started, so later edits of the tree do not change it, and two reports of one
    process must not differ because ``git`` was slow (a timeout) or a file was saved between
    them.
    """
    where = Path(__file__).resolve().parent if where is None else Path(where)
    return _git_commit(str(where))


@functools.lru_cache(maxsize=8)
def _git_commit(where: str) -> str | None:
    try:
        head = subprocess.run(["git", "-C", where, "rev-parse", "HEAD"],
                              capture_output=True, text=True, timeout=GIT_TIMEOUT_S, check=True)
        dirty = subprocess.run(["git", "-C", where, "status", "--porcelain",
                                "--untracked-files=no"],
                               capture_output=True, text=True, timeout=GIT_TIMEOUT_S, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def package_versions(names: Sequence[str] = DEPENDENCIES) -> list[dict[str, str]]:
    out = []
    for n in names:
        try:
            out.append({"name": n, "version": version(n)})
        except PackageNotFoundError:
            out.append({"name": n, "version": "not installed"})
    return out


def command_line(argv: Sequence[str] | None = None) -> str:
    """The command as typed (program name without its folder; secrets in URLs redacted,
    :func:`dropkit.store._redaction.redact`)."""
    argv = [redact(a) for a in (sys.argv if argv is None else argv)]
    if argv:
        argv[0] = Path(argv[0]).name
    return shlex.join(argv)


def provenance(
    *,
    inputs: Sequence[InputFile],
    store: Path | str,
    command: str,
    generated: str,
) -> dict[str, Any]:
    """``provenance`` section of the template data; secrets in the store location and the
    command line (``s3://key:secret@…``, ``postgresql://user:password@…``) are masked
    (:func:`dropkit.store._redaction.redact`)."""
    from dropkit import __version__

    return {
        "inputs": [i.to_dict() for i in inputs],
        "dropkit_version": __version__,
        "git_commit": git_commit(),
        "python": f"{platform.python_implementation()} {platform.python_version()}",
        "dependencies": package_versions(),
        "command": redact(command),
        "store": redact(str(store)),
        "generated": generated,
    }
