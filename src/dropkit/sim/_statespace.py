"""The linear track as the time integrator sees it: reduced second-order system, first-order
state space, complex modes.

Three stages, each a frozen dataclass:

1. :class:`ReducedSystem` — ``M q̈ + C q̇ + K q = g F`` (small, dense; from
   :func:`dropkit.sim._reduction.reduce_track`), with the static flexibility the reduction left
   out;
2. :class:`FirstOrderSystem` — ``ẏ = A y + b F`` with displacement rows on the state and the
   exact static flexibilities; :meth:`FirstOrderSystem.from_second_order` is the balanced
   companion form of a :class:`ReducedSystem`. A model with first-order internal variables
   (e.g. the dashpot states of viscoelastic layers, which have no mass) appends them as
   further states of A: nothing downstream assumes a second-order origin;
3. :class:`ModalStateSpace` — the complex modes ``q̇_j = λ_j q_j + β_j F`` of a first-order
   system (one per conjugate pair), what :func:`dropkit.sim._integrate.integrate_contact` and
   :func:`dropkit.sim._response.track_response` advance exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from dropkit.errors import ModelError
from dropkit.sim._blas import on_one_blas_thread


@dataclass(frozen=True)
class ReducedSystem:
    """A small dense linear track ``M q̈ + C q̇ + K q = g F`` as seen by the integrator.

    Parameters
    ----------
    mass, damping, stiffness : ndarray, shape (n, n)
        Reduced matrices (kg, N s/m, N/m in modal or physical coordinates).
    contact : ndarray, shape (n,)
        Generalised load of a unit downward contact force; the contact-point displacement is
        ``contact @ q`` (reciprocity), m.
    outputs : ndarray, shape (n_out, n)
        Rows giving recorded physical displacements ``outputs @ q`` (m, positive downwards).
    output_names : tuple of str
        One name per output row.
    residual_contact_m_per_n : float
        Static flexibility at the contact point of what the reduction left out, m/N
        (``b^T K⁻¹ b − g^T K_r⁻¹ g``; 0 for an unreduced model).
    residual_outputs_m_per_n : ndarray, shape (n_out,)
        Same for each output (``s_i^T K⁻¹ b − …``), m/N.
    """

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    contact: np.ndarray
    outputs: np.ndarray
    output_names: tuple[str, ...]
    residual_contact_m_per_n: float = 0.0
    residual_outputs_m_per_n: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = np.asarray(self.mass).shape[0]
        for name in ("mass", "damping", "stiffness"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (n, n):
                raise ModelError(f"ReducedSystem.{name} must be {n}×{n}, got {a.shape}")
            object.__setattr__(self, name, a)
        g = np.asarray(self.contact, dtype=float).reshape(-1)
        out = np.atleast_2d(np.asarray(self.outputs, dtype=float))
        if g.shape != (n,) or out.shape[1] != n:
            raise ModelError("ReducedSystem: contact/outputs do not match the system size")
        if len(self.output_names) != out.shape[0]:
            raise ModelError("ReducedSystem: one output name per output row")
        res = (
            np.zeros(out.shape[0])
            if self.residual_outputs_m_per_n is None
            else np.asarray(self.residual_outputs_m_per_n, dtype=float).reshape(-1)
        )
        if res.shape != (out.shape[0],):
            raise ModelError("ReducedSystem: one residual flexibility per output")
        if self.residual_contact_m_per_n < 0:
            raise ModelError("ReducedSystem: residual flexibility must be >= 0")
        object.__setattr__(self, "contact", g)
        object.__setattr__(self, "outputs", out)
        object.__setattr__(self, "output_names", tuple(self.output_names))
        object.__setattr__(self, "residual_outputs_m_per_n", res)


@dataclass(frozen=True)
class FirstOrderSystem:
    """A linear track in first-order form ``ẏ = A y + b F`` (positive down, as the integrator).

    Parameters
    ----------
    state : ndarray, shape (N, N)
        A, 1/s (real).
    input : ndarray, shape (N,)
        b: the state rate per unit contact force.
    contact : ndarray, shape (N,)
        Displacement of the contact point per state, ``contact @ y`` (m).
    outputs : ndarray, shape (n_out, N)
        Displacement of each output per state (m).
    output_names : tuple of str
        One name per output row.
    static_contact_m_per_n : float
        The exact static flexibility at the contact point, m/N: ``−contact A⁻¹ b`` plus the
        static flexibility of what the reduction left out.
    static_outputs_m_per_n : ndarray, shape (n_out,)
        The same for each output, m/N.
    """

    state: np.ndarray
    input: np.ndarray
    contact: np.ndarray
    outputs: np.ndarray
    output_names: tuple[str, ...]
    static_contact_m_per_n: float
    static_outputs_m_per_n: np.ndarray

    @classmethod
    def from_second_order(cls, system: ReducedSystem) -> FirstOrderSystem:
        """The balanced companion form of ``M q̈ + C q̇ + K q = g F``: y = [S q; q̇] with
        S = √(diag K / diag M), which keeps A well scaled when the natural frequencies span
        decades; the static flexibilities from K⁻¹ g (exact) plus the reduction's residual."""
        m, c, k = system.mass, system.damping, system.stiffness
        n = m.shape[0]
        try:
            chol = sla.cho_factor(m, check_finite=False)
            m_inv = sla.cho_solve(chol, np.column_stack([k, c, system.contact]),
                                  check_finite=False)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise ModelError(f"reduced mass matrix is not positive definite: {exc}") from exc
        m_inv_k, m_inv_c, m_inv_g = m_inv[:, :n], m_inv[:, n : 2 * n], m_inv[:, 2 * n]
        dk, dm = np.diag(k), np.diag(m)
        scale = np.sqrt(np.where((dk > 0) & (dm > 0), dk / np.where(dm > 0, dm, 1.0), 1.0))
        a = np.block(
            [[np.zeros((n, n)), np.diag(scale)], [-m_inv_k / scale[None, :], -m_inv_c]]
        )
        try:
            k_inv_g = sla.solve(k, system.contact, assume_a="sym")
        except np.linalg.LinAlgError as exc:
            raise ModelError(f"reduced stiffness matrix is singular: {exc}") from exc
        zeros = np.zeros((system.outputs.shape[0], n))
        return cls(
            state=a, input=np.concatenate([np.zeros(n), m_inv_g]),
            contact=np.concatenate([system.contact / scale, np.zeros(n)]),
            outputs=np.hstack([system.outputs / scale[None, :], zeros]),
            output_names=system.output_names,
            static_contact_m_per_n=float(system.contact @ k_inv_g)
            + system.residual_contact_m_per_n,
            static_outputs_m_per_n=system.outputs @ k_inv_g + system.residual_outputs_m_per_n,
        )


@dataclass(frozen=True)
class ModalStateSpace:
    """The track in complex modal coordinates ``q̇_j = λ_j q_j + β_j F`` (one per conjugate pair).

    Physical displacements are ``Re Σ_j rows[:, j] q_j`` with the conjugate partner folded into
    the row (factor 2; real, over-damped modes have factor 1).

    Attributes
    ----------
    eigvals : ndarray (n,) complex
        λ_j, 1/s (Im λ >= 0).
    input : ndarray (n,) complex
        β_j, modal participation of a unit contact force, 1/(N s)·(modal unit).
    contact_row : ndarray (n,) complex
        Displacement of the contact point per modal coordinate (factor folded in).
    output_rows : ndarray (n_out, n) complex
        Displacement of each output per modal coordinate.
    residual_contact_m_per_n, residual_outputs_m_per_n
        Static flexibility of everything not represented by the kept modes, m/N.
    output_names : tuple of str
    """

    eigvals: np.ndarray
    input: np.ndarray
    contact_row: np.ndarray
    output_rows: np.ndarray
    residual_contact_m_per_n: float
    residual_outputs_m_per_n: np.ndarray
    output_names: tuple[str, ...]

    @property
    def n_modes(self) -> int:
        """Number of kept complex modes (conjugate pairs count once)."""
        return int(self.eigvals.size)

    @property
    def freq_hz(self) -> np.ndarray:
        """Undamped natural frequency |λ|/2π of each kept mode, Hz."""
        return np.abs(self.eigvals) / (2 * np.pi)

    @classmethod
    def from_reduced(
        cls, system: ReducedSystem, *, f_max_hz: float | None = None
    ) -> ModalStateSpace:
        """Complex modes of ``system`` (:meth:`from_first_order` of its
        :meth:`FirstOrderSystem.from_second_order` form)."""
        return cls.from_first_order(FirstOrderSystem.from_second_order(system),
                                    f_max_hz=f_max_hz)

    @classmethod
    @on_one_blas_thread
    def from_first_order(
        cls, system: FirstOrderSystem, *, f_max_hz: float | None = None
    ) -> ModalStateSpace:
        """Complex modes of ``system``; keep those with |λ|/2π <= ``f_max_hz`` (all if None).

        The static flexibility of the dropped complex modes is added to the residuals, so the
        static response is exact whatever is kept.
        """
        try:
            lam, vec = sla.eig(system.state, check_finite=False)
            if not np.all(np.isfinite(lam)):
                raise ModelError("complex modes: eigenvalue solution failed")
            beta = np.linalg.solve(vec, system.input)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise ModelError(
                f"complex modes of the reduced system: {exc} (defective or ill-conditioned "
                "state matrix; check the parameter set)"
            ) from exc
        upper = lam.imag > 0
        real = lam.imag == 0
        keep = upper | real
        weight = np.where(upper, 2.0, 1.0)
        if f_max_hz is not None:
            keep &= np.abs(lam) <= 2 * np.pi * f_max_hz
        lam_k = lam[keep]
        beta_k = beta[keep]
        w_k = weight[keep]
        contact_row = w_k * (system.contact @ vec[:, keep])
        output_rows = w_k[None, :] * (system.outputs @ vec[:, keep])
        # static part carried by the kept modes: q = −β F / λ
        kept_contact = float(np.real(np.sum(contact_row * (-beta_k / lam_k))))
        kept_out = np.real(output_rows @ (-beta_k / lam_k))
        static_contact = system.static_contact_m_per_n
        # With non-proportional damping one complex (or over-damped real) mode's static share
        # −Re(c β/λ) can be negative, so the residual of the dropped ones may be slightly
        # negative; what must stay positive is the step compliance (checked by the integrator).
        res_c = static_contact - kept_contact
        if res_c < -1e-3 * abs(static_contact):
            raise ModelError(
                f"residual flexibility {res_c:.3e} m/N of {static_contact:.3e}: the dropped "
                "modes carry a large negative static share (inconsistent basis)"
            )
        order = np.argsort(np.abs(lam_k))
        return cls(
            eigvals=lam_k[order],
            input=beta_k[order],
            contact_row=contact_row[order],
            output_rows=output_rows[:, order],
            residual_contact_m_per_n=res_c,
            residual_outputs_m_per_n=np.asarray(system.static_outputs_m_per_n - kept_out,
                                                dtype=float),
            output_names=system.output_names,
        )
