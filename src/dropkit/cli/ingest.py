"""`dropkit ingest`, `ls`, `show`, `verify`: a thin layer over :class:`dropkit.store.Store`."""

from __future__ import annotations

import inspect
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer

from dropkit.cli import opts
from dropkit.cli.app import app, emit, progress, worded
from dropkit.cli.output import error, note, say, warn
from dropkit.errors import DropkitError
from dropkit.io import ReaderOption, options


def ingest(
    files: Annotated[list[Path] | None, typer.Argument(
        help="Source files (CSV, LVM, MCAP).", show_default=False)] = None,
    manifest: Annotated[Path | None, typer.Option(help="Campaign manifest (TOML).")] = None,
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    section: Annotated[str | None, typer.Option(
        help="Track section of FILE… (e.g. nomat; default 'default').")] = None,
    drop: Annotated[int | None, typer.Option(
        min=0, help="Drop number of the first FILE.")] = None,
    json_out: opts.JsonOpt = False,
    **reader_options: Any,
) -> None:
    """Ingest recordings into the store (FILE… or --manifest campaign.toml)."""
    from dropkit.ingest import file_hints
    from dropkit.manifest import ManifestWarning, load_manifest
    from dropkit.store._results import ingest_table

    if _DISCOVERY_ERROR is not None:
        raise _DISCOVERY_ERROR
    if manifest is not None and files:
        raise DropkitError("give either FILE… or --manifest, not both")
    if manifest is None and not files:
        raise DropkitError("nothing to ingest: give FILE… or --manifest campaign.toml")
    hints = file_hints(**_given(reader_options))
    if manifest is not None and (section or drop is not None or hints):
        flags = "/".join(["--section", "--drop", *(str(opt.flag) for opt in _FLAGGED)])
        raise DropkitError(f"{flags} apply to FILE…; a manifest gives them per recording")
    st = opts.open_store(store, existing=False)
    unknown: list[str] = []
    with progress(json_out, "ingest", None if manifest else len(files or [])) as tick:
        if manifest is not None:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", ManifestWarning)
                m = load_manifest(manifest)
                unknown = m.unknown_keys()
                results = st.ingest_manifest(m, progress=tick)
            for w in caught:
                if issubclass(w.category, ManifestWarning):
                    warn(worded(str(w.message)))
                else:
                    warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        else:
            results = st.ingest_files(files or [], section=section or "default", drop=drop,
                                      hints=hints, progress=tick)
    failed = [r for r in results if r.status == "failed"]
    if json_out or len(results) > 1 or not failed:
        emit([_worded(r.to_dict()) for r in results], json_out,
             lambda _d: say(ingest_table(results)))
    if unknown and not json_out:
        note(f"{manifest.name}: keys kept as metadata (not part of the manifest schema): "
             f"{', '.join(unknown)}")
    for w in [w for r in results if r.status == "ingested" for w in r.warnings]:
        warn(worded(w))
    for r in failed:
        error(worded(r.error or ""))
    if failed:
        raise typer.Exit(code=1)


def _worded(result: dict[str, Any]) -> dict[str, Any]:
    """An ``ingest --json`` object with its error and warnings as the CLI words them."""
    if result.get("error"):
        result["error"] = worded(result["error"])
    if "warnings" in result:
        result["warnings"] = [worded(w) for w in result["warnings"]]
    return result


def _reader_flags() -> tuple[tuple[ReaderOption, ...], DropkitError | None]:
    """The reader options with a CLI flag, and the error when a reader plugin is broken (shown
    when ``ingest`` runs, so that the other commands still work)."""
    try:
        return tuple(opt for opt in options() if opt.flag), None
    except DropkitError as exc:
        return (), exc


def _given(values: dict[str, Any]) -> dict[str, Any]:
    """Reader option name → its value on the command line (a switch given: its hint)."""
    out: dict[str, Any] = {}
    for opt in _FLAGGED:
        value = values.get(opt.name)
        if opt.form == "switch" and value:
            out[opt.name] = opt.switch
        elif opt.form != "switch" and value is not None:
            out[opt.name] = value
    return out


def _option_parameter(opt: ReaderOption) -> inspect.Parameter:
    """``ingest``'s parameter for one reader option (:func:`dropkit.io.options`)."""
    if opt.form == "switch":
        kind: Any = bool
        default: Any = False
    else:
        kind = list[str] | None if opt.form in ("pairs", "names") else opt.type | None
        default = None
    return inspect.Parameter(opt.name, inspect.Parameter.POSITIONAL_OR_KEYWORD, default=default,
                             annotation=Annotated[kind, typer.Option(opt.flag, help=opt.help)])


def _with_reader_options(command: Callable[..., None]) -> Callable[..., None]:
    """``command`` with one typer option per flagged reader option, before ``--json``: the
    flags are declared once, with their readers."""
    params = list(inspect.signature(command).parameters.values())[:-1]  # without **options
    extra = [_option_parameter(opt) for opt in _FLAGGED]
    command.__signature__ = inspect.Signature([*params[:-1], *extra, params[-1]])  # type: ignore[attr-defined]
    command.__annotations__ = {**command.__annotations__,
                               **{p.name: p.annotation for p in extra}}
    return command


_FLAGGED, _DISCOVERY_ERROR = _reader_flags()
app.command()(_with_reader_options(ingest))


@app.command("ls")
def ls(
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    section: Annotated[str | None, typer.Option(help="Only this section.")] = None,
    position: Annotated[str | None, typer.Option(
        help="Only recordings with this position.")] = None,
    json_out: opts.JsonOpt = False,
) -> None:
    """List the recordings in the store."""
    from dropkit.store._results import recordings_table

    infos = opts.open_store(store, read_only=True).recordings(section=section,
                                                                       position=position)
    emit([i.to_dict() for i in infos], json_out, lambda _d: say(recordings_table(infos)))


@app.command()
def show(
    rec_id: Annotated[str, typer.Argument(metavar="ID", help="Recording id (or a prefix).")],
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    json_out: opts.JsonOpt = False,
) -> None:
    """Show one recording: channels, flags, provenance."""
    info = opts.open_store(store, read_only=True).info(rec_id)
    emit({**info.to_dict(), "meta": info.meta}, json_out, lambda _d: say(*info.tables()))


@app.command()
def verify(
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    repair: Annotated[bool, typer.Option(
        "--repair", help="Remove orphans (objects no catalog row names, temp files of "
                         "interrupted ingests); rebuild damaged Parquet files from the raw "
                         "zone.")] = False,
    json_out: opts.JsonOpt = False,
) -> None:
    """Re-hash every raw and Parquet file; report mismatches, missing objects and orphans."""
    report = opts.open_store(store).verify(repair=repair)
    emit(report.to_dict(), json_out, lambda _d: say(*report.lines()))
    if not report.ok:
        raise typer.Exit(code=1)
