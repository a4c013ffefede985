"""Layer ``mat``: the under-ballast mat, a spring-damper under the ballast mass (``[mat]``):
bedding modulus × area (default the bounded area, :func:`dropkit.sim.ballast.mat_area_m2`),
damping in N s/m or from a loss factor (:func:`dropkit.sim.ballast.mat_damping_n_s_m`). On a
spring base (``subgrade``) the node between mat and base carries ``mat.interface_mass_kg``
(``mat.node = "mass"``) or nothing (``"massless"``: exact series connection).

Calibrated in stage 2 (the treated section): the bedding modulus (0.01–0.15 N/mm³), or the
stiffness when stated (that range times the mat area); the damping as the parameter set states
it: the loss factor (0.05–0.35) when ``mat.loss_factor`` is given, else N s/m (3e3–1e5).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from dropkit.layer_spec import (
    DAMPING,
    MASS,
    STIFFNESS,
    CalibrationKey,
    Item,
    LayerSpec,
    Link,
    Range,
    check,
)
from dropkit.sim.ballast import mat_area_m2

#: the method's bedding-modulus range, N/m³ (module docstring)
BEDDING_BOUNDS_N_M3 = (1e7, 1.5e8)


@dataclass(frozen=True)
class MatParams:
    """Under-ballast mat between the ballast mass and the base (layer ``mat``).

    Stiffness: ``stiffness_n_m`` when given, else bedding modulus × ``area_m2``; ``area_m2``
    absent means the bounded area, sleeper spacing × pyramid base width (the mat under one
    support cannot be longer than the spacing; :func:`dropkit.sim.ballast.bounded_mat_area_m2`).
    Damping: ``loss_factor`` η at ``loss_factor_freq_hz`` f when given (c = η k / (2π f), the
    viscous damper with that loss factor at f), else ``damping_n_s_m``.
    """

    bedding_modulus_n_m3: float
    damping_n_s_m: float
    node: str = "mass"
    interface_mass_kg: float = 1.0
    stiffness_n_m: float | None = None
    area_m2: float | None = None
    loss_factor: float | None = None
    loss_factor_freq_hz: float | None = None

    def validate(self) -> None:
        """The checks beyond the ranges: the node kind, the loss factor's frequency."""
        check("mat.node", self.node in ("mass", "massless"),
              f"{self.node!r} is not 'mass' or 'massless'")
        check("mat.loss_factor_freq_hz",
              self.loss_factor is None or self.loss_factor_freq_hz is not None,
              "must be given with mat.loss_factor (the frequency the loss factor holds at)")


def _validate(params: Any) -> None:
    mat_area_m2(params.mat, params.ballast, spacing_m=params.supports.spacing_m)  # <= bounded


def _stiffness_given(values: Mapping[str, Any], layers: Sequence[str] = ()) -> bool:
    return bool(values.get("mat.stiffness_n_m"))


def _loss_factor_given(values: Mapping[str, Any], layers: Sequence[str] = ()) -> bool:
    return values.get("mat.loss_factor") is not None


def _stiffness_bounds(params: Any) -> tuple[float, float]:
    area = mat_area_m2(params.mat, params.ballast, spacing_m=params.supports.spacing_m)
    return BEDDING_BOUNDS_N_M3[0] * area, BEDDING_BOUNDS_N_M3[1] * area


def _bedding_unused(values: Mapping[str, Any], layers: Sequence[str]) -> str | None:
    return ("the mat stiffness is given (mat.stiffness_n_m); fit mat.stiffness_n_m instead"
            if _stiffness_given(values) else None)


def _damping_unused(values: Mapping[str, Any], layers: Sequence[str]) -> str | None:
    return ("the mat damping is given as a loss factor (mat.loss_factor); fit mat.loss_factor "
            "instead" if _loss_factor_given(values) else None)


def _loss_factor_unused(values: Mapping[str, Any], layers: Sequence[str]) -> str | None:
    return None if _loss_factor_given(values) else (
        "the parameter set gives the mat damping in N s/m (fit mat.damping_n_s_m, or set "
        "mat.loss_factor and mat.loss_factor_freq_hz in the parameter file)")


def _build(params: Any, sup: Any, above: str) -> tuple[Item, ...]:
    m = params.mat
    return (Link("mat", sup.mat_k_n_m, sup.mat_c_n_s_m,
                 interface_mass_kg=m.interface_mass_kg if m.node == "mass" else 0.0),)


LAYER = LayerSpec(
    kind="mat", top="link", bottom="link", interface=True, base=False, build=_build,
    sections={"mat": MatParams},
    ranges={
        "mat.bedding_modulus_n_m3": Range(1.0, 1e20, "N/m^3"),
        "mat.damping_n_s_m": DAMPING,
        "mat.interface_mass_kg": MASS,
        "mat.stiffness_n_m": STIFFNESS,
        "mat.area_m2": Range(1e-6, 1e2, "m^2"),
        "mat.loss_factor": Range(0.0, 10.0),
        "mat.loss_factor_freq_hz": Range(1e-3, 1e5, "Hz"),
    },
    validate=_validate,
    calibration=(
        CalibrationKey("mat.bedding_modulus_n_m3", stage=2, bounds=BEDDING_BOUNDS_N_M3,
                       default=lambda v, _: not _stiffness_given(v), unused=_bedding_unused),
        CalibrationKey("mat.stiffness_n_m", stage=2, bounds=_stiffness_bounds,
                       default=_stiffness_given),
        CalibrationKey("mat.damping_n_s_m", stage=2, bounds=(3e3, 1e5),
                       default=lambda v, _: not _loss_factor_given(v), unused=_damping_unused),
        CalibrationKey("mat.loss_factor", stage=2, bounds=(0.05, 0.35),
                       default=_loss_factor_given, unused=_loss_factor_unused),
    ),
    order=50)
