"""``dropkit`` command line: a thin layer over the Python API (one module per command group)."""

from __future__ import annotations

from dropkit.cli import (  # noqa: F401
    analyze,
    calibrate,
    export,
    ingest,
    receptance,
    report,
    simulate,
    studies,
)
from dropkit.cli.app import app


def main() -> None:
    """Console-script entry point."""
    app()


__all__ = ["app", "main"]
