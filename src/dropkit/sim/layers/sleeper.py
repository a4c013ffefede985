"""Layer ``sleeper``: the half-sleeper (one rail) as a rigid mass (Hou et al. Table 1:
``[sleeper]``); recorded at position ``sleeper``. Its mass is fixed from the rig, not fitted."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from dropkit.layer_spec import MASS, Item, LayerSpec, Node


@dataclass(frozen=True)
class SleeperParams:
    """Half-sleeper (one rail) rigid mass [kg]."""

    mass_kg: float


def _build(params: Any, sup: Any, above: str) -> tuple[Item, ...]:
    return (Node("sleeper", sup.sleeper_mass_kg, position="sleeper"),)


LAYER = LayerSpec(kind="sleeper", top="node", bottom="node", interface=False, base=False,
                  build=_build, sections={"sleeper": SleeperParams},
                  ranges={"sleeper.mass_kg": MASS}, order=20)
