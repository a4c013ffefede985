"""Layer ``ballast``: Zhai's pyramid (:mod:`dropkit.sim._ballast`) — the ballast stiffness from
the layer above to the vibrating ballast mass, and the shear spring-dampers between the ballast
masses of neighbouring supports (Zhai et al. 2004; Hou et al. Table 1: ``[ballast]``,
``[shear]``); recorded at position ``ballast``.

Calibrated in stage 1: the modulus (3e7–4e8 Pa), or the stiffness when the parameter set states
one (the same range mapped through the parameter set's pyramid, K_b ∝ E_b); in stage 2 a site
factor on the acting one. The shear stays tied to the parameter set (a drop excites it too weakly
to separate it from the ballast stiffness).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from dropkit import layer_spec as ls
from dropkit.layer_spec import CalibrationKey, Item, LayerSpec, Link, Node, Range, SiteFactor
from dropkit.sim._ballast import pyramid
from dropkit.viscoelastic import SpringModel

#: ``ballast.pyramid`` values (dropkit.sim._ballast)
PYRAMIDS = ("auto", "isolated", "overlap")
#: the method's modulus range, Pa (module docstring)
MODULUS_BOUNDS_PA = (3e7, 4e8)


@dataclass(frozen=True)
class BallastParams(SpringModel):
    """Ballast under one half-sleeper: Zhai's pyramid inputs, or mass / stiffness given directly.

    ``mass_kg`` / ``stiffness_n_m`` = None means: from the pyramid (:mod:`dropkit.sim._ballast`).
    The ballast spring's damping model: :class:`dropkit.viscoelastic.SpringModel` (Kelvin–Voigt
    by default; the pyramid's stiffness is the static one).
    """

    density_kg_m3: float
    modulus_pa: float
    height_m: float
    effective_length_m: float
    base_width_m: float
    angle_deg: float
    damping_n_s_m: float
    mass_kg: float | None = None
    stiffness_n_m: float | None = None
    #: "auto": chosen from the geometry (overlap when h_b > h₀, dropkit.sim._ballast);
    #: "isolated": the pyramid formulas without overlap of neighbouring pyramids;
    #: "overlap": Zhai et al. (2004)'s case with overlapping neighbours
    pyramid: str = "auto"

    def validate(self) -> None:
        """The checks beyond the ranges: the pyramid's name."""
        ls.check("ballast.pyramid", self.pyramid in PYRAMIDS,
              f"{self.pyramid!r} is not one of {', '.join(PYRAMIDS)}")


def stiffness_given(values: Mapping[str, Any], layers: Sequence[str] = ()) -> bool:
    """Does the parameter set state the ballast stiffness (so the modulus does not act)?"""
    return bool(values.get("ballast.stiffness_n_m"))


def acting_key(values: Mapping[str, Any]) -> str:
    """The ballast stiffness key that acts: the explicit stiffness if it is set."""
    return "ballast.stiffness_n_m" if stiffness_given(values) else "ballast.modulus_pa"


def _stiffness_bounds(params: Any) -> tuple[float, float]:
    k_per_pa = pyramid(replace(params.ballast, modulus_pa=1.0),
                       spacing_m=params.supports.spacing_m).stiffness_n_m
    return MODULUS_BOUNDS_PA[0] * k_per_pa, MODULUS_BOUNDS_PA[1] * k_per_pa


def _modulus_unused(values: Mapping[str, Any], layers: Sequence[str]) -> str | None:
    if stiffness_given(values):
        return ("the ballast stiffness is given (ballast.stiffness_n_m); "
                "fit ballast.stiffness_n_m instead")
    return None


def _build(params: Any, sup: Any, above: str) -> tuple[Item, ...]:
    return (Link("ballast", sup.ballast_k_n_m, sup.ballast_c_n_s_m, spring=params.ballast,
                 section="ballast"),
            Node("ballast", sup.ballast_mass_kg, position="ballast",
                 shear_k_n_m=sup.shear_k_n_m, shear_c_n_s_m=sup.shear_c_n_s_m))


LAYER = LayerSpec(
    kind="ballast", top="link", bottom="node", interface=False, base=False, build=_build,
    sections={"ballast": BallastParams, "shear": ls.SpringDamper},
    ranges={
        "ballast.density_kg_m3": Range(1.0, 1e5, "kg/m^3"),
        "ballast.modulus_pa": ls.MODULUS,
        **{f"ballast.{k}": ls.LENGTH for k in ("height_m", "effective_length_m", "base_width_m")},
        "ballast.angle_deg": Range(0.0, 90.0, "deg", lo_open=True, hi_open=True),
        "ballast.damping_n_s_m": ls.DAMPING,
        "ballast.mass_kg": ls.MASS,
        "ballast.stiffness_n_m": ls.STIFFNESS,
        "shear.stiffness_n_m": ls.STIFFNESS,
        "shear.damping_n_s_m": ls.DAMPING,
        **ls.spring_ranges("ballast"),
    },
    validate=ls.check_spring("ballast"),
    calibration=(
        CalibrationKey("ballast.modulus_pa", stage=1, bounds=MODULUS_BOUNDS_PA,
                       default=lambda v, _: not stiffness_given(v), unused=_modulus_unused),
        CalibrationKey("ballast.stiffness_n_m", stage=1, bounds=_stiffness_bounds,
                       default=stiffness_given),
        *ls.spring_keys("ballast", 1),
    ),
    site_factors=(SiteFactor("ballast_stiffness", target=acting_key),),
    order=30)
