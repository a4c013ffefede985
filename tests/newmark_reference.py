"""The tests' independent reference of a drop: average-acceleration Newmark on the full
(dense) FE matrices, the wheel by the same rule, Hertz solved per step."""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla

from dropkit.sim._integrate import _solve_hertz_step
from dropkit.sim.drop import hertz_for

#: standard gravity, m/s² (the drop's)
G = 9.80665


def newmark_states(model, params, *, dt: float, n: int):
    """Independent reference: average-acceleration Newmark on the full (dense) augmented
    matrices (internal Maxwell nodes included), the wheel by the same rule, Hertz solved per
    step; returns the contact force and the full displacement and velocity histories (DOFs
    positive down)."""
    m_, c_, k_ = (a.toarray() for a in (model.M, model.C, model.K))
    lu = sla.lu_factor(k_ + 2 / dt * c_ + 4 / dt**2 * m_)
    b = model.contact_vector
    w = sla.lu_solve(lu, b)
    kh, mw = hertz_for(params).k_n_m15, params.wheel.mass_kg
    u, v, a = (np.zeros(b.size) for _ in range(3))
    z, vz, az = 0.0, math.sqrt(2 * G * params.drop.height_m), G
    s = dt * dt / (4 * mw) + b @ w
    force, disp, vel = np.zeros(n + 1), np.zeros((n + 1, b.size)), np.zeros((n + 1, b.size))
    for i in range(n):
        up = sla.lu_solve(lu, m_ @ (4 / dt**2 * u + 4 / dt * v + a) + c_ @ (2 / dt * u + v))
        d, _ = _solve_hertz_step(z + dt * vz + 0.25 * dt * dt * (az + G) - b @ up, s, kh)
        f = kh * d**1.5 if d > 0 else 0.0
        un = up + w * f
        an = 4 / dt**2 * (un - u) - 4 / dt * v - a
        v, u, a = v + 0.5 * dt * (a + an), un, an
        azn = G - f / mw
        z, vz, az = z + dt * vz + 0.25 * dt * dt * (az + azn), vz + 0.5 * dt * (az + azn), azn
        force[i + 1], disp[i + 1], vel[i + 1] = f, u, v
    return force, disp, vel
