"""`dropkit calibrate`: a thin layer over :func:`dropkit.studies._calibrate.calibrate_campaign`."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from dropkit.cli import opts
from dropkit.cli.app import app, emit, progress
from dropkit.cli.output import say
from dropkit.errors import CalibrationOptionError
from dropkit.options import named_as, parse_numbers
from dropkit.studies._engine import default_workers

if TYPE_CHECKING:
    from dropkit.studies._calibrate import CalibrationSpec

#: library setting → flag, for the messages of a refused value (:func:`dropkit.options.named_as`)
CALIBRATE_FLAGS = {"fit": "--fit", "fixed": "--fix", "priors": "--prior", "bounds": "--bounds",
                   "bands_hz": "--bands", "starts": "--starts", "out": "--out",
                   "workers": "--workers", "scheduler": "--scheduler", "holdout": "--holdout",
                   "compare": "--compare", "log_prior_odds": "--model-prior"}


@app.command()
def calibrate(
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    reference: opts.ReferenceOpt = None,
    treated: opts.TreatedOpt = None,
    fit: Annotated[list[str] | None, typer.Option(
        help="Parameter key to fit (repeatable; default: both stages).")] = None,
    fix: Annotated[list[str] | None, typer.Option(
        help="KEY=VALUE held fixed (repeatable).")] = None,
    prior: Annotated[list[str] | None, typer.Option(
        help="KEY=VALUE±SD: log-normal prior, median VALUE, coefficient of variation SD/VALUE "
             "(repeatable).")] = None,
    bounds: Annotated[list[str] | None, typer.Option(help="KEY=LOW:HIGH (repeatable).")] = None,
    bands: Annotated[str, typer.Option(
        help="Fitted band range LOW:HIGH, Hz (nominal centres).")] = "16:630",
    starts: Annotated[int, typer.Option(help="Number of starts.")] = 6,
    seed: Annotated[int, typer.Option(help="Seed of the Latin-hypercube starts.")] = 0,
    params_file: opts.ParamsOpt = None,
    scheduler: Annotated[str | None, typer.Option(
        envvar="DROPKIT_SCHEDULER", help="Dask scheduler address (default: a local cluster).")
    ] = None,
    workers: Annotated[int, typer.Option(
        help="Local worker processes (0: in this process).")] = default_workers(),
    out: Annotated[Path, typer.Option(help="Calibrated parameter file (TOML).")] = Path(
        "params.toml"),
    holdout: Annotated[str | None, typer.Option(
        help="Recording ids (comma-separated) left out of the fit and predicted; at least 2 "
             "drops per section must remain.")] = None,
    compare: Annotated[list[Path] | None, typer.Option(
        metavar="FILE",
        help="Another model class: a parameter file calibrated the same way as --params and "
             "ranked with it by evidence (repeatable; written beside --out as "
             "STEM.CANDIDATE.toml).")] = None,
    model_prior: Annotated[list[float] | None, typer.Option(
        metavar="P",
        help="With --compare: prior probability of each model class, --params first, then "
             "each --compare in order (repeatable; normalised; default equal).")] = None,
    json_out: opts.JsonOpt = False,
) -> None:
    """Fit the track model to the campaign: reference section first, then the mat."""
    from rich.progress import BarColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from dropkit.studies import _calibrate as cal
    from dropkit.studies._calresult import calibration_summary

    with named_as(CALIBRATE_FLAGS):
        spec = cal.CalibrationSpec(
            fit=tuple(fit or ()), fixed=parse_numbers(fix, option="--fix"),
            priors=dict(cal.parse_prior(p) for p in prior or ()),
            bounds=dict(cal.parse_bounds(b) for b in bounds or ()),
            bands_hz=cal.parse_band_range(bands), starts=starts, seed=seed,
            params_path=str(params_file) if params_file else None,
            holdout=tuple(h.strip() for h in (holdout or "").split(",") if h.strip()),
        )
        if compare:
            _compare(store, spec, compare, out, reference=reference, treated=treated,
                     scheduler=scheduler, workers=workers, json_out=json_out,
                     model_prior=model_prior)
            return
        if model_prior:
            raise CalibrationOptionError("log_prior_odds", ": only with --compare")
        with progress(json_out, "", cal.evaluation_budget(spec),
                      TextColumn("calibrating: {task.completed:.0f} of at most {task.total:.0f} "
                                 "section evaluations{task.description}"), BarColumn(),
                      TimeElapsedColumn(), TextColumn("at most"), TimeRemainingColumn()) as tick:
            result, paths = cal.calibrate_campaign(
                store, spec, out, reference=reference, treated=treated, scheduler=scheduler,
                workers=workers, on_evaluations=lambda n, best: tick(
                    advance=n, description=f", best chi2 {best:.1f}" if best < float("inf")
                    else ", posterior checks"))
    d = result.to_dict() | {"out": str(paths[0]), "out_treated": str(paths[1])}
    if len(paths) > 2:
        d["out_posterior"] = str(paths[2])
    emit(d, json_out, lambda d: say(
        *calibration_summary(result), f"written: {d['out']} (reference section and mat) and "
        f"{d['out_treated']} (treated section)" + (
            f", posterior samples {d['out_posterior']}" if "out_posterior" in d else "")))


def _compare(store: str, spec: CalibrationSpec, others: list[Path], out: Path, *,
             reference: str | None, treated: str | None, scheduler: str | None,
             workers: int, json_out: bool, model_prior: list[float] | None = None) -> None:
    """``--compare``: every candidate calibrated (one progress bar over all), then ranked."""
    from rich.progress import BarColumn, TextColumn, TimeElapsedColumn

    from dropkit.studies import _compare as cmp

    cands = cmp.check_candidates(spec, others, out)
    odds = cmp.log_prior_odds_of(model_prior) if model_prior else None
    if odds is not None and len(odds) != len(cands):
        raise CalibrationOptionError("log_prior_odds", f": {len(odds)} values for "
                                     f"{len(cands)} model classes")
    label = {"text": ""}

    def on_candidate(i: int, c: cmp.Candidate) -> None:
        label["text"] = f"candidate {i + 1} of {len(cands)} ({c.name})"
        tick(advance=0, description=label["text"])

    with progress(json_out, "", cmp.comparison_budget(spec, cands),
                  TextColumn("{task.description}: {task.completed:.0f} of at most "
                             "{task.total:.0f} section evaluations"), BarColumn(),
                  TimeElapsedColumn()) as tick:
        result = cmp.compare_campaign(
            store, spec, others, out, reference=reference, treated=treated,
            scheduler=scheduler, workers=workers, on_candidate=on_candidate,
            log_prior_odds=odds,
            on_evaluations=lambda n, best: tick(advance=n, description=label["text"]))
    base = result.results[0]
    d = base.to_dict() | {"out": str(result.paths[0][0]), "out_treated": str(result.paths[0][1]),
                          "comparison": result.to_dict()}
    if len(result.paths[0]) > 2:
        d["out_posterior"] = str(result.paths[0][2])
    emit(d, json_out, lambda d: say(
        *cmp.comparison_summary(result),
        *(f"written: {c.name}: {', '.join(str(p) for p in paths)}"
          for c, paths in zip(result.candidates, result.paths, strict=True))))
