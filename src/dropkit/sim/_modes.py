"""Modal basis of the linear track, complex modes of its damped reduction, residual flexibility.

Three steps (what both the modal receptance and the time integrator use):

1. **Undamped modes** ``K φ = ω² M φ`` up to ``f_max_hz`` (or the lowest ``n_modes``), mass
   normalised (Φᵀ M Φ = I): :func:`modal_basis`. The reduced equations are
   ``q̈ + C_r q̇ + Ω² q = Φᵀ f`` with the **full** projected damping ``C_r = Φᵀ C Φ``. The pads,
   ballast, subgrade (and mat) dampers make C strongly non-proportional, so C_r is not diagonal
   and is kept whole.
2. **Complex modes** of the reduced quadratic eigenproblem ``(λ² I + λ C_r + Ω²) ψ = 0``
   (2n eigenpairs from the state-space matrix [[0, I], [−Ω², −C_r]]): :func:`complex_modes`.
   Because I, C_r, Ω² are symmetric, left and right eigenvectors coincide (unconjugated), and the
   reduced dynamic flexibility has the partial-fraction form (Tisseur & Meerbergen 2001, eq. 3.8)

       (s² I + s C_r + Ω²)⁻¹ = Σ_j ψ_j ψ_jᵀ / (a_j (s − λ_j)),   a_j = ψ_jᵀ (2 λ_j I + C_r) ψ_j,

   with s = iω. In the time domain the same expansion decouples: ``ż_j = λ_j z_j + ψ_jᵀ Φᵀ f /
   a_j``, ``q = Σ ψ_j z_j`` — exact first-order modal equations for an exponential integrator.
   With all modes kept this is the full model, so the modal answer converges to the direct one.
3. **Residual flexibility** of the truncated modes between a load vector b and an output vector
   c: ``R = cᵀ K⁻¹ b − Σ_kept (cᵀφ)(φᵀb)/ω²`` (static correction; e.g. Craig & Kurdila,
   *Fundamentals of Structural Dynamics*, 2006, Sec. 14.6). :func:`residual_shape` gives the
   vector ``K⁻¹ b − Φ Ω⁻² Φᵀ b`` for any output.

References
----------
F. Tisseur, K. Meerbergen, "The quadratic eigenvalue problem", SIAM Review 43 (2001) 235–286.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl
import scipy.sparse.linalg as spl

from dropkit.errors import ModelError
from dropkit.sim._blas import one_blas_thread
from dropkit.sim._track import TrackModel


@dataclass(frozen=True)
class ModalBasis:
    """Undamped, mass-normalised modes and the full projected damping.

    Attributes
    ----------
    omega_rad_s : ndarray
        Natural angular frequencies ω_k [rad/s], ascending, (n,).
    shapes : ndarray
        Φ (n_dof, n), Φᵀ M Φ = I, Φᵀ K Φ = diag(ω²) [m/√kg].
    damping : ndarray
        C_r = Φᵀ C Φ (n, n) [1/s], full (non-proportional).
    """

    omega_rad_s: np.ndarray
    shapes: np.ndarray
    damping: np.ndarray

    @property
    def n_modes(self) -> int:
        """Number of kept modes."""
        return len(self.omega_rad_s)

    @property
    def freq_hz(self) -> np.ndarray:
        """Natural frequencies [Hz]."""
        return self.omega_rad_s / (2 * np.pi)

    def project(self, vector: np.ndarray) -> np.ndarray:
        """Φᵀ v (modal force of a nodal load vector, or modal participation of an output)."""
        return self.shapes.T @ np.asarray(vector, dtype=float)

    def truncate(self, n_modes: int) -> ModalBasis:
        """The basis of the lowest ``n_modes`` modes (a new object)."""
        if not 1 <= n_modes <= self.n_modes:
            raise ModelError(f"cannot keep {n_modes} of {self.n_modes} modes")
        return ModalBasis(self.omega_rad_s[:n_modes], self.shapes[:, :n_modes],
                          self.damping[:n_modes, :n_modes])

    def non_proportionality(self) -> float:
        """max over i ≠ j of |c_ij| / √(c_ii c_jj) of C_r: 0 for proportional (e.g. Rayleigh)
        damping, at most 1 (C_r is positive semi-definite)."""
        d = np.sqrt(np.abs(np.diag(self.damping)))
        d[d == 0] = np.inf
        g = np.abs(self.damping) / np.outer(d, d)
        np.fill_diagonal(g, 0.0)
        return float(g.max()) if g.size else 0.0


def modal_basis(model: TrackModel, *, f_max_hz: float | None = None,
                n_modes: int | None = None) -> ModalBasis:
    """Undamped modes of the track below ``f_max_hz`` or the lowest ``n_modes``.

    Parameters
    ----------
    model : TrackModel
        From :func:`dropkit.sim._track.build_track`; needs a positive-definite M (a mat model
        with ``mat.node = "mass"``).
    f_max_hz : float, optional
        Keep all modes with f ≤ f_max_hz [Hz].
    n_modes : int, optional
        Keep the lowest n_modes (exactly one of the two must be given).

    Returns
    -------
    ModalBasis

    Notes
    -----
    Dense solution (Cholesky of M, then LAPACK ``syevr`` on L⁻¹ K L⁻ᵀ for the selected
    eigenvalues): for the default ~1500 DOFs this takes about a second on one core and is exact
    to round-off, which a Lanczos iteration for hundreds of modes would not beat.
    """
    if (f_max_hz is None) == (n_modes is None):
        raise ModelError("give exactly one of f_max_hz and n_modes")
    with one_blas_thread():
        return _modal_basis(model, f_max_hz, n_modes)


def _modal_basis(model: TrackModel, f_max_hz: float | None, n_modes: int | None) -> ModalBasis:
    n = model.n_dof
    M = model.M.toarray()
    if np.any(np.diag(M) <= 0.0):
        raise ModelError("the modal basis needs a mass on every DOF (use mat.node = 'mass')")
    try:
        L = sl.cholesky(M, lower=True)
    except np.linalg.LinAlgError:
        raise ModelError("mass matrix is not positive definite") from None
    A = sl.solve_triangular(L, model.K.toarray(), lower=True)
    A = sl.solve_triangular(L, A.T, lower=True)
    A = 0.5 * (A + A.T)
    if n_modes is not None:
        if not 1 <= n_modes <= n:
            raise ModelError(f"n_modes = {n_modes}: the model has {n} DOFs")
        w2, Y = sl.eigh(A, subset_by_index=(0, n_modes - 1), driver="evr")
    else:
        if f_max_hz <= 0:
            raise ModelError("f_max_hz must be > 0")
        w2, Y = sl.eigh(A, subset_by_value=(-np.inf, (2 * np.pi * f_max_hz) ** 2),
                        driver="evr")
        if len(w2) == 0:
            raise ModelError(f"no mode below {f_max_hz} Hz")
    if w2[0] <= 0:
        raise ModelError("stiffness matrix is not positive definite")
    phi = sl.solve_triangular(L.T, Y, lower=False)
    cr = phi.T @ (model.C @ phi)
    return ModalBasis(omega_rad_s=np.sqrt(w2), shapes=phi, damping=0.5 * (cr + cr.T))


@dataclass(frozen=True)
class ComplexModes:
    """Complex (state-space) modes of the damped reduced system (see module docstring).

    Attributes
    ----------
    eigenvalues : ndarray
        λ_j (2n,) complex [rad/s]; Re λ < 0. Conjugate pairs (under-damped) or real
        (over-damped, e.g. the mat / subgrade interface node).
    shapes : ndarray
        ψ_j (n, 2n) complex, in modal coordinates q (physical: ``basis.shapes @ shapes``).
    norm : ndarray
        a_j = ψ_jᵀ (2 λ_j I + C_r) ψ_j (2n,) complex.
    """

    eigenvalues: np.ndarray
    shapes: np.ndarray
    norm: np.ndarray

    def residues(self, q_in: np.ndarray, q_out: np.ndarray) -> np.ndarray:
        """r_j with ``q_outᵀ (s² I + s C_r + Ω²)⁻¹ q_in = Σ_j r_j / (s − λ_j)`` (2n,).

        ``q_in`` = Φᵀ b (modal load), ``q_out`` = Φᵀ c (modal output), both (n,).
        """
        return (q_out @ self.shapes) * (q_in @ self.shapes) / self.norm

    def frf(self, q_in: np.ndarray, q_out: np.ndarray, freq_hz: np.ndarray) -> np.ndarray:
        """Reduced-model receptance at ``freq_hz`` [Hz] (complex, e^{iωt} convention).

        A conjugate pair (λ, λ̄) with residues (r, r̄) is summed as one real-coefficient term
        (2 Re r · s − 2 Re(r λ̄)) / (s² − 2 Re λ · s + |λ|²): one division per pair.
        """
        r = self.residues(q_in, q_out)
        lam = self.eigenvalues
        s = 2j * np.pi * np.asarray(freq_hz, dtype=float)
        up, real = lam.imag > 0, lam.imag == 0
        lp, rp = lam[up], r[up]
        inv = 1.0 / (s[:, None] ** 2 - 2 * lp.real[None, :] * s[:, None] + (np.abs(lp) ** 2)[None])
        h = s * (inv @ (2 * rp.real)) + inv @ (-2 * (rp * np.conj(lp)).real)
        if np.any(real):
            h = h + (1.0 / (s[:, None] - lam[real][None, :])) @ r[real]
        return h


def complex_modes(basis: ModalBasis) -> ComplexModes:
    """Eigen-decompose the reduced damped system ``q̈ + C_r q̇ + Ω² q = 0``.

    Returns
    -------
    ComplexModes

    Raises
    ------
    ModelError
        When the eigenproblem is (numerically) defective, e.g. an exactly critically damped
        mode, so that the partial-fraction expansion does not exist.
    """
    with one_blas_thread():
        return _complex_modes(basis)


def _complex_modes(basis: ModalBasis) -> ComplexModes:
    n = basis.n_modes
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -np.diag(basis.omega_rad_s**2)
    a[n:, n:] = -basis.damping
    lam, v = sl.eig(a, check_finite=False)
    psi = v[:n, :]
    # a_j = ψᵀ(2λ I + C_r)ψ  (unconjugated)
    norm = 2.0 * lam * np.sum(psi * psi, axis=0) + np.sum(psi * (basis.damping @ psi), axis=0)
    scale = np.abs(lam) * np.sum(np.abs(psi) ** 2, axis=0)
    if np.any(np.abs(norm) < 1e-10 * scale):
        raise ModelError("damped reduced system is defective (a critically damped mode)")
    order = np.argsort(np.abs(lam))
    return ComplexModes(eigenvalues=lam[order], shapes=psi[:, order], norm=norm[order])


def residual_shape(model: TrackModel, basis: ModalBasis, load: np.ndarray) -> np.ndarray:
    """Static displacement of the truncated modes under a unit load vector b [m/N].

    ``K⁻¹ b − Φ Ω⁻² Φᵀ b`` (n_dof,): add ``residual_shape(...) · F`` to the modal displacement
    for the quasi-static contribution of the modes above the basis (static correction).
    """
    b = np.asarray(load, dtype=float)
    static = spl.splu(model.K.tocsc()).solve(b)
    return static - basis.shapes @ (basis.project(b) / basis.omega_rad_s**2)


def residual_flexibility(model: TrackModel, basis: ModalBasis, load: np.ndarray,
                         output: np.ndarray | None = None) -> float:
    """Residual (truncated-mode) static flexibility ``cᵀ (K⁻¹ − Φ Ω⁻² Φᵀ) b`` [m/N].

    ``output`` defaults to ``load`` (driving point). It is ≥ 0 for c = b and tends to 0 as
    modes are added.
    """
    c = np.asarray(load if output is None else output, dtype=float)
    return float(c @ residual_shape(model, basis, load))
