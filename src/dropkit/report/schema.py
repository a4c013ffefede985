"""The template data layout as a JSON Schema (draft 2020-12), and its Markdown table.

The schema is assembled: :data:`CORE` plus the fragment each report section declares
(:func:`schema_for`); :data:`SCHEMA` is that of the shipped template's sections.
``schema.json`` next to this module is generated from it
(``python -m dropkit.report.schema > src/dropkit/report/schema.json``; a test keeps them equal),
and the table of ``docs/guide/report-data.md`` from :func:`markdown_table`
(``python -m dropkit.report.schema --markdown``).
Units are in the field names (``_hz``, ``_db``, ``_m_s2``, ``_kg``, ``_mm``, ``_s``).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from functools import cache
from typing import Any

S: dict[str, Any] = {"type": "string"}
N: dict[str, Any] = {"type": "number"}
I: dict[str, Any] = {"type": "integer"}
B: dict[str, Any] = {"type": "boolean"}


def nul(t: dict[str, Any]) -> dict[str, Any]:
    """``t`` or null (JSON null = the input lacks the information)."""
    base = t["type"]
    return {**t, "type": [base, "null"] if isinstance(base, str) else [*base, "null"]}


def d(t: dict[str, Any], text: str) -> dict[str, Any]:
    return {**t, "description": text}


def arr(items: dict[str, Any], text: str) -> dict[str, Any]:
    return {"type": "array", "items": items, "description": text}


def obj(text: str, **props: dict[str, Any]) -> dict[str, Any]:
    return {
        "type": "object",
        "description": text,
        "properties": props,
        "required": list(props),
    }


VERDICT = nul({"type": "string", "enum": ["PASS", "FAIL", "INCONCLUSIVE", None]})
#: the top of the template data, whatever the sections: the layout version and the report's
#: identification (cover, running header and footer)
CORE: dict[str, Any] = {
    "schema_version": d(I, "layout version (1)"),
    "report": obj(
        "Identification (cover, running header and footer).",
        title=S, subtitle=nul(S), number=d(S, "report number"), revision=S,
        status={"type": "string", "enum": ["draft", "final"]},
        issue_date=d(S, "YYYY-MM-DD"), test_dates=arr(S, "YYYY-MM-DD, sorted"),
        site=S, campaign_id=nul(S), laboratory=nul(S), client=nul(S),
    ),
}


def schema_for(sections: Sequence[Any]) -> dict[str, Any]:
    """The schema of the template data of ``sections`` (:class:`dropkit.report.Section`, in
    order): :data:`CORE`, then each section's fragment under its name."""
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "https://dropkit.invalid/report-data.schema.json",
        "title": "dropkit report template data",
        **obj(
            "Everything the report template receives as /data.json. Numbers are SI or named "
            "units; null means the input lacks the value.",
            **CORE, **{s.name: dict(s.schema) for s in sections if s.schema is not None},
        ),
    }


@cache
def shipped_schema() -> dict[str, Any]:
    """The schema of the shipped template's sections (``templates/report.toml``):
    ``schema.json`` and the docs' table."""
    from dropkit.report._section import sections_of

    return schema_for(sections_of())


def __getattr__(name: str) -> Any:
    # SCHEMA is assembled on first use: the section modules import the functions above
    if name == "SCHEMA":
        return shipped_schema()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _type(t: dict[str, Any]) -> str:
    ty = t.get("type", "")
    if isinstance(ty, list):
        base = [x for x in ty if x != "null"]
        return f"{'|'.join(base)} or null"
    if ty == "array":
        return f"array of {_type(t['items'])}"
    if "enum" in t:
        return " \\| ".join(f"`{e}`" for e in t["enum"] if e is not None)
    return ty


def rows(t: dict[str, Any], path: str = "") -> list[tuple[str, str, str]]:
    """(path, type, description) of every field, depth first."""
    out = []
    props = t.get("properties")
    if t.get("type") == "array" and "properties" in t["items"]:
        props = t["items"]["properties"]
    for k, v in (props or {}).items():
        p = f"{path}.{k}" if path else k
        ty = v.get("type")
        item = v.get("items", {}) if ty == "array" else {}
        out.append((p + ("[]" if ty == "array" else ""), _type(v), v.get("description", "")))
        if ty == "object" or (isinstance(ty, list) and "object" in ty):
            out += rows(v, p)
        elif ty == "array" and "properties" in item:
            out += rows(item, p + "[]")
    return out


def markdown_table() -> str:
    lines = ["| field | type | meaning |", "| --- | --- | --- |"]
    for p, ty, text in rows(shipped_schema()):
        lines.append(f"| `{p}` | {ty} | {text.replace('|', '/')} |")
    return "\n".join(lines)


def schema_json() -> str:
    return json.dumps(shipped_schema(), indent=1, ensure_ascii=False) + "\n"


if __name__ == "__main__":  # pragma: no cover
    sys.stdout.write(markdown_table() + "\n" if "--markdown" in sys.argv else schema_json())
