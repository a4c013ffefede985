"""The plugin discovery every registry shares (``dropkit.plugins``)."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

from dropkit.plugins import PLUGINS_ENV, PluginError, _discover, discover


@pytest.fixture
def toy_tree(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A package ``toyreg`` with two entry modules, one private and one plain module, and a
    stand-alone plugin module ``toy_plugin`` — all importable from ``tmp_path``."""
    pkg = tmp_path / "toyreg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "b_entry.py").write_text("THING = 'b'\n")
    (pkg / "a_entry.py").write_text("THING = 'a'\n")
    (pkg / "_private.py").write_text("THING = 'private'\n")
    (pkg / "plain.py").write_text("OTHER = 1\n")
    (tmp_path / "toy_plugin.py").write_text("THING = 'plugin'\nOTHER = 2\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    _discover.cache_clear()
    yield tmp_path
    _discover.cache_clear()
    for name in [m for m in sys.modules if m.startswith(("toyreg", "toy_plugin", "toy_broken"))]:
        del sys.modules[name]


def test_package_modules_in_name_order_private_skipped(toy_tree: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(PLUGINS_ENV, raising=False)
    assert discover("toys", "toyreg", "THING") == [("a_entry", "a"), ("b_entry", "b")]


def test_environment_plugins_come_last_and_may_serve_several_registries(
        toy_tree: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(PLUGINS_ENV, " toy_plugin , ")
    assert discover("toys", "toyreg", "THING")[-1] == ("toy_plugin", "plugin")
    assert discover("others", "toyreg", "OTHER") == [("plain", 1), ("toy_plugin", 2)]


def test_a_broken_plugin_is_an_error_naming_it(toy_tree: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    (toy_tree / "toy_broken.py").write_text("raise RuntimeError('half written')\n")
    monkeypatch.setenv(PLUGINS_ENV, "toy_broken")
    with pytest.raises(PluginError, match=r"toy_broken.*\$DROPKIT_PLUGINS.*half written"):
        discover("toys", "toyreg", "THING")


def test_a_prefixed_plugin_is_offered_to_its_registry_only(toy_tree: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """``kind:module`` in DROPKIT_PLUGINS: only registry ``kind`` imports it (a study kind that
    imports dropkit.sim must not be imported by the layer registry while dropkit.sim loads)."""
    (toy_tree / "toy_broken.py").write_text("raise RuntimeError('half written')\n")
    monkeypatch.setenv(PLUGINS_ENV, "others:toy_broken, toys:toy_plugin")
    assert discover("toys", "toyreg", "THING")[-1] == ("toy_plugin", "plugin")
    with pytest.raises(PluginError, match="toy_broken"):
        discover("others", "toyreg", "OTHER")


@pytest.fixture
def named_tree(toy_tree: Path) -> Path:
    """``toyreg`` modules whose entries are named objects: two of one name, one not an entry."""
    for module, body in [("a_entry", "name='one'"), ("b_entry", "name='two'"),
                         ("c_twin", "name='one'")]:
        (toy_tree / "toyreg" / f"{module}.py").write_text(
            f"from types import SimpleNamespace\nNAMED = SimpleNamespace({body})\n")
    (toy_tree / "toyreg" / "plain.py").write_text("NAMED = 3\n")
    return toy_tree


def test_entries_are_checked_for_type_and_a_unique_name(named_tree: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """One check and one message style for every registry: the module, where it was found,
    the attribute and what is wrong."""
    from types import SimpleNamespace

    monkeypatch.delenv(PLUGINS_ENV, raising=False)
    assert [n for n, _ in discover("toys", "toyreg", "NAMED")] == [
        "a_entry", "b_entry", "c_twin", "plain"]
    with pytest.raises(PluginError, match=r"^plugin module 'toyreg\.c_twin' \(module of toyreg\):"
                       r" NAMED\.name 'one' is taken by module 'toyreg\.a_entry'$"):
        discover("toys", "toyreg", "NAMED", entry_type=SimpleNamespace, key="name")
    (named_tree / "toyreg" / "c_twin.py").unlink()
    with pytest.raises(PluginError, match=r"^plugin module 'toyreg\.plain' \(module of toyreg\):"
                       r" NAMED must be a types\.SimpleNamespace, not int$"):
        discover("toys", "toyreg", "NAMED", entry_type=SimpleNamespace, key="name")
    (named_tree / "toyreg" / "plain.py").unlink()
    with pytest.raises(PluginError, match=r"'toyreg\.b_entry'.*NAMED\.name 'two' is taken by "
                       r"dropkit \(a reserved name\)$"):
        discover("toys", "toyreg", "NAMED", entry_type=SimpleNamespace, key="name",
                 reserved={"two"})
    assert [e.name for _, e in discover("toys", "toyreg", "NAMED", entry_type=SimpleNamespace,
                                        key="name")] == ["one", "two"]


@pytest.mark.parametrize(("attribute", "public", "registry"), [
    ("READER", "dropkit.io.ReaderSpec", "dropkit.io:readers"),
    ("METRIC", "dropkit.dsp.metrics.Metric", "dropkit.dsp.metrics:metrics"),
    ("LAYER", "dropkit.layer_spec.LayerSpec", "dropkit.sim.layers:registry"),
    ("SECTION", "dropkit.report.Section", "dropkit.report._section:registry"),
    ("KIND", "dropkit.studies.kind.StudyKind", "dropkit.studies.kind:KINDS"),
])
def test_every_registry_rejects_a_wrong_entry_in_the_one_style(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, attribute: str, public: str,
        registry: str) -> None:
    import importlib

    from dropkit import io

    module, name = registry.split(":")
    table = getattr(importlib.import_module(module), name)
    (tmp_path / "toy_wrong.py").write_text(f"{attribute} = 3\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv(PLUGINS_ENV, "toy_wrong")
    _discover.cache_clear()
    io._readers.cache_clear()
    try:
        with pytest.raises(PluginError, match=re.escape(
                f"plugin module 'toy_wrong' ($DROPKIT_PLUGINS): {attribute} must be a {public}, "
                "not int")):
            list(table) if name == "KINDS" else table()
    finally:
        sys.modules.pop("toy_wrong", None)
        _discover.cache_clear()
        io._readers.cache_clear()
