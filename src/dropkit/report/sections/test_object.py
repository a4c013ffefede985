"""The test object and site: the two track sections compared."""

from __future__ import annotations

from typing import Any

from dropkit.report import _data as rd
from dropkit.report._section import Section
from dropkit.report.context import ReportContext
from dropkit.report.schema import B, I, S, arr, d, nul, obj

SECTION_REF = obj(
    "A track section compared in the report.",
    section=d(S, "section name in the store"),
    label=d(nul(S), "description from the manifest"),
    has_mat=d(nul(B), "whether the section has the treatment (ballast mat)"),
    n_drops=d(I, "drops used in the averages"),
)

#: the JSON schema of ``data["test_object"]``
SCHEMA = obj(
    "Test object and site.",
    site=S, description=nul(S), reference=SECTION_REF, treated=SECTION_REF,
    extras=arr(obj("A manifest key the schema does not know.", key=S, value=S),
               "further manifest keys"),
)


def build(ctx: ReportContext) -> dict[str, Any]:
    """Site, description and the reference and treated sections."""
    return rd.test_object(ctx.campaign, reference=ctx.reference_dict, treated=ctx.treated_dict)


SECTION = Section("test_object", build=build, schema=SCHEMA)
