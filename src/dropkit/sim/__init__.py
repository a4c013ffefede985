"""The bundled wheel–track model (Hou et al. Section 2): rigid wheel, Hertz contact, Timoshenko
rail on discrete supports, each a stack of layers (pad, sleeper, [under-sleeper pad], ballast,
[mat], base: :mod:`dropkit.sim.layers`).

Public API::

    from dropkit.sim import load_params, build_track, receptance, simulate_drop

The names are imported eagerly: ``receptance`` is both a submodule and a function, and a lazy
re-export would let a later ``import dropkit.sim.receptance`` shadow the function by the module.
"""

from __future__ import annotations

from dropkit.sim._track import TrackModel, build_track
from dropkit.sim.drop import DropSimulation, simulate_drop
from dropkit.sim.params import TrackParams, load_params
from dropkit.sim.receptance import Receptance, receptance

__all__ = [
    "DropSimulation",
    "Receptance",
    "TrackModel",
    "TrackParams",
    "build_track",
    "load_params",
    "receptance",
    "simulate_drop",
]
