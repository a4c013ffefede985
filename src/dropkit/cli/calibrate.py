"""`dropkit calibrate`: fit the track model to the campaign in the store.

A thin layer over :func:`dropkit.studies.calibrate.calibrate_store` and
:func:`~dropkit.studies.calibrate.write_calibrated_params`.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer

from dropkit.cli.app import (
    DEFAULT_STORE,
    JsonOpt,
    ParamsOpt,
    ReferenceOpt,
    StoreOpt,
    TreatedOpt,
    app,
    console,
    err_console,
    print_json,
    show_progress,
)
from dropkit.errors import DropkitError
from dropkit.studies.engine import default_workers


def _fixed(items: list[str] | None) -> dict[str, float]:
    """``--fix KEY=NUMBER`` (the one ``KEY=VALUE`` parser, values as numbers)."""
    from dropkit.options import parse_pairs
    from dropkit.studies.fit import CalibrationError

    out: dict[str, float] = {}
    for key, value in parse_pairs(items, option="--fix", what="KEY=NUMBER").items():
        try:
            out[key] = float(value)
        except ValueError:
            raise CalibrationError(f"--fix {key}={value!r}: expected KEY=NUMBER") from None
    return out


@contextmanager
def _client(scheduler: str | None, workers: int) -> Iterator[Any]:
    """A Dask client on ``scheduler`` or on a LocalCluster of ``workers`` processes
    (:func:`dropkit.studies.engine.dask_client`), or None for ``--workers 0`` (this process)."""
    if scheduler is None and workers == 0:
        yield None
        return
    from dropkit.studies.engine import dask_client

    with dask_client(workers=None if scheduler else workers, scheduler=scheduler) as info:
        yield info.client


def _summary(result: Any) -> None:
    from rich.markup import escape
    from rich.table import Table

    table = Table(title="calibrated parameters")
    for col in ("stage", "parameter", "unit", "shipped", "calibrated", "95 % interval",
                "verdict"):
        table.add_column(escape(col))
    for s in result.stages:
        for e in s.estimates:
            table.add_row(s.name, e.key, escape(e.unit), f"{e.initial:.4g}", f"{e.value:.4g}",
                          f"{e.low_95:.3g} – {e.high_95:.3g}", e.verdict)
    console.print(table)
    for s in result.stages:
        for a, b, c in s.trade_offs:
            console.print(f"{s.name}: {a} and {b} trade off (correlation {c:+.2f})")
        console.print(f"{s.name}: chi2 {s.chi2_before:.1f} -> {s.chi2_after:.1f} over "
                      f"{s.n_residuals} residuals; condition number {s.condition_number:.3g}")
    for when in ("before", "after"):
        parts = [f"{sec} " + ", ".join(f"{p} {v:.2f}" for p, v in pos.items())
                 for sec, pos in result.rms_db[when].items()]
        console.print(f"rms dB {when}: " + "; ".join(parts))
    console.print("Agreement on the drops used for the fit is not validation: check the "
                  "leave-one-drop-out shifts (--json) or a second campaign.")


@app.command()
def calibrate(
    store: StoreOpt = DEFAULT_STORE,
    reference: ReferenceOpt = None,
    treated: TreatedOpt = None,
    fit: Annotated[
        list[str] | None,
        typer.Option("--fit", help="Parameter key to fit (repeatable; default: both stages)."),
    ] = None,
    fix: Annotated[
        list[str] | None, typer.Option("--fix", help="KEY=VALUE held fixed (repeatable).")
    ] = None,
    prior: Annotated[
        list[str] | None,
        typer.Option("--prior", help="KEY=VALUE±SD: log-normal prior, median VALUE, "
                                     "coefficient of variation SD/VALUE (repeatable)."),
    ] = None,
    bounds: Annotated[
        list[str] | None, typer.Option("--bounds", help="KEY=LOW:HIGH (repeatable).")
    ] = None,
    bands: Annotated[
        str, typer.Option("--bands", help="Fitted band range LOW:HIGH, Hz (nominal centres).")
    ] = "16:630",
    starts: Annotated[int, typer.Option("--starts", help="Number of starts.")] = 6,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the Latin-hypercube starts.")] = 0,
    params_file: ParamsOpt = None,
    scheduler: Annotated[
        str | None,
        typer.Option("--scheduler", envvar="DROPKIT_SCHEDULER",
                     help="Dask scheduler address (default: a local cluster)."),
    ] = None,
    workers: Annotated[
        int, typer.Option("--workers", help="Local worker processes (0: in this process).")
    ] = default_workers(),
    out: Annotated[
        Path, typer.Option("--out", help="Calibrated parameter file (TOML).")
    ] = Path("params.toml"),
    json_out: JsonOpt = False,
) -> None:
    """Fit the track model to the campaign: reference section first, then the mat."""
    from dropkit.store import Store
    from dropkit.studies.calibrate import (
        CalibrationSpec,
        calibrate_store,
        dask_evaluator,
        evaluation_budget,
        output_paths,
        parse_band_range,
        parse_bounds,
        parse_prior,
        serial_evaluator,
        validate_spec,
        write_calibrated_params,
    )

    if workers < 0:
        raise DropkitError("--workers must be 0 or more")
    spec = CalibrationSpec(
        fit=tuple(fit or ()), fixed=_fixed(fix), priors=dict(parse_prior(p) for p in prior or ()),
        bounds=dict(parse_bounds(b) for b in bounds or ()), bands_hz=parse_band_range(bands),
        starts=starts, seed=seed, params_path=str(params_file) if params_file else None,
    )
    validate_spec(spec)
    st = Store.existing(store)
    output_paths(out, spec.params_path)  # refuses to overwrite --params before any work
    with _client(scheduler, workers) as client:
        factory = serial_evaluator if client is None else (
            lambda task: dask_evaluator(task, client))
        use_bar = show_progress() and not json_out
        if use_bar:
            from rich.progress import (
                BarColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            budget = evaluation_budget(spec)
            with Progress(TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(),
                          TextColumn("at most"), TimeRemainingColumn(), console=err_console,
                          transient=True) as bar:
                task = bar.add_task("calibrating", total=budget)
                count = [0]

                def tick(n: int, best: float) -> None:
                    count[0] += n
                    bar.update(task, advance=n,
                               description=f"calibrating: {count[0]} of at most {budget} section "
                                           f"evaluations, best chi2 {best:.1f}")

                result, a_ref, a_tr = calibrate_store(st, spec, reference=reference,
                                                      treated=treated, evaluator=factory,
                                                      on_evaluations=tick)
        else:
            result, a_ref, a_tr = calibrate_store(st, spec, reference=reference,
                                                  treated=treated, evaluator=factory)
    camp = st.campaign() or {}
    ids = [f"{r.id} sha256 {r.sha256}" for s in (a_ref.section, a_tr.section)
           for r in st.recordings(section=s)]
    header = {
        "campaign": (camp.get("campaign") or camp).get("id", "not stated"),
        "store": str(Path(store).resolve()),
        "sections": f"reference {a_ref.section}, treated {a_tr.section}",
        "recordings": "; ".join(ids),
        "objective": (f"band levels {spec.bands_hz[0]:g}-{spec.bands_hz[1]:g} Hz / "
                      f"sqrt(se^2 + {spec.model_error_db:g} dB^2), flight time (1 ms), "
                      "ln sleeper/rail first-peak ratio (0.15), priors"),
    }
    paths = write_calibrated_params(result, out, params_path=spec.params_path, header=header)
    d = result.to_dict() | {"out": str(paths[0]), "out_treated": str(paths[1])}
    if json_out:
        print_json(d)
    else:
        _summary(result)
        console.print(f"written: {paths[0]} (reference section and mat) and {paths[1]} "
                      "(treated section)")
