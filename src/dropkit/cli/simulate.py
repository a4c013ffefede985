"""`dropkit simulate`: a thin layer over :func:`dropkit.sim.drop.simulate_drop` and
:meth:`dropkit.store.Store.add` (the drop stored as a recording of a simulated section)."""

from __future__ import annotations

from typing import Annotated

import typer

from dropkit.cli import opts
from dropkit.cli.app import app, emit, overrides, progress
from dropkit.cli.output import say
from dropkit.errors import DropkitError
from dropkit.studies.spec import DEFAULT_DURATION_S, DEFAULT_PRE_TRIGGER_S
from dropkit.tables import simulation_summary

# the default record (DEFAULT_DURATION_S, DEFAULT_PRE_TRIGGER_S): the one a study simulates,
# which the DSP's default event window fits (0.1 s pre-trigger, 1.3 s in all)


@app.command()
def simulate(
    params_file: opts.ParamsOpt = None,
    mat: opts.MatOpt = None,
    set_: opts.SetOpt = None,
    duration: Annotated[float, typer.Option(
        help="Record length incl. pre-trigger [s].")] = DEFAULT_DURATION_S,
    pre_trigger: Annotated[float, typer.Option(
        help="Record time before the first contact [s].")] = DEFAULT_PRE_TRIGGER_S,
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    section: Annotated[str | None, typer.Option(
        help="Section name (default sim-mat / sim-nomat; other stacks add their other layers, "
             "e.g. sim-nomat-deck).")] = None,
    drop: Annotated[int, typer.Option(help="Drop number in the section.")] = 1,
    no_store: Annotated[bool, typer.Option(
        "--no-store", help="Only simulate; do not write to the store.")] = False,
    json_out: opts.JsonOpt = False,
) -> None:
    """Simulate one wheelset drop (modal wheel–track model) and store it as a recording.

    The track is the stack of ``stack.layers`` (e.g. ``--set stack.layers=pad,sleeper,ballast,
    mat,deck``); ``--mat/--no-mat`` insert or remove the mat.
    """
    from dropkit.sim.drop import simulate_drop
    from dropkit.sim.layers import resolve_layers, section_name
    from dropkit.sim.params import load_params

    params = load_params(params_file, overrides=overrides(set_))
    sec = section or section_name(resolve_layers(params, mat))
    with progress(json_out, "solving the drop", 1.0) as tick:
        sim = simulate_drop(params, mat=mat, duration_s=duration, pre_trigger_s=pre_trigger,
                            section=sec, progress=lambda frac: tick(completed=frac))
    d, stored = sim.to_dict(), None
    if not no_store:
        from dropkit.store._jsonable import dumps

        meta = sim.recording.meta
        settings = {k: meta[k] for k in ("mat", "layers", "basis", "dt_s", "pre_trigger_s",
                                         "f_max_hz")}
        settings |= {"duration_s": duration, "section": sec, "drop": drop,
                     "fs_hz": sim.recording.fs_hz}
        stored = opts.open_store(store, existing=False).add(
            sim.recording, section=sec, drop=drop,
            source_name=f"simulate:{sec}:{drop}:{meta['params_hash'][:12]}",
            # canonical JSON: the same parameters with the same settings are one source
            source_bytes=dumps({"params": params.to_dict(), "simulation": settings}).encode(),
        )
        if not stored.ok:
            raise DropkitError(f"store: {stored.error}")
        d["stored"] = stored.to_dict()
    where = "not stored (--no-store)" if stored is None else (
        f"stored in {store}: {stored.id} ({stored.status}) section {stored.section} drop "
        f"{stored.drop}")
    emit(d, json_out, lambda d: say(*simulation_summary(d), where))
