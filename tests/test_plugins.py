"""The plugin discovery every registry shares (``dropkit.plugins``)."""

from __future__ import annotations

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
