"""Layer ``ballast``: Zhai's pyramid (:mod:`dropkit.sim.ballast`) — the ballast stiffness from
the layer above to the vibrating ballast mass, and the shear spring-dampers between the ballast
masses of neighbouring supports (Zhai et al. 2004; Hou et al. Table 1: ``[ballast]``,
``[shear]``); recorded at position ``ballast``."""

from __future__ import annotations

from typing import TYPE_CHECKING

from dropkit.sim.layers import Item, LayerType, Link, Node

if TYPE_CHECKING:
    from dropkit.sim.params import TrackParams
    from dropkit.sim.track import SupportProperties


def _build(params: TrackParams, sup: SupportProperties, above: str) -> tuple[Item, ...]:
    return (Link("ballast", sup.ballast_k_n_m, sup.ballast_c_n_s_m),
            Node("ballast", sup.ballast_mass_kg, position="ballast",
                 shear_k_n_m=sup.shear_k_n_m, shear_c_n_s_m=sup.shear_c_n_s_m))


LAYER = LayerType(kind="ballast", top="link", bottom="node", interface=False, base=False,
                  build=_build)
