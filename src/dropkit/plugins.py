"""Where dropkit's registries find their entries: readers, metrics, layers, report sections and
study kinds.

Every registry is filled from three sources, in this order:

1. the modules of its own package inside dropkit (e.g. every module of ``dropkit.sim.layers``),
   found by :func:`pkgutil.iter_modules` — adding a module there is all it takes;
2. the entry points of installed distributions in group ``dropkit.<kind>`` (a ``pyproject.toml``
   ``[project.entry-points."dropkit.layers"]`` table naming a module), for packages of one's own;
3. the modules named in the environment variable :data:`PLUGINS_ENV` (comma-separated import
   names, each optionally ``kind:`` prefixed to offer it to one registry only), for a single
   module on ``PYTHONPATH`` without packaging — the way the tests add toys.

A module contributes to a registry by defining the module-level attribute that registry names
(``READER``, ``METRIC``, ``LAYER``, ``SECTION``, ``KIND``); a plugin module named in
:data:`PLUGINS_ENV` may contribute to several. A module that fails to import is an error naming
it: dropkit choice, since a registry that skipped a broken module would fail silently later.

Examples
--------
>>> from dropkit.plugins import discover
>>> [name for name, _ in discover("layers", "dropkit.sim.layers", "LAYER")][:1]  # doctest: +SKIP
['ballast']
"""

from __future__ import annotations

import importlib
import os
import pkgutil
from collections.abc import Iterable
from functools import cache
from importlib.metadata import entry_points
from types import ModuleType

from dropkit.errors import DropkitError, PluginError

#: environment variable: comma-separated import names of extra plugin modules
PLUGINS_ENV = "DROPKIT_PLUGINS"


def _import(name: str, origin: str) -> ModuleType:
    try:
        return importlib.import_module(name)
    except DropkitError:
        raise
    except Exception as exc:  # noqa: BLE001 - any import failure is reported with its origin
        raise PluginError(f"cannot import plugin module {name!r} ({origin}): "
                          f"{type(exc).__name__}: {exc}") from exc


def plugin_module_names(kind: str | None = None) -> tuple[str, ...]:
    """Import names listed in :data:`PLUGINS_ENV` (empty when unset) for registry ``kind``.

    An entry is ``module`` (offered to every registry) or ``kind:module`` (offered to that
    registry only). The prefix is for a plugin that imports the package another registry lives
    in — a study kind that imports ``dropkit.sim`` must not be imported by the layer registry,
    which ``dropkit.sim`` fills while it is itself being imported.
    """
    names = []
    for part in os.environ.get(PLUGINS_ENV, "").split(","):
        wanted, sep, name = part.strip().rpartition(":")
        if name.strip() and (not sep or kind is None or wanted.strip() == kind):
            names.append(name.strip())
    return tuple(names)


def _public_name(entry_type: type) -> str:
    """``dropkit.io.ReaderSpec`` for a class of ``dropkit.io._spec``: the import path a plugin
    author writes, without the private modules."""
    parts = [p for p in entry_type.__module__.split(".") if not p.startswith("_")]
    return ".".join([*parts, entry_type.__qualname__])


@cache
def _discover(kind: str, package: str, attribute: str, extra: tuple[str, ...],
              entry_type: type | None = None, key: str | None = None,
              reserved: frozenset[str] = frozenset()) -> tuple[tuple[str, object], ...]:
    found: dict[str, tuple[str, object]] = {}
    owner: dict[str, str] = dict.fromkeys(reserved, "dropkit (a reserved name)")
    pkg = importlib.import_module(package)
    modules = [f"{package}.{info.name}" for info in pkgutil.iter_modules(pkg.__path__)
               if not info.name.startswith("_")]
    sources = [(name, f"module of {package}") for name in sorted(modules)]
    sources += [(ep.value.split(":")[0], f"entry point {ep.name!r} of group dropkit.{kind}")
                for ep in entry_points(group=f"dropkit.{kind}")]
    sources += [(name, f"${PLUGINS_ENV}") for name in extra]
    for name, origin in sources:
        module = _import(name, origin)
        entry = getattr(module, attribute, None)
        if entry is None or name in found:
            continue
        where = f"plugin module {name!r} ({origin}): {attribute}"
        if entry_type is not None and not isinstance(entry, entry_type):
            raise PluginError(f"{where} must be a {_public_name(entry_type)}, "
                              f"not {type(entry).__name__}")
        if key is not None:
            value = getattr(entry, key)
            if value in owner:
                raise PluginError(f"{where}.{key} {value!r} is taken by {owner[value]}")
            owner[value] = f"module {name!r}"
        found[name] = (name.rsplit(".", 1)[-1], entry)
    return tuple(found.values())


def discover(kind: str, package: str, attribute: str, *, entry_type: type | None = None,
             key: str | None = None, reserved: Iterable[str] = ()) -> list[tuple[str, object]]:
    """``(module short name, entry)`` of every module that defines ``attribute``.

    Parameters
    ----------
    kind : str
        Registry name; entry points are looked up in group ``dropkit.<kind>``.
    package : str
        The dropkit package whose modules are scanned (names starting with ``_`` are skipped).
    attribute : str
        The module-level attribute that makes a module an entry (e.g. ``"LAYER"``).
    entry_type : type, optional
        The class every entry must be an instance of.
    key : str, optional
        The entry's attribute that names it in its registry (e.g. ``"format"``); no two entries
        may share it.
    reserved : iterable of str
        Names no entry may take (keys the registry's output already uses).

    Returns
    -------
    list of (str, object)
        In discovery order: the package's modules sorted by name, then entry points, then the
        modules of :data:`PLUGINS_ENV`. A registry that needs another order sorts by a field of
        its entries.

    Raises
    ------
    PluginError
        A module fails to import, its ``attribute`` is not an ``entry_type``, or its ``key``
        is taken (by an earlier entry or ``reserved``); the message names the module, where it
        was found, the attribute and what is wrong.
    """
    return list(_discover(kind, package, attribute, plugin_module_names(kind), entry_type, key,
                          frozenset(reserved)))
