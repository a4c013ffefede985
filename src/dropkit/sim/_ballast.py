"""Ballast under one half-sleeper: Zhai's pyramid model, and the mat stiffness on its base.

The load under a half-sleeper of effective length ``l_e`` and base width ``l_b`` spreads through a
ballast layer of height ``h_b`` within a frustum of stress-distribution angle ``α`` (Zhai, Wang &
Lin 2004, eqs. (1)–(3), without the overlap of neighbouring pyramids):

    M_b = ρ h_b [ l_e l_b + (l_e + l_b) h_b tan α + 4/3 h_b² tan² α ]
    K_b = 2 (l_e − l_b) tan α E_b / ln[ l_e (l_b + 2 h_b tan α) / (l_b (l_e + 2 h_b tan α)) ]

With ``ballast.pyramid = "overlap"`` the overlap of neighbouring pyramids is taken into account
(Zhai, Wang & Lin 2004, the case h_b > h₀; :func:`overlap_pyramid`): where the sleeper spacing
l_s is smaller than the pyramid base, the frustum grows in both directions only down to
h₀ = (l_s − l_b)/(2 tan α); below h₀ its length along the rail is capped at l_s while its
transverse width keeps growing. ``"isolated"`` forces the formulas above; ``"auto"`` (the
default) chooses from the geometry: overlap when h_b > h₀ (:func:`pyramid_kind`). For Table 1
(l_s = 0.6 m, l_b = 0.273 m, α = 35°) h₀ = 0.2335 m < h_b = 0.45 m: overlap.

The ballast mat under the pyramid has stiffness = bedding modulus × area. The area defaults to
the bounded one, min(l_s, l_b + 2 h_b tan α) × (l_e + 2 h_b tan α) (:func:`bounded_mat_area_m2`):
along the track the mat under one support cannot be longer than the sleeper spacing, or the
mats of neighbouring supports would overlap. For Table 1: 0.6 × 1.580 = 0.948 m², k_mat =
1.896e7 N/m (the full isolated base, 0.903 × 1.580 = 1.427 m², gave 2.854e7 N/m).

References
----------
W. Zhai, K. Wang, J. Lin, "Modelling and experiment of railway ballast vibrations",
J. Sound Vib. 270 (2004) 673–683.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from dropkit.errors import ModelError

if TYPE_CHECKING:  # the layer modules own these parameter types (and import this module)
    from dropkit.sim.layers.ballast import BallastParams
    from dropkit.sim.layers.mat import MatParams


def overlap_height_m(b: BallastParams, *, spacing_m: float) -> float:
    """h₀ = (l_s − l_b) / (2 tan α) [m]: depth at which neighbouring pyramids start to overlap
    (Zhai, Wang & Lin 2004)."""
    return (spacing_m - b.base_width_m) / (2.0 * math.tan(math.radians(b.angle_deg)))


def pyramid_kind(b: BallastParams, *, spacing_m: float | None) -> str:
    """``"isolated"`` or ``"overlap"``: ``b.pyramid`` resolved (``"auto"``: overlap when
    h_b > h₀, :func:`overlap_height_m`)."""
    if b.pyramid != "auto":
        return b.pyramid
    if spacing_m is None:
        raise ModelError('ballast.pyramid = "auto" needs the sleeper spacing')
    return "overlap" if b.height_m > overlap_height_m(b, spacing_m=spacing_m) else "isolated"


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
        Area of the pyramid base on the subgrade (or mat) [m²] (overlap: its length along the
        track is the sleeper spacing).
    """

    mass_kg: float
    stiffness_n_m: float
    base_area_m2: float


def pyramid(b: BallastParams, *, spacing_m: float | None = None) -> Pyramid:
    """Zhai's pyramid mass, stiffness and base area (Zhai et al. 2004).

    Parameters
    ----------
    b : BallastParams
        ρ [kg/m³], E_b [Pa], h_b [m], l_e [m], l_b [m], α [deg]; ``b.pyramid`` chooses the
        isolated or the overlapping (:func:`overlap_pyramid`) pyramid.
    spacing_m : float, optional
        Sleeper spacing l_s [m]; needed for ``b.pyramid`` "overlap" and "auto".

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
    area = base_area_m2(b)
    if b.pyramid == "overlap" and spacing_m is None:
        raise ModelError('ballast.pyramid = "overlap" needs the sleeper spacing')
    if pyramid_kind(b, spacing_m=spacing_m) == "overlap":
        assert spacing_m is not None
        mass, stiff = overlap_pyramid(b, spacing_m=spacing_m)
        area = bounded_mat_area_m2(b, spacing_m=spacing_m)
    if not (mass > 0 and stiff > 0):
        raise ModelError("ballast pyramid gives a non-positive mass or stiffness")
    return Pyramid(mass_kg=mass, stiffness_n_m=stiff, base_area_m2=area)


def base_area_m2(b: BallastParams) -> float:
    """Isolated pyramid base area (l_e + 2 h_b tan α)(l_b + 2 h_b tan α) [m²]."""
    t = math.tan(math.radians(b.angle_deg))
    h = b.height_m
    return (b.effective_length_m + 2.0 * h * t) * (b.base_width_m + 2.0 * h * t)


def base_width_m(b: BallastParams) -> float:
    """Pyramid base width across the track, l_e + 2 h_b tan α [m]."""
    return b.effective_length_m + 2.0 * b.height_m * math.tan(math.radians(b.angle_deg))


def bounded_mat_area_m2(b: BallastParams, *, spacing_m: float) -> float:
    """Mat area per support: min(l_s, l_b + 2 h_b tan α) × (l_e + 2 h_b tan α) [m²] (dropkit
    choice: the pyramid base, bounded along the track by the sleeper spacing so that the mats of
    neighbouring supports do not overlap; it is the overlapping pyramid's base)."""
    t = math.tan(math.radians(b.angle_deg))
    along = min(spacing_m, b.base_width_m + 2.0 * b.height_m * t)
    return along * base_width_m(b)


def max_mat_area_m2(b: BallastParams, *, spacing_m: float) -> float:
    """Largest admissible mat area per support: spacing × pyramid base width [m²]."""
    return spacing_m * base_width_m(b)


def overlap_pyramid(b: BallastParams, *, spacing_m: float) -> tuple[float, float]:
    """Ballast mass [kg] and stiffness [N/m] of Zhai's pyramid with overlapping neighbours.

    Zhai, Wang & Lin (2004), J. Sound Vib. 270, 673–683, case h_b > h₀ with
    h₀ = (l_s − l_b)/(2 tan α): down to h₀ the frustum grows in both directions (the isolated
    formulas with h_b → h₀); from h₀ to h_b its length along the rail stays l_s while the
    transverse width l_e + 2 h tan α keeps growing. Mass = ρ × volume,

        V = h₀ [l_e l_b + (l_e + l_b) h₀ tan α + 4/3 h₀² tan² α]
            + (h_b − h₀) l_s (l_e + (h₀ + h_b) tan α);

    stiffness = the two layers in series, each ∫ dh / (E_b · area(h)):

        1/K_b = ln[l_e (l_b + 2 h₀ tan α) / (l_b (l_e + 2 h₀ tan α))] / (2 (l_e − l_b) tan α E_b)
              + ln[(l_e + 2 h_b tan α) / (l_e + 2 h₀ tan α)] / (2 tan α E_b l_s).

    Without overlap (h₀ ≥ h_b) this is the isolated pyramid. For the shipped Table 1 values
    (l_s = 0.6 m): h₀ = 0.234 m, M_b = 542.1 kg, K_b = 1.425e8 N/m (Zhai's overlap case).

    Parameters
    ----------
    b : BallastParams
        ρ [kg/m³], E_b [Pa], h_b [m], l_e [m], l_b [m], α [deg].
    spacing_m : float
        Sleeper spacing l_s [m].
    """
    if not spacing_m > 0:
        raise ModelError("sleeper spacing must be > 0")
    t = math.tan(math.radians(b.angle_deg))
    h, le, lb, ls = b.height_m, b.effective_length_m, b.base_width_m, spacing_m
    h0 = min((ls - lb) / (2.0 * t), h)
    if h0 <= 0:
        raise ModelError("sleeper spacing must exceed the sleeper base width")
    v1 = h0 * (le * lb + (le + lb) * h0 * t + 4.0 / 3.0 * h0 * h0 * t * t)
    v2 = (h - h0) * ls * (le + (h0 + h) * t)
    if math.isclose(le, lb):
        flex1 = h0 / (b.modulus_pa * le * (le + 2.0 * h0 * t))
    else:
        ratio = le * (lb + 2.0 * h0 * t) / (lb * (le + 2.0 * h0 * t))
        flex1 = math.log(ratio) / (2.0 * (le - lb) * t * b.modulus_pa)
    flex2 = math.log((le + 2.0 * h * t) / (le + 2.0 * h0 * t)) / (2.0 * t * b.modulus_pa * ls)
    return b.density_kg_m3 * (v1 + v2), 1.0 / (flex1 + flex2)


def ballast_mass_kg(b: BallastParams, *, spacing_m: float | None = None) -> float:
    """M_b [kg]: ``b.mass_kg`` when given, else Zhai's pyramid (``spacing_m``: l_s [m])."""
    return b.mass_kg if b.mass_kg is not None else pyramid(b, spacing_m=spacing_m).mass_kg


def ballast_stiffness_n_m(b: BallastParams, *, spacing_m: float | None = None) -> float:
    """K_b [N/m]: ``b.stiffness_n_m`` when given, else Zhai's pyramid (``spacing_m``: l_s [m])."""
    if b.stiffness_n_m is not None:
        return b.stiffness_n_m
    return pyramid(b, spacing_m=spacing_m).stiffness_n_m


def mat_area_m2(m: MatParams, b: BallastParams, *, spacing_m: float) -> float:
    """Mat area per support [m²]: ``m.area_m2`` when given (at most spacing × base width, else
    :class:`ModelError` naming ``mat.area_m2``), else :func:`bounded_mat_area_m2`."""
    if m.area_m2 is None:
        return bounded_mat_area_m2(b, spacing_m=spacing_m)
    top = max_mat_area_m2(b, spacing_m=spacing_m)
    if m.area_m2 > top * (1.0 + 1e-12):
        raise ModelError(f"parameter mat.area_m2: {m.area_m2:g} m² exceeds sleeper spacing × "
                         f"pyramid base width = {top:.4g} m² (mats of neighbouring supports "
                         "would overlap; give mat.stiffness_n_m to force a stiffness)")
    return m.area_m2


def mat_stiffness_n_m(m: MatParams, b: BallastParams, *, spacing_m: float) -> float:
    """Mat stiffness [N/m] per half-sleeper: ``m.stiffness_n_m`` when given, else bedding modulus
    [N/m³] × :func:`mat_area_m2` [m²]."""
    if m.stiffness_n_m is not None:
        return m.stiffness_n_m
    return m.bedding_modulus_n_m3 * mat_area_m2(m, b, spacing_m=spacing_m)


def mat_damping_n_s_m(m: MatParams, stiffness_n_m: float) -> float:
    """Mat damping [N s/m]: c = η k / (2π f) when ``m.loss_factor`` η is given (the viscous
    damper whose loss factor c ω / k equals η at f = ``m.loss_factor_freq_hz``), else
    ``m.damping_n_s_m`` (and always for a model other than Kelvin–Voigt: its loss factor is the
    model's, :mod:`dropkit.viscoelastic`, and ``damping_n_s_m`` a parallel damper)."""
    if m.loss_factor is None or m.model != "kelvin_voigt":
        return m.damping_n_s_m
    assert m.loss_factor_freq_hz is not None  # MatParams.validate
    return m.loss_factor * stiffness_n_m / (2.0 * math.pi * m.loss_factor_freq_hz)
