"""The typer application, the shared options, and the one place domain errors are caught."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from typer.core import TyperGroup

from dropkit.errors import DropkitError

#: where the store lives when neither --store nor DROPKIT_STORE says otherwise
DEFAULT_STORE = Path("dropkit-store")

console = Console()
err_console = Console(stderr=True)


class DropkitGroup(TyperGroup):
    """Catches :class:`DropkitError` once: a one-line message, a non-zero exit, no traceback."""

    def invoke(self, ctx: typer.Context) -> Any:
        try:
            return super().invoke(ctx)
        except DropkitError as exc:
            err_console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
            raise typer.Exit(code=exc.exit_code) from None


app = typer.Typer(
    cls=DropkitGroup,
    name="dropkit",
    help="Wheelset drop tests: ingest, analyse, simulate, report.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)

# -- shared options (defined once) ------------------------------------------------------------
StoreOpt = Annotated[
    Path,
    typer.Option(
        "--store",
        envvar="DROPKIT_STORE",
        help="Store folder (env DROPKIT_STORE).",
        show_default=True,
    ),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print machine-readable JSON on stdout.")]


def print_json(obj: Any) -> None:
    """Write ``obj`` as JSON to stdout (no rich markup, stable key order)."""
    sys.stdout.write(json.dumps(obj, indent=2, ensure_ascii=False, allow_nan=False) + "\n")
    sys.stdout.flush()


def show_progress() -> bool:
    """Progress bars only on an interactive terminal and outside CI."""
    return console.is_terminal and not os.environ.get("CI")


@app.command()
def version() -> None:
    """Print the dropkit version."""
    from dropkit import __version__

    console.print(f"dropkit {__version__}")


@app.callback()
def _root() -> None:
    """Wheelset drop tests: ingest, analyse, simulate, report."""
