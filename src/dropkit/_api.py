"""The public names of a dropkit package: what its API reference shows and what must carry a
numpydoc docstring with a runnable example (``tests/test_api_examples.py``).

A package's exported names are its ``__all__`` (the lazy ``_EXPORTS`` / ``_API`` tables of
:func:`dropkit._lazy.lazy_exports` give it), else the public names of ``dir(package)`` defined
inside dropkit; only functions and classes count (a constant carries a ``#:`` comment instead).
"""

from __future__ import annotations

import importlib
import inspect
import types
from typing import Any


def exported(package: str) -> dict[str, Any]:
    """Exported functions and classes of ``package`` by name (lazy names resolved).

    Parameters
    ----------
    package : str
        Dotted name, e.g. ``"dropkit.dsp"``.

    Returns
    -------
    dict of str to object
        Name → the function or class, in the package's declared order (else sorted).

    Examples
    --------
    >>> from dropkit._api import exported
    >>> sorted(exported("dropkit"))
    ['Channel', 'DropkitError', 'Recording', 'Store', 'read']
    """
    module = importlib.import_module(package)
    declared = getattr(module, "__all__", None)
    out = {}
    for name in declared if declared is not None else dir(module):
        if name.startswith("_"):
            continue
        obj = getattr(module, name)
        if isinstance(obj, types.ModuleType) or not (inspect.isclass(obj)
                                                    or inspect.isroutine(obj)):
            continue
        if declared is None and not str(getattr(obj, "__module__", "")).startswith("dropkit"):
            continue  # an import used by the package, not an export
        out[name] = obj
    return out


def reference_path(obj: Any) -> str:
    """Where ``obj`` is defined, as the dotted path mkdocstrings documents it under.

    Examples
    --------
    >>> from dropkit import Recording
    >>> from dropkit._api import reference_path
    >>> reference_path(Recording)
    'dropkit.recording.Recording'
    """
    return f"{obj.__module__}.{obj.__qualname__}"
