"""The bundled wheel–track model (Hou et al. Section 2): rigid wheel, Hertz contact, Timoshenko
rail on discrete pad / sleeper / ballast (/ mat) supports.

Public API (imported lazily so that ``import dropkit.sim`` stays cheap)::

    from dropkit.sim import load_params, build_track, receptance, simulate_drop
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "load_params": "dropkit.sim.params",
    "TrackParams": "dropkit.sim.params",
    "build_track": "dropkit.sim.track",
    "TrackModel": "dropkit.sim.track",
    "receptance": "dropkit.sim.receptance",
    "Receptance": "dropkit.sim.receptance",
    "simulate_drop": "dropkit.sim.drop",
    "DropSimulation": "dropkit.sim.drop",
}


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'dropkit.sim' has no attribute {name!r}")


__all__ = sorted(_EXPORTS)
