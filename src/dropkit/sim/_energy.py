"""Energy balance of a simulated drop: the wheel, the Hertz contact and the work into the track.

The wheel (rigid, z positive down from the touch point) obeys m z̈ = m g − F (Hou et al.
eq. 14), the contact F = k_H δ₊^1.5 with δ = z − u_c (eq. 15), and the track is linear and
passive, at rest at the touch. With

    E_w = ½ m ż² − m g z                 kinetic + gravitational energy of the wheel
    V_c = ∫ F dδ = (2/5) k_H δ₊^(5/2)    elastic energy of the Hertz contact (Johnson 1985, §11.4)
    W_t = ∫ F u̇_c dt                     work of the contact force on the rail = the track's
                                         stored (½ u̇ᵀM u̇ + ½ uᵀK u) + dissipated (∫ u̇ᵀC u̇ dt)

the work–energy theorem (e.g. Meriam & Kraige, *Engineering Mechanics: Dynamics*, §3/7:
U'₁₋₂ = ΔT + ΔV_g + ΔV_e, here with no external work) gives d/dt (E_w + V_c + W_t) = −F ż +
F (ż − u̇_c) + F u̇_c = 0, hence E_w + V_c + W_t = m g h at every instant (E_w = m g h at the
release and at the touch). W_t is integrated from the contact loop's own history by the
trapezoidal rule, ½ (F_n + F_n+1)(u_c,n+1 − u_c,n), exact for the scheme's piecewise-linear
force on the quasi-static residual flexibility. A drop whose residual leaves
:data:`ENERGY_TOLERANCE` of m g h is an error, not a result (:meth:`EnergyBalance.check`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dropkit.errors import ModelError
from dropkit.sim._integrate import ContactHistory, WheelDrop
from dropkit.sim.contact import HertzContact

#: largest accepted |E_w + V_c + W_t − m g h| over a drop, as a fraction of m g h (dropkit
#: choice: ten times the scheme's own residual at the chosen contact step, dropkit.sim.drop)
ENERGY_TOLERANCE = 0.01


@dataclass(frozen=True)
class EnergyBalance:
    """Energies of a drop, J (module docstring); the parts are those at the end of the drop.

    Attributes
    ----------
    initial_j : float
        m g h, the wheel's energy at the release (and at the touch).
    wheel_j, contact_j, track_j : float
        E_w, V_c and W_t at the end of the drop.
    max_residual_j : float
        max over the drop of |E_w + V_c + W_t − m g h|.
    t_max_residual_s : float
        When that maximum occurred, s from the release.
    """

    initial_j: float
    wheel_j: float
    contact_j: float
    track_j: float
    max_residual_j: float
    t_max_residual_s: float

    @property
    def relative_error(self) -> float:
        """``max_residual_j`` / ``initial_j``."""
        return self.max_residual_j / self.initial_j

    def check(self, *, dt_s: float) -> None:
        """Raise :class:`ModelError` (one line with the numbers) when the balance is off by
        more than :data:`ENERGY_TOLERANCE`; ``dt_s`` (the internal step, s) is named in it."""
        if not self.relative_error <= ENERGY_TOLERANCE:  # also catches nan
            raise ModelError(
                f"energy balance of the drop off by {100 * self.relative_error:.3g} % of "
                f"m g h = {self.initial_j:.4g} J at t = {self.t_max_residual_s:.4g} s (limit "
                f"{100 * ENERGY_TOLERANCE:g} %; at the end wheel {self.wheel_j:.4g} J + contact "
                f"{self.contact_j:.4g} J + work into the track {self.track_j:.4g} J): the "
                f"integration with the internal step {dt_s:.3g} s is not a solution of this "
                "parameter set")

    def to_dict(self) -> dict[str, Any]:
        return {"initial_j": self.initial_j, "wheel_j": self.wheel_j,
                "contact_j": self.contact_j, "track_j": self.track_j,
                "max_residual_j": self.max_residual_j,
                "t_max_residual_s": self.t_max_residual_s,
                "relative_error": self.relative_error, "tolerance": ENERGY_TOLERANCE}


def energy_balance(hist: ContactHistory, contact: HertzContact, wheel: WheelDrop
                   ) -> EnergyBalance:
    """The energy balance of the contact loop's history ``hist`` (module docstring); the drop
    height must be > 0 (the balance is relative to m g h)."""
    if not wheel.drop_height_m > 0:
        raise ModelError(f"energy balance: needs a drop height > 0 m, got {wheel.drop_height_m}")
    m, g = wheel.mass_kg, wheel.gravity_m_s2
    f, z, v, u = hist.force_n, hist.wheel_disp_m, hist.wheel_vel_m_s, hist.contact_disp_m
    delta = np.maximum(z - u, 0.0)
    wheel_j = 0.5 * m * v * v - m * g * z
    contact_j = 0.4 * contact.k_n_m15 * delta * delta * np.sqrt(delta)
    track_j = np.zeros_like(f)
    np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(u), out=track_j[1:])
    initial = m * g * wheel.drop_height_m
    residual = np.abs(wheel_j + contact_j + track_j - initial)
    i = int(np.argmax(residual))  # the first nan, if any
    return EnergyBalance(initial_j=initial, wheel_j=float(wheel_j[-1]),
                         contact_j=float(contact_j[-1]), track_j=float(track_j[-1]),
                         max_residual_j=float(residual[i]),
                         t_max_residual_s=float(hist.t0_s + i * hist.dt_s))


def track_energy(mass: Any, damping: Any, stiffness: Any, disp_m: np.ndarray,
                 vel_m_s: np.ndarray, *, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The track's own side of W_t from a full state history: stored ½ u̇ᵀM u̇ + ½ uᵀK u and
    dissipated ∫ u̇ᵀC u̇ dt (trapezoidal rule), J per step.

    Every dashpot of the model is in C, the Maxwell branches' of a viscoelastic spring too
    (:func:`dropkit.sim.layers.support_chain`): their internal nodes are DOFs of u, so the
    internal variables' dissipation is part of the second term. For a passive track driven only
    by the contact force, stored + dissipated = W_t (the module docstring's balance).

    Parameters
    ----------
    mass, damping, stiffness : sparse or ndarray (n_dof, n_dof)
        M (kg), C (N s/m), K (N/m).
    disp_m, vel_m_s : ndarray (n_steps, n_dof)
        u (m) and u̇ (m/s) at each step.
    dt_s : float
        The step, s.

    Returns
    -------
    stored_j, dissipated_j : ndarray (n_steps,)
    """
    def quad(a: Any, x: np.ndarray) -> np.ndarray:
        return np.einsum("ij,ij->i", x, np.asarray((a @ x.T).T))

    stored = 0.5 * quad(mass, vel_m_s) + 0.5 * quad(stiffness, disp_m)
    power = quad(damping, vel_m_s)
    dissipated = np.zeros_like(power)
    np.cumsum(0.5 * (power[1:] + power[:-1]) * dt_s, out=dissipated[1:])
    return stored, dissipated
