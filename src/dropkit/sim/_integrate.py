"""Time integration of a rigid wheel on a linear track through a Hertz contact.

Scheme (exponential integration of the complex-mode state space + implicit scalar contact)
------------------------------------------------------------------------------------------
The track is linear, ``M ü + C u̇ + K u = b F(t)`` (u positive downwards, b the contact
interpolation vector, Hou et al. eq. 17 with the contact force as its only load), reduced to a
small dense system (a modal basis, or the full matrices of a small test model). Its first-order
form is diagonalised by complex (state-space) modes, ``q̇_j = λ_j q_j + β_j F(t)``, which is
exact for any, also non-proportional, damping. Over a step h the contact force is taken as
linear in time, so each mode advances *exactly* for that force:

    q_j(n+1) = e^{λ_j h} q_j(n) + β_j h [(φ₁ − φ₂)(λ_j h) F(n) + φ₂(λ_j h) F(n+1)]

with φ₁(z) = (e^z − 1)/z, φ₂(z) = (e^z − 1 − z)/z². The rigid wheel (m z̈ = m g − F, Hou et al.
eq. 14) is advanced exactly for the same linear force. Hence the compression at the end of the
step is ``δ(n+1) = δ_free − s F(n+1)`` with a known free part and a positive step compliance s
(wheel + track over one step + the residual static flexibility of the truncated modes), and
the Hertz law F = k δ₊^1.5 (eq. 15) is solved for δ(n+1) by a monotone Newton iteration each
step (unique root, no tension). The scheme is unconditionally stable for the linear part (the
modal propagators are exact), second-order accurate in h through the linear-force assumption,
and exact for the free flight.

Truncated modes contribute quasi-statically: their static flexibility at the contact point
(``residual_contact_m_per_n``, the full static flexibility minus that of the kept modes) is added
to the contact compliance, and likewise to displacement outputs.

Implementation: the steps are grouped in blocks; inside a block the contact-point response is
the free response of the modal state at the block start plus a short convolution with the
contact point's exact discrete impulse response, so a step is scalar work only (compiled with
numba, :func:`_contact_kernel`), and the modal state advances once per block by one real
matrix-vector product.

The recorded outputs of the track follow from the force history afterwards
(:func:`dropkit.sim._response.track_response`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from dropkit.errors import ModelError
from dropkit.sim._blas import on_one_blas_thread
from dropkit.sim._statespace import (  # noqa: F401  (re-exported: public here too)
    FirstOrderSystem,
    ModalStateSpace,
    ReducedSystem,
)
from dropkit.sim.contact import HertzContact

#: |z| below which φ₁, φ₂ are evaluated by their Taylor series (relative error < 1e-16 with
#: 12 terms; the closed forms lose digits to cancellation there)
_PHI_SERIES_RADIUS = 0.1

#: steps per block of the contact loop (the modal state is advanced once per block)
_BLOCK_STEPS = 128

#: relative tolerance of the per-step Newton solve on √δ (machine-precision level)
_NEWTON_RTOL = 1e-13


def phi_functions(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """φ₁(z) = (eᶻ − 1)/z and φ₂(z) = (eᶻ − 1 − z)/z² of exponential integrators (complex)."""
    z = np.asarray(z, dtype=complex)
    phi1 = np.empty_like(z)
    phi2 = np.empty_like(z)
    small = np.abs(z) < _PHI_SERIES_RADIUS
    zs = z[small]
    # series: φ₁ = Σ zᵏ/(k+1)!, φ₂ = Σ zᵏ/(k+2)!
    p1 = np.zeros_like(zs)
    p2 = np.zeros_like(zs)
    term = np.ones_like(zs)
    fact1, fact2 = 1.0, 2.0
    for k in range(12):
        p1 += term / fact1
        p2 += term / fact2
        term = term * zs
        fact1 *= k + 2
        fact2 *= k + 3
    phi1[small] = p1
    phi2[small] = p2
    zl = z[~small]
    em1 = np.expm1(zl)
    phi1[~small] = em1 / zl
    phi2[~small] = (em1 - zl) / zl**2
    return phi1, phi2


@dataclass(frozen=True)
class WheelDrop:
    """The rigid wheel and its fall (Hou et al. eq. 14, gravity on).

    Parameters
    ----------
    mass_kg : float
        Wheel mass carried by this rail, kg.
    drop_height_m : float
        Release height of the wheel's contact point above the undeformed rail, m.
    gravity_m_s2 : float
        Acceleration of gravity, m/s².
    """

    mass_kg: float
    drop_height_m: float
    gravity_m_s2: float

    def __post_init__(self) -> None:
        if not (self.mass_kg > 0 and self.drop_height_m >= 0 and self.gravity_m_s2 > 0):
            raise ModelError("wheel drop: mass and gravity must be > 0, drop height >= 0")

    @property
    def impact_speed_m_s(self) -> float:
        """Free-fall speed at first contact, √(2 g h), m/s."""
        return math.sqrt(2.0 * self.gravity_m_s2 * self.drop_height_m)

    @property
    def fall_time_s(self) -> float:
        """Time from release to first contact, √(2 h / g), s."""
        return math.sqrt(2.0 * self.drop_height_m / self.gravity_m_s2)


@dataclass(frozen=True)
class ContactHistory:
    """Result of the contact loop on the internal time grid (all positive downwards).

    Attributes
    ----------
    dt_s : float
        Internal step, s.
    t0_s : float
        Time of sample 0 measured from the release of the wheel, s.
    force_n : ndarray (n+1,)
        Contact force, N (>= 0).
    wheel_disp_m : ndarray (n+1,)
        Wheel displacement from the position where it first touches the undeformed rail, m,
        positive downwards (−drop height at release).
    wheel_vel_m_s : ndarray (n+1,)
        Wheel velocity, m/s, positive downwards.
    contact_disp_m : ndarray (n+1,)
        Rail displacement at the contact point, m, positive downwards.
    n_newton : int
        Total Newton iterations spent.
    """

    dt_s: float
    t0_s: float
    force_n: np.ndarray
    wheel_disp_m: np.ndarray
    wheel_vel_m_s: np.ndarray
    contact_disp_m: np.ndarray
    n_newton: int = 0
    meta: dict = field(default_factory=dict)

    @property
    def n_steps(self) -> int:
        return int(self.force_n.size - 1)

    @property
    def time_s(self) -> np.ndarray:
        """Sample times from the release of the wheel, s."""
        return self.t0_s + self.dt_s * np.arange(self.force_n.size)

    @property
    def compression_m(self) -> np.ndarray:
        """Contact compression δ = wheel − rail displacement, m (negative = gap)."""
        return self.wheel_disp_m - self.contact_disp_m


def _solve_hertz_step(d0: float, s: float, k: float) -> tuple[float, int]:
    """Root δ of ``δ = d0 − s k δ₊^1.5`` (s > 0): returns (δ, iterations).

    Written in x = √δ: f(x) = s k x³ + x² − d0 is convex and increasing on x > 0, so Newton from
    a start to the right of the root decreases monotonically onto it.
    """
    if d0 <= 0.0:
        return d0, 0
    sk = s * k
    x = min(math.sqrt(d0), (d0 / sk) ** (1.0 / 3.0))  # both over-estimate the root
    for it in range(1, 60):
        f = sk * x * x * x + x * x - d0
        dx = f / (3.0 * sk * x * x + 2.0 * x)
        x -= dx
        if abs(dx) <= _NEWTON_RTOL * x:
            return x * x, it
    raise ModelError("Hertz contact Newton iteration did not converge")


def _contact_steps_py(acc: np.ndarray, kern: np.ndarray, m_steps: int, n0: int,
                      state: np.ndarray, h: float, grav: float, m_w: float, k: float,
                      sk: float, force: np.ndarray, wz: np.ndarray, wv: np.ndarray,
                      uc: np.ndarray) -> int:
    """Steps n0+1 … n0+m_steps of the contact loop (scheme in the module docstring).

    ``acc[j−1]`` enters as the free contact-point displacement of step j (the state at the
    block start and F(n0)); each contact force found is convolved into the later ``acc``
    entries through ``kern``. ``state`` = [wheel displacement, wheel velocity, previous √δ] is
    updated in place, as are ``force``, ``wz``, ``wv``, ``uc`` at n0+1 … n0+m_steps.
    Returns the Newton iterations spent, −1 if one step did not converge.

    Plain Python over scalars and 1-D arrays so that numba can compile it unchanged
    (:func:`_contact_kernel`).
    """
    z, v, x_prev = state[0], state[1], state[2]
    hh = h * h
    f_n = force[n0]
    n_newton = 0
    for j in range(1, m_steps + 1):
        z_free = z + v * h + 0.5 * grav * hh - hh * f_n / (3.0 * m_w)
        u_free = acc[j - 1]
        d0 = z_free - u_free
        if d0 > 0.0:
            # δ = d0 − s k δ^1.5 in x = √δ: f(x) = sk x³ + x² − d0, convex increasing, so
            # a Newton step from any x > 0 lands right of the root and then decreases
            # monotonically onto it; warm start from the previous step's x
            if x_prev > 0.0:
                x = x_prev
            else:
                x = min(math.sqrt(d0), (d0 / sk) ** (1.0 / 3.0))
            converged = False
            for _ in range(60):
                dx = (sk * x * x * x + x * x - d0) / (3.0 * sk * x * x + 2.0 * x)
                x -= dx
                n_newton += 1
                if abs(dx) <= _NEWTON_RTOL * x:
                    converged = True
                    break
            if not converged:
                return -1
            x_prev = x
            f_next = k * x * x * x
            for i in range(j, m_steps):
                acc[i] += f_next * kern[i - j + 1]
        else:
            x_prev = 0.0
            f_next = 0.0
        z = z_free - hh * f_next / (6.0 * m_w)
        v = v + grav * h - 0.5 * h * (f_n + f_next) / m_w
        f_n = f_next
        i = n0 + j
        force[i] = f_next
        wz[i] = z
        wv[i] = v
        uc[i] = u_free + kern[0] * f_next
    state[0], state[1], state[2] = z, v, x_prev
    return n_newton


@functools.cache
def _contact_kernel() -> Callable[..., int]:
    """:func:`_contact_steps_py` compiled by numba (cached on disk), or as is without numba.

    dropkit choice: the contact loop is a scalar recursion (one Newton solve per step) that
    numpy cannot vectorise; compiled it is no longer a cost that matters
    (docs/benchmarks-simulate.md).
    """
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is a dependency; the same code runs as is
        return _contact_steps_py
    return numba.njit(cache=True, nogil=True)(_contact_steps_py)


@on_one_blas_thread
def integrate_contact(
    track: ModalStateSpace,
    contact: HertzContact,
    wheel: WheelDrop,
    *,
    dt_s: float,
    duration_s: float,
    start: str = "contact",
    progress: Callable[[float], None] | None = None,
) -> ContactHistory:
    """March the wheel–track system through the drop (scheme in the module docstring).

    Parameters
    ----------
    track : ModalStateSpace
        The linear track, at rest and unloaded at the start.
    contact : HertzContact
        Wheel–rail contact law (Hou et al. eq. 15).
    wheel : WheelDrop
        Wheel mass, drop height, gravity.
    dt_s : float
        Internal time step, s.
    duration_s : float
        Simulated time after the start, s.
    start : {"contact", "release"}
        ``"contact"``: start at first touch with the free-fall speed √(2 g h) (the free fall
        is exact, the track at rest); ``"release"``: start at release and integrate the fall.
    progress : callable, optional
        Called with the fraction done (0–1) now and then.

    Returns
    -------
    ContactHistory
    """
    if not (0 < dt_s < math.inf and 0 < duration_s < math.inf):
        raise ModelError(f"dt_s and duration_s must be finite and > 0, got dt_s = {dt_s!r} s, "
                         f"duration_s = {duration_s!r} s")
    n = int(round(duration_s / dt_s))
    h = dt_s
    lam = track.eigvals
    phi1, phi2 = phi_functions(lam * h)
    e = np.exp(lam * h)
    g_now = track.input * h * (phi1 - phi2)  # weight of F(n)
    g_next = track.input * h * phi2  # weight of F(n+1)
    c_row = track.contact_row
    c_next = float(np.real(c_row @ g_next))
    r = track.residual_contact_m_per_n
    m_w, grav = wheel.mass_kg, wheel.gravity_m_s2
    # wheel advances exactly for a linear force: z += v h + g h²/2 − h²(F_n/3 + F_{n+1}/6)/m
    s = h * h / (6.0 * m_w) + c_next + r
    if not s > 0:
        raise ModelError(f"non-positive step compliance {s:.3e} m/N")
    k = contact.k_n_m15

    if start == "contact":
        t0, z, v = wheel.fall_time_s, 0.0, wheel.impact_speed_m_s
    elif start == "release":
        t0, z, v = 0.0, -wheel.drop_height_m, 0.0
    else:
        raise ModelError(f"start must be 'contact' or 'release', got {start!r}")

    force = np.zeros(n + 1)
    wz = np.zeros(n + 1)
    wv = np.zeros(n + 1)
    uc = np.zeros(n + 1)
    wz[0], wv[0] = z, v
    n_modes = lam.size
    q = np.zeros(n_modes, dtype=complex)
    n_newton = 0
    # Blocks of nb steps: the contact-point displacement inside a block is
    #   u(n0+j) = Re(c e^j q(n0)) + kin[j] F(n0) + Σ_{1<=i<=j} kern[j−i] F(n0+i)
    # (kern: the exact discrete impulse response of the contact point, kern[0] incl. the
    # residual flexibility), so each step is scalar work (compiled: :func:`_contact_steps_py`)
    # plus one short axpy while in contact; q is advanced once per block by two real
    # matrix-vector products (real and imaginary parts stacked: half the flops of complex).
    nb = _BLOCK_STEPS
    powers = np.exp(np.outer(np.arange(nb + 1), lam * h))  # e^{jλh}, j = 0..nb
    free_rows = powers[1:] * c_row[None, :]  # row j−1 → Re(c e^j q)
    free_ri = np.hstack([free_rows.real, -free_rows.imag])  # Re(R q) = [Re R, −Im R]·[Re q; Im q]
    kern = np.empty(nb + 1)
    kern[0] = c_next + r
    kern[1:] = np.real(powers[:-1] @ (c_row * (g_now + e * g_next)))
    kin = np.zeros(nb + 1)
    kin[1:] = np.real(powers[:-1] @ (c_row * g_now))
    # q(n0+nb) = e^{nb λh} q(n0) + Σ_j w[:, j] F(n0+j): column j collects the weights of F(n0+j)
    w_blk = np.zeros((n_modes, nb + 1), dtype=complex)
    w_blk[:, :nb] = powers[nb - 1 :: -1].T * g_now[:, None]
    w_blk[:, 1:] += powers[nb - 1 :: -1].T * g_next[:, None]
    w_ri = np.vstack([w_blk.real, w_blk.imag])
    e_nb = powers[nb]
    steps = _contact_kernel()
    state = np.array([z, v, 0.0])  # wheel displacement, velocity, previous √δ (warm start)
    qri = np.zeros(2 * n_modes)
    blocks = range(0, n, nb)
    for b_idx, n0 in enumerate(blocks):
        m_steps = min(nb, n - n0)
        qri[:n_modes], qri[n_modes:] = q.real, q.imag
        acc = free_ri[:m_steps] @ qri + kin[1 : m_steps + 1] * force[n0]
        it = steps(acc, kern, m_steps, n0, state, h, grav, m_w, k, s * k, force, wz, wv, uc)
        if it < 0:
            raise ModelError("Hertz contact Newton iteration did not converge")
        n_newton += it
        if m_steps == nb:  # (after a last, partial block the state is not needed)
            wq = w_ri @ force[n0 : n0 + nb + 1]
            q = e_nb * q + (wq[:n_modes] + 1j * wq[n_modes:])
        if progress is not None and b_idx % 16 == 0:
            progress(n0 / n)
    if progress is not None:
        progress(1.0)
    return ContactHistory(
        dt_s=h,
        t0_s=t0,
        force_n=force,
        wheel_disp_m=wz,
        wheel_vel_m_s=wv,
        contact_disp_m=uc,
        n_newton=n_newton,
        meta={"start": start, "n_modes": track.n_modes},
    )
