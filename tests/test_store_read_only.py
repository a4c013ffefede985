"""A store on a folder without write access (a read-only share, a copy on a DVD) opens for
`ls`, `show` and `export`: reading writes nothing (SQLite ``mode=ro``, else ``immutable=1``).

Tests may run as root, whom file modes do not stop: the CLI then runs in a child process
without the capabilities that bypass them (CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH, CAP_FOWNER
dropped from the bounding set before exec), and a probe checks that the child really cannot
write into the store before anything else is asserted.
"""

from __future__ import annotations

import ctypes
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from dropkit.errors import StoreError
from dropkit.store import Store
from test_store_util import files_under, make_recording

PR_CAPBSET_DROP = 24  # <linux/prctl.h>
#: CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH, CAP_FOWNER (<linux/capability.h>)
MODE_BYPASSING_CAPS = (1, 2, 3)


def _drop_mode_bypass() -> None:
    """preexec_fn: the child (and what it execs) obeys file modes even as root."""
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in MODE_BYPASSING_CAPS:
        if libc.prctl(PR_CAPBSET_DROP, cap, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    preexec = _drop_mode_bypass if os.geteuid() == 0 else None
    return subprocess.run([sys.executable, *args], text=True, capture_output=True, timeout=120,
                          preexec_fn=preexec, check=False)


def _chmod_tree(root: Path, *, writable: bool) -> None:
    for dirpath, _dirs, filenames in os.walk(root, topdown=not writable):
        for f in filenames:
            os.chmod(Path(dirpath) / f, 0o644 if writable else 0o444)
        os.chmod(dirpath, 0o755 if writable else 0o555)


def _snapshot(root: Path) -> dict[str, bytes]:
    return {p: (root / p).read_bytes() for p in files_under(root)}


@pytest.fixture
def store_root(tmp_path: Path):  # noqa: ANN201
    root = tmp_path / "store"
    st = Store(root)
    for s in (1, 2):
        st.add(make_recording(s), section="nomat", drop=s, source_name=f"s{s}",
               source_bytes=str(s).encode())
    st.close()
    return root


def test_read_only_store_folder_lists_shows_and_exports(store_root: Path, tmp_path: Path) -> None:
    before = _snapshot(store_root)
    _chmod_tree(store_root, writable=False)
    try:
        try:
            probe = _run("-c", f"open({str(store_root / 'probe')!r}, 'w')")
        except OSError as exc:  # no CAP_SETPCAP: the condition cannot be made here
            pytest.skip(f"cannot drop the capabilities that bypass file modes: {exc}")
        assert probe.returncode != 0 and "Permission denied" in probe.stderr  # really read-only

        ls = _run("-m", "dropkit", "ls", "--json", "--store", str(store_root))
        assert ls.returncode == 0, ls.stderr
        ids = [r["id"] for r in json.loads(ls.stdout)]
        assert len(ids) == 2
        show = _run("-m", "dropkit", "show", ids[0], "--json", "--store", str(store_root))
        assert show.returncode == 0, show.stderr
        assert json.loads(show.stdout)["id"] == ids[0]
        out = tmp_path / "exp"
        exp = _run("-m", "dropkit", "export", "--to", "csv", "--out", str(out),
                   "--store", str(store_root))
        assert exp.returncode == 0, exp.stderr
        assert len(list(out.iterdir())) == 2
        assert _snapshot(store_root) == before  # nothing written, nothing left behind
    finally:
        _chmod_tree(store_root, writable=True)


def test_read_only_open_writes_nothing_and_refuses_changes(store_root: Path) -> None:
    """The read-only code path itself, on a writable folder: reading works, no lock, temp or
    data file appears (SQLite's own ``-wal``/``-shm`` read protocol aside), the catalog's bytes
    stay, and a change is a one-line error."""
    before = _snapshot(store_root)
    st = Store.existing(store_root, read_only=True)
    assert len(st.recordings()) == 2
    assert st.load(st.recordings()[0].id).n_samples > 0
    sqlite_wal = {"catalog.sqlite-wal", "catalog.sqlite-shm"}
    assert set(files_under(store_root)) - sqlite_wal == set(before)
    with pytest.raises(StoreError, match="store opened read-only"):
        st.add(make_recording(9), section="x", drop=1, source_name="n", source_bytes=b"9")
    st.close()
    after = _snapshot(store_root)
    assert {k: v for k, v in after.items() if k not in sqlite_wal} == before
