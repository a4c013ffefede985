"""The test procedure: drops, window, bands, averaging and the IL formula."""

from __future__ import annotations

from typing import Any

from dropkit.report import _data as rd
from dropkit.report._section import Section
from dropkit.report.context import ReportContext
from dropkit.report.schema import I, N, S, arr, nul, obj

#: the JSON schema of ``data["procedure"]``
SCHEMA = obj(
    "How the test was done and analysed.",
    wheelset_mass_kg=nul(N), drop_height_mm=nul(N),
    drops_per_section=arr(obj("Drops of one section.", section=S, n_drops=I), ""),
    positions=arr(S, "positions compared"),
    window=S, bands=S, levels=S, averaging=S, il_formula=S, interval=S, reliability=S,
    deviations=arr(S, "deviations from the procedure"),
)


def build(ctx: ReportContext) -> dict[str, Any]:
    """How the test was done and analysed."""
    return rd.procedure(ctx.campaign, il=ctx.il, sections=[ctx.reference_dict, ctx.treated_dict],
                        positions=ctx.positions)


SECTION = Section("procedure", build=build, schema=SCHEMA)
