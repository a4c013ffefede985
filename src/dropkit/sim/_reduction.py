"""Model reduction of the track: a damped multi-shift rational Krylov basis (or undamped modes).

:func:`reduce_track` projects a :class:`~dropkit.sim._track.TrackModel` onto a small basis V and
returns the dense :class:`~dropkit.sim._statespace.ReducedSystem` the time integrator uses, with
the contact load and any set of displacement outputs (:class:`Observation`; default: rail at
the drop point, nearest sleeper, ballast under it).

Krylov basis (``basis="krylov"``, the default)
----------------------------------------------
A multi-shift block rational Krylov basis (the "load-dependent Ritz vectors" idea of Wilson,
Yuan & Dickens 1982 with damped shifts, as in interpolatory model reduction, e.g. Antoulas,
Beattie & Gugercin 2020, Ch. 3). Shift frequencies:

- ``n_shifts`` (:data:`DEFAULT_N_SHIFTS` = 12) grid shifts f_i = f_max (i/(n−1))^p,
  i = 0 … n−1, with f_max = :data:`DEFAULT_F_MAX_HZ` (5 kHz) and p =
  :data:`SHIFT_SPACING_POWER` (1.2: somewhat denser at low frequency; f_0 = 0; with the
  defaults 0, 282, 647, 1051, 1483, … 5000 Hz),
- plus :data:`LOW_SHIFTS_HZ` (5, 10, 15, 20, 30, 45 Hz: the bounce and the mat / track
  resonances),
- plus the relaxation frequencies 1/(2πτ_i) of a viscoelastic layer's Maxwell branches up to
  f_max (:attr:`~dropkit.sim._track.TrackModel.relaxation_freq_hz`, docs/viscoelastic.md).

At each shift, with the damped dynamic stiffness D_i = K + iω_i C − ω_i² M (factorised once,
:class:`~dropkit.sim._pencil.ShiftPencil`: a profile LDLᵀ), the blocks D_i⁻¹ B, (D_i⁻¹ M) D_i⁻¹
B, … are taken: for the contact load b, ``depth`` (:data:`DEFAULT_KRYLOV_DEPTH` = 2) of them at
the grid shifts, one more at those in :data:`DEEP_BAND_HZ` (1–3 kHz: 1051, 1483, 1937, 2410,
2906 Hz with the defaults) and :data:`LOW_DEPTH` = 3 at the low shifts; for the output vectors
(B = [b, outputs]) :data:`OUTPUT_DEPTH` = 1, at the grid shifts up to :data:`OUTPUT_MAX_HZ` =
700 Hz only (0, 282 and 647 Hz with the defaults). Their real and imaginary parts are
M-orthonormalised into V in one call (Gram matrix, re-orthogonalised until M-orthonormal;
directions that add nothing are dropped). Then refining passes each project, find the lightly
damped resonances (ζ < :data:`SHARP_DAMPING_RATIO`, up to :data:`REFINE_MAX_HZ`) that the
contact force excites and that no shift pins yet (the rail's pinned–pinned modes, which a grid
shift would miss; a resonance the first projection misplaces is found where it is in the next
pass) and add a shift on each (at most :data:`N_REFINE_SHIFTS` per pass, contact load only,
depth :data:`REFINE_DEPTH`), until a pass finds none (at most :data:`MAX_REFINE_PASSES` passes).
With the shipped pad damping that is seven or eight shifts in the first pass, one or two in the
next, and a last pass that finds nothing; a lightly damped pad (c ≈ 1e4 N s/m) leaves dozens of
rail modes of the finite track sharp in 0.4–5 kHz, and the passes pin them all up to 4 kHz (≈
280 basis vectors instead of ≈ 115). M, C, K are projected onto V (Galerkin: symmetric,
passive), so the projected model interpolates the exact transfer functions from the contact load
at every shift (and, being symmetric, the contact receptance to twice the order of its blocks).
The shift at 0 puts K⁻¹ B in the basis: the static flexibility at the contact and the outputs is
exact (the residual-flexibility correction is built in). Accuracy against a direct Newmark run
of the full model and timings: docs/benchmarks-simulate.md.

Eigen basis (``basis="eigen"``)
-------------------------------
The undamped eigenmodes of the track up to ``f_max_hz`` (:func:`dropkit.sim._modes.modal_basis`),
full projected damping, static residual: the textbook modal basis of the paper, kept for
comparison.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from dropkit.errors import ModelError
from dropkit.sim._pencil import ShiftPencil
from dropkit.sim._statespace import ReducedSystem

if TYPE_CHECKING:
    from dropkit.sim._track import TrackModel

#: upper frequency of the reduced basis (highest grid shift), Hz: above the 3 kHz beam-model
#: band (Hou et al. Sec. 2.2.2) and the DAQ passband 0.4·10 kHz, with a margin: the contact
#: receptance of a coarse rail mesh (0.2 m elements) peaks at 4–5 kHz, and a basis ending at
#: 4 kHz misses it by enough to move the peak contact force by ≈ 0.7 %
DEFAULT_F_MAX_HZ = 5000.0
#: number of grid shifts on [0, f_max] (including 0: exact statics)
DEFAULT_N_SHIFTS = 12
#: grid shift frequencies f_i = f_max (i/(n−1))^p: p > 1 puts more of them at low frequency,
#: where the track's main resonances (≈ 50 and 150 Hz, Hou et al. Fig. 5) and the bounce live;
#: 1.2 keeps the kHz range (pinned–pinned resonance, contact receptance antiresonances near
#: 3 kHz) covered too
SHIFT_SPACING_POWER = 1.2
#: extra shifts in the band of the wheel bounce and the ballast-mat and track resonances
#: (≈ 5–50 Hz), where the bounce and the insertion loss live (with the mat the first bounce
#: and the 2–3 Hz band levels need them 5 Hz apart: docs/benchmarks-simulate.md)
LOW_SHIFTS_HZ = (5.0, 10.0, 15.0, 20.0, 30.0, 45.0)
#: Krylov depth at the low shifts (contact load only): the bounce depends on the low-frequency
#: receptance to higher order than one block per shift gives
LOW_DEPTH = 3
#: poles of the projected model with a damping ratio below this are "sharp" resonances (the
#: rail's pinned–pinned modes: the pads sit at their nodes, ζ ≈ 1e-3; with a lightly damped pad,
#: c = 1e4–3e4 N s/m, the finite rail's bending modes at 0.4–5 kHz, ζ ≈ 0.005–0.1). With 0.05
#: the rail modes of a 2e4–3e4 N s/m pad at 0.4–1.3 kHz (ζ ≈ 0.05–0.1) sat between the grid
#: shifts, 0.4 dB off in the 1 kHz band (mat); 0.1 pins them (docs/benchmarks-simulate.md)
SHARP_DAMPING_RATIO = 0.1
#: at most this many sharp resonances get a shift of their own per refining pass (the shipped
#: track has eight or nine in the first; with a lightly damped pad, c ≈ 1e4 N s/m, the finite
#: rail's standing bending waves are sharp and 25–50 of them go in per pass at first)
N_REFINE_SHIFTS = 64
#: at most this many refining passes: each projects, finds the sharp resonances no shift pins
#: yet and adds shifts on them (a resonance the first projection misplaces is found where it is
#: in the next); they stop when a pass finds none (shipped track: the third or fourth; pad
#: c = 1e4 N s/m: the fifth or sixth)
MAX_REFINE_PASSES = 8
#: Krylov depth at the refining shifts (contact load only)
REFINE_DEPTH = 1
#: sharp resonances get a refining shift up to this frequency only, Hz: the DAQ passband of
#: the drop's record (0.4 · 10 kHz, :mod:`dropkit.sim._daq`). Above it a rail mode enters the
#: record only through the contact force, which the grid shifts up to f_max carry; pinning
#: the 4–5 kHz ones too took 2–3 more shifts for the shipped track (≈ 30 with a lightly
#: damped pad, c = 1e4 N s/m) and moved no drop metric of the accuracy table out of its
#: bounds either way (docs/benchmarks-simulate.md)
REFINE_MAX_HZ = 4000.0
#: Krylov blocks of the contact load per grid shift
DEFAULT_KRYLOV_DEPTH = 2
#: grid shifts in this band, Hz, get one contact-load block more (depth + 1): the contact
#: receptance's sharpest features sit there (the pinned–pinned resonance ≈ 1 kHz, the
#: antiresonance near 3 kHz); with depth 2 everywhere it is off by up to 8 % near 1.1 kHz
DEEP_BAND_HZ = (1000.0, 3000.0)
#: Krylov blocks of the output vectors per shift (the contact force and the bounce depend only
#: on the contact receptance, and the system being symmetric, the contact-load blocks
#: interpolate it to twice the order of an output's)
OUTPUT_DEPTH = 1
#: the output vectors join the starting block at grid shifts up to this frequency only, Hz
#: (with the defaults 0, 282 and 647 Hz; none at the low shifts): the sleeper and ballast
#: levels below the pinned–pinned resonance (≈ 1 kHz) need them (with outputs at the static
#: shift alone they were 0.2–0.8 dB off near 1 kHz); elsewhere the outputs' transfer functions
#: are interpolated (in value, not slope) by the contact-load blocks alone, which holds every
#: band level of the accuracy table within 0.16 dB (with 1051 Hz too: 0.13 dB, six more basis
#: vectors, docs/benchmarks-simulate.md)
OUTPUT_MAX_HZ = 700.0
#: names of the default outputs (rail at the drop point, nearest sleeper, ballast under it)
OUTPUTS = ("rail", "sleeper", "ballast")

#: relative M-norm below which a new Krylov direction counts as already in the basis
_DEFLATION_TOL = 1e-10
#: in the re-orthogonalisation passes (unit-M-norm columns), a direction keeping less than this
#: fraction w of its squared M-norm after re-projection is round-off, not a new direction
#: (√w = 1e-5: what survives is at most ≈ 1e-16/1e-5 accurate, i.e. no longer orthogonal)
_REORTH_TOL = 1e-10
#: a block counts as M-orthonormal (to v and within itself) when no entry of its Gram matrices
#: is off by more than this (round-off of one pass is ≈ 1e-15; the projection is insensitive to
#: 1e-9, while uncontrolled loss of orthogonality grows to O(1) over ~30 blocks)
_ORTH_TOL = 1e-9
#: at most this many re-orthogonalisation passes after the first (normally one suffices)
_MAX_REORTH_PASSES = 4


@dataclass(frozen=True)
class Observation:
    """Displacement outputs of the track: output i is ``matrix[i] @ u`` (m, DOFs positive up).

    Parameters
    ----------
    names : tuple of str
        One unique name per row.
    matrix : ndarray, shape (n_out, n_dof)
        Output vectors over the DOFs (a unit vector picks one DOF; a difference of two picks a
        relative displacement, e.g. the compression of a resilient layer).
    """

    names: tuple[str, ...]
    matrix: np.ndarray

    def __post_init__(self) -> None:
        mat = np.atleast_2d(np.asarray(self.matrix, dtype=float))
        names = tuple(self.names)
        if mat.ndim != 2 or mat.shape[0] != len(names) or not names:
            raise ModelError("Observation: one name per output row (at least one)")
        if len(set(names)) != len(names):
            raise ModelError(f"Observation: duplicate output names in {names}")
        if not np.all(np.isfinite(mat)):
            raise ModelError("Observation: output vectors must be finite")
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "matrix", mat)


def default_observation(model: TrackModel) -> Observation:
    """Rail at the drop point, nearest half-sleeper, ballast mass under it (:data:`OUTPUTS`)."""
    x = model.drop_x_m
    return Observation(OUTPUTS, np.stack([
        model.contact_vector,
        model.unit_vector(model.sleeper_dof_near(x)),
        model.unit_vector(model.ballast_dof_near(x)),
    ]))


def _m_orthonormalise(v: np.ndarray, x: np.ndarray, m: sp.sparray, tol: float,
                      root: sp.sparray | None) -> np.ndarray:
    """Columns of x made M-orthonormal to v and among themselves.

    Block classical Gram–Schmidt against v, twice ("twice is enough", Giraud et al. 2005), then
    an M-orthonormal basis of what is left from the SVD of R y (``root`` R, R^T R = M,
    :func:`_mass_root`); directions whose M-norm fell below ``tol`` × their original one carry
    nothing new and are dropped (deflation). The SVD and not the eigen-decomposition of the
    Gram matrix y^T M y: forming the Gram matrix squares the singular values, so below
    √eps ≈ 1e-8 (M-norm) its eigenvalues are round-off of random sign (≈ 1e-15, against the
    deflation threshold tol² = 1e-20), and which of those directions survived, as O(1) random
    vectors, depended on the BLAS kernels: 4.5e-4 of the peak rail acceleration between
    OpenBLAS core types (Golub & Van Loan 2013, Sec. 5.3.7: the SVD resolves singular values
    to ≈ eps · σ_max). The SVD is that of the triangular factor of a Householder QR of R y
    (same singular values and right singular vectors, backward stable; Golub & Van Loan 2013,
    Sec. 8.6.3, "R-SVD"): the tall factor is never formed. Without R (M not positive definite)
    the Gram matrix is used.
    """
    ref = np.sqrt(np.maximum(np.einsum("ij,ij->j", x, m @ x), 0.0))
    keep = ref > 0
    y = x[:, keep] / ref[keep]
    for _ in range(2):
        if v.shape[1]:
            y = y - v @ (v.T @ (m @ y))
    if root is not None:  # singular values of R y (R^T R = M): resolved to ≈ eps · σ_max
        ry = root @ y
        tri = sla.qr(ry, mode="r", check_finite=False)[0][: min(ry.shape)]
        _, sig, ut = np.linalg.svd(tri)
        w, u = sig * sig, ut.T
    else:
        gram = y.T @ (m @ y)
        w, u = np.linalg.eigh(0.5 * (gram + gram.T))
    ok = w > tol * tol
    if not np.any(ok):
        return np.zeros((x.shape[0], 0))
    z = y @ (u[:, ok] / np.sqrt(w[ok]))
    # further passes (against v and within the block) remove the round-off the first one left.
    # A first-pass direction with w near the eigh noise floor (≈ 1e-16) is mostly round-off:
    # re-projection leaves little of it (w ≪ 1 below), and dividing by that √w unchecked would
    # put a garbage column into V and make V^T M V indefinite (weak shear coupling: w ≈ 1e-16).
    # So deflate again, and repeat until the block is M-orthonormal to v and within itself
    # (checked before each pass: a block that already is goes as it is; after a Cholesky step
    # on a block whose Gram matrix is within 0.5 of I, κ <= √3, the error is ≈ n u κ² ≪
    # _ORTH_TOL (CholeskyQR2 analysis, Yamamoto et al. 2015), so a block without v is not
    # checked again).
    # When the Gram matrix is already near I (the usual case) a Cholesky step z R⁻¹ does the
    # same as the eigen-decomposition, cheaper (CholeskyQR2, Yamamoto et al. 2015).
    for it in range(_MAX_REORTH_PASSES + 1):
        if v.shape[1]:
            z = z - v @ (v.T @ (m @ z))
        mz = m @ z
        gram = z.T @ mz
        gram = 0.5 * (gram + gram.T)
        err = np.max(np.abs(gram - np.eye(z.shape[1])))
        if v.shape[1]:
            err = max(err, float(np.max(np.abs(v.T @ mz))))
        if err < _ORTH_TOL or it == _MAX_REORTH_PASSES:
            break
        r = _near_identity_cholesky(gram)
        if r is not None:  # CholeskyQR of a block with κ <= √3: orthonormal to ≈ n u κ²
            z = sla.solve_triangular(r, z.T, trans="T", check_finite=False).T  # z R⁻¹
            if not v.shape[1]:
                break  # (against v the next pass projects and checks once more)
        else:
            w, u = np.linalg.eigh(gram)
            ok = w > _REORTH_TOL
            z = z @ (u[:, ok] / np.sqrt(w[ok]))
        if z.shape[1] == 0:
            break
    return z


def _mass_root(m: sp.sparray) -> sp.csr_array | None:
    """Upper triangular R with R^T R = M (LAPACK banded Cholesky, ``?pbtrf``: the track's mass
    matrix is banded, half bandwidth ≈ 5), or None if M is not positive definite."""
    coo = sp.coo_array(m)
    up = coo.col >= coo.row
    row, col = coo.row[up], coo.col[up]
    bw = int(np.max(col - row, initial=0))
    ab = np.zeros((bw + 1, m.shape[0]))
    np.add.at(ab, (bw + row - col, col), coo.data[up])
    try:
        cb = sla.cholesky_banded(ab, lower=False, check_finite=False)
    except np.linalg.LinAlgError:
        return None
    return sp.dia_array((cb[::-1], np.arange(bw + 1)), shape=m.shape).tocsr()


def _near_identity_cholesky(gram: np.ndarray) -> np.ndarray | None:
    """Upper Cholesky factor R (R^T R = gram) if gram is near I: entries within 0.5 of it and
    every pivot R_ii² ≥ 0.5 (each direction keeps most of its norm against the others, so
    there is nothing to deflate and R is well conditioned); else None."""
    if np.max(np.abs(gram - np.eye(gram.shape[0]))) >= 0.5:
        return None
    try:
        r = sla.cholesky(gram, lower=False, check_finite=False)
    except np.linalg.LinAlgError:
        return None
    return r if np.min(np.diag(r)) ** 2 >= 0.5 else None


def krylov_basis(
    k: sp.sparray,
    m: sp.sparray,
    c: sp.sparray,
    loads: np.ndarray,
    *,
    f_max_hz: float,
    n_shifts: int = DEFAULT_N_SHIFTS,
    depth: int = DEFAULT_KRYLOV_DEPTH,
    extra_shifts_hz: tuple[float, ...] = (),
    refine: bool = True,
    pencil: ShiftPencil | None = None,
) -> np.ndarray:
    """M-orthonormal multi-shift block Krylov basis (module docstring), shape (n_dof, r).

    For each shift frequency f_i (the grid, :data:`LOW_SHIFTS_HZ` and ``extra_shifts_hz``)
    with the *damped* dynamic stiffness D_i = K + iω_i C − ω_i² M: the blocks D_i⁻¹ B,
    (D_i⁻¹ M) D_i⁻¹ B, … (for the first column of B ``depth`` of them at the grid and the
    extra shifts, ``depth`` + 1 at the grid shifts in :data:`DEEP_BAND_HZ`, :data:`LOW_DEPTH`
    at the low shifts; :data:`OUTPUT_DEPTH` for the others, which join at the grid and extra
    shifts up to :data:`OUTPUT_MAX_HZ` only); their real and imaginary parts are
    M-orthonormalised into the basis (:func:`_m_orthonormalise`; directions that add nothing
    are dropped). With ``refine``, refining passes add the sharp resonances of the projection
    so far as shifts (contact load only) until one finds none (at most
    :data:`MAX_REFINE_PASSES`). The projected model then interpolates the exact transfer
    functions from the contact load at every shift (from the outputs at the shifts where they
    join).

    Parameters
    ----------
    k, m, c : sparse (n_dof × n_dof)
        Stiffness (N/m), mass (kg) and damping (N s/m) matrices.
    loads : ndarray (n_dof, n_b)
        Starting block: the contact load vector first, then the output vectors.
    f_max_hz : float
        Highest grid shift frequency, Hz.
    n_shifts, depth : int
        Number of grid shifts and of contact-load blocks per grid (and extra) shift.
    extra_shifts_hz : tuple of float
        Further shift frequencies, Hz.
    refine : bool
        Run the refining (sharp-resonance) passes.
    pencil : ShiftPencil, optional
        The pencil of K, M, C if already built.
    """
    return _krylov_projected(k, m, c, loads, f_max_hz=f_max_hz, n_shifts=n_shifts, depth=depth,
                             extra_shifts_hz=extra_shifts_hz, refine=refine, pencil=pencil)[0]


def _krylov_projected(
    k: sp.sparray, m: sp.sparray, c: sp.sparray, loads: np.ndarray, *, f_max_hz: float,
    n_shifts: int, depth: int, extra_shifts_hz: tuple[float, ...], refine: bool,
    pencil: ShiftPencil | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`krylov_basis` V with the projections V^T K V and V^T C V, which the refining
    passes need and extend block by block."""
    if n_shifts < 1 or depth < 1 or not f_max_hz > 0:
        raise ModelError("krylov basis: need n_shifts >= 1, depth >= 1, f_max_hz > 0")
    pencil = ShiftPencil(k, m, c) if pencil is None else pencil
    mc = sp.csc_array(m)
    b0 = np.asarray(loads, dtype=float)
    grid = f_max_hz * np.linspace(0.0, 1.0, n_shifts) ** SHIFT_SPACING_POWER
    extra = np.asarray(extra_shifts_hz, dtype=float)
    shifts = np.concatenate([grid, LOW_SHIFTS_HZ, extra])
    # one M-orthonormalisation of all blocks (its Gram matrix drops the directions below the
    # deflation tolerance; as accurate for the projection as a block at a time, and cheaper)
    deep = (grid >= DEEP_BAND_HZ[0]) & (grid <= DEEP_BAND_HZ[1])
    blocks = (_krylov_blocks(pencil, mc, b0, grid[~deep], depth, OUTPUT_DEPTH)
              + _krylov_blocks(pencil, mc, b0, grid[deep], depth + 1, OUTPUT_DEPTH)
              + _krylov_blocks(pencil, mc, b0, np.asarray(LOW_SHIFTS_HZ), LOW_DEPTH, 0)
              + _krylov_blocks(pencil, mc, b0, extra, depth, OUTPUT_DEPTH))
    root = _mass_root(mc)
    v = _m_orthonormalise(np.zeros((b0.shape[0], 0)), np.hstack(blocks), mc, _DEFLATION_TOL,
                          root)
    kc, cc = sp.csc_array(k), sp.csc_array(c)
    kr, cr = (v.T @ (a @ v) for a in (kc, cc))
    for _ in range(MAX_REFINE_PASSES if refine else 0):
        sharp = _sharp_resonances_hz(kr, cr, v.T @ b0[:, 0],
                                     f_max_hz=min(f_max_hz, REFINE_MAX_HZ), shifts_hz=shifts)
        if not sharp.size:
            break
        new = _m_orthonormalise(v, np.hstack(_krylov_blocks(pencil, mc, b0[:, :1], sharp,
                                                            REFINE_DEPTH, 0)), mc,
                                _DEFLATION_TOL, root)
        kr, cr = (_extend_projection(ar, a, v, new) for ar, a in ((kr, kc), (cr, cc)))
        v = np.hstack([v, new])
        shifts = np.concatenate([shifts, sharp])
    return v, kr, cr


def _extend_projection(ar: np.ndarray, a: sp.sparray, v: np.ndarray,
                       u: np.ndarray) -> np.ndarray:
    """[v u]^T A [v u] from ar = v^T A v (A symmetric): only the new rows and columns."""
    au = a @ u
    top = v.T @ au
    return np.block([[ar, top], [top.T, u.T @ au]])


def _krylov_blocks(pencil: ShiftPencil, mc: sp.csc_array, b0: np.ndarray,
                   shifts_hz: np.ndarray, depth: int, output_depth: int) -> list[np.ndarray]:
    """Real and imaginary parts of the Krylov blocks D_i⁻¹ b0, (D_i⁻¹ M) D_i⁻¹ b0, … of each
    shift (n_dof, ·): ``depth`` blocks of the first column of b0 (the contact load),
    ``output_depth`` of the others (at shifts up to :data:`OUTPUT_MAX_HZ`), each column
    scaled to unit Euclidean norm."""
    blocks = []
    for f in shifts_hz:
        solve = pencil.factor(float(f))
        x = solve(b0 if f <= OUTPUT_MAX_HZ and output_depth > 0 else b0[:, :1])
        for level in range(depth):
            if level == output_depth:
                x = x[:, :1]
            blocks.append(x.real if f == 0 else np.hstack([x.real, x.imag]))
            if level + 1 < depth:
                x = solve(mc @ x)
                x = x / np.linalg.norm(x, axis=0)
    return blocks


def _sharp_resonances_hz(kr: np.ndarray, cr: np.ndarray, g: np.ndarray, *, f_max_hz: float,
                         shifts_hz: np.ndarray) -> np.ndarray:
    """Frequencies of the lightly damped resonances of the projected model that the contact
    force excites and no shift pins yet (at most :data:`N_REFINE_SHIFTS`), ascending.

    Undamped Ritz modes φ of (K_r = V^T K V, V^T M V = I) with their modal damping ratio
    ζ = φ^T C_r φ / (2ω) (the diagonal of the projected damping: enough to *find* them; g =
    V^T b the projected contact load); those with ζ < :data:`SHARP_DAMPING_RATIO` below f_max
    are ranked by their peak receptance (φ^T g)² / (2 ζ ω²). Where such a sharp resonance sits
    between two grid shifts the first basis misplaces it; a shift on it fixes that
    (pole-placing rational Krylov). A resonance with a shift (of ``shifts_hz`` or one chosen
    before it) within its half-power half-width ζ f is pinned already and skipped (dropkit
    choice: one shift per resonance peak).
    """
    w2, phi = _ritz(kr, None)  # V^T M V = I to _ORTH_TOL: enough to place shifts
    om = np.sqrt(np.maximum(w2, 0.0))
    zeta = np.einsum("ij,ij->j", phi, cr @ phi) / np.maximum(2.0 * om, 1e-300)
    part = (phi.T @ g) ** 2
    f = om / (2 * math.pi)
    sel = (f > 0) & (f <= f_max_hz) & (zeta < SHARP_DAMPING_RATIO)
    weight = part[sel] / np.maximum(2.0 * zeta[sel] * om[sel] ** 2, 1e-300)
    order = np.argsort(weight)[::-1]
    fc, half = f[sel][order], (zeta[sel] * f[sel])[order]
    shifts = np.asarray(shifts_hz, dtype=float)
    free = np.all(np.abs(fc[:, None] - shifts[None, :]) > half[:, None], axis=1)
    chosen: list[float] = []
    for fi, half_width in zip(fc[free], half[free], strict=True):
        if all(abs(fi - s) > half_width for s in chosen):  # nor near one chosen before it
            chosen.append(float(fi))
            if len(chosen) == N_REFINE_SHIFTS:
                break
    return np.sort(np.asarray(chosen))


def _ritz(kr: np.ndarray, mr: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Generalised symmetric eigenpairs (ω², φ) of the projected (K_r, M_r), φ^T M_r φ = I
    (``mr=None``: M_r = I)."""
    try:
        return sla.eigh(0.5 * (kr + kr.T), None if mr is None else 0.5 * (mr + mr.T),
                        driver="evd" if mr is None else None)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ModelError(
            f"reduced basis: the projected mass matrix is not positive definite ({exc}); "
            "the Krylov basis lost M-orthogonality (try basis=\"eigen\" or other shifts)"
        ) from exc


def eigen_basis(model: TrackModel, *, f_max_hz: float) -> np.ndarray:
    """Mass-normalised undamped eigenmodes with f <= ``f_max_hz``
    (:func:`dropkit.sim._modes.modal_basis`; this adapter only takes its shapes Φ)."""
    from dropkit.sim._modes import modal_basis

    return modal_basis(model, f_max_hz=f_max_hz).shapes


def _krylov_loads(contact: np.ndarray, obs: Observation) -> np.ndarray:
    """Starting block [contact, outputs] (n_dof, n_b); an output equal to the contact vector
    (the rail at the drop point) is not repeated."""
    rows = [contact] + [r for r in obs.matrix if not np.array_equal(r, contact)]
    return np.stack(rows).T


def reduce_track(model: TrackModel, *, basis: str = "krylov",
                 f_max_hz: float = DEFAULT_F_MAX_HZ,
                 n_shifts: int = DEFAULT_N_SHIFTS,
                 depth: int = DEFAULT_KRYLOV_DEPTH,
                 outputs: Observation | None = None) -> ReducedSystem:
    """Project a :class:`~dropkit.sim._track.TrackModel` onto a reduced basis.

    The track's matrices are used as they are; its DOFs are positive up, the integrator's
    positive down, which for a linear system is only a sign flip of every DOF (same matrices).
    Residual flexibility: ``b^T K⁻¹ s − (V^T b)^T K_r⁻¹ (V^T s)`` from one sparse static solve.

    Parameters
    ----------
    model : TrackModel
        The assembled track (positive mass on every DOF).
    basis : {"krylov", "eigen"}
        Reduced basis (module docstring).
    f_max_hz : float
        Upper frequency of the basis, Hz.
    n_shifts, depth : int
        Krylov grid shifts and contact-load blocks per grid shift.
    outputs : Observation, optional
        Displacement outputs (default :func:`default_observation`: :data:`OUTPUTS`). With the
        Krylov basis each output vector also joins the starting block at the grid shifts up
        to :data:`OUTPUT_MAX_HZ`, so more outputs give a larger basis (each is interpolated
        with its derivative at those shifts).

    Returns
    -------
    ReducedSystem
        ``outputs`` rows and ``output_names`` in the order of the observation.
    """
    if np.any(model.M.diagonal() <= 0):
        raise ModelError(
            "the time integrator needs a positive mass on every DOF (use mat.node = \"mass\")"
        )
    obs = default_observation(model) if outputs is None else outputs
    if obs.matrix.shape[1] != model.n_dof:
        raise ModelError(f"Observation has {obs.matrix.shape[1]} columns, the model "
                         f"{model.n_dof} DOFs")
    b = model.contact_vector
    s = obs.matrix
    pencil = ShiftPencil(model.K, model.M, model.C)
    if basis == "krylov":
        # a viscoelastic layer's relaxation poles are shifts too (pole placing, as the sharp
        # resonances are: a Maxwell mat's bounce is 1 % off without them)
        relax = tuple(f for f in model.relaxation_freq_hz if f <= f_max_hz)
        v, kr, cr = _krylov_projected(model.K, model.M, model.C, _krylov_loads(b, obs),
                                      f_max_hz=f_max_hz, n_shifts=n_shifts, depth=depth,
                                      extra_shifts_hz=relax, refine=True, pencil=pencil)
    elif basis == "eigen":
        v = eigen_basis(model, f_max_hz=f_max_hz)
        kr, cr = v.T @ (model.K @ v), v.T @ (model.C @ v)
    else:
        raise ModelError(f"basis must be 'krylov' or 'eigen', got {basis!r}")
    mr = v.T @ (model.M @ v)
    sym = lambda a: 0.5 * (a + a.T)  # noqa: E731
    kr, mr, cr = sym(kr), sym(mr), sym(cr)
    gr, sr = v.T @ b, s @ v
    static_shape = pencil.factor(0.0)(b)
    kr_inv_g = np.linalg.solve(kr, gr)
    res = s @ static_shape - sr @ kr_inv_g
    res_contact = float(b @ static_shape - gr @ kr_inv_g)
    return ReducedSystem(
        mass=mr, damping=cr, stiffness=kr, contact=gr, outputs=sr, output_names=obs.names,
        residual_contact_m_per_n=max(res_contact, 0.0), residual_outputs_m_per_n=res,
    )
