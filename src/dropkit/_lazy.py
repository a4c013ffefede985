"""Lazy re-exports of a package's public names (PEP 562 module ``__getattr__``).

dropkit choice: ``import dropkit.dsp`` (or ``.studies``, ``.report``) stays cheap; a name's
submodule, and what it imports (scipy, Dask, Typst), loads on first use of the name.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping
from typing import Any


def lazy_exports(package: str, table: Mapping[str, str]
                 ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for ``package``: name → ``package.<table[name]>``.

    A name resolved once is stored in the package's namespace, so later lookups skip this.
    """
    namespace = sys.modules[package].__dict__
    names = sorted(table)

    def __getattr__(name: str) -> Any:  # noqa: N807 - the module hook's name
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:  # noqa: N807
        return names

    return __getattr__, __dir__
