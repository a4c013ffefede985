"""Layer ``mat``: the under-ballast mat, a spring-damper under the ballast mass (``[mat]``):
bedding modulus × area (default the bounded area, :func:`dropkit.sim.ballast.mat_area_m2`),
damping in N s/m or from a loss factor (:func:`dropkit.sim.ballast.mat_damping_n_s_m`). On a
spring base (``subgrade``) the node between mat and base carries ``mat.interface_mass_kg``
(``mat.node = "mass"``) or nothing (``"massless"``: exact series connection)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from dropkit.sim.layers import Item, LayerType, Link

if TYPE_CHECKING:
    from dropkit.sim.params import TrackParams
    from dropkit.sim.track import SupportProperties


def _build(params: TrackParams, sup: SupportProperties, above: str) -> tuple[Item, ...]:
    m = params.mat
    return (Link("mat", sup.mat_k_n_m, sup.mat_c_n_s_m,
                 interface_mass_kg=m.interface_mass_kg if m.node == "mass" else 0.0),)


LAYER = LayerType(kind="mat", top="link", bottom="link", interface=True, base=False,
                  build=_build)
