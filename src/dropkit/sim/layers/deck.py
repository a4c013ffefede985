"""Base ``deck``: a bridge deck as one mass per support on bearings (``[deck]``).

Below a mass (the ballast) the deck starts with its bed spring-damper (ballast on concrete);
below a resilient layer (the mat) that layer rests on the deck mass directly. The deck mass sits
on the bearing spring-damper to ground; recorded at position ``deck``. The base force is the
force in the link landing on the deck mass. Neighbouring deck masses are not coupled (dropkit
choice: the deck's own bending is left out; the deck is a per-support mass-spring).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from dropkit.sim.layers import Item, LayerType, Link, Node

if TYPE_CHECKING:
    from dropkit.sim.params import TrackParams
    from dropkit.sim.track import SupportProperties


def _build(params: TrackParams, sup: SupportProperties, above: str) -> tuple[Item, ...]:
    n = len(sup.x_m)
    d = params.deck
    deck = (Node("deck", np.full(n, d.mass_kg), position="deck"),
            Link("bearing", np.full(n, d.bearing_stiffness_n_m),
                 np.full(n, d.bearing_damping_n_s_m)))
    if above == "node":
        return (Link("deck_bed", np.full(n, d.bed_stiffness_n_m),
                     np.full(n, d.bed_damping_n_s_m)), *deck)
    return deck


LAYER = LayerType(kind="deck", top="adapt", bottom="link", interface=False, base=True,
                  build=_build)
