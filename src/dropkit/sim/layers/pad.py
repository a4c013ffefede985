"""Layer ``pad``: the rail pad / fastening, a spring-damper between the rail point above the
support and the sleeper (Hou et al. Sec. 2.2.3, Table 1: ``[pad]``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from dropkit.sim.layers import Item, LayerType, Link

if TYPE_CHECKING:
    from dropkit.sim.params import TrackParams
    from dropkit.sim.track import SupportProperties


def _build(params: TrackParams, sup: SupportProperties, above: str) -> tuple[Item, ...]:
    return (Link("pad", sup.pad_k_n_m, sup.pad_c_n_s_m),)


LAYER = LayerType(kind="pad", top="link", bottom="link", interface=False, base=False,
                  build=_build)
