"""Recorded outputs of the track from the contact force history.

Recorded responses are linear in the force history, so they are computed after the scalar
contact loop (:func:`dropkit.sim._integrate.integrate_contact`) by FFT convolution of the force
with each output's exact discrete impulse response: the same modal recursion with a force linear
over each step, without per-step work for outputs; each mode's share of the response is
evaluated only while it is above round-off.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.signal import fftconvolve

from dropkit.errors import ModelError
from dropkit.sim._blas import on_one_blas_thread
from dropkit.sim._integrate import phi_functions
from dropkit.sim._statespace import ModalStateSpace

#: a mode's share of an output's discrete impulse response counts as gone once it is below
#: this fraction of the largest modal coefficient of that output (round-off level)
_KERNEL_RTOL = 1e-16


@on_one_blas_thread
def track_response(
    track: ModalStateSpace,
    force_n: np.ndarray,
    *,
    dt_s: float,
    quantity: str | Sequence[tuple[float, float, float]],
    names: Sequence[str] | None = None,
    block: int = 512,
) -> np.ndarray:
    """Outputs of the track driven by the piecewise-linear force history ``force_n``.

    Exactly the modal recursion of :func:`dropkit.sim._integrate.integrate_contact`, evaluated
    as a convolution of the force with each output's discrete impulse response (FFT), so it
    costs no per-step work.

    Parameters
    ----------
    track : ModalStateSpace
    force_n : ndarray (n+1,)
        Contact force on the internal grid, N; the track is at rest before sample 0 and
        ``force_n[0]`` must be 0 (the first touch).
    dt_s : float
        Internal step, s.
    quantity : {"displacement", "velocity", "acceleration"} or sequence of (a, b, c)
        The quantity of every selected output, or per selected output the weights of a linear
        combination a·displacement + b·velocity + c·acceleration (e.g. a spring-damper force
        k·u + c·u̇ in one pass). Displacement includes the residual (static) flexibility;
        velocity and acceleration are those of the kept modes (the residual part is
        quasi-static and above the modal band).
    names : sequence of str, optional
        Output names to return (default all, in ``track.output_names`` order).

    Returns
    -------
    ndarray (n_sel, n+1)
        m, m/s or m/s² (or the combination's unit), positive downwards.
    """
    f = np.asarray(force_n, dtype=float)
    if f.size == 0 or f[0] != 0.0:
        raise ModelError("track_response needs a force history starting from rest (F[0] = 0)")
    sel = (
        list(range(len(track.output_names)))
        if names is None
        else [track.output_names.index(nm) for nm in names]
    )
    unit = {"displacement": (1.0, 0.0, 0.0), "velocity": (0.0, 1.0, 0.0),
            "acceleration": (0.0, 0.0, 1.0)}
    if isinstance(quantity, str):
        if quantity not in unit:
            raise ModelError("quantity must be displacement/velocity/acceleration: "
                             f"{quantity!r}")
        weights = np.array([unit[quantity]] * len(sel))
    else:
        weights = np.asarray(quantity, dtype=float).reshape(-1, 3)
        if weights.shape[0] != len(sel):
            raise ModelError(f"track_response: {weights.shape[0]} weight triples for "
                             f"{len(sel)} outputs")
    rows = track.output_rows[sel]
    lam = track.eigvals
    h = dt_s
    wd, wv, wa = (weights[:, i : i + 1] for i in range(3))
    # d/dt of Re Σ R q is Re Σ R (λ q + β F): velocity rows R λ with a feed-through
    # Re(R β) F, acceleration rows R λ² with Re(R λ β) F
    r_rows = rows * (wd + wv * lam + wa * lam**2)
    feed = (wd[:, 0] * track.residual_outputs_m_per_n[sel]
            + np.real((rows * (wv + wa * lam)) @ track.input))
    phi1, phi2 = phi_functions(lam * h)
    e = np.exp(lam * h)
    g_now = track.input * h * (phi1 - phi2)
    g_next = track.input * h * phi2
    # impulse response: y(n) = Σ_m kern[n−m] F(m); kern[0] = Re Σ R g_next + feed,
    # kern[k>=1] = Re Σ R e^{k−1} (g_now + e g_next)
    n_s = f.size
    kern = np.zeros((len(sel), n_s))
    kern[:, 0] = np.real(r_rows @ g_next) + feed
    coef = r_rows * (g_now + e * g_next)[None, :]  # (n_out, n_modes)
    # mode j's term |coef_ij| |e_j|^k drops below _KERNEL_RTOL × the output's largest
    # coefficient after k_end_j steps; it is evaluated only up to there (dropkit choice: the
    # well damped modes die within a few ms, the kernel runs for the whole record)
    mag = np.abs(coef)
    ln_e = np.log(np.abs(e))
    with np.errstate(divide="ignore", invalid="ignore"):
        k_need = np.log(_KERNEL_RTOL * mag.max(axis=1, keepdims=True) / mag) / ln_e[None, :]
    k_end = np.where(ln_e < 0, np.max(np.nan_to_num(k_need, nan=-1.0, posinf=-1.0), axis=0),
                     np.inf)
    order = np.argsort(-k_end)  # longest-lived first: the live modes are a prefix
    k_end, coef, lam_o = k_end[order], coef[:, order], lam[order]
    cur = np.exp(np.outer(np.arange(block), lam_o * h))  # e^{k λh}, k = 0..block−1
    step_block = np.exp(lam_o * h * block)
    for k0 in range(1, n_s, block):  # kern[k] = Re Σ coef e^{k−1}
        n_live = int(np.count_nonzero(k_end >= k0 - 1))
        if n_live == 0:
            break
        k1 = min(n_s, k0 + block)
        cur = cur[:, :n_live]
        kern[:, k0:k1] = np.real(cur[: k1 - k0] @ coef[:, :n_live].T).T
        cur = cur * step_block[None, :n_live]
    return fftconvolve(kern, f[None, :], axes=1)[:, :n_s]
