"""Layer ``usp``: an under-sleeper pad, a spring-damper between the sleeper and the ballast
(``[usp]``). It sits in series with the ballast stiffness; the node between them carries
``usp.interface_mass_kg`` (dropkit choice, as for the mat)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from dropkit.sim.layers import Item, LayerType, Link

if TYPE_CHECKING:
    from dropkit.sim.params import TrackParams
    from dropkit.sim.track import SupportProperties


def _build(params: TrackParams, sup: SupportProperties, above: str) -> tuple[Item, ...]:
    n = len(sup.x_m)
    u = params.usp
    return (Link("usp", np.full(n, u.stiffness_n_m), np.full(n, u.damping_n_s_m),
                 interface_mass_kg=u.interface_mass_kg),)


LAYER = LayerType(kind="usp", top="link", bottom="link", interface=True, base=False,
                  build=_build)
