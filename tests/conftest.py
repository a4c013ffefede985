"""Shared fixtures. Per-format test files live under tests/data/, reached through ``data_dir``."""

from __future__ import annotations

from pathlib import Path

import pytest

DATA_DIR = Path(__file__).parent / "data"


@pytest.fixture(scope="session")
def data_dir() -> Path:
    """Folder of the per-format test files (good and broken)."""
    return DATA_DIR
