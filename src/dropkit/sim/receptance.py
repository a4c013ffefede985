"""Track receptance (Hou et al. eq. 19, Figs. 5–7): direct full-FE solution or modal superposition.

Convention: harmonic time dependence e^{iωt}; the displacement amplitude at the response point is
``u = H(ω) F`` for a vertical force F at the same point (driving-point receptance), both positive
up. Hence ``H = bᵀ (K − ω² M + iω C)⁻¹ b`` and, for a passive track, ``Im H ≤ 0`` (the phase
runs from 0° at low frequency through −90° at a resonance towards −180°). The paper quotes the
phase magnitude (90° at resonance, 180° above a sleeper).

Two methods:

- **direct** (``modes=None``): the full FE system is solved at each frequency. The DOFs are
  numbered along the rail, so the system is banded (half bandwidth ≈ 17); one complex banded
  LU (LAPACK ``zgbsv``) per frequency, O(n b²).
- **modal** (``modes=N`` or a :class:`~dropkit.sim._modes.ModalBasis`): N undamped modes, full
  projected damping, complex modes of the reduced system (:mod:`dropkit.sim._modes`), evaluated
  for all frequencies at once; optionally plus the residual static flexibility of the truncated
  modes (``residual=True``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.signal import find_peaks
from scipy.sparse.csgraph import connected_components

from dropkit.errors import ModelError
from dropkit.sim._ends import EndStiffness, end_continuation, exact_matrices
from dropkit.sim._modes import ModalBasis, complex_modes, modal_basis, residual_flexibility
from dropkit.sim._track import TrackModel, build_track
from dropkit.sim.params import TrackParams

#: minimum prominence of a receptance peak, in dB of |H| (smaller bumps are not reported)
PEAK_PROMINENCE_DB = 0.1
#: peak refinement (dropkit choice): rounds of 9 evaluations of the model between the grid
#: neighbours of a maximum, each keeping the 2 of 8 intervals around the largest; 4⁻⁸ of the
#: grid spacing (< 1e-3 Hz at 1 kHz on any grid of ≥ 100 points per decade), so a peak no longer
#: depends on the caller's grid
PEAK_REFINE_ROUNDS = 8
PEAK_REFINE_POINTS = 9
#: the modal receptance is valid below this fraction of its highest kept mode's frequency
#: (dropkit choice, measured on the shipped track against the direct solution for 300, 600,
#: 900 and 1200 modes, with and without the residual: ≤ 0.75 dB below it; at 0.5 up to 4.4 dB,
#: at 0.9 up to 17 dB, above the highest mode tens of dB). The pad's and ballast's localised
#: viscous dampers (cω ≫ k above ≈ 150 Hz) and the bays' dense modes make the truncated
#: modes matter well below the highest kept one (docs/model.md, "Modal receptance")
MODAL_VALID_FRACTION = 0.25


@dataclass(frozen=True)
class Receptance:
    """Driving-point receptance of the rail.

    Attributes
    ----------
    freq_hz : ndarray
        Frequencies [Hz].
    h_m_per_n : ndarray
        Complex receptance H [m/N] (e^{iωt}; Im H ≤ 0).
    at : str
        ``"midspan"``, ``"sleeper"`` or ``"x=<m>"``.
    x_m : float
        Position of the driving point along the rail [m].
    mat : bool
        Ballast mat in the model.
    layers : tuple of str
        The support stack of the model, top down (:mod:`dropkit.sim.layers`).
    method : str
        ``"direct"`` or ``"modal"``.
    n_modes : int or None
        Modes kept (modal method).
    residual : bool
        Residual flexibility of the truncated modes added (modal method).
    params_hash : str
        SHA-256 of the parameter set.
    refined_peaks_hz : tuple of float, optional
        The peaks located on the model itself (:func:`refine_peaks`) [Hz]; None for a curve
        built without its model.
    modal_f_max_hz : float, optional
        Modal method: the highest kept mode's frequency [Hz] (:attr:`valid_below_hz`).

    Examples
    --------
    A curve given as numbers (no model: its peaks are located on the grid):

    >>> import numpy as np
    >>> from dropkit.sim import Receptance
    >>> f = np.array([10.0, 20.0, 40.0])
    >>> h = np.array([1e-9 - 1e-10j, 2e-9 - 1e-9j, 5e-10 - 2e-10j])  # m/N
    >>> r = Receptance(f, h, at="midspan", x_m=30.0, mat=False, method="direct", n_modes=None,
    ...                residual=False, params_hash="0" * 64)
    >>> r.magnitude_m_per_n.round(12).tolist(), bool(np.all(r.phase_deg <= 0))
    ([1.005e-09, 2.236e-09, 5.39e-10], True)
    """

    freq_hz: np.ndarray
    h_m_per_n: np.ndarray
    at: str
    x_m: float
    mat: bool
    method: str
    n_modes: int | None
    residual: bool
    params_hash: str
    layers: tuple[str, ...] = ()
    refined_peaks_hz: tuple[float, ...] | None = None
    modal_f_max_hz: float | None = None

    @property
    def valid_below_hz(self) -> float | None:
        """Modal method: the frequency below which the modal superposition stands for the
        track, :data:`MODAL_VALID_FRACTION` of the highest kept mode [Hz]; None otherwise."""
        if self.modal_f_max_hz is None:
            return None
        return MODAL_VALID_FRACTION * self.modal_f_max_hz

    def plot(self, ax: Any = None) -> Any:
        """|H| against frequency, log-log, peaks marked (matplotlib); returns the Axes."""
        from dropkit.plot import receptance

        return receptance(self, ax)

    @property
    def magnitude_m_per_n(self) -> np.ndarray:
        """|H| [m/N]."""
        return np.abs(self.h_m_per_n)

    @property
    def phase_deg(self) -> np.ndarray:
        """arg H [deg], in (−180, 180] (≤ 0 for a passive track)."""
        return np.degrees(np.angle(self.h_m_per_n))

    @property
    def peaks_hz(self) -> np.ndarray:
        """Local maxima of |H| [Hz] (prominence ≥ :data:`PEAK_PROMINENCE_DB` on the grid).

        From :func:`receptance`: each maximum of the model's |H| located between the grid
        neighbours to < 1e-3 Hz (``refined_peaks_hz``), the same on any grid that resolves the
        peak. Otherwise (a curve without its model) the parabola through the three grid points
        around each maximum, which moves with the grid (:func:`find_receptance_peaks`).
        """
        if self.refined_peaks_hz is not None:
            return np.asarray(self.refined_peaks_hz, dtype=float)
        return find_receptance_peaks(self.freq_hz, self.magnitude_m_per_n)

    def to_dict(self) -> dict[str, Any]:
        """What ``dropkit receptance --json`` prints."""
        return {
            "at": self.at,
            "x_m": self.x_m,
            "mat": self.mat,
            "layers": list(self.layers),
            "method": self.method,
            "n_modes": self.n_modes,
            "residual": self.residual,
            "modal_f_max_hz": self.modal_f_max_hz,
            "valid_below_hz": self.valid_below_hz,
            "params_hash": self.params_hash,
            "convention": "exp(+i omega t); u = H F; Im H <= 0",
            "peaks_hz": [round(float(f), 3) for f in self.peaks_hz],
            "freq_hz": self.freq_hz.tolist(),
            "magnitude_m_per_n": self.magnitude_m_per_n.tolist(),
            "phase_deg": self.phase_deg.tolist(),
        }


def _grid_peaks(freq_hz: np.ndarray, magnitude: np.ndarray, prominence_db: float) -> np.ndarray:
    """Indices of the local maxima of 20·lg|H| with at least ``prominence_db`` (scipy)."""
    db = 20.0 * np.log10(np.asarray(magnitude, dtype=float))
    idx, _ = find_peaks(db, prominence=prominence_db)
    return idx


def refine_peaks(frf: Any, freq_hz: np.ndarray, idx: np.ndarray, *,
                 rounds: int = PEAK_REFINE_ROUNDS,
                 points: int = PEAK_REFINE_POINTS) -> np.ndarray:
    """Maxima of ``|frf(f)|`` [Hz] between the grid neighbours of the grid maxima ``idx``.

    ``frf`` maps an array of frequencies [Hz] to H; all peaks are refined together, ``rounds``
    calls of ``points`` frequencies each (a zoom search on a unimodal bracket, dropkit choice:
    one vectorised model evaluation per round instead of one per Brent step).
    """
    f = np.asarray(freq_hz, dtype=float)
    if len(idx) == 0:
        return np.empty(0)
    lo, hi = f[idx - 1], f[idx + 1]
    t = np.linspace(0.0, 1.0, points)
    rows = np.arange(len(idx))
    for _ in range(rounds):
        grid = lo[:, None] + (hi - lo)[:, None] * t[None, :]
        mag = np.abs(np.asarray(frf(grid.ravel()))).reshape(grid.shape)
        k = np.clip(np.argmax(mag, axis=1), 1, points - 2)
        lo, hi = grid[rows, k - 1], grid[rows, k + 1]
    return 0.5 * (lo + hi)


def find_receptance_peaks(freq_hz: np.ndarray, magnitude: np.ndarray, *,
                          prominence_db: float = PEAK_PROMINENCE_DB) -> np.ndarray:
    """Peak frequencies [Hz] of a sampled magnitude curve: a parabola in 20·lg|H| over f
    through the three grid points around each maximum; grid-dependent (a sharp peak moves by a
    fraction of the spacing), hence :func:`receptance` refines on the model instead."""
    f = np.asarray(freq_hz, dtype=float)
    db = 20.0 * np.log10(np.asarray(magnitude, dtype=float))
    idx = _grid_peaks(f, magnitude, prominence_db)
    out = []
    for i in idx:
        x, y = f[i - 1:i + 2], db[i - 1:i + 2]
        c2, c1, _ = np.polyfit(x - f[i], y, 2)
        fp = f[i] - c1 / (2 * c2) if c2 < 0 else f[i]
        out.append(float(np.clip(fp, x[0], x[2])))  # never outside the bracketing points
    return np.asarray(out)


def _upper_band(a: Any, bw: int) -> np.ndarray:
    """Upper band of a symmetric matrix: ``ub[i, d] = a[i, i + d]``, d = 0..bw."""
    coo = sp.triu(a).tocoo()
    ub = np.zeros((a.shape[0], bw + 1), dtype=coo.data.dtype)
    ub[coo.row, coo.col - coo.row] = coo.data
    return ub


@dataclass(frozen=True)
class _Group:
    """Identical slave clusters (e.g. the interior rail nodes of every regular bay)."""

    kss: np.ndarray
    css: np.ndarray
    hss: np.ndarray
    mss: np.ndarray
    ksm: np.ndarray
    csm: np.ndarray
    hsm: np.ndarray
    msm: np.ndarray
    #: per colour (clusters with disjoint targets): index into the flattened (n_coupled²) Schur
    #: block, and flat index into the (n · (bw + 1)) upper band
    scatter: tuple[tuple[np.ndarray, np.ndarray], ...]


@dataclass(frozen=True)
class _Condensed:
    """The FE system with the support-free rail nodes condensed out (exactly, per frequency)."""

    masters: np.ndarray
    bw: int
    kb: np.ndarray
    cb: np.ndarray
    hb: np.ndarray
    mb: np.ndarray
    groups: tuple[_Group, ...]


def _condense(model: TrackModel, keep: np.ndarray, exact: bool = True,
              coupled: tuple[np.ndarray, ...] = ()) -> _Condensed:
    """Partition the DOFs. Masters: the ballast masses, the rail nodes with a support attached
    and the load / output points. Slaves: everything else — the rail nodes inside each bay, the
    sleepers, the mat interface nodes. Slaves fall into clusters separated by masters (a bay's
    interior, one sleeper, one interface node); identical clusters share their
    frequency-dependent Schur complement. ``coupled``: DOF sets that an added block couples
    (the semi-infinite ends), kept as masters within the band. ``exact``: the frequency
    domain's own matrices (K, C − C_approx, H, M); otherwise the time-domain model's
    (K, C, 0, M)."""
    n = model.n_dof
    if exact:
        K, C, H, M = exact_matrices(model)
    else:
        K, C, H, M = model.K.tocsr(), model.C.tocsr(), sp.csr_array(model.K.shape), model.M
        M = M.tocsr()
    pattern = (abs(K) + abs(C) + abs(H) + abs(M)).tocsr()
    rail = np.zeros(n, bool)
    rail[model.rail_w_dof[model.rail_w_dof >= 0]] = True
    rail[model.rail_theta_dof[model.rail_theta_dof >= 0]] = True
    touches_support = np.asarray(pattern[:, np.flatnonzero(~rail)].sum(axis=1)).ravel() > 0
    master = (rail & touches_support) | keep
    for x in model.support_x_m:  # the rail point a support acts on (also with no support DOF)
        master[model.rail_point(float(x)) != 0] = True
    for group in coupled:
        master[group] = True
    master[model.ballast_dof[model.ballast_dof >= 0]] = True
    for i in range(len(model.node_x_m)):  # a rail node is master or slave as a whole
        d = [x for x in (model.rail_w_dof[i], model.rail_theta_dof[i]) if x >= 0]
        if any(master[d]):
            master[d] = True
    masters, slaves = np.flatnonzero(master), np.flatnonzero(~master)
    pos = -np.ones(n, int)
    pos[masters] = np.arange(len(masters))
    clusters = []
    bw = 0
    if len(slaves):
        n_comp, label = connected_components(pattern[slaves][:, slaves], directed=False)
        for c in range(n_comp):
            s_dofs = slaves[label == c]
            m_dofs = np.setdiff1d(np.unique(pattern[s_dofs].indices), s_dofs)
            clusters.append((s_dofs, m_dofs))
            bw = max(bw, int(np.ptp(pos[m_dofs])))
    for group in coupled:
        bw = max(bw, int(np.ptp(pos[group])))
    kmm, cmm, hmm, mmm = (a[masters][:, masters] for a in (K, C, H, M))
    for a in (kmm, cmm, hmm, mmm):
        coo = a.tocoo()
        if coo.nnz:
            bw = max(bw, int(np.max(np.abs(coo.row - coo.col))))
    groups: dict[bytes, list] = {}
    stacked = sp.hstack([K, C, H, M]).tocsr()
    for s_dofs, m_dofs in clusters:
        cols = np.concatenate([s_dofs, m_dofs])
        dense = stacked[s_dofs][:, np.concatenate([cols + i * n for i in range(4)])].toarray()
        rows = np.split(dense, 4, axis=1)  # K, C, H, M rows of the cluster
        ns = len(s_dofs)
        blocks = [r[:, :ns] for r in rows] + [r[:, ns:] for r in rows]
        key = b"".join(np.ascontiguousarray(x).tobytes() for x in blocks) + bytes(len(m_dofs))
        groups.setdefault(key, [blocks, []])[1].append(pos[m_dofs])
    out = []
    for blocks, targets in groups.values():
        nm = len(targets[0])
        r, c = np.meshgrid(np.arange(nm), np.arange(nm), indexing="ij")
        upper = (c >= r).ravel()
        entry = np.flatnonzero(upper)
        colours: list[tuple[set[int], list[np.ndarray]]] = []
        for t in targets:
            tr, tc = t[r.ravel()[upper]], t[c.ravel()[upper]]  # t is sorted: tc >= tr
            flat = tr * (bw + 1) + (tc - tr)
            for used, members in colours:  # fancy-index updates need distinct targets
                if used.isdisjoint(flat.tolist()):
                    used.update(flat.tolist())
                    members.append(flat)
                    break
            else:
                colours.append((set(flat.tolist()), [flat]))
        scatter = tuple((np.tile(entry, len(m)), np.concatenate(m)) for _, m in colours)
        out.append(_Group(*blocks, scatter=scatter))
    return _Condensed(masters=masters, bw=bw, kb=_upper_band(kmm, bw), cb=_upper_band(cmm, bw),
                      hb=_upper_band(hmm, bw), mb=_upper_band(mmm, bw), groups=tuple(out))


def _ldlt_quadratic_form(ub: np.ndarray, vb: np.ndarray, vc: np.ndarray) -> np.ndarray:
    """``vcᵀ A⁻¹ vb`` for a batch of complex-symmetric banded A (upper band ``ub``), in place.

    Banded LDLᵀ (unconjugated transpose, no pivoting) with the forward substitution of both
    vectors in the same sweep: with A = L D Lᵀ, ``cᵀ A⁻¹ b = (L⁻¹c)ᵀ D⁻¹ (L⁻¹b)`` — no back
    substitution and no storage of L. Frequency is the last axis: ub (n, bw + 1, n_f),
    vb, vc (n, n_f).
    """
    n, w, _ = ub.shape
    bw = w - 1
    ii, jj = np.triu_indices(bw)
    acc = np.zeros(ub.shape[2], dtype=complex)
    for k in range(n):
        d = ub[k, 0]
        acc += vb[k] * vc[k] / d
        m = min(bw, n - k - 1)
        if m == 0:
            continue
        row = ub[k, 1:m + 1]
        lk = row / d
        vb[k + 1:k + 1 + m] -= lk * vb[k]
        vc[k + 1:k + 1 + m] -= lk * vc[k]
        sel = jj < m
        i_, j_ = ii[sel], jj[sel]
        ub[k + 1 + i_, j_ - i_] -= row[i_] * lk[j_]
    return acc


#: frequencies solved together by the direct solver (memory ≈ chunk × n × band × 16 B)
_CHUNK = 500


def direct_frf(model: TrackModel, load: np.ndarray, output: np.ndarray,
               freq_hz: np.ndarray, *, exact: bool = True) -> np.ndarray:
    """``cᵀ (K + iH − ω² M + iω C)⁻¹ b`` of the full FE model at each frequency [m/N].

    Exact Gaussian elimination, organised for speed and vectorised over frequencies:

    1. the rail DOFs inside each bay, the sleepers and the mat interface nodes (unless at the
       load / output points) are eliminated cluster by cluster (Schur complement; one batched
       small solve per distinct cluster);
    2. the remaining complex-symmetric banded system (rail w, θ at the supports and the ballast
       masses, numbered along x, half bandwidth ≈ 5) is reduced by a banded LDLᵀ sweep that
       carries the load and output vectors along, giving ``cᵀ A⁻¹ b`` without back
       substitution.

    No pivoting across the band: a pivot vanishes only at an undamped resonance of a
    sub-structure, where the rounding error grows like 1/distance; the tests compare with
    ``scipy.sparse.linalg.spsolve`` on dense grids.

    ``exact`` (default): the frequency domain's own model — the rail loss factor as the
    hysteretic stiffness H, and ``semi_infinite`` ends as the exact continuation
    (:func:`dropkit.sim._ends.end_stiffness`) instead of the time domain's stand-ins
    (``TrackModel.C_approx``). ``exact=False``: the time-domain model as it is (K, C, M), e.g.
    to see what the end absorbers leave.

    Parameters
    ----------
    model : TrackModel
    load, output : ndarray
        Load vector b and output vector c (n_dof,), e.g. ``model.rail_point(x)``.
    freq_hz : ndarray
        Frequencies [Hz] (> 0).
    """
    return _direct_solver(model, load, output, exact=exact)(freq_hz)


def _direct_solver(model: TrackModel, load: np.ndarray, output: np.ndarray, *,
                   exact: bool = True) -> Any:
    """:func:`direct_frf` as a function of the frequencies, the condensation and the ends'
    periodic blocks prepared once (the peak refinement calls it eight times)."""
    b = np.asarray(load, dtype=float)
    c = np.asarray(output, dtype=float)
    ends = end_continuation(model) if model.semi_infinite and exact else None
    coupled = () if ends is None else (ends.dofs[:ends.n_left], ends.dofs[ends.n_left:])
    cond = _condense(model, (b != 0) | (c != 0), exact=exact, coupled=coupled)

    def solve(freq_hz: np.ndarray) -> np.ndarray:
        f = np.asarray(freq_hz, dtype=float)
        out = np.empty(len(f), dtype=complex)
        for start in range(0, len(f), _CHUNK):
            w = 2 * np.pi * f[start:start + _CHUNK]
            ub = cond.cb[..., None] * (1j * w)
            ub += cond.kb[..., None] + 1j * cond.hb[..., None]
            ub -= cond.mb[..., None] * (w * w)
            flat = ub.reshape(-1, len(w))
            if ends is not None:
                _add_ends(ub, cond, ends.stiffness(f[start:start + _CHUNK]))
            iw, w2 = (1j * w)[:, None, None], (w * w)[:, None, None]
            for g in cond.groups:
                a_ss = g.kss[None] + 1j * g.hss[None] + iw * g.css[None] - w2 * g.mss[None]
                a_sm = g.ksm[None] + 1j * g.hsm[None] + iw * g.csm[None] - w2 * g.msm[None]
                schur = np.swapaxes(a_sm, 1, 2) @ np.linalg.solve(a_ss, a_sm)
                vals = schur.reshape(len(w), -1).T
                for entry, target in g.scatter:
                    flat[target] -= vals[entry]
            vb = np.repeat(b[cond.masters].astype(complex)[:, None], len(w), axis=1)
            vc = np.repeat(c[cond.masters].astype(complex)[:, None], len(w), axis=1)
            out[start:start + len(w)] = _ldlt_quadratic_form(ub, vb, vc)
        if not np.all(np.isfinite(out)):
            raise ModelError("dynamic stiffness is singular at one of the frequencies")
        return out

    return solve


def _add_ends(ub: np.ndarray, cond: _Condensed, ends: EndStiffness) -> None:
    """Add the ends' Z (n_f, m, m) into the upper band ``ub`` (n, bw + 1, n_f), in place."""
    pos = np.searchsorted(cond.masters, ends.dofs)
    side = np.arange(len(pos)) >= ends.n_left
    for i, pi in enumerate(pos):
        for j, pj in enumerate(pos):
            if pj >= pi and side[i] == side[j]:
                ub[pi, pj - pi] += ends.z[:, i, j]


def modal_frf(model: TrackModel, basis: ModalBasis, load: np.ndarray, output: np.ndarray,
              freq_hz: np.ndarray, *, residual: bool = False) -> np.ndarray:
    """Receptance of the modally reduced model (complex modes), optionally + residual [m/N]."""
    cm = complex_modes(basis)
    h = cm.frf(basis.project(load), basis.project(output), freq_hz)
    if residual:
        h = h + residual_flexibility(model, basis, load, output)
    return h


def _point(model: TrackModel, at: str | float) -> tuple[str, float]:
    x_drop = model.drop_x_m
    if at == "midspan":
        return "midspan", model.midspan_x_m(x_drop)
    if at == "sleeper":
        return "sleeper", float(model.support_x_m[model.nearest_support(x_drop)])
    if isinstance(at, int | float) and not isinstance(at, bool):
        return f"x={float(at):g}", float(at)
    raise ModelError(f"at = {at!r}: expected 'midspan', 'sleeper' or a position in m")


def receptance(params: TrackParams, *, mat: bool | None = None, at: str | float = "midspan",
               freq_hz: np.ndarray, modes: int | ModalBasis | None = None,
               residual: bool = False, model: TrackModel | None = None) -> Receptance:
    """Driving-point receptance of the rail (Hou et al. eq. 19).

    Parameters
    ----------
    params : TrackParams
        Parameter set.
    mat : bool, optional
        Stack shorthand (:func:`dropkit.sim._track.build_track`): True with the ballast mat,
        False without, None (default) the stack of ``params`` as listed.
    at : {"midspan", "sleeper"} or float
        Mid-span of the bay containing the drop point (the paper's Figures 5–6), above the
        support nearest the drop point (Figure 7), or a position x [m].
    freq_hz : array_like
        Frequencies [Hz], all > 0 (no default: the grid is the caller's choice).
    modes : int or ModalBasis, optional
        None: direct full-FE solution. An int N: modal superposition with the lowest N
        undamped modes (complex modes of the reduced system). A ModalBasis: use it.
    residual : bool
        Modal method: add the residual static flexibility of the truncated modes.
    model : TrackModel, optional
        A model already built from ``params`` with this ``mat`` (saves the assembly). Without
        it the direct method builds the frequency-domain model
        (``build_track(causal=False)``: a viscoelastic spring's k*(ω) exact, loss factors
        included), the modal one the time-domain model its modes need.

    Returns
    -------
    Receptance
        H(f) [m/N] at the driving point, e^{iωt} convention, with the peaks located on the
        model (:attr:`Receptance.peaks_hz`).

    Notes
    -----
    The direct method is the frequency domain's exact model: a rail loss factor as hysteretic
    stiffness and ``semi_infinite`` ends as the exact continuation
    (:mod:`dropkit.sim._ends`). The modal method works on the time-domain model (the loss
    factor's stiffness-proportional stand-in and the end ramps), as the drop does.

    Examples
    --------
    The shipped set at mid-span: the three peaks of Hou et al. Figure 5 (track on
    ballast/subgrade, rail on pads, pinned–pinned; docs/model.md compares them with the paper's
    51.7 / 149.3 / 1570.8 Hz, the analytic Timoshenko pinned–pinned being 1072.7 Hz), and a
    passive track (Im H ≤ 0):

    >>> import numpy as np
    >>> from dropkit.sim import load_params, receptance
    >>> r = receptance(load_params(), freq_hz=np.geomspace(20.0, 3000.0, 60))
    >>> r.at, r.x_m, r.method, [round(float(f), 1) for f in r.peaks_hz]
    ('midspan', 30.0, 'direct', [51.2, 145.8, 1077.6])
    >>> bool(np.all(r.h_m_per_n.imag <= 0)), f"{r.magnitude_m_per_n.max():.2e} m/N"
    (True, '2.53e-08 m/N')
    """
    f = np.atleast_1d(np.asarray(freq_hz, dtype=float))
    if f.ndim != 1 or len(f) == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ModelError("freq_hz must be a non-empty 1-D array of positive frequencies")
    if model is None:  # direct: the frequency-domain model (exact viscoelastic springs)
        model = build_track(params, mat=mat, causal=modes is not None)
    elif model.params != params or (mat is not None and model.mat != mat):
        raise ModelError("the given model was built from other parameters or mat setting")
    label, x = _point(model, at)
    b = model.rail_point(x)
    if modes is None:
        if residual:
            raise ModelError("residual applies to the modal method only (give modes)")
        frf = _direct_solver(model, b, b)
        h = frf(f)
        method, n_modes, f_top = "direct", None, None
    else:
        basis = modes if isinstance(modes, ModalBasis) else modal_basis(model, n_modes=int(modes))
        if basis.shapes.shape[0] != model.n_dof:
            raise ModelError("the modal basis belongs to another model")
        h = modal_frf(model, basis, b, b, f, residual=residual)
        method, n_modes = "modal", basis.n_modes
        f_top = float(basis.freq_hz.max())

        def frf(fq: np.ndarray) -> np.ndarray:
            return modal_frf(model, basis, b, b, fq, residual=residual)

    idx = _grid_peaks(f, np.abs(h), PEAK_PROMINENCE_DB)
    peaks = tuple(float(v) for v in refine_peaks(frf, f, idx))
    return Receptance(freq_hz=f, h_m_per_n=h, at=label, x_m=x, mat=model.mat, method=method,
                      n_modes=n_modes, residual=residual, params_hash=params.params_hash(),
                      layers=model.layers, refined_peaks_hz=peaks, modal_f_max_hz=f_top)

