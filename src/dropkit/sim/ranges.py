"""The accepted range of every numeric simulator parameter (checked before anything runs).

One table, :data:`RANGES`, keyed ``section.field`` like the parameter files; every float and
integer field of :class:`dropkit.sim.params.TrackParams` has an entry (asserted in the tests),
tuples are checked item by item, and absent optionals (None) are not checked.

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
from dataclasses import dataclass
from typing import Any

from dropkit.errors import ModelError


@dataclass(frozen=True)
class Range:
    """Accepted values ``lo <= x <= hi`` (``lo < x`` when ``lo_open``), in ``unit``."""

    lo: float
    hi: float
    unit: str = ""
    lo_open: bool = False
    hi_open: bool = False

    def __contains__(self, x: float) -> bool:
        above = x > self.lo if self.lo_open else x >= self.lo
        below = x < self.hi if self.hi_open else x <= self.hi
        return bool(above and below)

    def __str__(self) -> str:
        lo, hi = f"{self.lo:g}", f"{self.hi:g}"
        unit = f" {self.unit}" if self.unit else ""
        return f"{'(' if self.lo_open else '['}{lo}, {hi}{')' if self.hi_open else ']'}{unit}"


def _pos(hi: float, unit: str) -> Range:
    return Range(0.0, hi, unit, lo_open=True)


#: stiffness of a spring, N/m: from "absent" (1e-3) to "rigid" (module docstring)
STIFFNESS = Range(1e-3, 1e18, "N/m")
#: viscous damping, N s/m
DAMPING = Range(0.0, 1e12, "N s/m")
#: a lumped mass, kg
MASS = Range(1e-6, 1e8, "kg")
#: Young's modulus, Pa
MODULUS = Range(1e3, 1e20, "Pa")
#: Poisson's ratio (thermodynamic bounds of an isotropic solid)
POISSON = Range(-1.0, 0.5, "", lo_open=True, hi_open=True)
#: a length of the track's geometry, m
LENGTH = Range(1e-3, 1e3, "m")
#: a per-support factor or a coefficient of variation of one
FACTOR = Range(0.0, 1e3, "", lo_open=True)
SCATTER = Range(0.0, 2.0)

#: ``section.field`` → accepted range (module docstring)
RANGES: dict[str, Range] = {
    "rail.E_pa": MODULUS,
    "rail.I_m4": _pos(1.0, "m^4"),
    "rail.mass_kg_m": Range(1e-3, 1e5, "kg/m"),
    "rail.area_m2": _pos(1.0, "m^2"),
    "rail.poisson": POISSON,
    "rail.shear_coefficient": _pos(1.0, ""),
    "rail.length_m": Range(0.1, 1e3, "m"),
    "rail.element_length_m": LENGTH,
    "supports.spacing_m": LENGTH,
    "supports.first_m": Range(0.0, 1e3, "m"),
    **{f"{s}.stiffness_n_m": STIFFNESS for s in ("pad", "shear", "subgrade", "usp")},
    **{f"{s}.damping_n_s_m": DAMPING for s in ("pad", "shear", "subgrade", "usp")},
    "sleeper.mass_kg": MASS,
    "ballast.density_kg_m3": Range(1.0, 1e5, "kg/m^3"),
    "ballast.modulus_pa": MODULUS,
    "ballast.height_m": LENGTH,
    "ballast.effective_length_m": LENGTH,
    "ballast.base_width_m": LENGTH,
    "ballast.angle_deg": Range(0.0, 90.0, "deg", lo_open=True, hi_open=True),
    "ballast.damping_n_s_m": DAMPING,
    "ballast.mass_kg": MASS,
    "ballast.stiffness_n_m": STIFFNESS,
    "mat.bedding_modulus_n_m3": Range(1.0, 1e20, "N/m^3"),
    "mat.damping_n_s_m": DAMPING,
    "mat.interface_mass_kg": MASS,
    "mat.stiffness_n_m": STIFFNESS,
    "mat.area_m2": Range(1e-6, 1e2, "m^2"),
    "mat.loss_factor": Range(0.0, 10.0),
    "mat.loss_factor_freq_hz": Range(1e-3, 1e5, "Hz"),
    "usp.interface_mass_kg": MASS,
    "deck.mass_kg": MASS,
    "deck.bed_stiffness_n_m": STIFFNESS,
    "deck.bed_damping_n_s_m": DAMPING,
    "deck.bearing_stiffness_n_m": STIFFNESS,
    "deck.bearing_damping_n_s_m": DAMPING,
    # the wheel's mass is bounded by the contact step it needs (dropkit.sim.drop), not here
    "wheel.mass_kg": Range(1e-6, 1e6, "kg"),
    "wheel.radius_m": LENGTH,
    "wheel.E_pa": MODULUS,
    "wheel.poisson": POISSON,
    "drop.height_m": _pos(10.0, "m"),
    "drop.position_m": Range(0.0, 1e3, "m", lo_open=True),
    "drop.gravity_m_s2": _pos(100.0, "m/s^2"),
    **{f"site.{s}_stiffness_scatter": SCATTER for s in ("pad", "ballast", "subgrade", "mat")},
    **{f"site.{s}_stiffness_factor": FACTOR for s in ("pad", "ballast", "subgrade", "mat")},
    # numpy's SeedSequence takes a non-negative integer
    "site.seed": Range(0, 2**63 - 1),
}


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
