"""The summary: the acceptance criteria, their verdicts and the decision rule."""

from __future__ import annotations

from typing import Any

from dropkit.report import _data as rd
from dropkit.report._calibration import calibration_notes
from dropkit.report._section import Section
from dropkit.report.context import ReportContext
from dropkit.report.schema import VERDICT, B, N, S, arr, d, nul, obj

#: the JSON schema of ``data["summary"]``
SCHEMA = obj(
    "Acceptance criteria, decision rule and verdicts.",
    criteria_supplied=B,
    criteria_source=d(nul(S), "e.g. 'criteria file x.toml' or 'the campaign manifest'"),
    decision_rule=d(S, "the rule, printed verbatim"),
    criteria=arr(obj(
        "One criterion at one position, with its verdict.",
        id=S, kind={"type": "string", "enum": ["min_il", "max_abs_difference"]},
        position=S, band_min_hz=N, band_max_hz=N, limit_db=N,
        statistic={"type": "string", "enum": ["each", "mean"]},
        description=S, verdict=VERDICT,
        value_db=d(nul(N), "judged value (worst band, band mean or max difference)"),
        low_db=d(nul(N), "its interval, lower bound"),
        high_db=d(nul(N), "its interval, upper bound"),
        reason=d(S, "why, when not PASS (empty otherwise)"),
    ), "criteria in file order ('all' expanded per position)"),
    positions=arr(obj("Verdict of one position.", position=S, verdict=VERDICT),
                  "measured positions in order"),
    overall=VERDICT, statement=d(S, "one-line summary of the verdicts"),
    notes=arr(S, "remarks shown under the summary"),
)


def build(ctx: ReportContext) -> dict[str, Any]:
    """The verdicts, with the valid-range statement (and, when the prediction was simulated
    for the report, where it comes from) as notes."""
    notes = [ctx.il_results["valid_range"]["statement"]]
    if ctx.prediction.simulated_here:
        notes.append(ctx.prediction.source)
    notes += calibration_notes(ctx.calibration)  # fitted drops apart from held-out ones
    return rd.summary(ctx.assessment, notes=notes)


SECTION = Section("summary", build=build, schema=SCHEMA)
