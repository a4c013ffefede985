"""The public API documents itself: every exported name has numpydoc sections and an example
that runs.

A package's exported names are its ``__all__`` (the lazy ``_EXPORTS`` / ``_API`` tables of
:func:`dropkit._lazy.lazy_exports` give it), else the public names of ``dir(package)`` defined
in dropkit; submodules and constants (a tuple cannot hold a docstring; they carry a ``#:``
comment) are left out. Each name is resolved (a lazy one loads its module) and its docstring
parsed with griffe's numpy parser, the one mkdocstrings uses for the API reference.

For the packages in :data:`REQUIRED_PACKAGES` each function and class must have a summary, the
sections its signature calls for (``Parameters`` when it takes arguments, ``Returns`` when it
returns a value, ``Parameters`` or ``Attributes`` for a class) and an ``Examples`` section with
a doctest. The examples of every package run (a name's docstring and those of its methods,
found by :class:`doctest.DocTestFinder`), with empty globals (an example imports what it
uses), ``ELLIPSIS`` and ``NORMALIZE_WHITESPACE``, and no ``+SKIP``.
"""

from __future__ import annotations

import doctest
import inspect
import logging
from typing import Any

import griffe
import pytest

from dropkit._api import exported

#: every documented package of dropkit (the CLI is documented by the user guide)
PACKAGES = ("dropkit", "dropkit.io", "dropkit.store", "dropkit.dsp", "dropkit.sim",
            "dropkit.plot", "dropkit.report", "dropkit.studies")
#: packages whose every exported function and class must have numpydoc sections and an example
#: (add a package here once its names are documented)
REQUIRED_PACKAGES = ("dropkit", "dropkit.io", "dropkit.store", "dropkit.dsp", "dropkit.sim",
                     "dropkit.plot", "dropkit.report", "dropkit.studies")
#: exported names not yet required although their package is: their module is being reworked
#: separately (remove a name once its docstring has the sections and an example)
NOT_YET_REQUIRED: frozenset[str] = frozenset()
#: the sections a docstring may have besides its summary (griffe's kinds)
SECTION_KINDS = ("parameters", "other parameters", "returns", "yields", "receives", "raises",
                 "warns", "attributes", "examples")
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def _cases() -> list[tuple[str, str, Any]]:
    seen: set[int] = set()
    cases = []
    for package in PACKAGES:
        for name, obj in sorted(exported(package).items()):
            if id(obj) not in seen:  # a name re-exported by another package: checked once
                seen.add(id(obj))
                cases.append((package, name, obj))
    return cases


CASES = _cases()
IDS = [f"{p}.{n}" for p, n, _ in CASES]


def sections(obj: Any) -> set[str]:
    """Kinds of the numpydoc sections of ``obj``'s docstring (``text`` for the summary)."""
    doc = inspect.getdoc(obj) if obj.__doc__ else None
    if not doc:
        return set()
    logging.getLogger("griffe").setLevel(logging.ERROR)  # no parent: parameter names unchecked
    return {s.kind.value for s in griffe.Docstring(doc, parser="numpy").parsed}


def expected_sections(obj: Any) -> set[str]:
    """The sections the signature of ``obj`` calls for (besides the summary and examples)."""
    if inspect.isclass(obj):
        return {"parameters|attributes"}
    sig = inspect.signature(obj)
    need = set()
    if sig.parameters:
        need.add("parameters")
    if sig.return_annotation not in ("None", None, inspect.Signature.empty):
        need.add("returns")
    return need


def _missing(obj: Any) -> list[str]:
    have = sections(obj)
    missing = ["summary"] if "text" not in have else []
    for need in sorted(expected_sections(obj)):
        if not have & set(need.split("|")):
            missing.append(need)
    if "examples" not in have:
        missing.append("examples")
    return missing


def doctests(package: str, name: str, obj: Any) -> list[doctest.DocTest]:
    module = inspect.getmodule(obj)
    found = doctest.DocTestFinder(recurse=True).find(obj, f"{package}.{name}", module=module,
                                                    globs={})
    return [t for t in found if t.examples]


REQUIRED = [(p, n, o) for p, n, o in CASES
            if p in REQUIRED_PACKAGES and f"{p}.{n}" not in NOT_YET_REQUIRED]
REQUIRED_IDS = [f"{p}.{n}" for p, n, _ in REQUIRED]


@pytest.mark.parametrize(("package", "name", "obj"), REQUIRED, ids=REQUIRED_IDS)
def test_required_names_have_numpydoc_and_an_example(package: str, name: str, obj: Any) -> None:
    assert not _missing(obj), f"{package}.{name}: docstring lacks {', '.join(_missing(obj))}"
    assert any(t.name == f"{package}.{name}" for t in doctests(package, name, obj)), (
        f"{package}.{name}: its Examples section has no doctest (>>>)")


@pytest.mark.parametrize(("package", "name", "obj"), CASES, ids=IDS)
def test_examples_run(package: str, name: str, obj: Any) -> None:
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    for test in doctests(package, name, obj):
        skipped = [e.source for e in test.examples if e.options.get(doctest.SKIP)]
        assert not skipped, f"{test.name}: +SKIP hides {skipped}"
        report: list[str] = []
        result = runner.run(test, out=report.append)
        assert result.failed == 0, "".join(report)


def test_the_lists_name_what_exists() -> None:
    exported_names = {f"{p}.{n}" for p in PACKAGES for n in exported(p)}
    assert set(REQUIRED_PACKAGES) <= set(PACKAGES)
    assert len(REQUIRED) >= 18  # the required names are found (not filtered away)
    assert sorted(NOT_YET_REQUIRED - exported_names) == []
    # the reference finds the lazy and the plain exports alike
    assert {"dropkit.report.ReportRequest", "dropkit.dsp.insertion_loss", "dropkit.Recording",
            "dropkit.plot.recording", "dropkit.store.Store"} <= exported_names
