"""Hertz wheel–rail contact (Hou et al. eq. 15–16) and its closed-form rigid impact.

The paper writes the contact force as

    F = (2/3) E √R δ^(3/2)   for δ > 0 (compression),   F = 0 otherwise      (eq. 15)

with the "elastic modulus"

    E = 2 E_w E_r / ((1 − ν_w²) E_r + (1 − ν_r²) E_w)                        (eq. 16)

What this is, checked against Hertz theory
------------------------------------------
Hertz's solution for a sphere of radius R pressed onto a half-space (or two bodies with
relative curvature radius R) is F = (4/3) E* √R δ^(3/2), with the *contact modulus*
1/E* = (1 − ν_w²)/E_w + (1 − ν_r²)/E_r (Johnson, *Contact Mechanics*, 1985, eq. 4.22–4.23).
Eq. (16) is exactly **twice** E*:  E_16 = 2 E_w E_r / ((1 − ν_w²) E_r + (1 − ν_r²) E_w) = 2 E*.
Hence (2/3) E_16 √R = (4/3) E* √R: the paper's 2/3 factor with its doubled modulus is the
ordinary Hertz law for a sphere of radius R on a flat, not a different law. For equal materials
E_16 = E/(1 − ν²). This module implements eq. (15)–(16) literally; the equivalence is asserted in
the tests (``hertz_constant`` = (4/3) E* √R). With E = 2.059e11 Pa, ν = 0.3, R = 0.43 m the
constant is k_H = 9.891e10 N/m^1.5.

Limits (as in the paper): R is the wheel radius only (the rail-head transverse radius is not in
the model), so k_H is that of a sphere on a flat rather than the usual elliptical wheel–rail
contact constant (≈ 9–11e10 N/m^1.5 for a 0.43 m wheel on a UIC60 head — similar magnitude).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import gamma

from dropkit.errors import ModelError

#: ∫₀¹ dx / √(1 − x^(5/2)) = √π Γ(7/5) / Γ(9/10): the shape integral of a Hertz impact
#: (Johnson 1985, §11.4); t_c = 2 · HERTZ_TIME_INTEGRAL · δ_max / v.
HERTZ_TIME_INTEGRAL = math.sqrt(math.pi) * gamma(1.4) / gamma(0.9)


def contact_modulus_eq16(
    e_wheel_pa: float, nu_wheel: float, e_rail_pa: float, nu_rail: float
) -> float:
    """The modulus of Hou et al. eq. (16), Pa (= 2 E* of Hertz theory).

    Parameters
    ----------
    e_wheel_pa, e_rail_pa : float
        Young's moduli of wheel and rail, Pa.
    nu_wheel, nu_rail : float
        Poisson's ratios (-).
    """
    for name, e in (("wheel", e_wheel_pa), ("rail", e_rail_pa)):
        if not (e > 0 and math.isfinite(e)):
            raise ModelError(f"Hertz contact: Young's modulus of the {name} must be > 0, got {e}")
    for name, nu in (("wheel", nu_wheel), ("rail", nu_rail)):
        if not (-1.0 < nu < 0.5):
            raise ModelError(f"Hertz contact: Poisson's ratio of the {name} must be in (-1, 0.5)")
    return 2.0 * e_wheel_pa * e_rail_pa / (
        (1.0 - nu_wheel**2) * e_rail_pa + (1.0 - nu_rail**2) * e_wheel_pa
    )


def hertz_constant(radius_m: float, modulus_eq16_pa: float) -> float:
    """Contact constant k_H of F = k_H δ^1.5 (Hou et al. eq. 15), N/m^1.5: (2/3) E √R."""
    if not (radius_m > 0 and math.isfinite(radius_m)):
        raise ModelError(f"Hertz contact: radius must be > 0 m, got {radius_m}")
    return (2.0 / 3.0) * modulus_eq16_pa * math.sqrt(radius_m)


@dataclass(frozen=True)
class HertzContact:
    """Hertzian wheel–rail spring F = k_H δ₊^1.5, no tension (Hou et al. eq. 15).

    Parameters
    ----------
    k_n_m15 : float
        Contact constant k_H, N/m^1.5.

    Notes
    -----
    δ (m) is the compression: wheel displacement minus rail displacement at the contact point,
    both positive downwards, so δ > 0 means the bodies overlap and push apart.
    """

    k_n_m15: float

    def __post_init__(self) -> None:
        if not (self.k_n_m15 > 0 and math.isfinite(self.k_n_m15)):
            raise ModelError(f"Hertz contact constant must be > 0, got {self.k_n_m15}")

    @classmethod
    def from_materials(
        cls,
        *,
        radius_m: float,
        e_wheel_pa: float,
        nu_wheel: float,
        e_rail_pa: float,
        nu_rail: float,
    ) -> HertzContact:
        """Contact of eq. (15) with the modulus of eq. (16)."""
        e16 = contact_modulus_eq16(e_wheel_pa, nu_wheel, e_rail_pa, nu_rail)
        return cls(hertz_constant(radius_m, e16))

    def force(self, delta_m: float | np.ndarray) -> float | np.ndarray:
        """Contact force F(δ), N (zero for δ <= 0: no tension)."""
        d = np.maximum(delta_m, 0.0)
        return self.k_n_m15 * d * np.sqrt(d)

    def stiffness(self, delta_m: float | np.ndarray) -> float | np.ndarray:
        """Tangent stiffness dF/dδ = 1.5 k_H √δ₊, N/m."""
        return 1.5 * self.k_n_m15 * np.sqrt(np.maximum(delta_m, 0.0))

    def compression(self, force_n: float | np.ndarray) -> float | np.ndarray:
        """Inverse law δ(F) = (F / k_H)^(2/3), m, for F >= 0."""
        return (np.maximum(force_n, 0.0) / self.k_n_m15) ** (2.0 / 3.0)


@dataclass(frozen=True)
class RigidImpact:
    """Closed-form impact of a rigid mass on a rigid-backed Hertz spring (no gravity).

    Attributes
    ----------
    max_compression_m : float
        δ_max = (5 m v² / (4 k_H))^(2/5), m (energy: ½ m v² = (2/5) k_H δ_max^(5/2)).
    peak_force_n : float
        k_H δ_max^(3/2), N.
    contact_time_s : float
        t_c = 2 I δ_max / v = 2.943 δ_max / v = 3.218 (m² / (k_H² v))^(1/5), s, with
        I = √π Γ(7/5)/Γ(9/10) = 1.4716 (Johnson 1985, §11.4).
    """

    max_compression_m: float
    peak_force_n: float
    contact_time_s: float


def rigid_impact(contact: HertzContact, *, mass_kg: float, speed_m_s: float) -> RigidImpact:
    """Hertz's closed-form impact of a rigid mass ``mass_kg`` (kg) at ``speed_m_s`` (m/s).

    Note the coefficient: in terms of m, k_H and v the contact time is
    3.218 (m²/(k_H² v))^(1/5); the familiar 2.94 multiplies δ_max / v instead.
    """
    if not (mass_kg > 0 and speed_m_s > 0):
        raise ModelError("rigid_impact: mass and speed must be > 0")
    k = contact.k_n_m15
    d_max = (5.0 * mass_kg * speed_m_s**2 / (4.0 * k)) ** 0.4
    return RigidImpact(
        max_compression_m=d_max,
        peak_force_n=k * d_max**1.5,
        contact_time_s=float(2.0 * HERTZ_TIME_INTEGRAL * d_max / speed_m_s),
    )


def linearised_frequency_rad_s(contact: HertzContact, *, mass_kg: float,
                               speed_m_s: float) -> float:
    """The Hertz contact's own linearised angular frequency ω_c = √(k_lin / m), rad/s.

    k_lin = dF/dδ = 1.5 k_H √δ_max is the tangent stiffness at the compression δ_max of the
    rigid impact of ``mass_kg`` at ``speed_m_s`` (:func:`rigid_impact`: the stiffest the contact
    gets when the rail does not yield, so an upper bound for a drop onto a track). The rigid
    impact lasts t_c = 2 I δ_max / v (:class:`RigidImpact`) with δ_max^(5/2) = 5 m v²/(4 k_H), so
    t_c ω_c = I √7.5 ≈ 4.03 for any m, v and k_H: a step h with h ω_c <= 0.1 puts >= 40 steps
    into the contact.
    """
    d_max = rigid_impact(contact, mass_kg=mass_kg, speed_m_s=speed_m_s).max_compression_m
    return math.sqrt(1.5 * contact.k_n_m15 * math.sqrt(d_max) / mass_kg)
