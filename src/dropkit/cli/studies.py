"""`dropkit montecarlo` and `dropkit sweep`: a thin layer over :mod:`dropkit.studies`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from dropkit.cli.app import (
    DEFAULT_STORE,
    JsonOpt,
    ParamsOpt,
    SetOpt,
    StoreOpt,
    app,
    console,
    err_console,
    print_json,
    show_progress,
)

WorkersOpt = Annotated[
    int | None, typer.Option("--workers", help="Worker processes of a local Dask cluster.")
]
SchedulerOpt = Annotated[
    str | None,
    typer.Option("--scheduler",
                 help="Address of a running Dask scheduler (default: env DROPKIT_SCHEDULER, "
                      "unless --workers is given)."),
]
DurationOpt = Annotated[
    float, typer.Option("--duration", help="Record length of each drop incl. pre-trigger, s.")
]
LengthOpt = Annotated[
    float, typer.Option("--length", help="Event window length of the band levels, s.")
]


def _overrides(items: list[str] | None) -> tuple[tuple[str, str], ...]:
    from dropkit.sim.params import parse_overrides

    return tuple(sorted(parse_overrides(items or []).items()))


def _sim(duration: float, length: float) -> Any:
    from dropkit.studies.spec import SimSettings

    return SimSettings(duration_s=duration, window_length_s=length)


def _on_client(quiet: bool):  # noqa: ANN202
    def show(ci: Any) -> None:
        if quiet:
            return
        where = "local cluster" if ci.local else "scheduler"
        dash = ci.dashboard or "none (the Dask dashboard needs bokeh)"
        err_console.print(f"dask {where}: {ci.n_workers} workers, dashboard {dash}",
                          highlight=False)
    return show


@app.command()
def montecarlo(
    n: Annotated[int, typer.Option("--n", help="Number of samples (one drop per section each).")],
    store: StoreOpt = DEFAULT_STORE,
    params_file: ParamsOpt = None,
    set_: SetOpt = None,
    cov: Annotated[list[str] | None, typer.Option(
        "--cov", help="Vary a parameter: section.key=CoV (mean-one log-normal; repeatable).")
    ] = None,
    per_support: Annotated[bool, typer.Option(
        "--per-support/--per-section", help="One factor per support (default) or per section.")
    ] = True,
    hanging: Annotated[float, typer.Option(
        "--hanging", help="Fraction of supports with a hanging sleeper (reduced ballast "
                          "stiffness).")] = 0.0,
    hanging_factor: Annotated[float, typer.Option(
        "--hanging-factor", help="Ballast stiffness of a hanging sleeper, fraction.")] = 0.1,
    drop_height_sd: Annotated[float, typer.Option(
        "--drop-height-sd", help="Standard deviation of the drop height, m.")] = 0.0,
    paired: Annotated[bool, typer.Option(
        "--paired/--independent",
        help="One track for both sections (default) or an independent draw per section.")
    ] = True,
    seed: Annotated[int, typer.Option("--seed", help="Root seed.")] = 0,
    workers: WorkersOpt = None,
    scheduler: SchedulerOpt = None,
    compare_with_store: Annotated[bool, typer.Option(
        "--compare-with-store", help="Coverage of the store's measured IL by the 90 % band.")
    ] = False,
    reference: Annotated[str | None, typer.Option(
        "--reference", help="Measured reference section (default: manifest).")] = None,
    treated: Annotated[str | None, typer.Option(
        "--treated", help="Measured treated section (default: manifest).")] = None,
    duration: DurationOpt = 1.3,
    length: LengthOpt = 1.0,
    json_out: JsonOpt = False,
) -> None:
    """Monte Carlo of track variability: predicted IL p5/p50/p95 per position and band."""
    from dropkit.studies.montecarlo import run_montecarlo
    from dropkit.studies.spec import MonteCarloSpec, parse_cov

    spec = MonteCarloSpec(
        n=n, seed=seed, covs=tuple(parse_cov(c) for c in cov or []), per_support=per_support,
        hanging_fraction=hanging, hanging_factor=hanging_factor,
        drop_height_sd_m=drop_height_sd, paired=paired, overrides=_overrides(set_),
        sim=_sim(duration, length))
    result = run_montecarlo(
        spec, store=store, params_file=params_file, compare_with_store=compare_with_store,
        reference=reference, treated=treated, workers=workers, scheduler=scheduler,
        progress=show_progress() and not json_out, console=err_console,
        on_client=_on_client(json_out))
    d = result.to_dict()
    if json_out:
        print_json(d)
        return
    _print_montecarlo(d, result.run)


def _print_montecarlo(d: dict[str, Any], run: Any) -> None:
    from rich.table import Table

    how = "already stored" if run.computed == 0 else f"{run.computed} samples computed"
    console.print(f"study {d['study_id']}: n = {d['n']}, seed {d['seed']} ({how}; "
                  f"{run.runtime_s:.1f} s on {run.workers} workers)", highlight=False)
    t = Table(title="predicted insertion loss, dB (p5 / p50 / p95)")
    t.add_column("band [Hz]")
    for p in d["positions"]:
        t.add_column(p, justify="right")
    for i, b in enumerate(d["bands"]):
        t.add_row(f"{b['nominal_hz']:g}", *(
            f"{v['p5_db'][i]:.1f} / {v['p50_db'][i]:.1f} / {v['p95_db'][i]:.1f}"
            for v in d["positions"].values()))
    console.print(t)
    c = d["coverage"]
    if c is not None:
        for p, v in c["positions"].items():
            share = "–" if v["share"] is None else f"{100 * v['share']:.0f} %"
            console.print(f"coverage {p}: {v['n_inside']} of {v['n_reliable']} reliable measured "
                          f"bands inside the 90 % band ({share})", highlight=False)


@app.command()
def sweep(
    param: Annotated[list[str], typer.Option(
        "--param", help="Swept parameter: section.key=LOW:HIGH:N[:log] (once or twice).")],
    metric: Annotated[list[str] | None, typer.Option(
        "--metric", help="il_max|il_mean|il_min|f_il_min:LO:HI or bounce_mm (repeatable).")
    ] = None,
    target: Annotated[str | None, typer.Option(
        "--target", help="Design target, e.g. il_min:63:63>=10.")] = None,
    position: Annotated[str, typer.Option(
        "--position", help="Position of the chart and the target.")] = "rail",
    out: Annotated[Path, typer.Option(
        "--out", help="Design chart (SVG; a PNG is written next to it).")] = Path("sweep.svg"),
    store: StoreOpt = DEFAULT_STORE,
    params_file: ParamsOpt = None,
    set_: SetOpt = None,
    workers: WorkersOpt = None,
    scheduler: SchedulerOpt = None,
    duration: DurationOpt = 1.3,
    length: LengthOpt = 1.0,
    json_out: JsonOpt = False,
) -> None:
    """Design sweep: IL and metrics on a grid of one or two parameters, with a design chart."""
    from dropkit.studies.chart import write_chart
    from dropkit.studies.spec import SweepSpec, parse_metric, parse_range, parse_target
    from dropkit.studies.sweep import run_sweep

    spec = SweepSpec(
        params=tuple(parse_range(p) for p in param),
        metrics=tuple(parse_metric(m) for m in metric or []),
        target=None if target is None else parse_target(target), position=position,
        overrides=_overrides(set_), sim=_sim(duration, length))
    result = run_sweep(spec, store=store, params_file=params_file, workers=workers,
                       scheduler=scheduler, progress=show_progress() and not json_out,
                       console=err_console, on_client=_on_client(json_out))
    paths = write_chart(result, out)
    d = result.to_dict()
    d["chart"] = [str(p) for p in paths]
    if json_out:
        print_json(d)
        return
    _print_sweep(result, d)


def _print_sweep(result: Any, d: dict[str, Any]) -> None:
    from rich.table import Table

    spec = result.spec
    pos = spec.position
    t = Table(title=f"sweep {d['study_id']} at {pos}"
                    + ("" if spec.target is None else f" (target {spec.target.text})"))
    for p in spec.params:
        t.add_column(p.key, justify="right")
    for m in spec.metrics:
        t.add_column(f"{m.name} [{m.unit}]", justify="right")
    if spec.target is not None:
        t.add_column("meets")
    met = d["target"]["met"] if d["target"] else None
    for i, pt in enumerate(d["points"]):
        cells = [f"{pt['params'][p.key]:.4g}" for p in spec.params]
        cells += ["–" if (v := pt["metrics"][pos][m.name]) is None else f"{v:.2f}"
                  for m in spec.metrics]
        if met is not None:
            cells.append("yes" if met[i] else "no")
        t.add_row(*cells)
    console.print(t)
    console.print(f"chart: {', '.join(d['chart'])}", highlight=False)
