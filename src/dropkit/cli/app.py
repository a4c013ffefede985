"""The typer application, the output functions every command uses, the one place domain errors
are caught, and the table of commands, each loaded when it runs.

Lazy commands (dropkit choice: a command starts without importing the other commands' modules
and what they import — numpy, scipy, pandas, matplotlib, Dask): :data:`COMMANDS` names, per
command, the module of ``dropkit.cli`` that registers it (``@app.command``). The click group
(:class:`DropkitGroup`) imports that module when the command is looked up; listing the
commands (``dropkit --help``) imports them all, so the help reads as if all were loaded.
Adding a command is one line in :data:`COMMANDS`.
"""

from __future__ import annotations

import importlib
import json
import os
import re
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from functools import cache
from typing import Annotated, Any

import click
import typer
from typer.core import TyperGroup

from dropkit._progress import progress_bar
from dropkit.cli.opts import store_scoped
from dropkit.cli.output import console, err_console, error, set_plain
from dropkit.errors import DropkitError
from dropkit.io import options
from dropkit.options import parse_pairs

#: every command (or command group) → the module of ``dropkit.cli`` that registers it, in the
#: order of a campaign, the order ``dropkit --help`` lists them (``version``, defined here, last;
#: a command missing here still runs, after every module is imported: a test checks the table)
COMMANDS: dict[str, str] = {
    "ingest": "ingest", "ls": "ingest", "show": "ingest", "verify": "ingest",
    "rm": "manage", "retag": "manage", "history": "manage", "store": "manage",
    "analyze": "analyze", "il": "analyze",
    "query": "query",
    "simulate": "simulate",
    "receptance": "receptance",
    "calibrate": "calibrate",
    "montecarlo": "studies", "sweep": "studies", "sensitivity": "studies", "study": "studies",
    "report": "report",
    "export": "export",
}
WORKFLOW_ORDER = (*COMMANDS, "version")


def load_commands(names: Iterable[str] | None = None) -> None:
    """Import the modules that register the commands ``names`` (default: every command of
    :data:`COMMANDS`); an unknown name imports them all (it may be a command the table
    lacks). A module imported already is not imported again."""
    wanted = set(COMMANDS) if names is None else set(names)
    modules = {COMMANDS[n] for n in wanted if n in COMMANDS}
    if wanted - set(COMMANDS):
        modules = set(COMMANDS.values())
    for module in sorted(modules):
        importlib.import_module(f"dropkit.cli.{module}")


class DropkitTyper(typer.Typer):
    """The application: every command it registers that takes ``--store`` gets ``--catalog``
    (and ``--campaign``) as it is registered (:func:`dropkit.cli.opts.store_scoped`), whenever
    its module is imported."""

    def command(self, name: str | None = None, **kwargs: Any) -> Callable[[Any], Any]:
        register = super().command(name, **kwargs)

        def decorator(fn: Callable[..., Any]) -> Callable[..., Any]:
            register(store_scoped(fn, name))
            return fn

        return decorator


class DropkitGroup(TyperGroup):
    """Catches :class:`DropkitError` once: a one-line message, a non-zero exit, no traceback;
    and loads each command's module when the command is looked up (:data:`COMMANDS`)."""

    def invoke(self, ctx: typer.Context) -> Any:
        try:
            return super().invoke(ctx)
        except DropkitError as exc:
            error(worded(str(exc)))
            raise typer.Exit(code=exc.exit_code) from None

    def _load(self, names: Iterable[str] | None = None) -> None:
        """Import the modules of ``names`` and add the click commands they registered."""
        load_commands(names)
        built = typer.main.get_group(app).commands
        for name, cmd in built.items():
            self.commands.setdefault(name, cmd)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in self.commands:
            self._load([cmd_name])
        return super().get_command(ctx, cmd_name)

    def list_commands(self, ctx: click.Context) -> list[str]:
        if not set(COMMANDS) <= set(self.commands):
            self._load()
        names = super().list_commands(ctx)
        rank = {n: i for i, n in enumerate(WORKFLOW_ORDER)}
        return sorted(names, key=lambda n: (rank.get(n, len(rank)), n))


app = DropkitTyper(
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


def print_json(obj: Any) -> None:
    """Write ``obj`` as JSON to stdout (no rich markup, stable key order)."""
    sys.stdout.write(json.dumps(obj, indent=2, ensure_ascii=False, allow_nan=False) + "\n")
    sys.stdout.flush()


#: how a library message names an option: "the fs_hz hint" (a reader option,
#: :class:`dropkit.io.ReaderOption`) or "the store option" (a parameter of a command, by its
#: library name); the CLI shows the flag instead
_OPTION_PHRASE = re.compile(r"\bthe ([a-z][a-z0-9_]*) (hint|option)\b")


@cache
def _command_flags() -> dict[str, str]:
    """Every command's options by parameter name → flag (the first command in the tree that
    has one)."""
    load_commands()
    params: dict[str, str] = {}
    todo = [typer.main.get_command(app)]
    while todo:
        cmd = todo.pop(0)
        for p in cmd.params:
            if p.param_type_name == "option" and p.name and p.opts[0].startswith("--"):
                params.setdefault(p.name, p.opts[0])
        todo.extend(getattr(cmd, "commands", {}).values())
    return params


def _flags() -> dict[str, dict[str, str]]:
    """``{"hint": {name: flag}, "option": {name: flag}}``: the reader options' flags (of the
    readers registered now, plugins included) and the commands' options."""
    try:
        hints = {o.name: o.flag for o in options() if o.flag}
    except DropkitError:  # a broken reader plugin: `ingest` reports it, the wording goes on
        hints = {}
    return {"hint": hints, "option": _command_flags()}


def worded(message: str) -> str:
    """A library message as the CLI shows it: each "the NAME hint" / "the NAME option" that
    has a flag becomes the flag (``"give the fs_hz hint"`` → ``"give --fs"``); library
    messages never name flags themselves."""
    if not _OPTION_PHRASE.search(message):
        return message  # nothing to word: no command's options are needed
    flags = _flags()
    return _OPTION_PHRASE.sub(lambda m: flags[m[2]].get(m[1], m[0]), message)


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


#: set by a Ctrl-C (SIGINT) once :func:`catch_interrupts` is installed: a progress tick raises
#: it again, so an interrupt that lands in a finalizer (where Python reports and drops the
#: exception) still stops the command at its next step
INTERRUPTED = threading.Event()


def catch_interrupts() -> None:
    """Install the SIGINT handler behind :data:`INTERRUPTED` (it raises KeyboardInterrupt as
    Python's default does); the console script's main thread only."""
    def handler(signum: int, frame: Any) -> None:
        INTERRUPTED.set()
        signal.default_int_handler(signum, frame)

    signal.signal(signal.SIGINT, handler)


@contextmanager
def progress(quiet: bool, description: str, total: float | None = None, *columns: Any
             ) -> Iterator[Callable[..., None]]:
    """A transient progress bar (:func:`dropkit._progress.progress_bar`) on stderr while the
    block runs, when :func:`show_progress` and not ``quiet`` (``--json``); ``columns`` replace
    rich's default columns.

    Yields ``tick``: ``tick(*_)`` advances the bar by one (a per-item callback),
    ``tick(**fields)`` updates its task (``completed=``, ``advance=``, ``description=``); a no-op
    without a bar. A tick after a Ctrl-C (:data:`INTERRUPTED`) raises KeyboardInterrupt.
    """
    with progress_bar(description, total, *columns, console=err_console,
                      enabled=not quiet and show_progress()) as update:
        def tick(*_a: Any, **fields: Any) -> None:
            if INTERRUPTED.is_set():
                raise KeyboardInterrupt
            update(**(fields or {"advance": 1}))

        yield tick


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


__all__ = ["COMMANDS", "app", "console", "emit", "err_console", "load_commands", "overrides",
           "print_json", "progress", "show_progress", "worded"]
