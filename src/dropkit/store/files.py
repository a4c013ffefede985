"""Crash-safe file primitives: temp file → fsync → rename → fsync the directory.

Every file the store publishes is first written completely under ``<store>/tmp/`` (never
visible to readers of ``data/`` or ``raw/``), flushed to disk, made read-only, then renamed
into place (atomic on POSIX) and its directory flushed. A process killed at any instant leaves
either no file or the complete file at the final path, plus at most a temp file that the next
run (or ``verify --repair``) removes.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path

#: read block size for hashing, bytes (1 MiB stays in L2 between read and hash: ~10 % faster
#: than 4 MiB here)
BLOCK_BYTES = 1024 * 1024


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


def copy_and_hash(src: Path, dst: Path) -> tuple[str, int]:
    """Copy the file ``src`` to ``dst`` (in the kernel where it can: ``sendfile`` /
    ``copy_file_range``), fsync it, make it read-only, then hash the copy itself (read back
    from the page cache); returns (SHA-256 hex, size in bytes) of ``dst``."""
    shutil.copyfile(src, dst)
    fsync_file(dst)
    return sha256_and_size(dst)


class GrowingFileHasher:
    """SHA-256 of a file that is being written, hashed range by range on a worker thread.

    The writer calls :meth:`advance` with the size it has flushed so far (after each Parquet
    row group); the worker reads the new bytes back from the page cache with ``pread`` and
    hashes them while the writer encodes the next range (hashlib releases the GIL).
    :meth:`finish` hashes the tail and returns the hex digest; use it as a context manager.
    """

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_RDONLY)
        self._h = hashlib.sha256()
        self._done = 0
        self._buf = bytearray(BLOCK_BYTES)
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="sha256")

    def _hash_to(self, end: int) -> None:
        view = memoryview(self._buf)
        while self._done < end:
            n = os.preadv(self._fd, [view[: min(len(view), end - self._done)]], self._done)
            if n == 0:
                raise OSError(f"file ends at {self._done} bytes, expected {end}")
            self._h.update(view[:n])
            self._done += n

    def advance(self, end: int) -> None:
        """Hash up to byte ``end`` (flushed to the OS) in the background."""
        self._pool.submit(self._hash_to, end)

    def finish(self, size: int) -> str:
        """Hash up to ``size`` bytes and wait; the hex digest of the whole file."""
        self._pool.submit(self._hash_to, size).result()
        return self._h.hexdigest()

    def __enter__(self) -> GrowingFileHasher:
        return self

    def __exit__(self, *exc: object) -> None:
        self._pool.shutdown(wait=True)
        os.close(self._fd)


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
