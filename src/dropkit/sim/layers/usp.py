"""Layer ``usp``: an under-sleeper pad, a spring-damper between the sleeper and the ballast
(``[usp]``). It sits in series with the ballast stiffness; the node between them carries
``usp.interface_mass_kg`` (dropkit choice, as for the mat). Not calibrated by default (no
method range; ``calibrate --fit usp.stiffness_n_m`` fits it in stage 1), but for the keys of
a viscoelastic model (:func:`dropkit.layer_spec.spring_keys`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dropkit import layer_spec as ls
from dropkit.layer_spec import Item, LayerSpec, Link
from dropkit.viscoelastic import SpringModel


@dataclass(frozen=True)
class UspParams(SpringModel):
    """Under-sleeper pad between the sleeper and the ballast (layer ``usp``).

    It acts in series with the ballast stiffness; the node between them carries
    ``interface_mass_kg`` (dropkit choice, as for the mat: a small mass keeps M positive
    definite for the modal solvers). Defaults: a medium-stiff pad, illustrative only (not from
    Hou et al.): 0.10 N/mm³ bedding modulus on a 0.95 m × 0.273 m half-sleeper base ≈ 2.6e7
    N/m, loss factor ≈ 0.2 at 20 Hz. The damping model:
    :class:`dropkit.viscoelastic.SpringModel` (Kelvin–Voigt by default).
    """

    stiffness_n_m: float = 2.6e7
    damping_n_s_m: float = 4.1e4
    interface_mass_kg: float = 1.0


def _build(params: Any, sup: Any, above: str) -> tuple[Item, ...]:
    n = len(sup.x_m)
    u = params.usp
    return (Link("usp", np.full(n, u.stiffness_n_m), np.full(n, u.damping_n_s_m),
                 interface_mass_kg=u.interface_mass_kg, spring=u, section="usp"),)


LAYER = LayerSpec(
    kind="usp", top="link", bottom="link", interface=True, base=False, build=_build,
    sections={"usp": UspParams},
    ranges={"usp.stiffness_n_m": ls.STIFFNESS, "usp.damping_n_s_m": ls.DAMPING,
            "usp.interface_mass_kg": ls.MASS, **ls.spring_ranges("usp")},
    validate=ls.check_spring("usp"),
    calibration=ls.spring_keys("usp", 1),
    order=60)
