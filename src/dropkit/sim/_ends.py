"""Semi-infinite rail ends: the exact dynamic stiffness of the track beyond each rail end.

With ``rail.boundary = "semi_infinite"`` the rail and its supports continue periodically beyond
both ends of the modelled rail, to infinity. In the frequency domain that continuation is exact:
the track beyond an end is a chain of identical periods (one support spacing of rail FE with
its support), whose dynamic stiffness D(ω) = K + iH + iωC − ω²M is block tridiagonal with the
period's own block A and the coupling B to the next period. Eliminating the chain leaves a
frequency-dependent stiffness on the DOFs of the modelled rail's end period,

    Z_left  = (A − D_end) − Bᵀ S⁻¹ B,     S = A − Bᵀ S⁻¹ B        (left end)
    Z_right = (A − D_end) − B S⁻¹ Bᵀ,     S = A − B S⁻¹ Bᵀ        (right end)

(A − D_end: the halves of the rail element and the ballast shear link that cross the end,
which the modelled end period lacks). S, the dynamic stiffness of a semi-infinite chain seen
from its first period, is the fixed point of the Schur complement; it is computed by the
decimation ("doubling") scheme of López Sancho, López Sancho & Rubio, J. Phys. F 15 (1985)
851–858, eqs. (10)–(12): each step eliminates every other period, so k steps stand for 2^k
periods, and it converges quadratically wherever the waves decay (any damping). It is the
transfer-matrix end impedance of periodic-structure theory (Mead, J. Sound Vib. 40 (1975) 1–18)
computed without the eigen-decomposition of the transfer matrix, which is ill-conditioned for
the strongly evanescent waves of a supported rail.

The continuation is the nominal track: the modelled rail's mesh and support pattern repeated,
the ``site`` scatter not. It needs a periodic mesh (the element length divides the spacing)
and supports that continue up to the rail ends; otherwise a :class:`ModelError`.

In the time domain the rail ends instead carry a damping ramp
(:func:`dropkit.sim._track.end_ramp_n_s_m2`), which the exact frequency domain leaves out
(``TrackModel.C_approx``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from dropkit.errors import ModelError
from dropkit.sim._track import TrackModel, build_track
from dropkit.sim.params import with_overrides

__all__ = ["EndContinuation", "EndStiffness", "end_continuation", "end_stiffness",
           "exact_matrices", "semi_infinite_chain"]

#: decimation steps at most (2^60 periods: far beyond any decay length) and the relative size
#: of the remaining coupling at which the chain counts as eliminated (dropkit choices)
MAX_DOUBLINGS = 60
COUPLING_TOL = 1e-14
#: periods of the auxiliary track the blocks A and B are read from (its ends stay out of reach)
_AUX_PERIODS = 6


@dataclass(frozen=True)
class _Blocks:
    """Real K, C (exact), H, M blocks of one period (``a``) and its coupling (``b``)."""

    a: tuple[np.ndarray, ...]
    b: tuple[np.ndarray, ...]
    end: tuple[np.ndarray, ...]
    dofs: np.ndarray


@dataclass(frozen=True)
class EndStiffness:
    """The continuation's dynamic stiffness on the modelled rail's end DOFs.

    Attributes
    ----------
    dofs : ndarray of int
        DOFs of the model it acts on (rail w, θ at the ends; ballast DOFs a shear link reaches).
    z : ndarray
        (n_f, n, n) complex dynamic stiffness [N/m, N/rad, N m/rad] to add to
        K + iH + iωC − ω²M on ``dofs`` (e^{iωt}).
    n_left : int
        The first ``n_left`` of ``dofs`` belong to the left end (Z is block diagonal).
    """

    dofs: np.ndarray
    z: np.ndarray
    n_left: int


def exact_matrices(model: TrackModel) -> tuple[sp.csr_array, ...]:
    """K, C − C_approx, H, M of the model: the frequency domain's exact matrices (N/m, N s/m,
    N/m, kg), whose dynamic stiffness is K + iH + iωC − ω²M."""
    n = model.n_dof
    c = model.C if model.C_approx is None else model.C - model.C_approx
    h = sp.csr_array((n, n)) if model.H is None else model.H
    return model.K.tocsr(), sp.csr_array(c), h.tocsr(), model.M.tocsr()


def _period(x: np.ndarray, start: float, spacing: float, left: bool) -> np.ndarray:
    """DOFs with x in [start, start + s) (``left``) or (start, start + s] (right end), sorted."""
    tol = 1e-9
    if left:
        sel = (x > start - tol) & (x < start + spacing - tol)
    else:
        sel = (x > start + tol) & (x < start + spacing + tol)
    return np.flatnonzero(sel)


def _blocks(model: TrackModel, aux: TrackModel, left: bool) -> _Blocks:
    """A, B of the periodic auxiliary track and the modelled end period's own block."""
    s = model.params.supports.spacing_m
    length = model.params.rail.length_m
    phase = 0.0 if left else length % s
    xa = aux.dof_x_m()
    p0 = _period(xa, phase + 2 * s, s, left)
    p1 = _period(xa, phase + 3 * s, s, left)
    x = model.dof_x_m()
    end = _period(x, 0.0 if left else length - s, s, left)
    off = (xa[p0] - (phase + 2 * s), xa[p1] - (phase + 3 * s),
           x[end] - (0.0 if left else length - s))
    if not (len(p0) == len(p1) == len(end)
            and np.allclose(off[0], off[1], atol=1e-9) and np.allclose(off[0], off[2], atol=1e-9)):
        raise ModelError("semi-infinite rail ends need a periodic track at both ends: the "
                         "element length must divide the support spacing and the supports "
                         "must continue up to the rail ends")
    parts, fin = exact_matrices(aux), exact_matrices(model)
    return _Blocks(a=tuple(m[p0][:, p0].toarray() for m in parts),
                   b=tuple(m[p0][:, p1].toarray() for m in parts),
                   end=tuple(m[end][:, end].toarray() for m in fin), dofs=end)


def _dynamic(parts: tuple[np.ndarray, ...], w: np.ndarray) -> np.ndarray:
    """(n_f, n, n) K + iH + iωC − ω²M from the real parts (K, C, H, M)."""
    k, c, h, m = parts
    w = w[:, None, None]
    return (k + 1j * h)[None] + 1j * w * c[None] - w * w * m[None]


def semi_infinite_chain(a: np.ndarray, beta: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """S = a − β S⁻¹ γ: the dynamic stiffness of a semi-infinite chain of identical periods
    seen from its first one (on-site block ``a``, coupling β from a period to the next away
    from the surface and γ back), batched over the leading axis.

    Decimation of López Sancho, López Sancho & Rubio (1985), eqs. (10)–(12).

    Examples
    --------
    A chain of unit masses on springs k to ground and k between neighbours, statically
    (a = 3k, coupling −k): S solves S = 3k − k²/S, S = k (3 + √5)/2:

    >>> import numpy as np
    >>> from dropkit.sim._ends import semi_infinite_chain
    >>> a, b = np.array([[[3.0]]]), np.array([[[-1.0]]])
    >>> s = semi_infinite_chain(a.astype(complex), b, b)
    >>> round(float(s.real[0, 0, 0]), 12), round((3 + 5 ** 0.5) / 2, 12)
    (2.61803398875, 2.61803398875)
    """
    eps_s = np.array(a, dtype=complex)
    eps = eps_s.copy()
    al = np.array(np.broadcast_to(beta, eps.shape), dtype=complex)
    ga = np.array(np.broadcast_to(gamma, eps.shape), dtype=complex)
    scale = np.max(np.abs(eps), axis=(1, 2))
    live = np.arange(len(eps))  # frequencies still iterating (the others would underflow)
    for _ in range(MAX_DOUBLINGS):
        e, a_, g_ = eps[live], al[live], ga[live]
        g_al = np.linalg.solve(e, a_)
        g_ga = np.linalg.solve(e, g_)
        eps_s[live] -= a_ @ g_ga
        eps[live] = e - a_ @ g_ga - g_ @ g_al
        al[live], ga[live] = a_ @ g_al, g_ @ g_ga
        size = np.maximum(np.max(np.abs(al[live]), axis=(1, 2)),
                          np.max(np.abs(ga[live]), axis=(1, 2)))
        live = live[size > COUPLING_TOL * scale[live]]
        if len(live) == 0:
            return eps_s
    raise ModelError("semi-infinite rail end: the continuation did not converge (an undamped "
                     "wave travels along the track; give the rail or its supports damping)")


@dataclass(frozen=True)
class EndContinuation:
    """The prepared continuation of both rail ends (:func:`end_continuation`).

    Attributes
    ----------
    dofs : ndarray of int
        The model's DOFs it acts on, the left end's first.
    n_left : int
        How many of ``dofs`` belong to the left end.
    """

    dofs: np.ndarray
    n_left: int
    sides: tuple[tuple[bool, _Blocks, np.ndarray], ...]

    def stiffness(self, freq_hz: np.ndarray) -> EndStiffness:
        """Z(ω) of both ends at ``freq_hz`` [Hz] (module docstring)."""
        w = 2 * np.pi * np.asarray(freq_hz, dtype=float)
        z = np.zeros((len(w), len(self.dofs), len(self.dofs)), dtype=complex)
        at = 0
        for left, bl, idx in self.sides:
            # condense each period onto the DOFs the couplings reach (exact, and it keeps the
            # decimation's matrices small)
            reach = sum(np.abs(x) for x in bl.b)
            inner = np.flatnonzero((reach.sum(axis=0) > 0) | (reach.sum(axis=1) > 0))
            rest = np.setdiff1d(np.arange(len(bl.dofs)), inner)
            a_full = _dynamic(bl.a, w)
            a = a_full[:, inner][:, :, inner]
            if len(rest):
                a_ir = a_full[:, inner][:, :, rest]
                a_ri = a_full[:, rest][:, :, inner]
                a = a - a_ir @ np.linalg.solve(a_full[:, rest][:, :, rest], a_ri)
            b = _dynamic(tuple(x[inner][:, inner] for x in bl.b), w)
            bt = np.swapaxes(b, 1, 2)
            if left:
                tail_i = bt @ np.linalg.solve(semi_infinite_chain(a, bt, b), b)
            else:
                tail_i = b @ np.linalg.solve(semi_infinite_chain(a, b, bt), bt)
            tail = np.zeros_like(a_full)
            tail[:, inner[:, None], inner[None, :]] = tail_i
            a = a_full
            zi = (a - _dynamic(bl.end, w) - tail)[:, idx][:, :, idx]
            z[:, at:at + len(idx), at:at + len(idx)] = zi
            at += len(idx)
        return EndStiffness(dofs=self.dofs, z=z, n_left=self.n_left)


def end_continuation(model: TrackModel) -> EndContinuation:
    """Prepare the continuation of a ``semi_infinite`` model's ends (the periodic blocks).

    Parameters
    ----------
    model : TrackModel
        A model with ``rail.boundary = "semi_infinite"``.

    Returns
    -------
    EndContinuation
        Its :meth:`~EndContinuation.stiffness` gives Z(ω).

    Examples
    --------
    The ends of the default track act on the rail's end node (w, θ) and the first and last
    ballast masses (the shear springs cross the ends):

    >>> from dropkit.sim import build_track, load_params
    >>> from dropkit.sim._ends import end_continuation
    >>> p = load_params(overrides={"rail.boundary": "semi_infinite"})
    >>> ends = end_continuation(build_track(p))
    >>> len(ends.dofs), ends.n_left
    (6, 3)
    """
    if not model.semi_infinite:
        raise ModelError("end stiffness: the rail's ends are not semi_infinite")
    p = model.params
    s = p.supports.spacing_m
    aux_params = with_overrides(p, {
        "rail.length_m": _AUX_PERIODS * s, "rail.boundary": "clamped",
        "rail.element_length_m": model.element_length_m,
        "supports.first_m": p.supports.first_m % s, "supports.count": None,
        "drop.position_m": 0.5 * s, "stack.layers": list(model.layers),
        **{f"site.{name}_stiffness_{what}": off for name in ("pad", "ballast", "subgrade", "mat")
           for what, off in (("scatter", 0.0), ("factor", []))},
    })
    aux = build_track(aux_params, causal=model.causal)  # the same viscoelastic expansion
    if not np.isclose(aux.element_length_m, model.element_length_m, rtol=1e-9):
        raise ModelError("semi-infinite rail ends need a periodic track at both ends: the "
                         "element length must divide the support spacing")
    sides, dofs = [], []
    for left in (True, False):
        bl = _blocks(model, aux, left)
        # the DOFs the continuation touches (the rest of Z vanishes)
        touched = sum(np.abs(x) for x in bl.b).sum(axis=0 if left else 1) > 0
        diff = sum(np.abs(x - y) for x, y in zip(bl.a, bl.end, strict=True))
        touched |= diff.sum(axis=0) > 1e-9 * max(float(np.abs(bl.a[0]).max()), 1.0)
        idx = np.flatnonzero(touched)
        sides.append((left, bl, idx))
        dofs.append(bl.dofs[idx])
    all_dofs = np.concatenate(dofs)
    if len(np.unique(all_dofs)) != len(all_dofs):
        raise ModelError("semi-infinite rail ends: the rail is too short for both ends "
                         "(it needs at least two support spacings)")
    return EndContinuation(dofs=all_dofs, n_left=len(dofs[0]), sides=tuple(sides))


def end_stiffness(model: TrackModel, freq_hz: np.ndarray) -> EndStiffness:
    """Dynamic stiffness of the track beyond both rail ends, on the modelled end DOFs.

    Parameters
    ----------
    model : TrackModel
        A model with ``rail.boundary = "semi_infinite"``.
    freq_hz : ndarray
        Frequencies [Hz].

    Returns
    -------
    EndStiffness
        The DOFs it acts on and Z(ω) (module docstring) for both ends together.

    Examples
    --------
    A rail end continued to infinity: the driving-point receptance no longer depends on where
    the modelled rail ends (:func:`dropkit.sim.receptance`):

    >>> import numpy as np
    >>> from dropkit.sim import load_params, receptance
    >>> f = np.array([100.0, 1000.0])
    >>> def h(length_m):
    ...     p = load_params(overrides={"rail.boundary": "semi_infinite",
    ...                                "rail.length_m": length_m, "drop.position_m": 6.0,
    ...                                "rail.absorber_length_m": 1.0})
    ...     return receptance(p, freq_hz=f).h_m_per_n
    >>> bool(np.allclose(h(12.0), h(24.0), rtol=1e-6))
    True
    """
    return end_continuation(model).stiffness(freq_hz)
