"""Real servers for the integration tests: PostgreSQL 15 from the machine's packages.

:class:`Postgres` runs ``initdb`` and ``pg_ctl`` from :data:`PG_BIN` in a temp folder, on
127.0.0.1 and a free port, password authentication (scram-sha-256) only; as root (CI
containers), as the ``postgres`` user, since PostgreSQL refuses to run as root. That is also why
pytest-postgresql does not serve here: it starts the server as the current user. ``.ci/run``
installs the packages when a machine lacks them.

The fixtures (``conftest.py``): one server per test session (per xdist worker), and per test a
catalog of its own — a role that owns one schema of the same name and nothing else, so the
catalog works with no right outside its schema.
"""

from __future__ import annotations

import itertools
import os
import shutil
import socket
import subprocess
import tempfile
from pathlib import Path

PG_BIN = Path(os.environ.get("DROPKIT_PG_BIN", "/usr/lib/postgresql/15/bin"))
SUPERUSER = "postgres"
_roles = itertools.count(1)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _as_server_user() -> list[str]:
    return ["runuser", "-u", "postgres", "--"] if os.geteuid() == 0 else []


class Postgres:
    """A PostgreSQL server of its own in a temp folder (``start``, ``stop``, ``url``); the
    folder is under the system's temp directory, which the ``postgres`` user can reach (a
    pytest ``tmp_path`` is private to root)."""

    def __init__(self) -> None:
        if not (PG_BIN / "initdb").is_file():
            raise RuntimeError(f"PostgreSQL 15 not found in {PG_BIN} (apt-get install "
                               "postgresql-15; .ci/run does)")
        self.folder = folder = Path(tempfile.mkdtemp(prefix="dropkit-pg-"))
        self.data = folder / "data"
        self.port = free_port()
        self.password = "pg-" + os.urandom(6).hex()
        if os.geteuid() == 0:
            shutil.chown(folder, "postgres")
        pwfile = folder / "pw"
        pwfile.write_text(self.password + "\n", encoding="utf-8")
        if os.geteuid() == 0:
            shutil.chown(pwfile, "postgres")
        self._run("initdb", "-D", str(self.data), "-U", SUPERUSER, "--auth=scram-sha-256",
                  f"--pwfile={pwfile}", "--no-sync", "-E", "UTF8", "--locale=C")
        pwfile.unlink()

    def _run(self, tool: str, *args: str) -> None:
        subprocess.run([*_as_server_user(), str(PG_BIN / tool), *args], check=True,
                       capture_output=True, timeout=60)

    def start(self) -> Postgres:
        opts = (f"-h 127.0.0.1 -p {self.port} -k {self.folder} -F -c fsync=off "
                "-c full_page_writes=off -c max_connections=40")
        self._run("pg_ctl", "-D", str(self.data), "-o", opts, "-w", "-l",
                  str(self.folder / "log"), "start")
        return self

    def stop(self) -> None:
        self._run("pg_ctl", "-D", str(self.data), "-m", "immediate", "-w", "stop")

    def remove(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)

    def url(self, user: str = SUPERUSER, password: str | None = None, db: str = "postgres"
            ) -> str:
        return (f"postgresql://{user}:{password or self.password}@127.0.0.1:{self.port}/{db}")

    def new_catalog(self) -> str:
        """A fresh role owning one schema (its catalog) and nothing else; its URL."""
        import psycopg

        n = next(_roles)
        role, password = f"dk{os.getpid()}_{n}", f"pw-{n}-{os.urandom(4).hex()}"
        with psycopg.connect(self.url(), autocommit=True) as con:
            con.execute(f'CREATE ROLE "{role}" LOGIN PASSWORD \'{password}\'')
            con.execute(f'CREATE SCHEMA "{role}" AUTHORIZATION "{role}"')
        return self.url(role, password)
