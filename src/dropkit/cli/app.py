"""The typer application, the shared options, and the one place domain errors are caught."""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import click
import typer
from typer.core import TyperGroup

from dropkit.cli.output import console, err_console, error, set_plain
from dropkit.errors import DropkitError
from dropkit.options import Averaging, Method, parse_pairs

#: where the store lives when neither --store nor DROPKIT_STORE says otherwise (``make demo``
#: writes the same folder, so ``dropkit ls`` works after it)
DEFAULT_STORE = Path("dropkit-store")

#: ``dropkit --help`` lists the commands in the order of a campaign; others follow, sorted
WORKFLOW_ORDER = ("ingest", "ls", "show", "verify", "analyze", "il", "simulate", "receptance",
                  "calibrate", "montecarlo", "sweep", "report", "export", "version")


class DropkitGroup(TyperGroup):
    """Catches :class:`DropkitError` once: a one-line message, a non-zero exit, no traceback."""

    def invoke(self, ctx: typer.Context) -> Any:
        try:
            return super().invoke(ctx)
        except DropkitError as exc:
            error(str(exc))
            raise typer.Exit(code=exc.exit_code) from None

    def list_commands(self, ctx: click.Context) -> list[str]:
        names = super().list_commands(ctx)
        rank = {n: i for i, n in enumerate(WORKFLOW_ORDER)}
        return sorted(names, key=lambda n: (rank.get(n, len(rank)), n))


app = typer.Typer(
    cls=DropkitGroup,
    name="dropkit",
    help="Wheelset drop tests: ingest, analyse, simulate, report.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    # help text is printed as written: no rich markup, so "[s]" and "[m/N]" survive
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)

# -- shared options (defined once) ------------------------------------------------------------
StoreOpt = Annotated[Path, typer.Option(
    "--store", envvar="DROPKIT_STORE", help="Store folder (env DROPKIT_STORE).", show_default=True)]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print machine-readable JSON on stdout.")]
MethodOpt = Annotated[Method, typer.Option(
    "--method", help="Band method: FFT band summation or the IEC 61260-1 filter bank.")]
AveragingOpt = Annotated[Averaging, typer.Option(
    "--averaging", help="Mean over drops: of the energies, or of the dB values.")]
PreOpt = Annotated[float | None, typer.Option(
    "--pre", help="Event window pre-trigger before the first onset [s] (default 0.05).")]
LengthOpt = Annotated[float | None, typer.Option(
    "--length", help="Event window length [s] (default 1.0).")]
ExcludeOpt = Annotated[list[str] | None, typer.Option(
    "--exclude", help="Recording id to leave out (repeatable).")]
ParamsOpt = Annotated[Path | None, typer.Option(
    "--params", help="TOML parameter set (default: paper Table 1).")]
MatOpt = Annotated[bool | None, typer.Option(
    "--mat/--no-mat", help="Insert the ballast mat above the base / remove it (default: the "
                           "stack as the parameters list it, stack.layers).")]
ReferenceOpt = Annotated[str | None, typer.Option(
    "--reference", help="Reference section (default: manifest).")]
TreatedOpt = Annotated[str | None, typer.Option(
    "--treated", help="Treated section (default: manifest).")]
SetOpt = Annotated[list[str] | None, typer.Option(
    "--set", help="Override a parameter: section.key=value, e.g. pad.stiffness_n_m=1e8 "
                  "(repeatable).")]


def print_json(obj: Any) -> None:
    """Write ``obj`` as JSON to stdout (no rich markup, stable key order)."""
    sys.stdout.write(json.dumps(obj, indent=2, ensure_ascii=False, allow_nan=False) + "\n")
    sys.stdout.flush()


def overrides(items: list[str] | None) -> dict[str, str]:
    """``--set section.key=value`` options (:func:`dropkit.options.parse_pairs`)."""
    return parse_pairs(items, option="--set", what="section.key=value")


def emit(data: Any, json_out: bool, show: Callable[[Any], None]) -> None:
    """``data`` as JSON on stdout with ``--json``, else ``show(data)`` (the tables)."""
    if json_out:
        print_json(data)
    else:
        show(data)


def show_progress() -> bool:
    """Progress bars only on an interactive terminal and outside CI."""
    return console.is_terminal and not os.environ.get("CI")


@contextmanager
def progress(quiet: bool, description: str, total: float | None = None, *columns: Any
             ) -> Iterator[Callable[..., None]]:
    """A transient rich progress bar on stderr while the block runs, when :func:`show_progress`
    and not ``quiet`` (``--json``); ``columns`` replace rich's default columns.

    Yields ``tick``: ``tick(*_)`` advances the bar by one (a per-item callback),
    ``tick(**fields)`` updates its task (``completed=``, ``advance=``, ``description=``); a no-op
    without a bar.
    """
    if quiet or not show_progress():
        yield lambda *_a, **_k: None
        return
    from rich.progress import Progress

    with Progress(*columns, console=err_console, transient=True) as bar:
        task = bar.add_task(description, total=total)
        yield lambda *_a, **fields: bar.update(task, **(fields or {"advance": 1}))


def _version(value: bool) -> None:
    if value:
        from dropkit import __version__

        sys.stdout.write(f"dropkit {__version__}\n")
        raise typer.Exit()


@app.command()
def version() -> None:
    """Print the dropkit version."""
    _version(True)


@app.callback()
def _root(
    plain: Annotated[bool, typer.Option(
        "--plain", help="Tab-separated tables and plain lines (the default when stdout is not "
                        "a terminal).")] = False,
    _v: Annotated[bool, typer.Option(
        "--version", "-V", is_eager=True, expose_value=True, callback=_version,
        help="Print the dropkit version and exit.")] = False,
) -> None:
    """Wheelset drop tests: ingest, analyse, simulate, report."""
    set_plain(plain)


__all__ = ["DEFAULT_STORE", "app", "console", "emit", "err_console", "overrides", "print_json",
           "progress", "show_progress"]
