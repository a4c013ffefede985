"""`dropkit ingest`, `ls`, `show`, `verify`: a thin layer over :class:`dropkit.store.Store`."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Annotated

import typer

from dropkit.cli import opts
from dropkit.cli.app import app, emit, progress
from dropkit.cli.output import error, say, warn
from dropkit.errors import DropkitError
from dropkit.options import parse_pairs


@app.command()
def ingest(
    files: Annotated[list[Path] | None, typer.Argument(
        help="Source files (CSV, LVM, MCAP).", show_default=False)] = None,
    manifest: Annotated[Path | None, typer.Option(help="Campaign manifest (TOML).")] = None,
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    section: Annotated[str | None, typer.Option(
        help="Track section of FILE… (e.g. nomat; default 'default').")] = None,
    drop: Annotated[int | None, typer.Option(
        min=0, help="Drop number of the first FILE.")] = None,
    map_: Annotated[list[str] | None, typer.Option(
        "--map", help="COLUMN=POSITION (rail, sleeper, ballast, wheel, other).")] = None,
    fs: Annotated[float | None, typer.Option(
        help="Sample rate in Hz when the file lacks it.")] = None,
    units: Annotated[str | None, typer.Option(
        help="Unit of all channels when the file lacks it.")] = None,
    field: Annotated[list[str] | None, typer.Option(
        help="MCAP field ROLE=NAME (samples=payload).")] = None,
    encoding: Annotated[str | None, typer.Option(
        help="Text encoding of CSV/LVM (e.g. gb18030).")] = None,
    delimiter: Annotated[str | None, typer.Option(
        help="CSV delimiter: ',' ';' or 'tab'.")] = None,
    decimal: Annotated[str | None, typer.Option(
        help="CSV decimal separator: '.' or ','.")] = None,
    channels: Annotated[list[str] | None, typer.Option(
        help="Keep only these channels (NAME, repeatable or comma-separated); the others are "
             "not read.")] = None,
    no_time_column: Annotated[bool, typer.Option(
        "--no-time-column",
        help="CSV: the first column is data, not time (give --fs or a header rate).")] = False,
    json_out: opts.JsonOpt = False,
) -> None:
    """Ingest recordings into the store (FILE… or --manifest campaign.toml)."""
    from dropkit.ingest import file_hints
    from dropkit.manifest import ManifestWarning
    from dropkit.store import Store
    from dropkit.store.results import ingest_table

    if manifest is not None and files:
        raise DropkitError("give either FILE… or --manifest, not both")
    if manifest is None and not files:
        raise DropkitError("nothing to ingest: give FILE… or --manifest campaign.toml")
    hints = file_hints(
        channel_map=parse_pairs(map_, option="--map", what="COLUMN=POSITION"),
        fields=parse_pairs(field, option="--field", what="ROLE=NAME"), fs_hz=fs, units=units,
        encoding=encoding, delimiter=delimiter, decimal=decimal, channels=channels,
        time_column=not no_time_column)
    if manifest is not None and (section or drop is not None or hints):
        raise DropkitError("--section/--drop/--map/--fs/--units/--field/--encoding/--delimiter/"
                           "--decimal/--channels/--no-time-column apply to FILE…; a manifest "
                           "gives them per recording")
    st = Store(store)
    with progress(json_out, "ingest", None if manifest else len(files or [])) as tick:
        if manifest is not None:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", ManifestWarning)
                results = st.ingest_manifest(manifest, progress=tick)
            for w in caught:
                if issubclass(w.category, ManifestWarning):
                    warn(str(w.message))
                else:
                    warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        else:
            results = st.ingest_files(files or [], section=section or "default", drop=drop,
                                      hints=hints, progress=tick)
    failed = [r for r in results if r.status == "failed"]
    if json_out or len(results) > 1 or not failed:
        emit([r.to_dict() for r in results], json_out, lambda _d: say(ingest_table(results)))
    for w in [w for r in results if r.status == "ingested" for w in r.warnings]:
        warn(w)
    for r in failed:
        error(r.error or "")
    if failed:
        raise typer.Exit(code=1)


@app.command("ls")
def ls(
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    section: Annotated[str | None, typer.Option(help="Only this section.")] = None,
    position: Annotated[str | None, typer.Option(
        help="Only recordings with this position.")] = None,
    json_out: opts.JsonOpt = False,
) -> None:
    """List the recordings in the store."""
    from dropkit.store import Store
    from dropkit.store.results import recordings_table

    infos = Store.existing(store, read_only=True).recordings(section=section, position=position)
    emit([i.to_dict() for i in infos], json_out, lambda _d: say(recordings_table(infos)))


@app.command()
def show(
    rec_id: Annotated[str, typer.Argument(metavar="ID", help="Recording id (or a prefix).")],
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    json_out: opts.JsonOpt = False,
) -> None:
    """Show one recording: channels, flags, provenance."""
    from dropkit.store import Store

    info = Store.existing(store, read_only=True).info(rec_id)
    emit({**info.to_dict(), "meta": info.meta}, json_out, lambda _d: say(*info.tables()))


@app.command()
def verify(
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    repair: Annotated[bool, typer.Option(
        "--repair", help="Remove orphans of interrupted ingests; rebuild damaged Parquet files "
                         "from the raw zone.")] = False,
    json_out: opts.JsonOpt = False,
) -> None:
    """Re-hash every raw and Parquet file; report mismatches and orphans."""
    from dropkit.store import Store

    report = Store.existing(store).verify(repair=repair)
    emit(report.to_dict(), json_out, lambda _d: say(*report.lines()))
    if not report.ok:
        raise typer.Exit(code=1)
