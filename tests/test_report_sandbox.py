"""The template sandbox (docs/guide/report.md, "What a template can reach"): a hostile template
gets a one-line error and leaves nothing behind; it reaches no file outside its folder, no
network, no user package cache; a full TMPDIR is named with its free bytes."""

from __future__ import annotations

import errno
import os
import socket
import tempfile
import threading
from datetime import UTC, datetime
from pathlib import Path

import pytest

from dropkit.errors import ReportError
from dropkit.report import render

TS = datetime(2026, 3, 20, tzinfo=UTC)


@pytest.fixture
def tmpdir_root(tmp_path, monkeypatch) -> Path:  # noqa: ANN001
    """A private TMPDIR, to see what a compile leaves in it."""
    root = tmp_path / "tmp"
    root.mkdir()
    monkeypatch.setenv("TMPDIR", str(root))
    monkeypatch.setattr(tempfile, "tempdir", None)  # re-read TMPDIR
    return root


def _template(folder: Path, body: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "report.typ").write_text(body, encoding="utf-8")
    return folder


BIG_ARRAY = "#for i in range(2000000000) {}\nx\n"  # 2e9 elements: the allocation fails
BUSY = "#for i in range(20000) { for j in range(20000) { } }\nx\n"  # 4e8 loops, little memory


@pytest.mark.parametrize(("body", "limits", "message"), [
    (BIG_ARRAY, render.CompileLimits(wall_s=60.0, cpu_s=10, memory_mib=1024),
     "stopped (signal SIGABRT); a template must compile within 1024 MiB of memory and 10 s"),
    (BUSY, render.CompileLimits(wall_s=60.0, cpu_s=1, memory_mib=1024),
     "stopped (signal SIGXCPU); a template must compile within 1024 MiB of memory and 1 s"),
    (BUSY, render.CompileLimits(wall_s=0.5, cpu_s=60, memory_mib=1024),
     "did not compile within the limit of 0.5 s wall time"),
])
def test_runaway_template_is_stopped_and_cleaned_up(tmp_path, tmpdir_root, body, limits,  # noqa: ANN001
                                                    message) -> None:
    """The compiler runs in its own process within the limits (memory, CPU, wall time): this
    process survives (before, the compiler's abort on the failed allocation took the caller
    with it and left its build folder), the error is one line naming the limit, no build
    folder is left in TMPDIR and nothing is written at ``out``."""
    tdir = _template(tmp_path / "tpl", body)
    out = tmp_path / "r.pdf"
    with pytest.raises(ReportError) as exc:
        render.render_pdf({}, figures={}, out=out, timestamp=TS, template_dir=tdir,
                          limits=limits)
    msg = str(exc.value)
    assert "\n" not in msg and message in msg, msg
    assert list(tmpdir_root.iterdir()) == []
    assert not out.exists()


@pytest.mark.parametrize("kind", ["file", "folder"])
def test_links_in_a_template_are_refused(tmp_path, kind) -> None:  # noqa: ANN001
    """``leak.txt -> /etc/passwd`` (or a link to a folder) would copy that file (tree) into the
    build folder, where ``#read`` puts it into the PDF: refused, naming the link."""
    tdir = _template(tmp_path / "tpl", '#read("leak/passwd")\n' if kind == "folder"
                     else '#read("leak.txt")\n')
    if kind == "file":
        (tdir / "leak.txt").symlink_to("/etc/passwd")
    else:
        (tdir / "leak").symlink_to("/etc", target_is_directory=True)
    out = tmp_path / "r.pdf"
    with pytest.raises(ReportError, match="is a symbolic link") as exc:
        render.render_pdf({}, figures={}, out=out, timestamp=TS, template_dir=tdir)
    assert ("leak.txt" if kind == "file" else "leak") in str(exc.value)
    assert not out.exists()


def test_a_linked_template_folder_is_followed_once(tmp_path) -> None:  # noqa: ANN001
    """The folder itself may be reached through a link (the installed package's
    ``report/templates`` is one); only links inside it are refused."""
    real = _template(tmp_path / "real", "Hello from a linked folder\n")
    (tmp_path / "via").symlink_to(real, target_is_directory=True)
    pdf, _ = render.compile_pdf({}, figures={}, template_dir=tmp_path / "via", timestamp=TS)
    assert pdf.startswith(b"%PDF")


def test_outside_files_and_absolute_paths_stay_unreachable(tmp_path) -> None:  # noqa: ANN001
    """``/`` is the build folder (the Typst root): ``/etc/passwd`` and ``../`` do not leave it."""
    for body in ('#read("/etc/passwd")\n', '#read("../../../../etc/passwd")\n'):
        tdir = _template(tmp_path / "tpl", body)
        with pytest.raises(ReportError, match="does not compile"):
            render.compile_pdf({}, figures={}, template_dir=tdir, timestamp=TS)


def test_package_import_makes_no_network_connection(tmp_path, monkeypatch) -> None:  # noqa: ANN001
    """``#import "@preview/cetz:0.2.2"`` must not download: the caller's proxy variables point
    at a local listener; the compile fails with a one-line error and the listener sees no
    connection (in this process, the compiler sent it ``CONNECT packages.typst.org:443``)."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    srv.settimeout(0.1)
    hits: list[bytes] = []
    stop = threading.Event()

    def serve() -> None:
        while not stop.is_set():
            try:
                conn, _ = srv.accept()
            except TimeoutError:
                continue
            conn.settimeout(2.0)
            hits.append(conn.recv(200))
            conn.close()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    url = f"http://127.0.0.1:{srv.getsockname()[1]}"
    for k in ("HTTPS_PROXY", "HTTP_PROXY", "ALL_PROXY"):
        monkeypatch.setenv(k, url)
        monkeypatch.setenv(k.lower(), url)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    tdir = _template(tmp_path / "tpl", '#import "@preview/cetz:0.2.2": *\nx\n')
    try:
        with pytest.raises(ReportError, match="no network packages") as exc:
            render.compile_pdf({}, figures={}, template_dir=tdir, timestamp=TS)
    finally:
        stop.set()
        thread.join(5.0)
        srv.close()
    assert "\n" not in str(exc.value)
    assert hits == []


def test_the_user_package_cache_is_not_used(tmp_path, monkeypatch) -> None:  # noqa: ANN001
    """A package in the user's Typst cache (``$XDG_CACHE_HOME/typst/packages``) is outside the
    template folder too: not found."""
    pkg = tmp_path / "cache" / "typst" / "packages" / "preview" / "mini" / "0.1.0"
    pkg.mkdir(parents=True)
    (pkg / "typst.toml").write_text('[package]\nname = "mini"\nversion = "0.1.0"\n'
                                    'entrypoint = "lib.typ"\n')
    (pkg / "lib.typ").write_text("#let secret = [from the user cache]\n")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    tdir = _template(tmp_path / "tpl", '#import "@preview/mini:0.1.0": secret\n#secret\n')
    with pytest.raises(ReportError, match="does not compile"):
        render.compile_pdf({}, figures={}, template_dir=tdir, timestamp=TS)


def test_full_tmpdir_says_so_with_the_free_bytes(tmp_path, tmpdir_root, monkeypatch) -> None:  # noqa: ANN001
    """No room for the build folder: the error names TMPDIR and its free bytes, not the PDF."""
    def full(_src, _dst) -> None:  # noqa: ANN001
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmpdir_root / "x"))

    monkeypatch.setattr(render, "copy_template", full)
    tdir = _template(tmp_path / "tpl", "x\n")
    with pytest.raises(ReportError) as exc:
        render.render_pdf({}, figures={}, out=tmp_path / "r.pdf", timestamp=TS,
                          template_dir=tdir)
    msg = str(exc.value)
    assert f"no space left in the temporary folder {tmpdir_root} (TMPDIR={tmpdir_root})" in msg
    assert "bytes free" in msg and "r.pdf" not in msg
    assert list(tmpdir_root.iterdir()) == []
