"""``dropkit`` command line: a thin layer over the Python API (one module per command group)."""

from __future__ import annotations

from dropkit.cli import (
    analyze,
    calibrate,
    export,
    ingest,
    manage,
    query,
    receptance,
    report,
    simulate,
    studies,
)
from dropkit.cli.app import app
from dropkit.cli.opts import scope_store_commands

scope_store_commands(app)


def main() -> None:
    """Console-script entry point."""
    app()


#: the command modules are imported for their ``@app.command`` registrations
__all__ = ["analyze", "app", "calibrate", "export", "ingest", "main", "manage", "query",
           "receptance", "report", "simulate", "studies"]
