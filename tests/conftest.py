"""Shared fixtures. Per-format test files live under tests/data/, reached through ``data_dir``."""

from __future__ import annotations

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
    """Mark the tests of :data:`NUMERIC_MODULES` ``numeric``."""
    for item in items:
        if item.path.name.startswith(NUMERIC_MODULES):
            item.add_marker(pytest.mark.numeric)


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
