"""Layer ``sleeper``: the half-sleeper (one rail) as a rigid mass (Hou et al. Table 1:
``[sleeper]``); recorded at position ``sleeper``."""

from __future__ import annotations

from typing import TYPE_CHECKING

from dropkit.sim.layers import Item, LayerType, Node

if TYPE_CHECKING:
    from dropkit.sim.params import TrackParams
    from dropkit.sim.track import SupportProperties


def _build(params: TrackParams, sup: SupportProperties, above: str) -> tuple[Item, ...]:
    return (Node("sleeper", sup.sleeper_mass_kg, position="sleeper"),)


LAYER = LayerType(kind="sleeper", top="node", bottom="node", interface=False, base=False,
                  build=_build)
