"""Layer ``mat``: the under-ballast mat, a spring-damper under the ballast mass (``[mat]``):
static bedding modulus × area (default the bounded area, :func:`dropkit.sim._ballast.mat_area_m2`),
damping in N s/m or from a loss factor (:func:`dropkit.sim._ballast.mat_damping_n_s_m`), or a
viscoelastic mat as EN 17282 / DIN 45673-1 data sheets state it (:mod:`dropkit.viscoelastic`:
``model = "sls"`` with ``stiffening_ratio``, ``at_hz``, ``loss_factor``; ``"maxwell"`` with
the sheet's points; ``"loss_factor"``). On a spring base (``subgrade``) the node between mat
and base carries ``mat.interface_mass_kg`` (``mat.node = "mass"``) or nothing
(``"massless"``: exact series connection).

Calibrated in stage 2 (the treated section): the bedding modulus (0.01–0.15 N/mm³), or the
stiffness when stated (that range times the mat area); the damping as the parameter set states
it: the loss factor (0.05–0.35) when ``mat.loss_factor`` is given, else N s/m (3e3–1e5); a
standard linear solid's stiffening ratio (:func:`dropkit.layer_spec.spring_keys`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from dropkit import layer_spec as ls
from dropkit.layer_spec import CalibrationKey, Item, LayerSpec, Link, Range
from dropkit.sim._ballast import mat_area_m2
from dropkit.viscoelastic import SpringModel

#: the method's bedding-modulus range, N/m³ (module docstring)
BEDDING_BOUNDS_N_M3 = (1e7, 1.5e8)


@dataclass(frozen=True)
class MatParams(SpringModel):
    """Under-ballast mat between the ballast mass and the base (layer ``mat``).

    Stiffness: ``stiffness_n_m`` when given, else bedding modulus × ``area_m2``; ``area_m2``
    absent means the bounded area, sleeper spacing × pyramid base width (the mat under one
    support cannot be longer than the spacing; :func:`dropkit.sim._ballast.bounded_mat_area_m2`).
    Damping (Kelvin–Voigt, ``model`` absent): ``loss_factor`` η at ``loss_factor_freq_hz`` f
    when given (c = η k / (2π f), the viscous damper with that loss factor at f), else
    ``damping_n_s_m``. Other models (:class:`dropkit.viscoelastic.SpringModel`): the stiffness
    is the static one, ``damping_n_s_m`` a parallel damper, ``loss_factor`` the model's.
    """

    bedding_modulus_n_m3: float
    damping_n_s_m: float
    node: str = "mass"
    interface_mass_kg: float = 1.0
    stiffness_n_m: float | None = None
    area_m2: float | None = None
    loss_factor_freq_hz: float | None = None

    def validate(self) -> None:
        """The checks beyond the ranges: the node kind, the loss factor's frequency."""
        ls.check("mat.node", self.node in ("mass", "massless"),
                 f"{self.node!r} is not 'mass' or 'massless'")
        kv = self.model == "kelvin_voigt"
        ls.check("mat.loss_factor_freq_hz", kv or self.loss_factor_freq_hz is None,
                 f"applies to mat.model = \"kelvin_voigt\" only (a viscous damper), here "
                 f"{self.model!r}; remove it (\"sls\" states the frequency as mat.at_hz)")
        ls.check("mat.loss_factor_freq_hz",
                 not kv or self.loss_factor is None or self.loss_factor_freq_hz is not None,
                 "must be given with mat.loss_factor (the frequency the loss factor holds at)")
        self.check_model("mat", viscous_loss_factor=True)


def _validate(params: Any) -> None:
    mat_area_m2(params.mat, params.ballast, spacing_m=params.supports.spacing_m)  # <= bounded


def _stiffness_given(values: Mapping[str, Any], layers: Sequence[str] = ()) -> bool:
    return bool(values.get("mat.stiffness_n_m"))


def _loss_factor_given(values: Mapping[str, Any], layers: Sequence[str] = ()) -> bool:
    return values.get("mat.loss_factor") is not None


def _viscous(values: Mapping[str, Any], layers: Sequence[str] = ()) -> bool:
    """Does ``mat.damping_n_s_m`` carry the mat's damping (no loss factor, Kelvin–Voigt)?"""
    return (not _loss_factor_given(values)
            and values.get("mat.model", "kelvin_voigt") == "kelvin_voigt")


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
                 interface_mass_kg=m.interface_mass_kg if m.node == "mass" else 0.0,
                 spring=m, section="mat"),)


LAYER = LayerSpec(
    kind="mat", top="link", bottom="link", interface=True, base=False, build=_build,
    sections={"mat": MatParams},
    ranges={
        "mat.bedding_modulus_n_m3": Range(1.0, 1e20, "N/m^3"),
        "mat.damping_n_s_m": ls.DAMPING,
        "mat.interface_mass_kg": ls.MASS,
        "mat.stiffness_n_m": ls.STIFFNESS,
        "mat.area_m2": Range(1e-6, 1e2, "m^2"),
        "mat.loss_factor_freq_hz": Range(1e-3, 1e5, "Hz"),
        **ls.spring_ranges("mat"),
    },
    validate=_validate,
    calibration=(
        CalibrationKey("mat.bedding_modulus_n_m3", stage=2, bounds=BEDDING_BOUNDS_N_M3,
                       default=lambda v, _: not _stiffness_given(v), unused=_bedding_unused),
        CalibrationKey("mat.stiffness_n_m", stage=2, bounds=_stiffness_bounds,
                       default=_stiffness_given),
        CalibrationKey("mat.damping_n_s_m", stage=2, bounds=(3e3, 1e5), default=_viscous,
                       unused=_damping_unused),
        CalibrationKey("mat.loss_factor", stage=2, bounds=(0.05, 0.35),
                       default=_loss_factor_given, unused=_loss_factor_unused),
        *ls.spring_keys("mat", 2, loss_factor=False),
    ),
    order=50)
