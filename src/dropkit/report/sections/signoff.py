"""The sign-off rows: prepared, checked, approved (signatures left blank)."""

from __future__ import annotations

from typing import Any

from dropkit.report import _data as rd
from dropkit.report._section import Section
from dropkit.report.context import ReportContext
from dropkit.report.schema import S, arr, nul, obj

#: the JSON schema of ``data["signoff"]``
SCHEMA = arr(obj("One sign-off row (signature always left blank).",
                action={"type": "string", "enum": ["Prepared", "Checked", "Approved"]},
                name=nul(S), role=nul(S), date=nul(S)), "prepared / checked / approved")


def build(ctx: ReportContext) -> list[dict[str, Any]]:
    """The three rows, names from the options or the campaign manifest."""
    req = ctx.request
    return rd.signoff(prepared=req.prepared, checked=req.checked, approved=req.approved,
                      campaign=ctx.campaign)


SECTION = Section("signoff", build=build, schema=SCHEMA)
