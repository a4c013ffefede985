"""Base ``subgrade``: a spring-damper from the layer above to the fixed ground (Hou et al.
Table 1: ``[subgrade]``). Its force is the base force."""

from __future__ import annotations

from typing import TYPE_CHECKING

from dropkit.sim.layers import Item, LayerType, Link

if TYPE_CHECKING:
    from dropkit.sim.params import TrackParams
    from dropkit.sim.track import SupportProperties


def _build(params: TrackParams, sup: SupportProperties, above: str) -> tuple[Item, ...]:
    return (Link("subgrade", sup.subgrade_k_n_m, sup.subgrade_c_n_s_m),)


LAYER = LayerType(kind="subgrade", top="link", bottom="link", interface=False, base=True,
                  build=_build)
