"""Base ``deck``: a bridge deck as one mass per support on bearings (``[deck]``).

Below a mass (the ballast) the deck starts with its bed spring-damper (ballast on concrete);
below a resilient layer (the mat) that layer rests on the deck mass directly. The deck mass sits
on the bearing spring-damper to ground; recorded at position ``deck``. The base force is the
force in the link landing on the deck mass. Neighbouring deck masses are not coupled (dropkit
choice: the deck's own bending is left out; the deck is a per-support mass-spring).

The bearings may be viscoelastic (elastomeric bearings: ``deck.model`` and the other keys of
:class:`dropkit.viscoelastic.SpringModel` describe the bearing spring; the bed stays a
Kelvin–Voigt spring-damper).

Calibrated in stage 1: the bearing stiffness and damping and, where the layer above rests on the
deck through its bed, the bed stiffness and damping; stiffnesses 3e7–1e9 N/m (a ballast bed on
concrete and the bearings are stiffer than soil), dampings 3e3–1e5 N s/m, the bearings' damping
model keys; in stage 2 site factors on the bearing (and bed) stiffness.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from dropkit import layer_spec as ls
from dropkit.layer_spec import CalibrationKey, Item, LayerSpec, Link, Node, SiteFactor
from dropkit.sim.layers import registry
from dropkit.viscoelastic import SpringModel


@dataclass(frozen=True)
class DeckParams(SpringModel):
    """A bridge deck as the base (layer ``deck``): one deck mass per support on bearings.

    The layer above rests on the deck mass through the bed spring-damper (ballast on concrete;
    not used when a resilient layer, e.g. the mat, sits directly on the deck); the deck mass
    rests on the bearing spring-damper to ground. Defaults are illustrative (not from Hou et
    al.): 0.6 m of a 0.25 m thick, 2.5 m wide concrete slab half (0.6·0.25·2.5·2400 = 900 kg),
    the bed as the Table 1 subgrade spring with a tenth of its damping, bearings 1e8 N/m per
    support with ζ ≈ 1.7 %. The damping-model keys (``model``, …) are the bearings'.
    """

    mass_kg: float = 900.0
    bed_stiffness_n_m: float = 7.75e7
    bed_damping_n_s_m: float = 3.115e3
    bearing_stiffness_n_m: float = 1.0e8
    bearing_damping_n_s_m: float = 1.0e4


def bed_used(layers: Sequence[str]) -> bool:
    """Does the layer above the deck rest on it through the bed (a mass above it: the ``adapt``
    top)?"""
    if "deck" not in layers[1:]:
        return False
    return registry()[layers[layers.index("deck") - 1]].bottom == "node"


def _bed_used(values: Mapping[str, Any], layers: Sequence[str]) -> bool:
    return bed_used(layers)


def _bed_unused(values: Mapping[str, Any], layers: Sequence[str]) -> str | None:
    return None if bed_used(layers) else (f"the deck's bed is not used under {', '.join(layers)}"
                                          " (a resilient layer rests on the deck)")


def _build(params: Any, sup: Any, above: str) -> tuple[Item, ...]:
    n = len(sup.x_m)
    d = params.deck
    deck = (Node("deck", np.full(n, d.mass_kg), position="deck"),
            Link("bearing", np.full(n, d.bearing_stiffness_n_m),
                 np.full(n, d.bearing_damping_n_s_m), spring=d, section="deck"))
    if above == "node":
        return (Link("deck_bed", np.full(n, d.bed_stiffness_n_m),
                     np.full(n, d.bed_damping_n_s_m)), *deck)
    return deck


LAYER = LayerSpec(
    kind="deck", top="adapt", bottom="link", interface=False, base=True, build=_build,
    sections={"deck": DeckParams},
    ranges={"deck.mass_kg": ls.MASS,
            **{f"deck.{p}_stiffness_n_m": ls.STIFFNESS for p in ("bed", "bearing")},
            **{f"deck.{p}_damping_n_s_m": ls.DAMPING for p in ("bed", "bearing")},
            **ls.spring_ranges("deck")},
    validate=ls.check_spring("deck"),
    calibration=(
        CalibrationKey("deck.bed_stiffness_n_m", stage=1, bounds=(3e7, 1e9), default=_bed_used,
                       unused=_bed_unused),
        CalibrationKey("deck.bed_damping_n_s_m", stage=1, bounds=(3e3, 1e5), default=_bed_used,
                       unused=_bed_unused),
        CalibrationKey("deck.bearing_stiffness_n_m", stage=1, bounds=(3e7, 1e9)),
        CalibrationKey("deck.bearing_damping_n_s_m", stage=1, bounds=(3e3, 1e5)),
        *ls.spring_keys("deck", 1),
    ),
    site_factors=(SiteFactor("deck_bed_stiffness", target="deck.bed_stiffness_n_m",
                             default=_bed_used),
                  SiteFactor("deck_bearing_stiffness", target="deck.bearing_stiffness_n_m")),
    order=70)
