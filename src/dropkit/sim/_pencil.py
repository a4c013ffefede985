"""The damped dynamic stiffness D(ω) = K + iωC − ω²M of the track, factorised per shift.

:class:`ShiftPencil` stores K, M, C once on their common sparsity pattern and factorises
D(ω) at any shift frequency for the Krylov basis of :mod:`dropkit.sim._reduction`, returning a
solve ``x = D⁻¹ b`` that the Krylov blocks of that shift reuse.

Factorisation: profile LDLᵀ
---------------------------
D(ω) is complex *symmetric* (Dᵀ = D, not Hermitian), and the track's DOFs are numbered along x,
so its lower triangle lies inside a narrow *envelope* (profile): row i has entries from a first
column f_i to i, with i − f_i ≤ ≈ 15. A symmetric factorisation D = L D_d Lᵀ without pivoting
has no fill outside the envelope (George & Liu, *Computer Solution of Large Sparse Positive
Definite Systems*, 1981, Ch. 4: the envelope method), and for the track the envelope is exactly
the pattern of L (≈ 5000 entries for ≈ 1400 DOFs: ≈ 3e4 complex multiply-adds per shift).
The kernel (:func:`_ldlt_profile_py`, row-oriented Crout form, compiled by numba) and its
solves run in tens of microseconds where SuperLU's supernodal machinery spends ≈ 0.45 ms
per factorisation and ≈ 0.1 ms per solve on this size (docs/benchmarks-simulate.md).

Pivoting: none, as in the direct receptance (:func:`dropkit.sim.receptance.direct_frf`). The
factorisation is checked instead: the computed factors satisfy D + ΔD = L D_d Lᵀ with
|ΔD| ≤ γ_n |L| |D_d| |Lᵀ| (Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed.
2002, Thm. 9.3 with U = D_d Lᵀ), and the entries of |L| |D_d| |Lᵀ| are bounded by its diagonal
(Cauchy–Schwarz). So the growth ρ = max_i (|L||D_d||Lᵀ|)_ii / max_j |D_ij| (row i) bounds the
row-wise backward error by ≈ n ε ρ; a shift with ρ above :data:`MAX_GROWTH` (a pivot near a
resonance of a leading sub-structure) is factorised by SuperLU with partial pivoting instead
(:func:`scipy.sparse.linalg.splu`), as is every shift when numba is not installed.

dropkit choice (hand-written instead of SuperLU): a cold drop factorises ≈ 30 shifts; the
kernel makes factorisation and solves ≈ 10× cheaper than SuperLU, measured end to end
(docs/benchmarks-simulate.md). The pattern is generic (any stack, any extra DOFs such as
internal variables of viscoelastic layers, massless or not): only K + iωC − ω²M must be
non-singular at the shift.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from dropkit.errors import ModelError

#: largest accepted growth ρ of the pivot-free LDLᵀ (module docstring): row-wise backward error
#: ≈ n ε ρ ≈ 1e-13 × ρ / 1e3 for the track's ≈ 1500 DOFs; above it the shift goes to SuperLU
#: with partial pivoting (dropkit choice; the shipped shifts stay below ≈ 1e2)
MAX_GROWTH = 1e3


def _ldlt_profile_py(a: np.ndarray, first: np.ndarray, ptr: np.ndarray) -> float:
    """In-place LDLᵀ (unconjugated) of a symmetric matrix in profile storage; returns ρ.

    Row i of the lower triangle is ``a[ptr[i] : ptr[i+1]]``, columns ``first[i] … i``
    (diagonal last). On return the strictly lower entries hold L and the diagonal D_d. The
    result is the growth ρ = max_i (|D_i| + Σ_j |L_ij|² |D_j|) / s_i (s_i: the largest |entry|
    of row i of the matrix), ``inf`` at a zero pivot.

    Crout form: for j < i, g_ij = a_ij − Σ_k g_ik L_jk (k from max(f_i, f_j) to j − 1, row i
    still holding g = L D_d, row j final), then L_ij = g_ij / D_j and D_i = a_ii − Σ_j g_ij L_ij.
    Plain Python over 1-D arrays so that numba compiles it unchanged (:func:`_kernels`).
    """
    n = first.size
    scale = np.zeros(n)  # s_i (a symmetric matrix's row i is its column i)
    for i in range(n):
        for j in range(first[i], i + 1):
            x = abs(a[ptr[i] - first[i] + j])
            scale[i] = max(scale[i], x)
            scale[j] = max(scale[j], x)
    growth = 0.0
    abs_d = np.empty(n)  # |D_j|
    for i in range(n):
        fi = first[i]
        pi = ptr[i] - fi  # a[pi + j] is row i, column j
        for j in range(fi, i):
            pj = ptr[j] - first[j]
            s = a[pi + j]
            for k in range(max(fi, first[j]), j):
                s -= a[pi + k] * a[pj + k]
            a[pi + j] = s
        d = a[pi + i]
        diag = 0.0
        for j in range(fi, i):
            g = a[pi + j]
            lij = g / a[ptr[j + 1] - 1]
            a[pi + j] = lij
            d -= g * lij
            diag += (lij.real * lij.real + lij.imag * lij.imag) * abs_d[j]
        a[pi + i] = d
        abs_d[i] = abs(d)
        if abs_d[i] == 0.0:
            return math.inf
        growth = max(growth, (diag + abs_d[i]) / scale[i])
    return growth


def _ldlt_solve_py(a: np.ndarray, first: np.ndarray, ptr: np.ndarray, b: np.ndarray) -> None:
    """x = (L D_d Lᵀ)⁻¹ b in place, b of shape (n, n_rhs) (factors of :func:`_ldlt_profile_py`)."""
    n, m = b.shape
    for i in range(n):  # L y = b, row by row (a dot product per entry)
        fi = first[i]
        pi = ptr[i] - fi
        for r in range(m):
            acc = b[i, r]
            for j in range(fi, i):
                acc -= a[pi + j] * b[j, r]
            b[i, r] = acc
    for i in range(n):  # D_d z = y
        d = a[ptr[i + 1] - 1]
        for r in range(m):
            b[i, r] /= d
    for i in range(n - 1, -1, -1):  # Lᵀ x = z, column by column (x_i scattered upwards)
        fi = first[i]
        pi = ptr[i] - fi
        for j in range(fi, i):
            lij = a[pi + j]
            for r in range(m):
                b[j, r] -= lij * b[i, r]


@functools.cache
def _kernels() -> tuple[Callable, Callable] | None:
    """The LDLᵀ factorisation and solve compiled by numba (cached on disk), or None without
    numba (the kernels are scalar loops: interpreted they would be slower than SuperLU)."""
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is a dependency
        return None
    jit = numba.njit(cache=True, nogil=True)
    return jit(_ldlt_profile_py), jit(_ldlt_solve_py)


class ShiftPencil:
    """The damped dynamic stiffness D(ω) = K + iωC − ω²M of the track, factorised per shift
    (module docstring: profile LDLᵀ, SuperLU as the fallback).

    Parameters
    ----------
    k, m, c : sparse (n × n), symmetric
        Stiffness (N/m), mass (kg) and damping (N s/m) matrices.
    """

    def __init__(self, k: sp.sparray, m: sp.sparray, c: sp.sparray) -> None:
        n = k.shape[0]
        coos = [sp.coo_array(a) for a in (k, m, c)]
        self.n = n
        self._static: Callable[[np.ndarray], np.ndarray] | None = None
        # CSC on the common pattern (the SuperLU fallback)
        key = np.concatenate([a.col.astype(np.int64) * n + a.row for a in coos])
        cells, where = np.unique(key, return_inverse=True)  # column-major: CSC order
        self.indices = (cells % n).astype(np.int32)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(cells // n, minlength=n))]
                                     ).astype(np.int32)
        self.data = [self._on(cells.size, where, coos, i) for i in range(3)]
        # profile storage of the lower triangle (the LDLᵀ kernel): entry ``low`` of the
        # pattern goes to ``slot``
        rows, cols = cells % n, cells // n
        first = np.arange(n)
        np.minimum.at(first, rows, cols)
        self.first = first.astype(np.int64)
        self.ptr = np.concatenate([[0], np.cumsum(np.arange(n) - first + 1)]).astype(np.int64)
        low = np.flatnonzero(cols <= rows)
        slot = self.ptr[rows[low]] + cols[low] - first[rows[low]]
        self.profile = []
        for d in self.data:
            p = np.zeros(self.ptr[-1])
            p[slot] = d[low]
            self.profile.append(p)

    @staticmethod
    def _on(size: int, where: np.ndarray, coos: list[sp.coo_array], i: int) -> np.ndarray:
        """Values of matrix i of (K, M, C) on the common pattern (duplicates summed)."""
        start = sum(a.nnz for a in coos[:i])
        d = np.zeros(size)
        np.add.at(d, where[start:start + coos[i].nnz], coos[i].data)
        return d

    def factor(self, freq_hz: float) -> Callable[[np.ndarray], np.ndarray]:
        """Factorise D(2π f); returns the solve x = D⁻¹ b (b: (n,) or (n, n_rhs); real for
        f = 0, complex otherwise). The static one (f = 0: K) is kept, as the Krylov basis and
        the residual flexibility both use it."""
        if freq_hz == 0 and self._static is not None:
            return self._static
        w = 2 * math.pi * freq_hz
        solve = self._ldlt(w) if _kernels() is not None else None
        if solve is None:
            solve = self._superlu(freq_hz, w)
        if freq_hz == 0:
            self._static = solve
        return solve

    @staticmethod
    def _values(parts: list[np.ndarray], w: float) -> np.ndarray:
        """D(ω) from the values of K, M, C (on the common pattern or in profile storage)."""
        kd, md, cd = parts
        return kd.copy() if w == 0 else kd + (1j * w) * cd - (w * w) * md

    def _ldlt(self, w: float) -> Callable[[np.ndarray], np.ndarray] | None:
        """Profile LDLᵀ of D(ω), or None when its growth exceeds :data:`MAX_GROWTH`."""
        factor_kernel, solve_kernel = _kernels()  # type: ignore[misc]
        a = self._values(self.profile, w)
        if not factor_kernel(a, self.first, self.ptr) <= MAX_GROWTH:
            return None
        first, ptr, n = self.first, self.ptr, self.n

        def solve(b: np.ndarray) -> np.ndarray:
            x = np.array(b, dtype=a.dtype, order="C", copy=True)
            solve_kernel(a, first, ptr, x.reshape(n, -1))
            return x

        return solve

    def _superlu(self, freq_hz: float, w: float) -> Callable[[np.ndarray], np.ndarray]:
        """SuperLU (partial pivoting, natural order) of D(ω)."""
        d = sp.csc_array((self._values(self.data, w), self.indices, self.indptr),
                         shape=(self.n, self.n))
        try:
            lu = spla.splu(d, permc_spec="NATURAL")
        except RuntimeError as exc:  # exactly singular (undamped, on an eigenvalue)
            raise ModelError(f"krylov shift {freq_hz:.1f} Hz hits an eigenvalue: {exc}") from exc
        dtype = float if w == 0 else complex

        def solve(b: np.ndarray) -> np.ndarray:
            return lu.solve(np.asarray(b, dtype=dtype))

        return solve
