"""Each mutant of ``tests/mutation_check.py`` still applies: its original text occurs exactly
once in the file it mutates (else the check would report it and prove nothing)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("mutation_check",
                                               ROOT / "tests" / "mutation_check.py")
assert _spec and _spec.loader
mutation_check = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(mutation_check)


@pytest.mark.parametrize("mutant", mutation_check.M, ids=lambda m: m[0])
def test_mutant_applies_once_and_names_existing_tests(mutant: tuple) -> None:
    name, path, original, mutated, tests = mutant
    assert (ROOT / path).read_text(encoding="utf-8").count(original) == 1, name
    assert mutated != original
    for t in tests:
        assert (ROOT / t.split("::")[0]).is_file(), t
