"""The command line imports a command's module only when that command runs
(:data:`dropkit.cli.app.COMMANDS`): ``dropkit query`` starts without the modules of the other
commands and their libraries, while ``--help`` (tests/test_cli_snapshot.py) still lists them all."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import typer

from dropkit.cli.app import COMMANDS, WORKFLOW_ORDER, app, load_commands
from dropkit.store import Store
from test_store_util import make_recording

ROOT = Path(__file__).resolve().parents[1]

#: what a query must not import (the analysis, simulation, study and plotting stack)
HEAVY = ("scipy", "pandas", "matplotlib", "dask", "distributed", "numba", "emcee", "SALib")

_SCRIPT = """
import json, sys
from dropkit.cli import main
sys.argv = ["dropkit", *sys.argv[1:]]
try:
    main()
except SystemExit as exc:
    code = exc.code
else:
    code = 0
sys.stdout.write("\\n" + json.dumps({"code": code, "modules": sorted(sys.modules)}))
"""


def _run(*args: str) -> tuple[str, int, list[str]]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        filter(None, [str(ROOT / "src"), os.environ.get("PYTHONPATH")]))}
    proc = subprocess.run([sys.executable, "-c", _SCRIPT, *args], capture_output=True,
                          text=True, env=env, timeout=120, check=True)
    out, _, tail = proc.stdout.rpartition("\n")
    seen = json.loads(tail)
    return out, seen["code"], seen["modules"]


def test_a_query_imports_only_its_own_command_module(tmp_path):
    root = tmp_path / "store"
    store = Store(root, campaign="c1")
    store.add(make_recording(1), section="nomat", drop=1, source_name="a", source_bytes=b"a")
    store.close()
    out, code, modules = _run("query", "select campaign, drop from recordings", "--store",
                              str(root), "--json")
    assert code == 0 and json.loads(out) == [{"campaign": "c1", "drop": 1}]
    commands = {m for m in modules if m.startswith("dropkit.cli.")}
    assert commands == {"dropkit.cli.app", "dropkit.cli.opts", "dropkit.cli.output",
                        "dropkit.cli.query"}
    assert [m for m in modules if m.split(".")[0] in HEAVY] == []


def test_help_loads_every_command_module():
    out, code, modules = _run("--help")
    assert code == 0 and "query" in out and "simulate" in out
    assert {f"dropkit.cli.{m}" for m in COMMANDS.values()} <= set(modules)


def test_the_table_names_every_command_and_its_module():
    """Each registered command (and group) is in the table, with the module that defines it;
    ``dropkit --help`` lists them in the table's order."""
    load_commands()
    registered = {(info.name or info.callback.__name__.replace("_", "-")):
                  info.callback.__module__ for info in app.registered_commands}
    for group in app.registered_groups:
        (first, *_) = group.typer_instance.registered_commands
        registered[group.name] = first.callback.__module__
    assert set(registered) == {*COMMANDS, "version"}
    assert {name: module.removeprefix("dropkit.cli.") for name, module in registered.items()
            if name != "version"} == COMMANDS
    group = typer.main.get_command(app)
    ctx = typer.Context(group)
    assert group.list_commands(ctx) == list(WORKFLOW_ORDER)


def test_a_command_the_table_lacks_still_runs(monkeypatch):
    """An unknown name imports every command module before click says "No such command"."""
    from typer.testing import CliRunner

    cli_app = sys.modules["dropkit.cli.app"]  # the package's name `app` is the application
    monkeypatch.setattr(cli_app, "COMMANDS", {k: v for k, v in COMMANDS.items()
                                              if k != "ls"})
    group = typer.main.get_command(app)
    group.commands.pop("ls", None)
    assert group.get_command(typer.Context(group), "ls") is not None
    res = CliRunner().invoke(app, ["nosuch"])
    assert res.exit_code == 2 and "No such command 'nosuch'" in res.output


def test_a_progress_tick_after_a_ctrl_c_stops_the_command():
    """An interrupt Python dropped (raised in a finalizer) is raised again at the next tick."""
    import pytest

    from dropkit.cli.app import INTERRUPTED, progress

    with progress(True, "x", 3) as tick:
        tick()
        INTERRUPTED.set()
        try:
            with pytest.raises(KeyboardInterrupt):
                tick()
        finally:
            INTERRUPTED.clear()
