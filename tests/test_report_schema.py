"""The template data schema: the shipped schema.json and the docs' field table are generated from
``dropkit.report.schema``, and the data the builders produce fits it exactly (no field missing,
none undocumented, every type and enum respected)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dropkit.report import schema
from test_report_support import template_data

ROOT = Path(__file__).resolve().parents[1]

_TYPES = {
    "string": str, "number": (int, float), "integer": int, "boolean": bool, "object": dict,
    "array": list, "null": type(None),
}


def validate(x, t, path="$") -> list[str]:  # noqa: ANN001
    """Minimal strict JSON-Schema check (type, enum, required, no extra keys, items)."""
    errs = []
    types = t.get("type")
    types = [types] if isinstance(types, str) else (types or [])
    ok = any(isinstance(x, _TYPES[ty]) and not (ty in ("number", "integer") and
                                                 isinstance(x, bool)) for ty in types)
    if types and not ok:
        return [f"{path}: {type(x).__name__} is not {types}"]
    if "enum" in t and x not in t["enum"]:
        errs.append(f"{path}: {x!r} not in {t['enum']}")
    if isinstance(x, dict) and "properties" in t:
        missing = set(t.get("required", ())) - set(x)
        extra = set(x) - set(t["properties"])
        errs += [f"{path}: missing {sorted(missing)}"] if missing else []
        errs += [f"{path}: undocumented {sorted(extra)}"] if extra else []
        for k, v in x.items():
            if k in t["properties"]:
                errs += validate(v, t["properties"][k], f"{path}.{k}")
    if isinstance(x, list) and "items" in t:
        for i, v in enumerate(x):
            errs += validate(v, t["items"], f"{path}[{i}]")
    return errs


def test_validator_can_fail() -> None:
    t = schema.obj("x", a=schema.N, b=schema.nul(schema.S))
    assert validate({"a": 1.0, "b": None}, t) == []
    assert validate({"a": "1", "b": None}, t)
    assert validate({"a": 1.0}, t)
    assert validate({"a": 1.0, "b": None, "c": 2}, t)


@pytest.mark.parametrize("with_criteria", [True, False])
def test_template_data_fits_schema(with_criteria: bool) -> None:
    data = json.loads(json.dumps(template_data(with_criteria=with_criteria), allow_nan=False))
    assert validate(data, schema.SCHEMA) == []


def test_shipped_schema_json_is_current() -> None:
    shipped = (ROOT / "src/dropkit/report/schema.json").read_text(encoding="utf-8")
    assert shipped == schema.schema_json()


def test_docs_document_every_field() -> None:
    page = (ROOT / "docs/guide/report-data.md").read_text(encoding="utf-8")
    for line in schema.markdown_table().splitlines():
        assert line in page, line
