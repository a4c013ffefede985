"""`dropkit export`: recordings of the store to MATLAB, UFF 58 or decimal-comma CSV — a thin
layer over :mod:`dropkit.export`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from dropkit.cli import opts
from dropkit.cli.app import app
from dropkit.cli.output import say
from dropkit.export import ExportFormat


@app.command("export")
def export_cmd(
    ids: Annotated[list[str] | None, typer.Argument(
        metavar="[ID]...", help="Recording ids or prefixes (default: every recording, or those "
                                "of --section).", show_default=False)] = None,
    to: Annotated[ExportFormat, typer.Option(
        "--to", help="mat: MATLAB .mat; uff: Universal File Format 58; csv: ';' delimited, "
                     "',' decimals.")] = "mat",
    out: Annotated[Path, typer.Option("--out", help="Folder to write into.")] = Path("export"),
    section: Annotated[str | None, typer.Option("--section", help="Only this section.")] = None,
    store: opts.StoreOpt = opts.DEFAULT_STORE,
) -> None:
    """Export recordings (SI units) for MATLAB, modal-analysis tools or spreadsheets."""
    from dropkit.export import export_store

    say(export_store(opts.open_store(store, read_only=True), out, fmt=to, ids=ids or (),
                     section=section))
