"""Exact receptance of an infinite rail on discrete supports (Green's functions, no FE mesh).

The reference solution the rail FE, its damping and the semi-infinite ends are checked against
(docs/verification.md). An infinite uniform beam under a unit harmonic point force (e^{iωt})
has the deflection, by Fourier transform and residues (Graff, *Wave Motion in Elastic Solids*,
1975, Sec. 3.4 for the Timoshenko beam; Sec. 3.1 for Euler–Bernoulli),

    G(x) = i Σ_j N(s_j) e^{iξ_j |x|} / (2 a ξ_j (s_j − s_k)),     ξ_j = √s_j, Im ξ_j > 0,

where s_1, s_2 are the roots in ξ² of the dispersion polynomial D(ξ) = a ξ⁴ + b ξ² + c₀ of
the beam equations ``ρA ẅ + c ẇ = κGA (w' − θ)' + f`` and ``ρI θ̈ = EI θ'' + κGA (w' − θ)``,
with q = ω²ρA − iωc:

    a = κGA·EI,  b = −κGA ω²ρI − q EI,  c₀ = −q (κGA − ω²ρI),  N(s) = κGA + EI s − ω²ρI

(Euler–Bernoulli: a = EI, b = 0, c₀ = −q, N = 1). A loss factor η enters as EI (1 + iη) and
κGA (1 + iη). The supports are point springs of complex stiffness k_s(ω) at x_j acting on the
rail's deflection, so the deflections at the supports solve (I + G_ss K_s) u_s = G_s0 and the
receptance at x is G(x − x_0) − G_xs K_s u_s (superposition of the beam's Green's function;
e.g. Nordborg, Acta Acustica 84 (1998) 280–288, for the same construction with a periodic
support). It is exact for N supports on an infinite rail; N large approaches the infinitely
long periodic track, which :func:`periodic_track_receptance` solves exactly: with supports
at x_n = n s for every integer n, the discrete Fourier transform over n turns the support
equations into one scalar equation per Floquet wavenumber μ,

    H = G(0) − (k_s / 2π) ∫_{−π}^{π} Ĝ₀(μ) Ĝ₀(−μ) / (1 + k_s Ĝ(μ)) dμ,

Ĝ(μ) = Σ_n G(n s) e^{−inμ}, Ĝ₀(μ) = Σ_n G(n s − x₀) e^{−inμ}: geometric series in closed form,
as G is a sum of exponentials (Mead, J. Sound Vib. 11 (1970) 181–197, for the lattice sums);
the μ-integral of a smooth periodic function is taken by the trapezoidal rule, which
converges exponentially, as e^{−N d} for poles of the integrand a distance d from the real μ
axis: the free rail's waves put poles at d = Im ξ s, so N follows the rail's damping (a light
one needs many points; an undamped rail, whose lattice sums diverge, is refused), and the rule
with every other point checks the result (the track's own weakly decaying waves).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.linalg import solve_toeplitz

from dropkit.errors import ModelError
from dropkit.sim.params import RailParams
from dropkit.viscoelastic import prony_series

__all__ = ["beam_green", "periodic_track_receptance", "support_stiffness",
           "supported_rail_receptance"]

#: trapezoidal points of the Floquet integral per unit of 1/(Im ξ s), the distance of the
#: integrand's nearest pole from the real μ axis (error ≈ e^{−24} ≈ 4e-11 of the pole's
#: weight), at most :data:`MAX_MU_POINTS`; and the change from half the points above which the
#: result is refused as not converged (dropkit choices)
MU_POINTS_PER_STRIP = 24.0
MAX_MU_POINTS = 2**22
MU_CHECK_RTOL = 1e-3


def _roots(rail: RailParams, w: np.ndarray) -> tuple[np.ndarray, ...]:
    """(a, s1, s2, N(s1), N(s2)) per frequency (module docstring)."""
    eta = rail.loss_factor
    ei = rail.E_pa * rail.I_m4 * (1 + 1j * eta)
    q = w * w * rail.mass_kg_m - 1j * w * rail.damping_n_s_m2
    if rail.theory == "euler":
        a = ei * np.ones_like(w)
        root = np.sqrt(q / ei)
        one = np.ones_like(q)
        return a, root, -root, one, one
    kga = rail.shear_coefficient * rail.G_pa * rail.area_m2 * (1 + 1j * eta)
    rho_i = rail.rho_i_kg_m
    a = kga * ei * np.ones_like(w)
    b = -kga * w * w * rho_i - q * ei
    c0 = -q * (kga - w * w * rho_i)
    disc = np.sqrt(b * b - 4 * a * c0)
    s1, s2 = (-b + disc) / (2 * a), (-b - disc) / (2 * a)
    return a, s1, s2, kga + ei * s1 - w * w * rho_i, kga + ei * s2 - w * w * rho_i


def beam_green(rail: RailParams, freq_hz: np.ndarray, x_m: np.ndarray) -> np.ndarray:
    """Deflection [m] of an infinite rail at distance x from a unit upward force [N].

    Parameters
    ----------
    rail : RailParams
        E, I, mass, area, ν, κ, ρI, ``theory``, ``damping_n_s_m2`` and ``loss_factor``.
    freq_hz : ndarray
        Frequencies [Hz], shape (n_f,).
    x_m : ndarray
        Distances [m], any shape.

    Returns
    -------
    ndarray
        Complex G, shape (n_f, *x_m.shape) (e^{iωt}: Im G(0) < 0).

    Examples
    --------
    The free Euler–Bernoulli rail's driving point: G(0) = −(1 + i) / (4 EI k³),
    k = (ω²m / EI)^¼ (Graff 1975, Sec. 3.1; phase −135°):

    >>> import numpy as np
    >>> from dropkit.sim import load_params
    >>> from dropkit.sim._green import beam_green
    >>> rail = load_params(overrides={"rail.theory": "euler",
    ...                               "rail.damping_n_s_m2": 1e-6}).rail
    >>> g = beam_green(rail, np.array([500.0]), np.array(0.0))[0]
    >>> ei, w = rail.E_pa * rail.I_m4, 2 * np.pi * 500.0
    >>> k = (w * w * rail.mass_kg_m / ei) ** 0.25
    >>> bool(np.isclose(g, -(1 + 1j) / (4 * ei * k**3), rtol=1e-9))
    True
    """
    w = 2 * np.pi * np.asarray(freq_hz, dtype=float)
    x = np.abs(np.asarray(x_m, dtype=float))
    out = np.zeros((len(w), *x.shape), dtype=complex)
    shape = (-1, *([1] * x.ndim))
    for coef, xi in _waves(rail, w):
        out += coef.reshape(shape) * np.exp(1j * xi.reshape(shape) * x)
    return out


def _waves(rail: RailParams, w: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """G(x) = Σ coef · e^{iξ|x|}: the (coef, ξ) of both wave pairs, Im ξ > 0 (module
    docstring)."""
    a, s1, s2, n1, n2 = _roots(rail, w)
    out = []
    for s, n, other in ((s1, n1, s2), (s2, n2, s1)):
        xi = np.sqrt(s)
        # Im ξ > 0 decays; a wave of a lossless rail (Im ξ = 0 to round-off) takes the limit
        # of vanishing loss, Re ξ < 0: e^{i(ωt + ξ|x|)} travels outwards (radiation condition)
        lossless = np.abs(xi.imag) <= 1e-12 * np.abs(xi)
        xi = np.where(np.where(lossless, xi.real > 0, xi.imag < 0), -xi, xi)
        out.append((1j * n / (2 * a * xi * (s - other)), xi))
    return out


def supported_rail_receptance(rail: RailParams, freq_hz: np.ndarray, support_x_m: np.ndarray,
                              support_k_n_m: np.ndarray, x_m: float,
                              x_force_m: float | None = None) -> np.ndarray:
    """Receptance [m/N] of an infinite rail on point supports (module docstring).

    Parameters
    ----------
    rail : RailParams
        The rail (:func:`beam_green`).
    freq_hz : ndarray
        Frequencies [Hz], (n_f,).
    support_x_m : ndarray
        Support positions [m], (n_s,).
    support_k_n_m : ndarray
        Complex dynamic stiffness of one support seen from the rail [N/m], (n_f,) (the same
        for every support) or (n_f, n_s).
    x_m : float
        Response point [m].
    x_force_m : float, optional
        Force point [m]; default ``x_m`` (driving point).

    Returns
    -------
    ndarray
        Complex H (n_f,), e^{iωt}.

    Examples
    --------
    Rigid supports every 0.6 m hold the rail still at the supports, so far below the
    pinned–pinned frequency a force above a support barely moves it:

    >>> import numpy as np
    >>> from dropkit.sim import load_params
    >>> from dropkit.sim._green import supported_rail_receptance
    >>> rail = load_params(overrides={"rail.damping_n_s_m2": 10.0}).rail
    >>> xs = 0.6 * np.arange(-20, 21)
    >>> k = np.full(1, 1e14 + 0j)
    >>> h_sup = supported_rail_receptance(rail, np.array([100.0]), xs, k, 0.0)
    >>> h_mid = supported_rail_receptance(rail, np.array([100.0]), xs, k, 0.3)
    >>> bool(abs(h_sup[0]) < 1e-4 * abs(h_mid[0]))
    True
    """
    f = np.asarray(freq_hz, dtype=float)
    xs = np.asarray(support_x_m, dtype=float)
    x0 = x_m if x_force_m is None else x_force_m
    k_in = np.asarray(support_k_n_m, dtype=complex)
    ks = np.broadcast_to(k_in.reshape(len(f), -1), (len(f), len(xs)))
    gaps = np.diff(xs)
    if k_in.ndim == 1 and len(xs) > 2 and np.allclose(gaps, gaps[0], rtol=1e-12, atol=0):
        return _toeplitz_receptance(rail, f, xs, k_in, x_m, x0)
    out = np.empty(len(f), dtype=complex)
    step = max(1, 2**22 // len(xs) ** 2)  # frequencies per block (≈ 64 MB per array)
    for i in range(0, len(f), step):
        fb, kb = f[i:i + step], ks[i:i + step]
        g_ss = beam_green(rail, fb, xs[:, None] - xs[None, :])
        g_s0 = beam_green(rail, fb, xs - x0)
        g_xs = beam_green(rail, fb, x_m - xs)
        g_x0 = beam_green(rail, fb, np.array(x_m - x0))
        lhs = np.eye(len(xs))[None] + g_ss * kb[:, None, :]
        u_s = np.linalg.solve(lhs, g_s0[..., None])[..., 0]
        out[i:i + step] = g_x0 - np.einsum("fs,fs,fs->f", g_xs, kb, u_s)
    return out


def _toeplitz_receptance(rail: RailParams, f: np.ndarray, xs: np.ndarray, ks: np.ndarray,
                         x_m: float, x0: float) -> np.ndarray:
    """:func:`supported_rail_receptance` for equally spaced identical supports: I + k G_ss is
    then a symmetric Toeplitz matrix, solved by Levinson recursion in O(n²) per frequency
    (:func:`scipy.linalg.solve_toeplitz`) instead of O(n³); the same solution (tested against
    the dense solve)."""
    col = beam_green(rail, f, xs - xs[0]) * ks[:, None]
    col[:, 0] += 1.0
    g_s0 = beam_green(rail, f, xs - x0)
    g_xs = beam_green(rail, f, x_m - xs)
    g_x0 = beam_green(rail, f, np.array(x_m - x0))
    # (c, r) = (c, c): complex symmetric, not Hermitian (the default r = conj(c))
    u_s = np.array([solve_toeplitz((col[i], col[i]), g_s0[i]) for i in range(len(f))])
    return g_x0 - ks * np.einsum("fs,fs->f", g_xs, u_s)


def _lattice(rail: RailParams, w: np.ndarray, spacing_m: float, x0_m: float,
             mu: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """G(0), Ĝ(μ), Ĝ₀(μ), Ĝ₀(−μ) per frequency (rows) and μ (columns)."""
    g_hat = np.zeros((len(w), len(mu)), dtype=complex)
    g0p = np.zeros_like(g_hat)
    g0m = np.zeros_like(g_hat)
    g_zero = np.zeros(len(w), dtype=complex)
    for c, x in _waves(rail, w):
        coef, xi = c[:, None], x[:, None]
        g_zero += c
        e = np.exp(1j * xi * spacing_m)
        for sign, out in ((1.0, g0p), (-1.0, g0m)):
            zp, zm = e * np.exp(-1j * sign * mu), e * np.exp(1j * sign * mu)
            out += coef * (np.exp(-1j * xi * x0_m) * zp / (1 - zp)
                           + np.exp(1j * xi * x0_m) / (1 - zm))
        zp, zm = e * np.exp(-1j * mu), e * np.exp(1j * mu)
        g_hat += coef * (1 + zp / (1 - zp) + zm / (1 - zm))
    return g_zero, g_hat, g0p, g0m


def periodic_track_receptance(rail: RailParams, freq_hz: np.ndarray, spacing_m: float,
                              support_k_n_m: np.ndarray, x_m: float, *,
                              n_mu: int = 4096) -> np.ndarray:
    """Driving-point receptance [m/N] of an infinite rail on identical supports at n·s, n ∈ ℤ.

    Parameters
    ----------
    rail : RailParams
        As for :func:`beam_green`.
    freq_hz : ndarray
        Frequencies [Hz], shape (n_f,).
    spacing_m : float
        Support spacing s [m].
    support_k_n_m : ndarray
        Complex dynamic stiffness of one support seen from the rail [N/m], (n_f,).
    x_m : float
        Driving point, measured from a support [m] (any real; taken modulo s).
    n_mu : int
        Trapezoidal points of the Floquet integral over μ ∈ [−π, π) at least; more where the
        rail's waves decay little per support spacing (:data:`MU_POINTS_PER_STRIP`).

    Returns
    -------
    ndarray
        Complex H (n_f,), e^{iωt} (module docstring).

    Raises
    ------
    ModelError
        Without rail damping, or when the rule with half the points differs by more than
        :data:`MU_CHECK_RTOL` (the support's own waves barely decaying).

    Examples
    --------
    The same track as many supports on an infinite rail (:func:`supported_rail_receptance`),
    far from their ends:

    >>> import numpy as np
    >>> from dropkit.sim import load_params
    >>> from dropkit.sim._green import periodic_track_receptance, supported_rail_receptance
    >>> rail = load_params(overrides={"rail.damping_n_s_m2": 3000.0}).rail
    >>> f, k = np.array([80.0, 600.0]), np.full(2, 1e8 + 5e6j)
    >>> h = periodic_track_receptance(rail, f, 0.6, k, 0.3)
    >>> h_n = supported_rail_receptance(rail, f, 0.6 * np.arange(-40, 41), k, 0.3)
    >>> bool(np.allclose(h, h_n, rtol=1e-3))
    True
    """
    if rail.damping_n_s_m2 <= 0 and rail.loss_factor <= 0:
        raise ModelError("periodic track receptance: the rail is lossless, so its propagating "
                         "waves put poles on the Floquet integral's path; damp the rail or use "
                         "supported_rail_receptance (a finite number of supports)")
    f = np.asarray(freq_hz, dtype=float)
    w = 2 * np.pi * f
    ks = np.asarray(support_k_n_m, dtype=complex).reshape(len(f), 1)
    # the free rail's waves put poles of the integrand at Im μ = Im ξ s: the trapezoidal rule's
    # error is ≈ e^{−N Im ξ s}, so N follows the lightest-damped wave per frequency
    strip = np.min([xi.imag for _, xi in _waves(rail, w)], axis=0) * spacing_m
    need = np.maximum(n_mu, 2 ** np.ceil(np.log2(MU_POINTS_PER_STRIP / strip))).astype(int)
    if need.max() > MAX_MU_POINTS:
        raise ModelError(f"exact periodic track: the rail's damping is too light for the Floquet "
                         f"integral at {f[np.argmax(need)]:g} Hz (needs {need.max()} points, "
                         f"at most {MAX_MU_POINTS})")
    out = np.empty(len(f), dtype=complex)
    for n in np.unique(need):
        mu = -np.pi + 2 * np.pi * np.arange(n) / n
        rows = np.flatnonzero(need == n)
        step = max(1, 2**22 // int(n))  # frequencies per block (≈ 64 MB per array)
        for i in range(0, len(rows), step):
            sl = rows[i:i + step]
            g_zero, g_hat, g0p, g0m = _lattice(rail, w[sl], spacing_m,
                                               float(x_m) % spacing_m, mu)
            values = g0p * g0m / (1 + ks[sl] * g_hat)
            out[sl] = g_zero - ks[sl, 0] * np.mean(values, axis=1)  # (1/2π) ∫ dμ
            # every other point is the rule with n/2 points: its change bounds the error
            half = g_zero - ks[sl, 0] * np.mean(values[:, ::2], axis=1)
            bad = np.abs(half - out[sl]) > MU_CHECK_RTOL * np.abs(out[sl])
            if np.any(bad):
                raise ModelError(
                    f"exact periodic track: the Floquet integral at {f[sl][bad][0]:g} Hz is "
                    f"not converged with {n} points (raise n_mu)")
    return out


def _spring(layer: Any, w: np.ndarray, section: str) -> np.ndarray:
    """Complex stiffness k*(ω) + iωc of one spring layer [N/m]: Kelvin–Voigt k + iωc and the
    hysteretic k (1 + iη) + iωc by hand; a standard linear solid or a Maxwell series by its
    relaxation spectrum k κ(ω) (:meth:`dropkit.viscoelastic.PronySeries.kappa`, tested against
    the Zener closed form in ``tests/test_sim_viscoelastic.py``)."""
    model = getattr(layer, "model", "kelvin_voigt")
    k, c = layer.stiffness_n_m, layer.damping_n_s_m
    if model == "kelvin_voigt":
        return k + 1j * w * c
    if model == "loss_factor":
        return k * (1 + 1j * float(layer.loss_factor)) + 1j * w * c
    kappa = prony_series(layer, causal=False, section=section).kappa(w / (2 * np.pi))
    return k * kappa + 1j * w * c


def support_stiffness(params: object, freq_hz: np.ndarray) -> np.ndarray:
    """Dynamic stiffness of one support seen from the rail [N/m], in closed form.

    For the stacks ``pad, sleeper, subgrade`` (the pad k_p* on the sleeper mass m_s on the
    ground spring k_g*: k_p* (k_g* − ω²m_s) / (k_p* + k_g* − ω²m_s), the two springs in series
    with the sleeper's inertia between them) and ``pad, rigid`` (the pad
    alone), by hand and independent of the layer assembly. Each spring is complex: k + iωc
    (Kelvin–Voigt), k (1 + iη) + iωc (``model = "loss_factor"``), or the standard linear solid's
    / Maxwell series' k κ(ω) + iωc (:mod:`dropkit.viscoelastic`).

    Parameters
    ----------
    params : TrackParams
        ``pad``, ``sleeper``, ``subgrade`` and ``stack.layers``.
    freq_hz : ndarray
        Frequencies [Hz], (n_f,).

    Returns
    -------
    ndarray
        Complex k_s(ω) (n_f,), e^{iωt}.

    Examples
    --------
    At low frequency the pad and the ground spring in series:

    >>> import numpy as np
    >>> from dropkit.sim import load_params
    >>> from dropkit.sim._green import support_stiffness
    >>> p = load_params(overrides={"stack.layers": "pad,sleeper,subgrade"})
    >>> k = support_stiffness(p, np.array([1e-3]))[0]
    >>> kp, kg = p.pad.stiffness_n_m, p.subgrade.stiffness_n_m
    >>> bool(np.isclose(k.real, kp * kg / (kp + kg), rtol=1e-6))
    True

    A hysteretic pad on a rigid base: k (1 + iη) at every frequency:

    >>> p = load_params(overrides={"stack.layers": "pad,rigid", "pad.model": "loss_factor",
    ...                            "pad.loss_factor": 0.25, "pad.damping_n_s_m": 0.0})
    >>> k = support_stiffness(p, np.array([10.0, 1000.0]))
    >>> bool(np.allclose(k, p.pad.stiffness_n_m * (1 + 0.25j)))
    True
    """
    p: Any = params
    layers = tuple(p.stack.layers)
    if layers not in (("pad", "sleeper", "subgrade"), ("pad", "rigid")):
        raise ModelError(f"support stiffness in closed form: stack {', '.join(layers)} is "
                         "neither pad, sleeper, subgrade nor pad, rigid")
    w = 2 * np.pi * np.asarray(freq_hz, dtype=float)
    kp = _spring(p.pad, w, "pad")
    if layers[1] == "rigid":
        return kp
    kg = _spring(p.subgrade, w, "subgrade") - w * w * p.sleeper.mass_kg
    return kp * kg / (kp + kg)
