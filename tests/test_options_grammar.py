"""The one grammar of KEY=VALUE items (dropkit.options) and its one error style, used by the
study and calibration parsers; every domain error class lives in dropkit.errors."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from dropkit import errors
from dropkit.errors import (
    CalibrationError,
    CalibrationOptionError,
    DropkitError,
    OptionError,
    StudyError,
)
from dropkit.options import named_as, parse_span, parse_uncertain, split_pair

SRC = Path(__file__).resolve().parents[1] / "src" / "dropkit"


@pytest.mark.parametrize("item, form, problem", [
    ("k", "KEY=VALUE", "expected KEY=VALUE"),
    ("=1", "KEY=VALUE", "expected KEY=VALUE"),
    ("k=", "KEY=VALUE", "expected KEY=VALUE"),
])
def test_split_pair_refuses_in_one_style(item, form, problem):
    with pytest.raises(OptionError) as e:
        split_pair(item, setting="thing", form=form)
    assert str(e.value) == f"thing {item!r}: {problem}"
    assert isinstance(e.value, ValueError) and e.value.setting == "thing"


def test_split_pair_strips_and_keeps_later_equals():
    assert split_pair(" pad.k = a=b ", setting="s") == ("pad.k", "a=b")
    with pytest.raises(OptionError, match="expected section.key"):
        split_pair("k=1", setting="s", dotted=True, form="section.key=V")


def test_spans_with_and_without_points():
    s = parse_span("m.k=1e7:1e8:8:log", setting="s", points="required", form="F")
    assert (s.key, s.low, s.high, s.n, s.log) == ("m.k", 1e7, 1e8, 8, True)
    b = parse_span("m.k = 2 : 3", setting="s", points="none", form="F")
    assert (b.low, b.high, b.n, b.log) == (2.0, 3.0, None, False)
    for item, points, message in (("m.k=1:2", "required", "expected F"),
                                  ("m.k=1:2:3", "none", "expected F"),
                                  ("m.k=1:x", "none", "'x' is not a number"),
                                  ("m.k=1:inf", "none", "must be finite"),
                                  ("m.k=1:2:x", "optional", "N 'x' is not an integer"),
                                  ("m.k=1:2:3:cubic", "optional", "'lin' or 'log'")):
        with pytest.raises(OptionError, match=re.escape(f"s {item!r}: ") + ".*" + message):
            parse_span(item, setting="s", points=points, form="F")


@pytest.mark.parametrize("item", ["pad.k=1e8±2e7", "pad.k = 1e8 +- 2e7", "pad.k=1e8+/-2e7"])
def test_value_plus_minus_sd(item):
    assert parse_uncertain(item, setting="priors") == ("pad.k", 1e8, 2e7)


def test_value_plus_minus_sd_refused():
    with pytest.raises(OptionError, match=r"priors 'pad.k=1e8': expected KEY=VALUE±SD"):
        parse_uncertain("pad.k=1e8", setting="priors")
    with pytest.raises(OptionError, match=r"priors 'pad.k=1e8±x': 'x' is not a number"):
        parse_uncertain("pad.k=1e8±x", setting="priors")


def test_the_library_names_the_setting_and_the_cli_the_flag():
    from dropkit.studies._calibrate import parse_bounds, parse_prior
    from dropkit.studies.spec import MonteCarloSpec, parse_cov, parse_range

    for call, setting in ((lambda: parse_cov("x"), "covs"), (lambda: parse_range("x"), "params"),
                          (lambda: MonteCarloSpec(n=0), "n"),
                          (lambda: parse_prior("x"), "priors"),
                          (lambda: parse_bounds("x"), "bounds")):
        with pytest.raises(OptionError) as e:
            call()
        assert str(e.value).startswith(f"{setting} ") and "--" not in str(e.value)
        with pytest.raises(type(e.value)) as renamed, named_as({setting: "--flag"}):
            call()
        assert str(renamed.value) == "--flag" + e.value.detail
    with pytest.raises(StudyError):
        parse_cov("x")
    with pytest.raises(CalibrationError):
        parse_prior("x")


def test_no_library_message_in_studies_names_a_flag():
    """Messages of errors raised in dropkit.studies name settings, not CLI flags (the one
    exception: the hint to quote a target that a shell cut at ``>``)."""
    found = []
    for path in sorted((SRC / "studies").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Raise) and node.exc is not None:
                for c in ast.walk(node.exc):
                    if isinstance(c, ast.Constant) and isinstance(c.value, str) and re.search(
                            r"(^|[ (])--[a-z]", c.value):
                        found.append(f"{path.name}:{node.lineno}: {c.value}")
    assert found == []


def test_every_domain_error_class_is_in_errors_py():
    """No module but dropkit.errors defines a DropkitError subclass; the bad-value ones are
    ValueErrors too."""
    names = {n for n, v in vars(errors).items() if isinstance(v, type)
             and issubclass(v, DropkitError)}
    outside = []
    for path in sorted(SRC.rglob("*.py")):
        if path.name == "errors.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef) and any(
                    isinstance(b, ast.Name) and b.id in names for b in node.bases):
                outside.append(f"{path.relative_to(SRC)}:{node.name}")
    assert outside == [], outside
    for name in ("OptionError", "StudyOptionError", "CalibrationOptionError"):
        assert issubclass(getattr(errors, name), ValueError)
    for name in ("StudyError", "CalibrationError", "PluginError", "UndecodableError"):
        assert issubclass(getattr(errors, name), DropkitError)


def test_a_refused_fit_key_names_the_setting_in_the_library():
    """The library says ``fit``; the CLI adds the flag (``--fit``, tests/test_studies_calibrate)."""
    from dropkit.studies._calibrate import CalibrationSpec, build_parameters

    with pytest.raises(CalibrationOptionError) as info:
        build_parameters(CalibrationSpec(fit=("site_factor.deck_bed_stiffness",)))
    assert info.value.setting == "fit"
    assert str(info.value).startswith("fit site_factor.deck_bed_stiffness: the treated")


#: modules that split on ``=`` for a reason other than a KEY=VALUE setting (module → why)
_SPLITS_EQUALS = {"io/csv.py": "a ``key = value`` pair inside a CSV file's header line"}


def test_only_options_splits_key_value_items():
    """KEY=VALUE settings are split by :func:`dropkit.options.split_pair` only: no module
    partitions on ``=`` by hand but those of :data:`_SPLITS_EQUALS`."""
    found = []
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).as_posix()
        if rel in ("options.py", *_SPLITS_EQUALS):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                    and node.func.attr in ("partition", "split") and node.args \
                    and isinstance(node.args[0], ast.Constant) and node.args[0].value == "=":
                found.append(f"{rel}:{node.lineno}")
    assert found == []
