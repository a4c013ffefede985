"""``dropkit`` command line: a thin layer over the Python API (one module per command group).

The command modules are imported when a command of theirs runs (:data:`dropkit.cli.app.COMMANDS`),
so ``dropkit query …`` does not import what ``dropkit simulate`` needs.
"""

from __future__ import annotations

from dropkit.cli.app import app, catch_interrupts


def main() -> None:
    """Console-script entry point (a Ctrl-C stops the command even where Python would drop it:
    :func:`dropkit.cli.app.catch_interrupts`)."""
    catch_interrupts()
    app()


__all__ = ["app", "main"]
