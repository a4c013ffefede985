"""Crash-safe file primitives: temp file → fsync → rename → fsync the directory.

Every file the store publishes is first written completely under ``<store>/tmp/`` (never
visible to readers of ``data/`` or ``raw/``), flushed to disk, made read-only, then renamed
into place (atomic on POSIX) and its directory flushed. A process killed at any instant leaves
either no file or the complete file at the final path, plus at most a temp file that the next
run (or ``verify --repair``) removes.

Portability (dropkit choice: the same store works on Linux, macOS and Windows, where most
acquisition software runs). Each POSIX-only call has a fallback, chosen by feature, not by
platform name, so the fallbacks are testable anywhere:

- directories are flushed only where they can be opened (``os.O_DIRECTORY``); without it
  (Windows) the rename's metadata is left to the file system's journal (NTFS journals it);
- a file is opened for ``fsync`` read-write where read-only descriptors cannot be flushed
  (Windows' ``_commit`` needs write access);
- published files are read-only; deleting or replacing one first clears its read-only bit,
  which Windows requires (POSIX needs only the folder's write permission);
- the growing-file hasher reads with ``os.preadv`` where it exists, else with seek + readinto
  on a descriptor of its own.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import stat
import sys
import tempfile
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path

#: read block size for hashing, bytes (1 MiB stays in L2 between read and hash: ~10 % faster
#: than 4 MiB here)
BLOCK_BYTES = 1024 * 1024


def fsync_dir(path: Path) -> None:
    """Flush a directory entry (after a rename or unlink) to disk.

    A no-op where directories cannot be opened (no ``os.O_DIRECTORY``, i.e. Windows).
    """
    if not hasattr(os, "O_DIRECTORY"):
        return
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
        remove(path)  # it may have been made read-only already


def _fsync_flags() -> int:
    """Open flags of a descriptor that ``os.fsync`` accepts: read-only on POSIX, read-write on
    Windows (``_commit`` refuses read-only descriptors)."""
    return os.O_RDWR if os.name == "nt" else os.O_RDONLY


def fsync_file(path: Path) -> None:
    """Flush a closed file's data to disk and make it read-only (published files are immutable)."""
    fd = os.open(path, _fsync_flags())
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    os.chmod(path, 0o444)


def make_writable(path: Path) -> None:
    """Clear the read-only bit of an existing file, so that it can be deleted or replaced on
    Windows (``os.chmod`` only toggles that attribute there); nothing when ``path`` is absent."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return
    if not stat.S_ISDIR(mode) and not mode & stat.S_IWRITE:
        os.chmod(path, stat.S_IMODE(mode) | stat.S_IWRITE)


def publish(tmp: Path, final: Path) -> None:
    """Atomically move the complete, fsynced ``tmp`` to ``final`` and flush the directory.

    An existing ``final`` (a damaged file being rebuilt) is replaced, read-only or not.
    """
    if not final.parent.is_dir():
        final.parent.mkdir(parents=True, exist_ok=True)
        fsync_dir(final.parent.parent)  # the new folder's own entry (e.g. raw/ab, section=x)
    make_writable(final)
    os.replace(tmp, final)
    fsync_dir(final.parent)


def write_temp(path: Path, payload: bytes, *, tmp: Path | None = None) -> Path:
    """Write ``payload`` completely to a temp file beside ``path`` and fsync it; returns the
    temp path, for :func:`publish` (or removal) by the caller. ``tmp`` names the temp file
    (replaced if present: a fixed name lets the next run remove what a killed one left), else
    a fresh one ``.<name>.*.tmp`` in ``path``'s folder. The file gets ordinary permissions,
    ``0o666`` less the umask (``mkstemp`` makes ``0o600``), set through its path with
    ``os.chmod``, which every platform has (dropkit choice: not ``os.fchmod``, POSIX only).
    Nothing is left behind when the write fails."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if tmp is None:
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        tmp = Path(name)
    else:
        tmp = Path(tmp)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_BINARY", 0),
                     0o666)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return tmp


def write_atomic(path: Path, payload: bytes) -> None:
    """Write ``payload`` to ``path`` whole or not at all: :func:`write_temp`, then moved over
    ``path`` by :func:`publish` (an existing file is replaced, read-only or not). For files
    outside a store, e.g. a report."""
    path = Path(path)
    tmp = write_temp(path, payload)
    try:
        publish(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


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
        self._fd = os.open(path, os.O_RDONLY | getattr(os, "O_BINARY", 0))
        self._h = hashlib.sha256()
        self._done = 0
        self._buf = bytearray(BLOCK_BYTES)
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="sha256")

    def _read_at(self, view: memoryview, offset: int) -> int:
        """Read into ``view`` from ``offset``: ``os.preadv`` where it exists, else seek + read
        (the descriptor is this object's own and read on one thread only)."""
        if hasattr(os, "preadv"):
            return os.preadv(self._fd, [view], offset)
        os.lseek(self._fd, offset, os.SEEK_SET)
        data = os.read(self._fd, len(view))
        view[: len(data)] = data
        return len(data)

    def _hash_to(self, end: int) -> None:
        view = memoryview(self._buf)
        while self._done < end:
            n = self._read_at(view[: min(len(view), end - self._done)], self._done)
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


def _clear_readonly_and_retry(func, path, _exc) -> None:  # noqa: ANN001 - shutil.rmtree hook
    """``shutil.rmtree`` error hook: clear the read-only bit and retry once (best effort, as
    ``ignore_errors``: whatever is left is an orphan for ``verify --repair``)."""
    try:
        make_writable(Path(path))
        func(path)
    except OSError:
        pass


def remove(path: Path) -> None:
    """Remove a (possibly read-only) file or an empty-or-not directory, if it exists.

    Read-only files (every published file) get their read-only bit cleared first where the
    deletion needs it (Windows)."""
    if path.is_dir() and not path.is_symlink():
        if sys.version_info >= (3, 12):
            shutil.rmtree(path, onexc=_clear_readonly_and_retry)
        else:  # Python 3.11
            shutil.rmtree(path, onerror=_clear_readonly_and_retry)
        return
    try:
        path.unlink(missing_ok=True)
    except PermissionError:
        make_writable(path)
        path.unlink(missing_ok=True)
