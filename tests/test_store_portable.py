"""The store without its POSIX-only paths: no ``fcntl``, no ``os.O_DIRECTORY``, no ``os.preadv``,
and Windows' rule that a read-only file cannot be deleted or replaced.

The platform is emulated on this machine: the POSIX calls are removed with monkeypatch (the
store picks its fallbacks by feature), and ``os.unlink`` / ``os.remove`` / ``os.replace`` /
``os.rename`` refuse a read-only target with ``PermissionError`` as Windows does
(``DeleteFileW`` / ``MoveFileExW`` fail with ERROR_ACCESS_DENIED on FILE_ATTRIBUTE_READONLY).
Truth: the same store operations give the same bytes and rows as on POSIX, and
``hashlib.sha256`` of the finished files.
"""

from __future__ import annotations

import hashlib
import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from dropkit.io._csv_export import write_dewesoft_csv
from dropkit.store import Store
from dropkit.store import _files as store_files
from dropkit.store._store import LOCK_EX, LOCK_SH
from test_store_util import child_env, make_recording


def _read_only(path, dir_fd=None) -> bool:  # noqa: ANN001
    try:
        mode = os.lstat(path, dir_fd=dir_fd) if dir_fd is not None else os.lstat(path)
    except FileNotFoundError:
        return False
    return not stat.S_ISDIR(mode.st_mode) and not mode.st_mode & stat.S_IWRITE


@pytest.fixture
def windows_like(monkeypatch):
    """No O_DIRECTORY, no preadv, and read-only files that refuse deletion and replacement."""
    monkeypatch.delattr(os, "O_DIRECTORY", raising=False)
    monkeypatch.delattr(os, "preadv", raising=False)
    real_unlink, real_replace, real_rename = os.unlink, os.replace, os.rename

    def unlink(path, *, dir_fd=None):  # noqa: ANN001, ANN202
        if _read_only(path, dir_fd):
            raise PermissionError(13, "Access is denied (read-only file)", str(path))
        return real_unlink(path, dir_fd=dir_fd)

    def replace(src, dst, *, src_dir_fd=None, dst_dir_fd=None):  # noqa: ANN001, ANN202
        if _read_only(dst, dst_dir_fd):
            raise PermissionError(13, "Access is denied (read-only target)", str(dst))
        return real_replace(src, dst, src_dir_fd=src_dir_fd, dst_dir_fd=dst_dir_fd)

    def rename(src, dst, *, src_dir_fd=None, dst_dir_fd=None):  # noqa: ANN001, ANN202
        if _read_only(dst, dst_dir_fd):
            raise PermissionError(13, "Access is denied (read-only target)", str(dst))
        return real_rename(src, dst, src_dir_fd=src_dir_fd, dst_dir_fd=dst_dir_fd)

    monkeypatch.setattr(os, "unlink", unlink)
    monkeypatch.setattr(os, "remove", unlink)
    monkeypatch.setattr(os, "replace", replace)
    monkeypatch.setattr(os, "rename", rename)


def test_emulation_refuses_what_windows_refuses(tmp_path, windows_like):
    """The fixture itself: a read-only file cannot be unlinked or replaced, a writable one can."""
    f = tmp_path / "f"
    f.write_bytes(b"x")
    os.chmod(f, 0o444)
    with pytest.raises(PermissionError):
        f.unlink()
    g = tmp_path / "g"
    g.write_bytes(b"y")
    with pytest.raises(PermissionError):
        os.replace(g, f)
    assert not hasattr(os, "O_DIRECTORY") and not hasattr(os, "preadv")


def test_fsync_dir_without_o_directory_opens_nothing(tmp_path, windows_like, monkeypatch):
    calls = []
    monkeypatch.setattr(os, "fsync", lambda fd: calls.append(fd))
    store_files.fsync_dir(tmp_path)
    assert calls == []


def test_growing_file_hasher_without_preadv(tmp_path, windows_like):
    """Seek + read fallback: ranges of any size, across the read buffer; hashlib's digest."""
    path = tmp_path / "growing.bin"
    rng = np.random.default_rng(3)
    n_block = store_files.BLOCK_BYTES
    pieces = [rng.bytes(int(n)) for n in (0, 1, 4095, n_block + 7, 12, 2 * n_block)]
    with open(path, "wb", buffering=0) as f, store_files.GrowingFileHasher(path) as hasher:
        for piece in pieces:
            f.write(piece)
            hasher.advance(f.tell())
        f.write(b"tail")
        digest = hasher.finish(f.tell())
    assert digest == hashlib.sha256(b"".join(pieces) + b"tail").hexdigest()


def test_read_only_files_are_deleted_and_replaced(tmp_path, windows_like):
    # a published (read-only) file, alone and inside a folder
    f = tmp_path / "published.bin"
    f.write_bytes(b"a")
    store_files.fsync_file(f)
    assert _read_only(f)
    store_files.remove(f)
    assert not f.exists()
    folder = tmp_path / "folder"
    (folder / "sub").mkdir(parents=True)
    for p in (folder / "x", folder / "sub" / "y"):
        p.write_bytes(b"b")
        store_files.fsync_file(p)
    store_files.remove(folder)
    assert not folder.exists()
    # publish over an existing read-only file (a damaged file being rebuilt)
    final = tmp_path / "out" / "final.bin"
    final.parent.mkdir()
    final.write_bytes(b"old")
    os.chmod(final, 0o444)
    tmp = tmp_path / "new.tmp"
    tmp.write_bytes(b"new")
    store_files.fsync_file(tmp)
    store_files.publish(tmp, final)
    assert final.read_bytes() == b"new" and not tmp.exists()
    # a temp file made read-only and never published is still cleaned up
    with store_files.temp_file(tmp_path) as t:
        t.write_bytes(b"c")
        store_files.fsync_file(t)
    assert not t.exists()


def test_store_cycle_on_a_windows_like_platform(tmp_path, windows_like):
    """Ingest (CSV, so the hasher and the raw copy run), add, duplicate, load, repair a damaged
    Parquet file, remove orphans: the same results as on POSIX."""
    root = tmp_path / "store"
    rec = make_recording(11)
    src = tmp_path / "nomat_drop1.csv"
    write_dewesoft_csv(rec, src, units="m/s^2")
    store = Store(root)
    res = store.ingest(src, section="nomat", drop=1)
    assert res.status == "ingested"
    added = store.add(make_recording(12), section="mat", drop=1, source_name="x",
                      source_bytes=b"x")
    assert store.ingest(src, section="nomat", drop=1).status == "duplicate"
    np.testing.assert_array_equal(store.load(added.id).data, make_recording(12).data)
    before = store.load(res.id).data

    info = store.catalog.get(res.id)
    pq_path = root / info.parquet_path
    assert _read_only(pq_path)
    os.chmod(pq_path, 0o644)
    pq_path.write_bytes(b"damaged")
    os.chmod(pq_path, 0o444)
    orphan = root / "tmp" / "leftover.parquet"
    orphan.write_bytes(b"half")
    os.chmod(orphan, 0o444)

    report = Store(root).verify(repair=True)
    assert report.ok, report.problems
    assert info.parquet_path in report.rebuilt
    assert "tmp/leftover.parquet" in report.removed and not orphan.exists()
    np.testing.assert_array_equal(Store(root).load(res.id).data, before)
    assert hashlib.sha256(pq_path.read_bytes()).hexdigest() == \
        Store(root).catalog.get(res.id).parquet_sha256
    assert Store(root).verify().orphans == ()


def test_lock_is_shared_for_writers_and_exclusive_for_cleanup(tmp_path):
    """Two Store objects in one process conflict as two processes do (one lock per hold)."""
    a, b = Store(tmp_path), Store(tmp_path)
    with a._flock(LOCK_SH) as got_a, b._flock(LOCK_SH) as got_b:
        assert got_a and got_b  # writers share
        with b._flock(LOCK_EX, blocking=False) as ex:
            assert not ex  # cleanup waits for the writers
    with b._flock(LOCK_EX, blocking=False) as ex:
        assert ex
        with a._flock(LOCK_SH, blocking=False) as sh:
            assert not sh  # and writers wait for the cleanup


#: a child without the fcntl module (as on Windows): ingest, lock, verify
NO_FCNTL = textwrap.dedent(
    """
    import sys
    sys.modules["fcntl"] = None  # `import fcntl` raises ImportError from here on
    sys.path.insert(0, {tests!r})
    from test_store_util import make_recording
    from dropkit.store import Store
    from dropkit.store._store import LOCK_EX, LOCK_SH
    s = Store(sys.argv[1])
    r = s.add(make_recording(5), section="a", drop=1, source_name="n", source_bytes=b"n")
    with s._flock(LOCK_SH), Store(sys.argv[1])._flock(LOCK_EX, blocking=False) as ex:
        assert not ex  # a writer is active: no cleanup
    with Store(sys.argv[1])._flock(LOCK_EX, blocking=False) as ex:
        assert ex  # nobody writes: cleanup may run (a real lock, not a stand-in)
    import dropkit
    print(r.status, s.verify().ok, sys.modules["fcntl"] is None, dropkit.__file__)
    """
).format(tests=str(Path(__file__).parent))


def test_store_needs_no_fcntl(tmp_path):
    proc = subprocess.run([sys.executable, "-c", NO_FCNTL, str(tmp_path / "s")],
                          capture_output=True, text=True, timeout=120, env=child_env())
    assert proc.returncode == 0, proc.stdout + proc.stderr
    status, ok, no_fcntl, source = proc.stdout.split()
    assert (status, ok, no_fcntl) == ("ingested", "True", "True"), proc.stdout + proc.stderr
    # this tree's dropkit, not an installed one
    assert Path(source).resolve() == Path(store_files.__file__).resolve().parents[1] / "__init__.py"
