"""`dropkit montecarlo`, `dropkit sweep`, `dropkit sensitivity` and `dropkit study`: a thin
layer over :mod:`dropkit.studies`.

``dropkit study run KIND`` runs any study kind of :data:`dropkit.studies.kind.KINDS` (a new
kind is one module, found by the registry: no edit here); its settings are ``--opt NAME=VALUE``
(repeatable; a repeated name gives a list) or a TOML table (``--spec FILE``).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.text import Text

from dropkit.cli import opts
from dropkit.cli.app import app, emit, err_console, overrides, show_progress
from dropkit.cli.output import say
from dropkit.options import named_as, split_pair
from dropkit.studies._plan import DEFAULT_MAX_HOURS
from dropkit.studies.spec import SimSettings

#: library setting → flag, for the messages of a refused value (:func:`dropkit.options.named_as`)
ENGINE_FLAGS = {"workers": "--workers", "scheduler": "--scheduler", "max_hours": "--max-hours",
                "duration_s": "--duration", "window_length_s": "--length"}
MONTECARLO_FLAGS = ENGINE_FLAGS | {
    "n": "--n", "seed": "--seed", "covs": "--cov", "hanging_fraction": "--hanging",
    "posterior": "--posterior",
    "hanging_factor": "--hanging-factor", "drop_height_sd_m": "--drop-height-sd"}
SENSITIVITY_FLAGS = ENGINE_FLAGS | {"params": "--param", "base_n": "--n", "n": "--n",
                                   "seed": "--seed"}
SWEEP_FLAGS = ENGINE_FLAGS | {"params": "--param", "metrics": "--metric", "target": "--target",
                              "position": "--position"}

WorkersOpt = Annotated[int | None, typer.Option(
    "--workers", help="Worker processes of a local Dask cluster.")]
SchedulerOpt = Annotated[str | None, typer.Option(
    "--scheduler", help="Address of a running Dask scheduler (default: env DROPKIT_SCHEDULER, "
                        "unless --workers is given).")]
DurationOpt = Annotated[float, typer.Option(
    "--duration", help="Record length of each drop incl. pre-trigger, s.")]
LengthOpt = Annotated[float, typer.Option(
    "--length", help="Event window length of the band levels, s.")]
MaxHoursOpt = Annotated[float, typer.Option(
    "--max-hours", help="Longest planned run, h: a study that would run longer at the rate of "
                        "a pilot sample is refused before it starts.")]


def _study(flags: dict[str, str], make_spec: Callable[[Any, SimSettings], Any],
           run: Callable[..., Any], *, json_out: bool, set_: list[str] | None, duration: float,
           length: float, max_hours: float, **kw: Any) -> Any:
    """Build a study's spec from the options and run it, with the library's setting names
    renamed to ``flags``: the ``--set`` overrides, the simulation, the run-time limit, and the
    progress bar and the line naming the Dask client on stderr (neither with --json)."""
    with named_as(flags):
        spec = make_spec(tuple(sorted(overrides(set_).items())),
                         SimSettings(duration_s=duration, window_length_s=length))
        return run(spec, progress=show_progress() and not json_out, console=err_console,
                   max_hours=max_hours,
                   on_client=None if json_out else lambda ci: err_console.print(Text(str(ci))),
                   **kw)


@app.command()
def montecarlo(
    n: Annotated[int, typer.Option("--n", help="Number of samples (one drop per section each).")],
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    params_file: opts.ParamsOpt = None,
    set_: opts.SetOpt = None,
    cov: Annotated[list[str] | None, typer.Option(
        help="Vary a parameter: section.key=CoV (mean-one log-normal; repeatable).")] = None,
    per_support: Annotated[bool, typer.Option(
        "--per-support/--per-section", help="One factor per support (default) or per section.")
    ] = True,
    hanging: Annotated[float, typer.Option(
        help="Fraction of supports with a hanging sleeper (reduced ballast stiffness).")] = 0.0,
    hanging_factor: Annotated[float, typer.Option(
        help="Ballast stiffness of a hanging sleeper, fraction.")] = 0.1,
    drop_height_sd: Annotated[float, typer.Option(
        help="Standard deviation of the drop height, m.")] = 0.0,
    paired: Annotated[bool, typer.Option(
        "--paired/--independent",
        help="One track for both sections (default) or an independent draw per section.")
    ] = True,
    seed: Annotated[int, typer.Option(help="Root seed.")] = 0,
    workers: WorkersOpt = None,
    scheduler: SchedulerOpt = None,
    posterior: Annotated[Path | None, typer.Option(
        "--posterior", help="Calibrated parameter set (dropkit calibrate --out): draw from its "
                            "posterior samples and discrepancy (files beside it) instead of "
                            "--cov; --set changes both sections.")] = None,
    discrepancy: Annotated[bool, typer.Option(
        "--discrepancy/--no-discrepancy",
        help="With --posterior: add the calibration's model discrepancy to the levels.")
    ] = True,
    compare_with_store: Annotated[bool, typer.Option(
        "--compare-with-store", help="Score the prediction against the store's measured IL "
                                     "(energy-score rank test; share inside the 90 % band).")
    ] = False,
    reference: Annotated[str | None, typer.Option(
        help="Measured reference section (default: manifest).")] = None,
    treated: Annotated[str | None, typer.Option(
        help="Measured treated section (default: manifest).")] = None,
    duration: DurationOpt = 1.3,
    length: LengthOpt = 1.0,
    max_hours: MaxHoursOpt = DEFAULT_MAX_HOURS,
    json_out: opts.JsonOpt = False,
) -> None:
    """Monte Carlo of track variability, or (--posterior) the posterior-predictive IL of a
    calibrated model: IL p5/p50/p95 per position and band."""
    from dropkit.studies.montecarlo import run_montecarlo
    from dropkit.studies.spec import MonteCarloSpec, parse_cov

    common = dict(json_out=json_out, set_=set_, duration=duration, length=length,
                  max_hours=max_hours, store=store, compare_with_store=compare_with_store,
                  reference=reference, treated=treated, workers=workers, scheduler=scheduler)
    if posterior is not None:
        result = _posterior(posterior, params_file, n=n, seed=seed, discrepancy=discrepancy,
                            variability=bool(cov) or hanging > 0 or drop_height_sd > 0
                            or not per_support or not paired, **common)
    else:
        result = _study(MONTECARLO_FLAGS, lambda over, sim: MonteCarloSpec(
            n=n, seed=seed, covs=tuple(parse_cov(c) for c in cov or []),
            per_support=per_support, hanging_fraction=hanging, hanging_factor=hanging_factor,
            drop_height_sd_m=drop_height_sd, paired=paired, overrides=over, sim=sim),
            run_montecarlo, params_file=params_file, **common)
    emit(result.to_dict(), json_out, lambda _d: say(*result.summary()))


def _posterior(posterior: Path, params_file: Path | None, *, n: int, seed: int,
               discrepancy: bool, variability: bool, **common: Any) -> Any:
    """``montecarlo --posterior``: the posterior-predictive kind on the calibrated set."""
    from dropkit.errors import StudyOptionError
    from dropkit.studies._predictive import PosteriorSpec
    from dropkit.studies.kind import KINDS
    from dropkit.studies.montecarlo import run_band_study

    if params_file is not None:
        raise StudyOptionError("--posterior", f" {posterior}: the calibrated set is the "
                               "parameter set; leave out --params")
    if variability:
        raise StudyOptionError("--posterior", f" {posterior}: draws from the calibration's "
                               "posterior; --cov, --hanging, --drop-height-sd, --per-section "
                               "and --independent are for the variability model")
    return _study(MONTECARLO_FLAGS, lambda over, sim: PosteriorSpec(
        n=n, seed=seed, discrepancy=discrepancy, overrides=over, sim=sim),
        lambda spec, **kw: run_band_study(KINDS["posterior"], spec, params_file=posterior,
                                          **kw), **common)


#: the options a simulated study command with a chart shares, appended to its own (name,
#: annotation, default): see :func:`_study_options`
COMMON_OPTIONS: tuple[tuple[str, Any, Any], ...] = (
    ("store", opts.StoreOpt, opts.DEFAULT_STORE), ("params_file", opts.ParamsOpt, None),
    ("set_", opts.SetOpt, None), ("workers", WorkersOpt, None),
    ("scheduler", SchedulerOpt, None), ("duration", DurationOpt, 1.3),
    ("length", LengthOpt, 1.0), ("max_hours", MaxHoursOpt, DEFAULT_MAX_HOURS),
    ("json_out", opts.JsonOpt, False))


def _study_options(fn: Callable[..., None]) -> Callable[..., None]:
    """Append :data:`COMMON_OPTIONS` to a command's own options (typer reads the signature)
    and hand them to it as one ``common`` dict (the keywords of :func:`_study`)."""
    import functools
    import inspect
    import typing

    hints = typing.get_type_hints(fn, include_extras=True)
    own = [p.replace(annotation=hints[p.name]) for p in inspect.signature(fn).parameters.values()
           if p.name != "common"]
    extra = [inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=default,
                               annotation=ann) for name, ann, default in COMMON_OPTIONS]

    @functools.wraps(fn)
    def command(**kw: Any) -> None:
        fn(**{k: v for k, v in kw.items() if k not in dict.fromkeys(n for n, *_ in
                                                                     COMMON_OPTIONS)},
           common={n: kw[n] for n, *_ in COMMON_OPTIONS})

    command.__signature__ = inspect.Signature([*own, *extra])  # type: ignore[attr-defined]
    command.__annotations__ = {p.name: p.annotation for p in (*own, *extra)}
    return command


def _emit_with_chart(result: Any, paths: list[Path], common: dict[str, Any] | None) -> None:
    """``--json`` (the result and its chart files) or the summary and the chart's paths."""
    emit(result.to_dict() | {"chart": [str(p) for p in paths]},
         bool((common or {}).get("json_out")),
         lambda d: say(*result.summary(), f"chart: {', '.join(d['chart'])}"))


@app.command()
@_study_options
def sweep(
    param: Annotated[list[str], typer.Option(
        help="Swept parameter: section.key=LOW:HIGH:N[:log] (once or twice).")],
    metric: Annotated[list[str] | None, typer.Option(
        help="il_max|il_mean|il_min|f_il_min:LO:HI or bounce_mm (repeatable).")] = None,
    target: Annotated[str | None, typer.Option(
        help="Design target, quoted (> and < are shell redirections), e.g. "
             "'il_min:63:63>=10'.")] = None,
    position: Annotated[str, typer.Option(help="Position of the chart and the target.")] = "rail",
    out: Annotated[Path, typer.Option(
        help="Design chart (SVG; a PNG is written next to it).")] = Path("sweep.svg"),
    common: dict[str, Any] | None = None,
) -> None:
    """Design sweep: IL and metrics on a grid of one or two parameters, with a design chart."""
    from dropkit.studies.chart import write_chart
    from dropkit.studies.spec import SweepSpec, parse_metric, parse_range, parse_target
    from dropkit.studies.sweep import run_sweep

    result = _study(SWEEP_FLAGS, lambda over, sim: SweepSpec(
        params=tuple(parse_range(p) for p in param),
        metrics=tuple(parse_metric(m) for m in metric or []),
        target=None if target is None else parse_target(target), position=position,
        overrides=over, sim=sim), run_sweep, **(common or {}))
    _emit_with_chart(result, write_chart(result, out), common)


@app.command()
@_study_options
def sensitivity(
    param: Annotated[list[str], typer.Option(
        help="Varied parameter: section.key=LOW:HIGH[:log|:lin] (default log), or section.key "
             "for the calibration's default range (at least two; repeatable).")],
    n: Annotated[int, typer.Option(
        "--n", help="Saltelli base sample N (a power of 2); the study has N (D + 2) samples "
                    "for D parameters.")] = 64,
    seed: Annotated[int, typer.Option(help="Seed of the Sobol' scrambling and the "
                                           "bootstrap.")] = 0,
    out: Annotated[Path, typer.Option(
        help="Chart (SVG; a PNG is written next to it).")] = Path("sensitivity.svg"),
    common: dict[str, Any] | None = None,
) -> None:
    """Which parameter controls which band: Sobol first-order and total indices of the IL and
    the levels per band and position, with a chart."""
    from dropkit.sim import load_params
    from dropkit.studies._sensitivity import SensitivitySpec, parse_factor
    from dropkit.studies.chart import write_sensitivity_chart
    from dropkit.studies.kind import KINDS, run_kind

    common = common or {}
    with named_as(SENSITIVITY_FLAGS):
        base = load_params(common.get("params_file"))
        factors = tuple(parse_factor(p, base) for p in param)
    result = _study(SENSITIVITY_FLAGS, lambda over, sim: SensitivitySpec(
        factors=factors, base_n=n, seed=seed, overrides=over, sim=sim),
        lambda spec, **kw: run_kind(KINDS["sensitivity"], spec, **kw), **common)
    _emit_with_chart(result, write_sensitivity_chart(result, out), common)


study_app = typer.Typer(
    help="Any study kind (the registry's): run one, list the kinds.", no_args_is_help=True,
    rich_markup_mode=None)
app.add_typer(study_app, name="study")


def study_settings(opt: list[str] | None, spec_file: Path | None) -> dict[str, Any]:
    """Named settings: the TOML table of ``spec_file``, then each ``--opt NAME=VALUE`` (a
    name given more than once is a list, in order)."""
    import tomllib

    out: dict[str, Any] = {}
    if spec_file is not None:
        try:
            out = tomllib.loads(spec_file.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            from dropkit.errors import StudyOptionError

            raise StudyOptionError("--spec", f" {str(spec_file)!r}: {exc}") from None
    given: dict[str, list[str]] = {}
    for item in opt or ():
        name, value = split_pair(item, setting="--opt", form="NAME=VALUE")
        given.setdefault(name, []).append(value)
    return out | {k: v[0] if len(v) == 1 else v for k, v in given.items()}


@study_app.command("run")
def study_run(
    kind: Annotated[str, typer.Argument(help="Study kind (see `dropkit study kinds`).")],
    opt: Annotated[list[str] | None, typer.Option(
        "--opt", help="A setting of the kind: NAME=VALUE (repeatable; repeated: a list).")
    ] = None,
    spec_file: Annotated[Path | None, typer.Option(
        "--spec", help="TOML file of settings (NAME = value); --opt wins.")] = None,
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    params_file: opts.ParamsOpt = None,
    set_: opts.SetOpt = None,
    workers: WorkersOpt = None,
    scheduler: SchedulerOpt = None,
    max_hours: MaxHoursOpt = DEFAULT_MAX_HOURS,
    json_out: opts.JsonOpt = False,
) -> None:
    """Run (or find) a study of any kind and print its summary."""
    from dropkit.studies.kind import KINDS, parse_spec, run_kind

    k = KINDS[kind]
    spec = parse_spec(k, study_settings(opt, spec_file), overrides(set_))
    with named_as(ENGINE_FLAGS):
        result = run_kind(
            k, spec, store=store, params_file=params_file, workers=workers, scheduler=scheduler,
            max_hours=max_hours, progress=show_progress() and not json_out, console=err_console,
            on_client=None if json_out else lambda ci: err_console.print(Text(str(ci))))
    emit(result.to_dict(), json_out, lambda _d: say(*result.summary()))


@study_app.command("kinds")
def study_kinds(json_out: opts.JsonOpt = False) -> None:
    """List the study kinds (built in and plugins) with one line each."""
    from dropkit.studies.kind import KINDS
    from dropkit.tables import Table

    rows = [[name, k.help] for name, k in sorted(KINDS.items())]
    emit({name: h for name, h in rows}, json_out,
         lambda _d: say(Table("study kinds", ["kind", "what"], rows)))
