"""Shared fixtures. Per-format test files live under tests/data/, reached through ``data_dir``."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

DATA_DIR = Path(__file__).parent / "data"

#: test modules (name prefixes) whose results are numerical: the simulator, the DSP, the
#: studies, the sample data and the reports that simulate. They carry the marker ``numeric``,
#: which ``make test`` runs a second time under another OpenBLAS core type (Makefile), so a
#: result that holds on one CPU's BLAS kernels only fails there
NUMERIC_MODULES = ("test_sim_", "test_dsp_", "test_studies_", "test_sample_data",
                   "test_ingest_sample_data", "test_cli_simulate", "test_report_simulated",
                   "test_report_calibration")


@pytest.fixture(scope="session", autouse=True)
def _command_modules() -> None:
    """Every command module of the command line imported before any test patches what one of
    them reads when it is imported (``ingest`` declares a flag per option of the readers
    registered then): as in a ``dropkit`` process, where a command's module is imported before
    anything else happens (dropkit.cli.app.COMMANDS)."""
    from dropkit.cli.app import load_commands

    load_commands()


@pytest.fixture(scope="session")
def data_dir() -> Path:
    """Folder of the per-format test files (good and broken)."""
    return DATA_DIR


def pytest_report_header() -> str:
    """The BLAS kernel sets in use (``make test`` runs the numerical tests under a second
    OpenBLAS core type, ``OPENBLAS_CORETYPE``), so a log says which CPU path a result is from."""
    import numpy  # noqa: F401  (loads numpy's and scipy's OpenBLAS for threadpoolctl to see)
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_info

    libs = sorted({f"{i['internal_api']} {i.get('architecture') or '?'}"
                   for i in threadpool_info() if i.get("user_api") == "blas"})
    return "BLAS: " + (", ".join(libs) or "none found")


@pytest.hookimpl(tryfirst=True)  # before ``-m`` deselects by marker
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark the tests of :data:`NUMERIC_MODULES` ``numeric``, but those marked ``plumbing``."""
    for item in items:
        if item.path.name.startswith(NUMERIC_MODULES) and not item.get_closest_marker("plumbing"):
            item.add_marker(pytest.mark.numeric)


@pytest.fixture(scope="session")
def s3_server(tmp_path_factory: pytest.TempPathFactory):
    """A real S3 server (SeaweedFS ``weed mini``, tests/servers.py) on 127.0.0.1 and free
    ports, for the whole session (each pytest-xdist worker starts its own), with the standard
    AWS variables that reach it (endpoint, key, secret) set meanwhile; stops it at the end."""
    from servers import SeaweedServer

    with SeaweedServer(tmp_path_factory.mktemp("seaweedfs")) as server, \
            pytest.MonkeyPatch.context() as mp:
        for key, value in server.env().items():
            mp.setenv(key, value)
        for key in ("AWS_PROFILE", "AWS_CA_BUNDLE", "DROPKIT_STORE", "DROPKIT_CATALOG"):
            mp.delenv(key, raising=False)
        yield server


def s3_url(server, name: str) -> str:
    """A store URL on ``server`` with a prefix of its own (``name``: e.g. the test's)."""
    from servers import BUCKET

    clean = "".join(c if c.isalnum() else "-" for c in name)
    return f"s3://{BUCKET}/{clean}-{os.getpid()}"


@pytest.fixture
def s3_env(s3_server, request: pytest.FixtureRequest) -> str:
    """A store URL of this test's own on the session's S3 server (:func:`s3_server`)."""
    return s3_url(s3_server, request.node.name)


@pytest.fixture(scope="session")
def postgres():
    """A PostgreSQL 15 server for this test session (per xdist worker; tests/servers.py)."""
    from servers import Postgres

    server = Postgres().start()
    yield server
    server.stop()
    server.remove()


@pytest.fixture
def pg_catalog(postgres) -> str:
    """The URL of a fresh catalog on :func:`postgres`: a role owning one schema, nothing else."""
    return postgres.new_catalog()


@pytest.fixture(scope="module")
def client():
    """A Dask LocalCluster of two single-thread worker processes (the machine's two cores) and
    its client, for one test module."""
    import distributed

    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=40)
    c = distributed.Client(cluster, set_as_default=False)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def sample_store(tmp_path_factory) -> Path:
    """The sample campaign (``sample_data/campaign.toml``) ingested into a folder store of the
    test module's own."""
    from dropkit.store import Store

    root = tmp_path_factory.mktemp("sample") / "store"
    Store(root).ingest_manifest(Path(__file__).resolve().parents[1] / "sample_data"
                                / "campaign.toml")
    return root
