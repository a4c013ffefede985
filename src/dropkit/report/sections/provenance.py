"""Provenance: input files with their hashes, versions and the command."""

from __future__ import annotations

from typing import Any

from dropkit.report._provenance import InputFile, provenance
from dropkit.report._section import Section
from dropkit.report.context import ReportContext
from dropkit.report.schema import I, S, arr, d, nul, obj

#: the JSON schema of ``data["provenance"]``
SCHEMA = obj(
    "Where everything came from.",
    inputs=arr(obj("One input file.", path=S, sha256=S, section=S, drop=nul(I)), ""),
    dropkit_version=S, git_commit=nul(S), python=S,
    dependencies=arr(obj("One package.", name=S, version=S), ""),
    command=S, store=S, generated=d(S, "YYYY-MM-DD"),
)


def build(ctx: ReportContext) -> dict[str, Any]:
    """Every input file once (measured, then predicted), versions, commit and command."""
    req = ctx.request
    measured = [InputFile(i.source, i.sha256, i.section, i.drop) for i in ctx.measured_infos]
    return provenance(inputs=list(dict.fromkeys(measured + list(ctx.prediction.inputs))),
                      store=req.store, command=req.command, generated=ctx.issue_date)


SECTION = Section("provenance", build=build, schema=SCHEMA)
