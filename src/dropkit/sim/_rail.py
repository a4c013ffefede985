"""Two-node beam element of the rail: Timoshenko (Friedman & Kosmatka 1993) or Euler–Bernoulli.

Degrees of freedom per element, in this order: ``w1, θ1, w2, θ2`` — vertical displacement [m]
(positive up) and cross-section rotation [rad] (θ = dw/dx for the Euler beam). The Timoshenko
element uses the interdependent (exact static) interpolation of Friedman & Kosmatka, with the
shear parameter

    φ = 12 E I / (κ G A L²),

its exact stiffness and its consistent mass, translational (ρA) plus rotary inertia (ρI; the
rail's ``rotary_inertia_kg_m2_m`` or (m/A)·I). With φ = 0 and no rotary inertia it is the
classical cubic-Hermite Euler–Bernoulli element.

Rail damping (:func:`rail_damping`): a viscous force per unit length c ẇ [N s/m²] gives the
element damping c/(ρA) · M_t (M_t the translational consistent mass: the same shape functions,
Rayleigh's dissipation function ½ ∫ c ẇ² dx); a loss factor η multiplies EI and κGA by (1 + iη),
i.e. the element stiffness by (1 + iη) (φ stays real), exact in the frequency domain. In the
time domain the loss factor becomes the causal stiffness-proportional damping β K_e with
β = η / (2π f_ref), whose loss factor ω β equals η at f_ref (dropkit choice, the same rule as
the mat's ``loss_factor``; it grows ∝ f above f_ref and falls below it).

References
----------
Z. Friedman, J. B. Kosmatka, "An improved two-node Timoshenko beam finite element",
Computers & Structures 47 (1993) 473–481, eqs. (19), (23)–(25).
J. S. Przemieniecki, *Theory of Matrix Structural Analysis*, McGraw-Hill 1968, Sec. 11.6.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dropkit.sim.params import RailParams


@dataclass(frozen=True)
class BeamElement:
    """Element matrices of one rail element (4 × 4, DOFs ``w1, θ1, w2, θ2``).

    Attributes
    ----------
    length_m : float
        Element length L [m].
    phi : float
        Shear parameter φ = 12EI/(κGAL²) (0 for the Euler beam).
    stiffness : ndarray
        K_e [N/m, N/rad, N m/rad].
    mass : ndarray
        Consistent M_e [kg, kg m, kg m²] (translational + rotary inertia).
    mass_translational : ndarray
        Its translational part M_t (ρA; the shape of a distributed viscous damping).
    """

    length_m: float
    phi: float
    stiffness: np.ndarray
    mass: np.ndarray
    mass_translational: np.ndarray


def shear_parameter(rail: RailParams, length_m: float) -> float:
    """φ = 12 E I / (κ G A L²) of an element of length ``length_m`` (0 for ``theory="euler"``)."""
    if rail.theory == "euler":
        return 0.0
    kga = rail.shear_coefficient * rail.G_pa * rail.area_m2
    return 12.0 * rail.E_pa * rail.I_m4 / (kga * length_m**2)


def beam_element(rail: RailParams, length_m: float) -> BeamElement:
    """Stiffness and consistent mass of one element (Friedman & Kosmatka 1993, eqs. 19, 23–25).

    Parameters
    ----------
    rail : RailParams
        E [Pa], I [m⁴], m = ρA [kg/m], A [m²], ν, κ, theory.
    length_m : float
        Element length [m].
    """
    L = float(length_m)
    phi = shear_parameter(rail, L)
    ei = rail.E_pa * rail.I_m4
    k = ei / ((1.0 + phi) * L**3) * np.array(
        [
            [12.0, 6.0 * L, -12.0, 6.0 * L],
            [6.0 * L, (4.0 + phi) * L**2, -6.0 * L, (2.0 - phi) * L**2],
            [-12.0, -6.0 * L, 12.0, -6.0 * L],
            [6.0 * L, (2.0 - phi) * L**2, -6.0 * L, (4.0 + phi) * L**2],
        ]
    )
    p = phi
    a1 = 70 * p * p + 147 * p + 78
    a2 = (35 * p * p + 77 * p + 44) * L / 4
    a3 = 35 * p * p + 63 * p + 27
    a4 = (35 * p * p + 63 * p + 26) * L / 4
    a5 = (7 * p * p + 14 * p + 8) * L * L / 4
    a6 = (7 * p * p + 14 * p + 6) * L * L / 4
    m_t = rail.mass_kg_m * L / (210.0 * (1.0 + p) ** 2) * np.array(
        [
            [a1, a2, a3, -a4],
            [a2, a5, a4, -a6],
            [a3, a4, a1, -a2],
            [-a4, -a6, -a2, a5],
        ]
    )
    mass = m_t
    if rail.theory == "timoshenko":
        rho_i = rail.rho_i_kg_m
        b1 = (15 * p - 3) * L
        b2 = (10 * p * p + 5 * p + 4) * L * L
        b3 = (5 * p * p - 5 * p - 1) * L * L
        m_r = rho_i / (30.0 * (1.0 + p) ** 2 * L) * np.array(
            [
                [36.0, -b1, -36.0, -b1],
                [-b1, b2, b1, b3],
                [-36.0, b1, 36.0, b1],
                [-b1, b3, b1, b2],
            ]
        )
        mass = m_t + m_r
    return BeamElement(length_m=L, phi=phi, stiffness=k, mass=mass, mass_translational=m_t)


def rail_damping(rail: RailParams, element: BeamElement,
                 c_n_s_m2: float | np.ndarray = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Viscous and hysteretic damping matrices of rail elements (module docstring).

    Parameters
    ----------
    rail : RailParams
        ``damping_n_s_m2`` (viscous, N s/m²), ``loss_factor`` η, ``loss_factor_freq_hz``.
    element : BeamElement
        The element (:func:`beam_element`).
    c_n_s_m2 : float or ndarray
        Extra viscous damping per unit length of each element [N s/m²] (an absorbing ramp),
        shape () or (n_el,).

    Returns
    -------
    c_time, h_loss : ndarray
        (n_el, 4, 4): the time-domain damping C_e [N s/m] (viscous + stiffness-proportional
        η/(2π f_ref) K_e) and the hysteretic stiffness η K_e [N/m] (the imaginary part of the
        frequency-domain stiffness; the frequency domain uses it instead of the
        stiffness-proportional part).

    Examples
    --------
    The viscous part integrates c over the element: its entries on the translations sum to
    c · L (a rigid vertical motion dissipates c L ẇ²):

    >>> from dropkit.sim import load_params
    >>> from dropkit.sim._rail import beam_element, rail_damping
    >>> rail = load_params(overrides={"rail.damping_n_s_m2": 1000.0}).rail
    >>> el = beam_element(rail, 0.1)
    >>> c, h = rail_damping(rail, el)
    >>> round(float(c[0][[0, 2]][:, [0, 2]].sum()), 6), float(abs(h).max())
    (100.0, 0.0)
    """
    c = np.atleast_1d(rail.damping_n_s_m2 + np.asarray(c_n_s_m2, dtype=float))
    per_mass = element.mass_translational / rail.mass_kg_m
    c_time = c[:, None, None] * per_mass[None]
    h_loss = np.zeros_like(c_time) + rail.loss_factor * element.stiffness[None]
    if rail.loss_factor > 0.0:
        beta = rail.loss_factor / (2.0 * np.pi * float(rail.loss_factor_freq_hz))
        c_time = c_time + beta * element.stiffness[None]
    return c_time, h_loss


def displacement_shape(xi: float | np.ndarray, length_m: float, phi: float) -> np.ndarray:
    """Interpolation of w inside an element: ``w(ξ) = N(ξ) · [w1, θ1, w2, θ2]``.

    Friedman & Kosmatka (1993) eq. (19) (interdependent interpolation, exact for static end
    loads); cubic Hermite for φ = 0.

    Parameters
    ----------
    xi : float or ndarray
        Local coordinate ξ = (x − x1)/L in [0, 1].
    length_m : float
        Element length L [m].
    phi : float
        Shear parameter of the element.

    Returns
    -------
    ndarray
        Shape ``(..., 4)`` interpolation weights.
    """
    x = np.asarray(xi, dtype=float)
    L, p = length_m, phi
    c = 1.0 / (1.0 + p)
    n1 = c * (2 * x**3 - 3 * x**2 - p * x + 1 + p)
    n2 = c * L * (x**3 - (2 + p / 2) * x**2 + (1 + p / 2) * x)
    n3 = -c * (2 * x**3 - 3 * x**2 - p * x)
    n4 = c * L * (x**3 - (1 - p / 2) * x**2 - (p / 2) * x)
    return np.stack([n1, n2, n3, n4], axis=-1)


def timoshenko_dispersion_omega(rail: RailParams, wavenumber_rad_m: float) -> float:
    """Lower-branch angular frequency [rad/s] of free bending waves of wavenumber k.

    The Timoshenko beam's frequency equation (also the exact frequencies of a simply supported
    beam, k = nπ/L; e.g. Graff, *Wave Motion in Elastic Solids*, 1975, eq. 3.4.15):

        (EI k² + κGA − ρI ω²)(κGA k² − ρA ω²) = (κGA k)²

    For ``theory="euler"``: ω = k² √(EI/ρA).
    """
    k = wavenumber_rad_m
    ei, m = rail.E_pa * rail.I_m4, rail.mass_kg_m
    if rail.theory == "euler":
        return float(k * k * np.sqrt(ei / m))
    kga = rail.shear_coefficient * rail.G_pa * rail.area_m2
    rho_i = rail.rho_i_kg_m
    # quadratic in x = ω²: a x² + b x + c = 0
    a = rho_i * m
    b = -(rho_i * kga * k * k + m * (ei * k * k + kga))
    c = (ei * k * k + kga) * kga * k * k - (kga * k) ** 2
    x = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
    return float(np.sqrt(x))
