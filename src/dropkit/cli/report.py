"""`dropkit report`: the sign-off PDF, a thin layer over `dropkit.report.pipeline.build_report`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from dropkit.cli import opts
from dropkit.cli.app import app, emit, progress, worded
from dropkit.cli.output import say, warn
from dropkit.options import FailOn, ReportStatus

#: exit code of ``report --fail-on`` when the overall verdict reaches the threshold (1 stays the
#: code of an error, so a pipeline can tell "no report" from "a report that does not pass")
VERDICT_EXIT_CODE = 3

Name = Annotated[str | None, typer.Option(help="Name for the sign-off block.")]


@app.command("report")
def report_cmd(
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    reference: Annotated[str | None, typer.Option(
        help="Reference section (default: the manifest's reference_section).")] = None,
    treated: Annotated[str | None, typer.Option(
        help="Treated section (default: the manifest's treated_section).")] = None,
    predicted_reference: Annotated[str | None, typer.Option(
        help="Predicted reference section in the store (default: simulate).")] = None,
    predicted_treated: Annotated[str | None, typer.Option(
        help="Predicted treated section in the store (default: simulate).")] = None,
    criteria: Annotated[Path | None, typer.Option(
        help="Acceptance criteria TOML (default: the manifest's criteria tables).")] = None,
    template: Annotated[Path | None, typer.Option(
        help="Template folder with report.typ (default: the bundled template).")] = None,
    out: Annotated[Path, typer.Option(help="PDF to write.")] = Path("reports/report.pdf"),
    fmax: Annotated[float, typer.Option(help="Upper end of the IL comparison, Hz.")] = 600.0,
    date: Annotated[str | None, typer.Option(
        help="Issue date YYYY-MM-DD (default: SOURCE_DATE_EPOCH, else today); fixes the PDF "
             "bytes.")] = None,
    status: Annotated[ReportStatus, typer.Option(help="Report status.")] = "draft",
    fail_on: Annotated[FailOn | None, typer.Option(
        "--fail-on", help=f"Exit with code {VERDICT_EXIT_CODE} when the overall verdict is FAIL "
                          "(fail), or FAIL or INCONCLUSIVE (inconclusive); the PDF is written "
                          "either way.")] = None,
    prepared: Name = None,
    checked: Name = None,
    approved: Name = None,
    number: Annotated[str | None, typer.Option(help="Report number.")] = None,
    revision: Annotated[str | None, typer.Option(help="Report revision.")] = None,
    exclude: opts.ExcludeOpt = None,
    pre: opts.PreOpt = None,
    length: opts.LengthOpt = None,
    export_data: Annotated[Path | None, typer.Option(
        help="Also write the template data (data.json, figures/) to this folder.")] = None,
    study: Annotated[str | None, typer.Option(
        help="Study id (or a unique prefix): a Monte Carlo or --posterior study (dropkit "
             "montecarlo) adds its predicted 5–95 % band to the IL figure; a sensitivity study "
             "(dropkit sensitivity) its section.")] = None,
    params: Annotated[Path | None, typer.Option(
        "--params", help="Calibrated parameter file (dropkit calibrate --out): simulate the "
                         "prediction with it and add the model calibration section.")] = None,
    json_out: opts.JsonOpt = False,
) -> None:
    """Write the sign-off PDF: measured vs predicted insertion loss, 0–FMAX Hz."""
    from rich.progress import SpinnerColumn, TextColumn, TimeElapsedColumn

    from dropkit.report._criteria import reaches
    from dropkit.report._provenance import command_line
    from dropkit.report.pipeline import ReportRequest, build_report

    req = ReportRequest(
        store=store, out=out, reference=reference, treated=treated,
        predicted_reference=predicted_reference, predicted_treated=predicted_treated,
        criteria=criteria, template=template, fmax_hz=fmax, date=date, status=status,
        prepared=prepared, checked=checked, approved=approved, number=number,
        revision=revision, command=command_line(), exclude=tuple(exclude or ()),
        pre_s=pre, length_s=length, export_data=export_data, study=study, params=params,
    )
    with progress(json_out, "report", None, SpinnerColumn(), TextColumn("{task.description}"),
                  TimeElapsedColumn()) as tick:
        result = build_report(req, on_step=lambda msg: tick(description=msg))
    emit(result.to_dict(), json_out, lambda _d: say(
        f"wrote {result.path} ({result.n_bytes / 1024:.0f} KiB, overall verdict: "
        f"{result.overall or 'no criteria'}) in {result.timings_s.get('total', 0):.1f} s"))
    for w in result.warnings:
        warn(worded(w))
    if fail_on is not None and reaches(result.overall, fail_on):
        raise typer.Exit(code=VERDICT_EXIT_CODE)
