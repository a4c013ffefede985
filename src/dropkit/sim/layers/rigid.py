"""Base ``rigid``: the layer above (a resilient one, e.g. the mat) rests on fixed ground; a mass
directly on it is refused (:func:`dropkit.sim.layers.validate_stack`). The base force is the
force of that layer."""

from __future__ import annotations

from typing import TYPE_CHECKING

from dropkit.sim.layers import Item, LayerType

if TYPE_CHECKING:
    from dropkit.sim.params import TrackParams
    from dropkit.sim.track import SupportProperties


def _build(params: TrackParams, sup: SupportProperties, above: str) -> tuple[Item, ...]:
    return ()


LAYER = LayerType(kind="rigid", top="none", bottom="link", interface=False, base=True,
                  build=_build)
