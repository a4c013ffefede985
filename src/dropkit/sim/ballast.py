"""Ballast under one half-sleeper: Zhai's pyramid model, and the mat stiffness on its base.

The load under a half-sleeper of effective length ``l_e`` and base width ``l_b`` spreads through a
ballast layer of height ``h_b`` within a frustum of stress-distribution angle ``α`` (Zhai, Wang &
Lin 2004, eqs. (1)–(3), without the overlap of neighbouring pyramids; formulas as in dropkit
issue 4):

    M_b = ρ h_b [ l_e l_b + (l_e + l_b) h_b tan α + 4/3 h_b² tan² α ]
    K_b = 2 (l_e − l_b) tan α E_b / ln[ l_e (l_b + 2 h_b tan α) / (l_b (l_e + 2 h_b tan α)) ]

The ballast mat under the pyramid has stiffness = bedding modulus × base area
``(l_e + 2 h_b tan α)(l_b + 2 h_b tan α)`` (issue 4).

References
----------
W. Zhai, K. Wang, J. Lin, "Modelling and experiment of railway ballast vibrations",
J. Sound Vib. 270 (2004) 673–683.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dropkit.errors import ModelError
from dropkit.sim.params import BallastParams, MatParams


@dataclass(frozen=True)
class Pyramid:
    """Zhai pyramid quantities for one half-sleeper.

    Attributes
    ----------
    mass_kg : float
        Vibrating ballast mass M_b [kg].
    stiffness_n_m : float
        Ballast stiffness K_b [N/m].
    base_area_m2 : float
        Area of the pyramid base on the subgrade (or mat) [m²].
    """

    mass_kg: float
    stiffness_n_m: float
    base_area_m2: float


def pyramid(b: BallastParams) -> Pyramid:
    """Zhai's pyramid mass, stiffness and base area (Zhai et al. 2004; issue 4 formulas).

    Parameters
    ----------
    b : BallastParams
        ρ [kg/m³], E_b [Pa], h_b [m], l_e [m], l_b [m], α [deg].

    Returns
    -------
    Pyramid
        The computed values (``b.mass_kg`` / ``b.stiffness_n_m`` are not applied here; see
        :func:`ballast_mass_kg`, :func:`ballast_stiffness_n_m`).
    """
    t = math.tan(math.radians(b.angle_deg))
    h, le, lb = b.height_m, b.effective_length_m, b.base_width_m
    mass = b.density_kg_m3 * h * (le * lb + (le + lb) * h * t + 4.0 / 3.0 * h * h * t * t)
    if math.isclose(le, lb):
        # limit l_e -> l_b of the log formula: K_b = E_b l (l + 2 h tanα) / h  (L'Hôpital)
        stiff = b.modulus_pa * le * (le + 2.0 * h * t) / h
    else:
        ratio = le * (lb + 2.0 * h * t) / (lb * (le + 2.0 * h * t))
        stiff = 2.0 * (le - lb) * t * b.modulus_pa / math.log(ratio)
    area = (le + 2.0 * h * t) * (lb + 2.0 * h * t)
    if not (mass > 0 and stiff > 0):
        raise ModelError("ballast pyramid gives a non-positive mass or stiffness")
    return Pyramid(mass_kg=mass, stiffness_n_m=stiff, base_area_m2=area)


def ballast_mass_kg(b: BallastParams) -> float:
    """M_b [kg]: ``b.mass_kg`` when given, else Zhai's pyramid."""
    return b.mass_kg if b.mass_kg is not None else pyramid(b).mass_kg


def ballast_stiffness_n_m(b: BallastParams) -> float:
    """K_b [N/m]: ``b.stiffness_n_m`` when given, else Zhai's pyramid."""
    return b.stiffness_n_m if b.stiffness_n_m is not None else pyramid(b).stiffness_n_m


def mat_stiffness_n_m(m: MatParams, b: BallastParams) -> float:
    """Mat stiffness [N/m] per half-sleeper: ``m.stiffness_n_m`` when given, else bedding modulus
    [N/m³] × pyramid base area [m²] (issue 4)."""
    if m.stiffness_n_m is not None:
        return m.stiffness_n_m
    return m.bedding_modulus_n_m3 * pyramid(b).base_area_m2
