"""The agreement of measurement and model, per position."""

from __future__ import annotations

from typing import Any

from dropkit.report import _data as rd
from dropkit.report._section import Section
from dropkit.report.context import ReportContext
from dropkit.report.schema import VERDICT, B, I, N, S, arr, d, nul, obj

#: the JSON schema of ``data["agreement"]``
SCHEMA = obj(
    "Measured vs predicted.",
    fmax_hz=N, predicted_available=B, note=d(S, "the DIN SPEC 45673-3 note"),
    positions=arr(obj(
        "One position.", position=S, n_bands=d(I, "reliable bands compared"),
        mean_abs_db=nul(N), max_abs_db=nul(N), tolerance_db=nul(N),
        tolerance_range_hz=nul({"type": "array", "items": N}),
        criterion=d(nul(S), "id of the max_abs_difference criterion judged"),
        verdict=d(VERDICT, "that criterion's verdict (as in the summary)"),
        reason=d(nul(S), "why, when not PASS"),
    ), ""),
)


def build(ctx: ReportContext) -> dict[str, Any]:
    """Measured against predicted insertion loss, with the criteria's verdicts."""
    return rd.agreement(ctx.il_results, ctx.criteria, predicted_available=True,
                        assessment=ctx.assessment)


SECTION = Section("agreement", build=build, schema=SCHEMA)
