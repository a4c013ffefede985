"""Crash-safe file primitives: temp file → fsync → rename → fsync the directory.

Every file the store publishes is first written completely under ``<store>/tmp/`` (never
visible to readers of ``data/`` or ``raw/``), flushed to disk, made read-only, then renamed
into place (atomic on POSIX) and its directory flushed. A process killed at any instant leaves
either no file or the complete file at the final path, plus at most a temp file that the next
run (or ``verify --repair``) removes.
"""

from __future__ import annotations

import hashlib
import io
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO

#: read/copy block size, bytes
BLOCK_BYTES = 4 * 1024 * 1024


def fsync_dir(path: Path) -> None:
    """Flush a directory entry (after a rename or unlink) to disk."""
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def temp_file(tmp_dir: Path, *, suffix: str = "") -> Iterator[Path]:
    """A fresh temp path in ``tmp_dir``; removed on exit unless it was renamed away."""
    fd, name = tempfile.mkstemp(dir=tmp_dir, prefix=f"{os.getpid()}-", suffix=suffix)
    os.close(fd)
    path = Path(name)
    try:
        yield path
    finally:
        path.unlink(missing_ok=True)


def fsync_file(path: Path) -> None:
    """Flush a closed file's data to disk and make it read-only (published files are immutable)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    os.chmod(path, 0o444)


def publish(tmp: Path, final: Path) -> None:
    """Atomically move the complete, fsynced ``tmp`` to ``final`` and flush the directory."""
    if not final.parent.is_dir():
        final.parent.mkdir(parents=True, exist_ok=True)
        fsync_dir(final.parent.parent)  # the new folder's own entry (e.g. raw/ab, section=x)
    os.replace(tmp, final)
    fsync_dir(final.parent)


def copy_durable(src: Path, dst: Path) -> int:
    """Copy the file ``src`` to ``dst`` (in the kernel where it can: ``sendfile`` /
    ``copy_file_range``, no pass through user space), fsync it, make it read-only; returns the
    size in bytes. The caller hashes ``src`` on its own (:func:`sha256_file`)."""
    shutil.copyfile(src, dst)
    fsync_file(dst)
    return dst.stat().st_size


class HashingWriter(io.RawIOBase):
    """A write-only file that hashes what passes through (so a written file needs no re-read).

    ``sha256`` is the hex digest of everything written so far.
    """

    def __init__(self, f: BinaryIO) -> None:
        self._f = f
        self._h = hashlib.sha256()
        self._n = 0

    def writable(self) -> bool:
        return True

    def write(self, b: Any) -> int:
        view = memoryview(b)
        self._h.update(view)
        self._f.write(view)
        self._n += view.nbytes
        return view.nbytes

    def tell(self) -> int:
        return self._n

    @property
    def sha256(self) -> str:
        return self._h.hexdigest()


def sha256_file(path: Path) -> str:
    """SHA-256 (hex) of a file's bytes, read in blocks."""
    return sha256_and_size(path)[0]


def sha256_and_size(path: Path) -> tuple[str, int]:
    """(SHA-256 hex, bytes hashed) of a file, read into one reused buffer (hashlib releases the
    GIL, so this runs alongside other work on a thread)."""
    h = hashlib.sha256()
    size = 0
    buf = bytearray(BLOCK_BYTES)
    view = memoryview(buf)
    with open(path, "rb", buffering=0) as f:
        while n := f.readinto(buf):
            h.update(view[:n])
            size += n
    return h.hexdigest(), size


def remove(path: Path) -> None:
    """Remove a (possibly read-only) file or an empty-or-not directory, if it exists."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)
