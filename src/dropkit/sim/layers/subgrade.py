"""Base ``subgrade``: a spring-damper from the layer above to the fixed ground (Hou et al.
Table 1: ``[subgrade]``). Its force is the base force. Calibrated in stage 1 (stiffness 3e7–3e8
N/m, damping 3e3–1e5 N s/m) and by a site factor on its stiffness in stage 2."""

from __future__ import annotations

from typing import Any

from dropkit.layer_spec import (
    DAMPING,
    STIFFNESS,
    CalibrationKey,
    Item,
    LayerSpec,
    Link,
    SiteFactor,
    SpringDamper,
)


def _build(params: Any, sup: Any, above: str) -> tuple[Item, ...]:
    return (Link("subgrade", sup.subgrade_k_n_m, sup.subgrade_c_n_s_m),)


LAYER = LayerSpec(
    kind="subgrade", top="link", bottom="link", interface=False, base=True, build=_build,
    sections={"subgrade": SpringDamper},
    ranges={"subgrade.stiffness_n_m": STIFFNESS, "subgrade.damping_n_s_m": DAMPING},
    calibration=(CalibrationKey("subgrade.stiffness_n_m", stage=1, bounds=(3e7, 3e8)),
                 CalibrationKey("subgrade.damping_n_s_m", stage=1, bounds=(3e3, 1e5))),
    site_factors=(SiteFactor("subgrade_stiffness", target="subgrade.stiffness_n_m"),),
    order=40)
