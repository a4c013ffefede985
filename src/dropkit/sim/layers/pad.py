"""Layer ``pad``: the rail pad / fastening, a spring-damper between the rail point above the
support and the sleeper (Hou et al. Sec. 2.2.3, Table 1: ``[pad]``). Calibrated in stage 1:
stiffness 4e7–2e8 N/m, damping 1e4–1e5 N s/m (dropkit choice after Table 1 of Hou et al. and
typical track values)."""

from __future__ import annotations

from typing import Any

from dropkit.layer_spec import (
    DAMPING,
    STIFFNESS,
    CalibrationKey,
    Item,
    LayerSpec,
    Link,
    SpringDamper,
)


def _build(params: Any, sup: Any, above: str) -> tuple[Item, ...]:
    return (Link("pad", sup.pad_k_n_m, sup.pad_c_n_s_m),)


LAYER = LayerSpec(
    kind="pad", top="link", bottom="link", interface=False, base=False, build=_build,
    sections={"pad": SpringDamper},
    ranges={"pad.stiffness_n_m": STIFFNESS, "pad.damping_n_s_m": DAMPING},
    calibration=(CalibrationKey("pad.stiffness_n_m", stage=1, bounds=(4e7, 2e8)),
                 CalibrationKey("pad.damping_n_s_m", stage=1, bounds=(1e4, 1e5))),
    order=10)
