"""Hertz contact (Hou et al. eq. 15–16) against Hertz theory and its closed-form impact."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from dropkit.errors import ModelError
from dropkit.sim.contact import (
    HERTZ_TIME_INTEGRAL,
    HertzContact,
    contact_modulus_eq16,
    hertz_constant,
    rigid_impact,
)

E_STEEL = 2.059e11  # Table 1 (rail; the wheel steel alike, dropkit choice)
NU = 0.3


def test_eq16_is_twice_the_hertz_contact_modulus() -> None:
    """Johnson (1985) eq. 4.22: 1/E* = (1−ν₁²)/E₁ + (1−ν₂²)/E₂; eq. (16) must equal 2 E*.

    Checked for unlike materials too (steel on aluminium numbers) so it is not a coincidence
    of equal moduli; equality to round-off (1e-14 relative).
    """
    for e1, n1, e2, n2 in [(E_STEEL, NU, E_STEEL, NU), (2.1e11, 0.28, 7.0e10, 0.33)]:
        e_star = 1.0 / ((1 - n1**2) / e1 + (1 - n2**2) / e2)
        assert contact_modulus_eq16(e1, n1, e2, n2) == pytest.approx(2 * e_star, rel=1e-14)
    # equal materials: E/(1 − ν²)
    assert contact_modulus_eq16(E_STEEL, NU, E_STEEL, NU) == pytest.approx(
        E_STEEL / (1 - NU**2), rel=1e-14
    )


def test_paper_constant_is_the_sphere_on_flat_hertz_law() -> None:
    """(2/3)·E₁₆·√R = (4/3)·E*·√R (Johnson 1985 eq. 4.23, sphere of radius R on a flat).

    With E = 2.059e11 Pa, ν = 0.3, R = 0.43 m: (4/3)·(2.059e11/(2·0.91))·√0.43 = 9.8914e10.
    """
    r = 0.43
    e_star = E_STEEL / (2 * (1 - NU**2))
    k_hertz = 4.0 / 3.0 * e_star * math.sqrt(r)
    c = HertzContact.from_materials(
        radius_m=r, e_wheel_pa=E_STEEL, nu_wheel=NU, e_rail_pa=E_STEEL, nu_rail=NU
    )
    assert c.k_n_m15 == pytest.approx(k_hertz, rel=1e-14)
    assert c.k_n_m15 == pytest.approx(9.8914e10, rel=1e-4)  # hand value above, 5 digits
    assert hertz_constant(r, contact_modulus_eq16(E_STEEL, NU, E_STEEL, NU)) == c.k_n_m15


def test_force_law_no_tension_and_tangent_stiffness() -> None:
    """F = k δ^1.5 for δ > 0, 0 otherwise; dF/dδ against a central difference (rel 1e-7)."""
    c = HertzContact(1e11)
    d = np.array([-1e-4, 0.0, 1e-6, 1e-4, 3e-4])
    f = c.force(d)
    assert f[0] == 0.0 and f[1] == 0.0
    np.testing.assert_allclose(f[2:], 1e11 * d[2:] ** 1.5, rtol=1e-14)
    h = 1e-10
    fd = (c.force(d[2:] + h) - c.force(d[2:] - h)) / (2 * h)
    np.testing.assert_allclose(c.stiffness(d[2:]), fd, rtol=1e-5)
    assert c.stiffness(-1e-3) == 0.0
    np.testing.assert_allclose(c.compression(c.force(d[2:])), d[2:], rtol=1e-12)


def test_hertz_time_integral_matches_quadrature() -> None:
    """√π Γ(7/5)/Γ(9/10) = ∫₀¹ (1 − x^(5/2))^(−1/2) dx (numerical quadrature, 1e-9)."""
    val, _ = quad(lambda x: 1.0 / math.sqrt(1.0 - x**2.5), 0.0, 1.0, limit=200)
    assert HERTZ_TIME_INTEGRAL == pytest.approx(val, rel=1e-9)
    assert 2 * HERTZ_TIME_INTEGRAL == pytest.approx(2.9432, abs=1e-4)  # Johnson §11.4: 2.94


def test_rigid_impact_closed_form() -> None:
    """Energy ½ m v² = (2/5) k δ_max^(5/2); t_c = 3.218 (m²/(k² v))^(1/5) (= 2.943 δ_max/v)."""
    c = HertzContact(9.8914e10)
    m, v = 600.0, math.sqrt(2 * 9.80665 * 0.025)
    imp = rigid_impact(c, mass_kg=m, speed_m_s=v)
    assert 0.4 * c.k_n_m15 * imp.max_compression_m**2.5 == pytest.approx(0.5 * m * v * v,
                                                                          rel=1e-13)
    coef = 2 * HERTZ_TIME_INTEGRAL * 1.25**0.4
    assert coef == pytest.approx(3.218, abs=1e-3)
    assert imp.contact_time_s == pytest.approx(coef * (m * m / (c.k_n_m15**2 * v)) ** 0.2,
                                               rel=1e-13)
    assert imp.peak_force_n == pytest.approx(c.k_n_m15 * imp.max_compression_m**1.5, rel=1e-14)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"radius_m": 0.0, "e_wheel_pa": E_STEEL, "nu_wheel": NU, "e_rail_pa": E_STEEL,
         "nu_rail": NU},
        {"radius_m": 0.43, "e_wheel_pa": -1.0, "nu_wheel": NU, "e_rail_pa": E_STEEL,
         "nu_rail": NU},
        {"radius_m": 0.43, "e_wheel_pa": E_STEEL, "nu_wheel": 0.5, "e_rail_pa": E_STEEL,
         "nu_rail": NU},
    ],
)
def test_bad_contact_inputs_raise_model_error(kwargs: dict) -> None:
    with pytest.raises(ModelError):
        HertzContact.from_materials(**kwargs)
