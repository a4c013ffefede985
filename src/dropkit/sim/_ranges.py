"""The accepted range of every numeric simulator parameter (checked before anything runs).

One table, :data:`RANGES`, keyed ``section.field`` like the parameter files: the ranges of the
core sections here (rail, supports, wheel, drop, site) and those each layer declares with its
parameters (:attr:`dropkit.sim.layers.LayerSpec.ranges`). Every float and integer field of
:class:`dropkit.sim.params.TrackParams` has an entry (asserted in the tests and, for a layer, at
its registration), tuples are checked item by item, and absent optionals (None) are not checked.

The ranges are dropkit choices, wide on purpose: they admit every real track and the limits the
analytical checks use (a rail of E = 1e18 Pa as rigid, a shear spring of 1e-3 N/m as absent),
and refuse what is negative, zero where the model divides by it, or so large that the reduced
matrices lose all their digits in double precision (a stiffness of 1e300 N/m overflows them:
RuntimeWarnings, then a nan step compliance or a singular Krylov shift). A stiffness up to
1e18 N/m against the rail's local ≈ 1e8 N/m is ten decades of rigidity and still leaves six
digits of the 16.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from dropkit.errors import ModelError
from dropkit.layer_spec import (
    DAMPING,
    FACTOR,
    LENGTH,
    MASS,
    MODULUS,
    POISSON,
    SCATTER,
    STIFFNESS,
    CalibrationKey,
    Range,
    positive,
)
from dropkit.sim.layers import registry

__all__ = ["CORE_CALIBRATION", "DAMPING", "FACTOR", "LENGTH", "MASS", "MODULUS", "POISSON",
           "RANGES", "SCATTER", "STIFFNESS", "Range", "check_ranges"]

#: the core sections' ranges (the layers' are theirs)
_CORE: dict[str, Range] = {
    "rail.E_pa": MODULUS,
    "rail.I_m4": positive(1.0, "m^4"),
    "rail.mass_kg_m": Range(1e-3, 1e5, "kg/m"),
    "rail.area_m2": positive(1.0, "m^2"),
    "rail.poisson": POISSON,
    "rail.shear_coefficient": positive(1.0, ""),
    "rail.length_m": Range(0.1, 1e3, "m"),
    "rail.element_length_m": LENGTH,
    "rail.damping_n_s_m2": Range(0.0, 1e9, "N s/m^2"),
    "rail.loss_factor": Range(0.0, 10.0, ""),
    "rail.loss_factor_freq_hz": positive(1e5, "Hz"),
    "rail.rotary_inertia_kg_m2_m": positive(1e3, "kg m^2/m"),
    "rail.absorber_length_m": Range(0.0, 1e3, "m", lo_open=True),
    "rail.absorber_damping_n_s_m2": Range(0.0, 1e9, "N s/m^2"),
    "supports.spacing_m": LENGTH,
    "supports.first_m": Range(0.0, 1e3, "m"),
    "supports.count": Range(1, 100_000),
    # the wheel's mass is bounded by the contact step it needs (dropkit.sim.drop), not here
    "wheel.mass_kg": Range(1e-6, 1e6, "kg"),
    "wheel.radius_m": LENGTH,
    "wheel.E_pa": MODULUS,
    "wheel.poisson": POISSON,
    "drop.height_m": positive(10.0, "m"),
    "drop.position_m": Range(0.0, 1e3, "m", lo_open=True),
    "drop.gravity_m_s2": positive(100.0, "m/s^2"),
    **{f"site.{s}_stiffness_scatter": SCATTER for s in ("pad", "ballast", "subgrade", "mat")},
    **{f"site.{s}_stiffness_factor": FACTOR for s in ("pad", "ballast", "subgrade", "mat")},
    # numpy's SeedSequence takes a non-negative integer
    "site.seed": Range(0, 2**63 - 1),
}



def _rail_loss_unused(values: Mapping[str, Any], layers: Any = ()) -> str | None:
    if values.get("rail.loss_factor_freq_hz") is None:
        return ("rail.loss_factor acts in a drop with rail.loss_factor_freq_hz only (the "
                "frequency its stiffness-proportional damping is matched at); set it")
    return None


#: calibration keys of the core sections (each layer declares its own,
#: :attr:`dropkit.sim.layers.LayerSpec.calibration`): the rail's damping and rotary inertia,
#: fitted in stage 1 (the rail is the same in both sections) when asked for, never by default.
#: Bounds (dropkit choice): viscous rail damping 1e2–1e4 N s/m² (Rolland's UIC60: 1e3), loss
#: factor 0.002–0.05 (rails ≈ 0.01–0.02), ρI 0.1–0.5 kg m²/m (UIC60: 0.239)
CORE_CALIBRATION: tuple[CalibrationKey, ...] = (
    CalibrationKey("rail.damping_n_s_m2", stage=1, bounds=(1e2, 1e4), default=False),
    CalibrationKey("rail.loss_factor", stage=1, bounds=(2e-3, 5e-2), default=False,
                   unused=_rail_loss_unused),
    CalibrationKey("rail.rotary_inertia_kg_m2_m", stage=1, bounds=(0.1, 0.5), default=False),
)

#: ``section.field`` → accepted range (module docstring)
RANGES: dict[str, Range] = {**_CORE, **{key: rng for spec in registry().values()
                                        for key, rng in spec.ranges.items()}}


def check_ranges(table: Mapping[str, Mapping[str, Any]]) -> None:
    """Raise :class:`ModelError` on the first value of ``table`` (``TrackParams.to_dict()``)
    outside :data:`RANGES`, naming the key, the value and the range."""
    for section, fields in table.items():
        for name, value in fields.items():
            key = f"{section}.{name}"
            rng = RANGES.get(key)
            if rng is None or value is None:
                continue
            for x in value if isinstance(value, list | tuple) else (value,):
                if not (math.isfinite(x) and x in rng):
                    raise ModelError(f"parameter {key}: must be in {rng}, got {x!r}")
