"""The model calibration behind the prediction (``dropkit report --params``), or null."""

from __future__ import annotations

from typing import Any

from dropkit.report._calibration import calibration_section
from dropkit.report._section import Section
from dropkit.report.context import ReportContext
from dropkit.report.schema import B, N, S, arr, d, nul, obj

#: the JSON schema of ``data["calibration"]``
SCHEMA = nul(obj(
    "The model calibration behind the prediction (dropkit calibrate), or null.",
    file=d(S, "the calibrated parameter file (reference section)"), sha256=S,
    treated_file=d(nul(S), "its treated-section twin"),
    summary_found=d(B, "whether the calibration summary was found beside the file"),
    params=arr(obj("One fitted parameter.", key=S, stage=nul(S), unit=nul(S),
                   initial=nul(N), value=nul(N), low_95=nul(N), high_95=nul(N),
                   verdict=nul(S),
                   contraction=d(nul(N), "posterior contraction 1 - Var_post/Var_prior"),
                   model_form=d(nul(S), "'compensating for model-form error' or null")),
               "fitted parameters with 95 % intervals (joint posterior)"),
    discrepancy=arr(obj("The model discrepancy of one section.", section=S,
                        sigma_db=nul(N), sigma_low_db=nul(N), sigma_high_db=nul(N),
                        correlation_octaves=nul(N), position_correlation=nul(N)),
                    "estimated model discrepancy per section"),
    adequacy=nul(obj("The posterior-predictive check.", verdict=nul(S),
                     sections=arr(obj("One section's check.", section=S, verdict=nul(S),
                                      p_value=nul(N), not_followed=arr(S, "position at bands")),
                                  "per section"))),
    validation=arr(S, "agreement on the fitted drops, then prediction of held-out drops"),
    posterior=nul(obj("How the posterior was drawn.", sampler=nul(S), draws=nul(N),
                      emulator_max_error_db=nul(N))),
    rms_db=arr(obj("Agreement of one section and position.", section=S, position=S,
                   before_db=nul(N), after_db=nul(N)),
               "rms level difference over the fitted bands, dB"),
    trade_offs=arr(S, "parameter pairs that trade off"),
    leave_one_out_stable=nul(B), leave_one_out_max_shift_in_se=nul(N),
    statement=d(S, "that agreement on the fitted data is not validation"),
))


def build(ctx: ReportContext) -> dict[str, Any] | None:
    """:func:`dropkit.report._calibration.calibration_section` of the calibrated set the report
    read (``--params``)."""
    return calibration_section(ctx.calibration)


SECTION = Section("calibration", build=build, schema=SCHEMA)
