"""Base ``rigid``: the layer above (a resilient one, e.g. the mat) rests on fixed ground; a mass
directly on it is refused (:func:`dropkit.sim.layers.validate_stack`). The base force is the
force of that layer. No parameters, nothing to calibrate."""

from __future__ import annotations

from typing import Any

from dropkit.layer_spec import Item, LayerSpec


def _build(params: Any, sup: Any, above: str) -> tuple[Item, ...]:
    return ()


LAYER = LayerSpec(kind="rigid", top="none", bottom="link", interface=False, base=True,
                  build=_build, order=80)
