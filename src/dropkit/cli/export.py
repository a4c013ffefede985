"""`dropkit export`: recordings of the store to MATLAB, UFF 58 or decimal-comma CSV — a thin
layer over :mod:`dropkit.export`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from dropkit.cli.app import DEFAULT_STORE, StoreOpt, app
from dropkit.cli.output import say
from dropkit.errors import DropkitError
from dropkit.export import EXTENSIONS, ExportFormat
from dropkit.tables import Col, Table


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
    store: StoreOpt = DEFAULT_STORE,
) -> None:
    """Export recordings (SI units) for MATLAB, modal-analysis tools or spreadsheets."""
    from dropkit.export import export
    from dropkit.store import Store

    st = Store.existing(store)
    infos = ([st.info(i) for i in ids] if ids else st.recordings(section=section))
    if section is not None:
        infos = [i for i in infos if i.section == section]
    if not infos:
        raise DropkitError("nothing to export: no recording matches")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DropkitError(f"{out}: cannot create the folder: {exc.strerror or exc}") from None
    rows = []
    for info in infos:
        drop = "" if info.drop is None else f"_drop{info.drop}"
        path = out / f"{info.section}{drop}_{info.id}{EXTENSIONS[to]}"
        export(st.load(info.id), path, fmt=to)
        rows.append([info.id, info.section, "" if info.drop is None else str(info.drop),
                     str(path)])
    say(Table(f"exported {len(rows)} recordings ({to})",
              ["id", "section", Col("drop", True), "file"], rows))
