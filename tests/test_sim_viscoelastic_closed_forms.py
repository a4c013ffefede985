"""The standard linear solid and the Maxwell branch against closed forms derived apart from
:mod:`dropkit.viscoelastic`: the Zener element in its ratio form, and the branch with the
time-domain internal mass condensed by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from dropkit.sim._track import support_properties
from dropkit.sim.layers import INTERNAL_MASS_FRACTION, support_chain
from dropkit.sim.params import load_params, shipped_path, with_overrides
from dropkit.viscoelastic import SpringModel, sls_series


def _zener_ratio_form(ratio: float, f0_hz: float, eta: float) -> tuple[float, float]:
    """(τ_σ, τ_ε) of the Zener element κ = (1 + iωτ_ε)/(1 + iωτ_σ) (the ratio form of
    Tschoegl 1989, ch. 3: relaxation time τ_σ, retardation time τ_ε = p τ_σ, p = k_unrelaxed/k_s)
    with |κ(f0)| = R and Im κ/Re κ = η at f0: with x = ω0 τ_σ, |κ|² = (1 + x²p²)/(1 + x²) gives
    x² = (R² − 1)/(p² − R²), and η = x(p − 1)/(1 + x²p) fixes p (a root bracketed above R)."""
    def x_of(p: float) -> float:
        return math.sqrt((ratio * ratio - 1) / (p * p - ratio * ratio))

    p = brentq(lambda p: x_of(p) * (p - 1) / (1 + x_of(p) ** 2 * p) - eta,
               ratio * (1 + 1e-12), 1e4, xtol=1e-14)
    tau = x_of(p) / (2 * math.pi * f0_hz)
    return tau, p * tau


@pytest.mark.parametrize(("ratio", "f0_hz", "eta"), [(1.5, 100.0, 0.2), (1.3, 20.0, 0.09),
                                                     (3.0, 10.0, 0.6)])
def test_sls_equals_the_zener_ratio_form_at_every_frequency(ratio, f0_hz, eta) -> None:
    """κ(f) of the stated SLS equals (1 + iωτ_ε)/(1 + iωτ_σ) at 1 Hz–5 kHz to 1e-12 (the case
    (1.5, 100 Hz, 0.2): τ = 2.5475 ms, r = 0.65465; |κ| 1.0215, 1.5, 1.6327 at 10, 100,
    300 Hz)."""
    tau_s, tau_e = _zener_ratio_form(ratio, f0_hz, eta)
    s = sls_series(SpringModel(model="sls", stiffening_ratio=ratio, at_hz=f0_hz,
                               loss_factor=eta), section="mat")
    f = np.array([1.0, 10.0, 50.0, f0_hz, 300.0, 1e3, 5e3])
    w = 2 * np.pi * f
    ref = (1 + 1j * w * tau_e) / (1 + 1j * w * tau_s)
    np.testing.assert_allclose(s.kappa(f), ref, rtol=1e-10)
    assert s.tau_s[0] == pytest.approx(tau_s, rel=1e-10)


def test_sls_stated_by_relaxation_time_equals_the_ratio_form() -> None:
    """With τ_σ stated, |κ(f0)| = R gives p = √(R²(1 + x²) − 1)/x (x = ω0 τ_σ)."""
    ratio, f0, tau = 1.5, 100.0, 1e-3
    x = 2 * math.pi * f0 * tau
    p = math.sqrt(ratio * ratio * (1 + x * x) - 1) / x
    s = sls_series(SpringModel(model="sls", stiffening_ratio=ratio, at_hz=f0,
                               relaxation_time_s=tau), section="mat")
    w = 2 * np.pi * np.array([1.0, 30.0, 100.0, 2e3])
    np.testing.assert_allclose(s.kappa(w / (2 * np.pi)),
                               (1 + 1j * w * p * tau) / (1 + 1j * w * tau), rtol=1e-12)


def test_time_domain_branch_departs_by_at_most_the_mass_fraction() -> None:
    """The branch of the assembled chain (spring k to the internal node of mass m, dashpot c
    from it) condensed by hand: F/u = k(sc + s²m)/(k + sc + s²m), against the massless
    k sτ/(1 + sτ). With m = ε k τ² the relative departure is ε z/(1 + z + ε z²), z = iωτ,
    whose modulus peaks at exactly ε where ωτ = 1/√ε: the assembled m, k, c reach ε within
    1 % there and never exceed it from 1e-3 to 1e6 relaxation frequencies."""
    params = with_overrides(load_params(shipped_path("mat_datasheet.toml")),
                            {"stack.layers": "pad,sleeper,ballast,mat,subgrade"})
    chain = support_chain(params, support_properties(params), params.stack.layers)
    by_name: dict[str, dict] = {}
    for link, _, lower in chain.links:
        if "_branch" in link.layer:
            part = by_name.setdefault(link.layer, {})
            if float(link.k_n_m[0]) > 0:
                part["k"] = float(link.k_n_m[0])
                part["m"] = float(chain.nodes[lower].mass_kg[0])
            else:
                part["c"] = float(link.c_n_s_m[0])
    assert len(by_name) == 7
    eps = INTERNAL_MASS_FRACTION
    for part in by_name.values():
        k, c, m = part["k"], part["c"], part["m"]
        tau = c / k
        assert m == pytest.approx(eps * k * tau * tau, rel=1e-12)
        s = 1j * np.geomspace(1e-3, 1e6, 4001) / tau
        massive = k * (s * c + s * s * m) / (k + s * c + s * s * m)
        massless = k * s * tau / (1 + s * tau)
        rel = np.abs(massive / massless - 1)
        assert rel.max() <= eps * (1 + 1e-9)
        assert rel.max() > 0.99 * eps
