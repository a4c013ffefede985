"""`dropkit ingest`, `ls`, `show`, `verify`: a thin layer over :class:`dropkit.store.Store`."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from dropkit.cli.app import DEFAULT_STORE, JsonOpt, StoreOpt, app, emit, progress
from dropkit.cli.output import Col, error, print_table, say, styled, warn
from dropkit.errors import DropkitError
from dropkit.options import parse_pairs

if TYPE_CHECKING:
    from dropkit.store import IngestResult, RecordingInfo


def _channels_text(channels: Any) -> str:
    """Positions in channel order (names are in `dropkit show`)."""
    return " ".join(c.position for c in channels)


def _notes(flags: tuple[str, ...], channels: Any) -> str:
    notes = [f for f in flags if f != "clipped"]
    notes += [f"{c.name} clipped ({c.n_clipped})" for c in channels if c.clipped]
    return "; ".join(notes)


def _summary(results: list[IngestResult]) -> None:
    style = {"ingested": "green", "duplicate": "yellow", "failed": "bold red"}
    print_table("ingest", ["source", "status", "id", "section", Col("drop", True),
                           Col("fs [Hz]", True), "positions", "notes"],
                [[Path(r.source).name, styled(r.status, style[r.status]), r.id or "",
                  r.section or "", "" if r.drop is None else str(r.drop),
                  "" if r.fs_hz is None else f"{r.fs_hz:g}", _channels_text(r.channels),
                  r.error if r.status == "failed" else _notes(r.flags, r.channels)]
                 for r in results])


@app.command()
def ingest(
    files: Annotated[list[Path] | None, typer.Argument(
        help="Source files (CSV, LVM, MCAP).", show_default=False)] = None,
    manifest: Annotated[Path | None, typer.Option(help="Campaign manifest (TOML).")] = None,
    store: StoreOpt = DEFAULT_STORE,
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
    json_out: JsonOpt = False,
) -> None:
    """Ingest recordings into the store (FILE… or --manifest campaign.toml)."""
    from dropkit.ingest import file_hints
    from dropkit.store import Store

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
            results = st.ingest_manifest(manifest, progress=tick)
        else:
            results = st.ingest_files(files or [], section=section or "default", drop=drop,
                                      hints=hints, progress=tick)
    failed = [r for r in results if r.status == "failed"]
    if json_out or len(results) > 1 or not failed:
        emit([r.to_dict() for r in results], json_out, lambda _d: _summary(results))
    for r in results:
        for w in r.warnings if r.status == "ingested" else ():
            warn(w)
    for r in failed:
        error(r.error or "")
    if failed:
        raise typer.Exit(code=1)


def _ls_table(infos: list[RecordingInfo]) -> None:
    print_table(f"{len(infos)} recordings",
                ["id", "section", Col("drop", True), "source", Col("fs [Hz]", True),
                 Col("duration [s]", True), "positions", "flags"],
                [[i.id, i.section, "" if i.drop is None else str(i.drop), i.source,
                  f"{i.fs_hz:g}", f"{i.duration_s:.3f}", _channels_text(i.channels),
                  _notes(i.flags, i.channels)] for i in infos])


@app.command("ls")
def ls(
    store: StoreOpt = DEFAULT_STORE,
    section: Annotated[str | None, typer.Option(help="Only this section.")] = None,
    position: Annotated[str | None, typer.Option(
        help="Only recordings with this position.")] = None,
    json_out: JsonOpt = False,
) -> None:
    """List the recordings in the store."""
    from dropkit.store import Store

    infos = Store.existing(store).recordings(section=section, position=position)
    emit([i.to_dict() for i in infos], json_out, lambda _d: _ls_table(infos))


@app.command()
def show(
    rec_id: Annotated[str, typer.Argument(metavar="ID", help="Recording id (or a prefix).")],
    store: StoreOpt = DEFAULT_STORE,
    json_out: JsonOpt = False,
) -> None:
    """Show one recording: channels, flags, provenance."""
    from dropkit.store import Store

    info = Store.existing(store).info(rec_id)
    emit({**info.to_dict(), "meta": info.meta}, json_out, lambda _d: _show(info))


def _show(info: RecordingInfo) -> None:
    from dropkit.units import STANDARD_GRAVITY_M_S2

    prov = [
        ("id", info.id), ("section", info.section), ("drop", info.drop),
        ("source", info.source), ("sha256", info.sha256), ("reader", info.reader),
        ("fs", f"{info.fs_hz:g} Hz"), ("samples", f"{info.n_samples} ({info.duration_s:.3f} s)"),
        ("t0", info.t0.isoformat() if info.t0 else "—"),
        ("flags", ", ".join(info.flags) or "—"), ("campaign", info.campaign_id or "—"),
        ("raw", info.raw_path), ("parquet", info.parquet_path),
        ("ingested", info.ingested_at),
    ]
    prov += [(k, v) for k, v in info.meta.items()
             if k not in {"id", "section", "drop", "source", "sha256", "reader", "campaign",
                          "header"}]
    print_table(f"recording {info.id}", ["key", "value"],
                [[k, "—" if v is None else str(v)] for k, v in prov])
    rows = []
    for c in info.channels:
        if c.sensor_range is None:
            rng = "—"
        elif c.quantity == "acceleration":
            rng = f"{c.sensor_range / STANDARD_GRAVITY_M_S2:g} g"
        else:
            rng = f"{c.sensor_range:g} {c.unit}"
        rows.append([c.name, c.position, c.quantity, c.unit_in, rng,
                     styled(str(c.n_clipped), "red") if c.clipped else "no", ", ".join(c.flags)])
    print_table("channels", ["name", "position", "quantity", "unit in", "range", "clipped",
                             "flags"], rows)


@app.command()
def verify(
    store: StoreOpt = DEFAULT_STORE,
    repair: Annotated[bool, typer.Option(
        "--repair", help="Remove orphans of interrupted ingests; rebuild damaged Parquet files "
                         "from the raw zone.")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Re-hash every raw and Parquet file; report mismatches and orphans."""
    from dropkit.store import Store

    report = Store.existing(store).verify(repair=repair)
    emit(report.to_dict(), json_out, lambda _d: _verify_lines(report))
    if not report.ok:
        raise typer.Exit(code=1)


def _verify_lines(report: Any) -> None:
    say(f"{report.n_recordings} recordings, {report.n_files_checked} files re-hashed")
    for p in report.problems:
        say(f"{p.kind} {p.path}: {p.detail}")
    if report.rebuilt:
        say(f"rebuilt from the raw zone: {', '.join(report.rebuilt)}")
    if report.removed:
        say(f"removed {len(report.removed)} orphan(s): {', '.join(report.removed)}")
    elif report.orphans:
        say(f"{len(report.orphans)} orphan(s) of interrupted ingests (remove with --repair): "
            f"{', '.join(report.orphans)}")
    if not report.orphan_check:
        say("another ingest is running: orphans not checked")
    say(styled("ok", "green") if report.ok else styled("store damaged", "bold red"))
