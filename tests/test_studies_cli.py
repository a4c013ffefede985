"""`dropkit montecarlo` / `dropkit sweep` bad input: one clear line, non-zero exit, before any
cluster starts (none of these tests starts one)."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from dropkit.cli import app

#: messages and deadlines: nothing here depends on the BLAS kernels
pytestmark = pytest.mark.plumbing


@pytest.mark.parametrize("args, msg", [
    (["montecarlo", "--n", "4", "--cov", "pad.stiffness_n_m=-0.1"], "must be >= 0"),
    (["montecarlo", "--n", "4", "--cov", "pad.stifness_n_m=0.1"], "unknown parameter"),
    (["montecarlo", "--n", "4", "--set", "pad.stifness_n_m=1e8"], "unknown parameter"),
    (["montecarlo", "--n", "0"], "at least one sample"),
    (["montecarlo", "--n", "4", "--workers", "0"], "at least one worker"),
    (["sweep", "--param", "mat.bedding_modulus_n_m3=1e8:1e7:4"], "inverted"),
    (["sweep", "--param", "mat.bedding_modulus_n_m3=1e7:1e8:0"], "empty range"),
    (["sweep", "--param", "mat.bedding_modulus=1e7:1e8:3"], "unknown parameter"),
    (["sweep", "--param", "mat.bedding_modulus_n_m3=1e7:1e8:3", "--metric", "il_max:40"],
     "--metric"),
    (["sweep", "--param", "mat.bedding_modulus_n_m3=1e7:1e8:3", "--target", "il_min:63:63=10"],
     "--target"),
])
def test_bad_input_is_one_line_and_a_nonzero_exit(args, msg, tmp_path):
    r = CliRunner().invoke(app, [*args, "--store", str(tmp_path / "s")])
    assert r.exit_code != 0
    assert msg in r.output
    assert r.output.strip().count("\n") == 0, r.output
    assert "Traceback" not in r.output


def test_a_scheduler_that_does_not_answer_is_a_study_error():
    """Nothing listens on port 1: the connection fails within the timeout (0.5 s here, 10 s in
    the CLI) with a StudyError naming the address."""
    from dropkit.studies._engine import dask_client
    from dropkit.studies.spec import StudyError

    with pytest.raises(StudyError, match="tcp://127.0.0.1:1 did not answer within 0.5 s"):
        with dask_client(scheduler="tcp://127.0.0.1:1", connect_timeout_s=0.5):
            pass


def _serve_http():
    """An HTTP server on a free loopback port (not a Dask scheduler)."""
    import http.server
    import threading

    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    return srv, srv.server_address[1]


def _serve_silent():
    """A listener that accepts connections and never answers."""
    import socket
    import threading

    srv = socket.create_server(("127.0.0.1", 0))
    held = []

    def accept():
        while True:
            try:
                held.append(srv.accept()[0])
            except OSError:
                return

    threading.Thread(target=accept, daemon=True).start()
    return srv, srv.getsockname()[1], held


def _run_cli(args, tmp_path, **env_vars):
    """`python -m dropkit ARGS` in a subprocess, with ``env_vars`` set; the 60 s bound only
    marks a hang."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path), **env_vars}
    return subprocess.run([sys.executable, "-m", "dropkit", *args, "--store",
                           str(tmp_path / "s")], capture_output=True, text=True, timeout=60,
                          env=env)


def _assert_one_line(r, match):
    out = (r.stdout + r.stderr).strip()
    assert r.returncode != 0, out
    assert match in out, out
    assert out.count("\n") == 0, out
    assert "Traceback" not in out


def test_scheduler_at_an_http_server_is_one_line(tmp_path):
    srv, port = _serve_http()
    try:
        r = _run_cli(["montecarlo", "--n", "2", "--scheduler", f"tcp://127.0.0.1:{port}"],
                     tmp_path, DROPKIT_CONNECT_TIMEOUT_S="2")
    finally:
        srv.shutdown()
        srv.server_close()
    _assert_one_line(r, f"scheduler tcp://127.0.0.1:{port}")


def test_scheduler_at_a_silent_listener_is_one_line_within_the_stated_deadline(tmp_path):
    from dropkit.studies._engine import dask_client
    from dropkit.studies.spec import StudyError

    srv, port, held = _serve_silent()
    try:
        with pytest.raises(StudyError, match=f"tcp://127.0.0.1:{port} did not answer within "
                                             "0.5 s"):
            with dask_client(scheduler=f"tcp://127.0.0.1:{port}", connect_timeout_s=0.5):
                pass
        r = _run_cli(["montecarlo", "--n", "2", "--scheduler", f"tcp://127.0.0.1:{port}"],
                     tmp_path, DROPKIT_CONNECT_TIMEOUT_S="1.5")
    finally:
        srv.close()
        for c in held:
            c.close()
    _assert_one_line(r, "did not answer within 1.5 s")


def test_the_default_deadline_and_a_bad_one_from_the_environment(monkeypatch):
    from dropkit.studies._engine import CONNECT_TIMEOUT_S, connect_timeout_from_env
    from dropkit.studies.spec import StudyError

    monkeypatch.delenv("DROPKIT_CONNECT_TIMEOUT_S", raising=False)
    assert connect_timeout_from_env() == CONNECT_TIMEOUT_S == 10.0
    monkeypatch.setenv("DROPKIT_CONNECT_TIMEOUT_S", "2.5")
    assert connect_timeout_from_env() == 2.5
    for bad in ("soon", "0", "-1", "inf", "nan"):
        monkeypatch.setenv("DROPKIT_CONNECT_TIMEOUT_S", bad)
        with pytest.raises(StudyError, match="DROPKIT_CONNECT_TIMEOUT_S=.*not a positive"):
            connect_timeout_from_env()


@pytest.mark.parametrize("address", ["notaurl", "http://127.0.0.1:80", "tcp://host:port"])
def test_a_malformed_scheduler_address_is_refused_at_once(address, tmp_path):
    r = CliRunner().invoke(app, ["montecarlo", "--n", "2", "--scheduler", address, "--store",
                                 str(tmp_path / "s")])
    assert r.exit_code != 0
    assert "not a scheduler address" in r.output, r.output
    assert r.output.strip().count("\n") == 0 and "Traceback" not in r.output
