"""Assembly of the linear track: rail FE on discrete supports, each a stack of layers.

TrackModel API (what the time integrator and the receptance use)
----------------------------------------------------------------
``model = build_track(params)`` (the stack as ``params.stack.layers`` lists it) or
``build_track(params, mat=True|False)`` (the shorthand: the mat inserted above the base or
removed) returns a frozen :class:`TrackModel` with

- ``M, C, K`` : ``scipy.sparse.csr_array`` (n_dof × n_dof) in SI units; equation of motion
  ``M ü + C u̇ + K u = f`` (u positive up, f positive up; gravity is not included — the track is
  linear, so its static sag under self-weight is irrelevant to the dynamic response).
- ``n_dof``; DOFs are ordered along x (rail node DOFs, then the support DOFs at that x), so the
  matrices are banded (``bandwidth``).
- rail: ``node_x_m`` (n_nodes,), ``rail_w_dof`` / ``rail_theta_dof`` (n_nodes,) DOF index or −1
  where the boundary condition removes it.
- supports: ``support_x_m`` (n_sup,), ``layers`` (the resolved stack), ``node_dof`` (node name →
  DOF per support: ``sleeper``, ``ballast``, ``deck``, and the interface nodes ``mat``, ``usp``),
  ``node_position`` (node name → recording position or None), ``sleeper_dof``, ``ballast_dof``,
  ``mat_dof`` (n_sup,; −1 where the stack has no such node), ``supports``
  (:class:`SupportProperties`, the per-support values), ``mat`` (the stack has a mat).
- base force: ``base_force_rows(x_m)`` / ``base_force_total_rows()`` → (k-row, c-row) with
  F = k-row · u + c-row · u̇ the compression force [N] of the link landing on the base, at the
  support nearest to x or summed over all supports (:mod:`dropkit.sim.layers`).
- ``rail_point(x_m) -> ndarray (n_dof,)``: interpolation vector b with ``w(x) = b · u``; the same
  vector is the consistent load vector of a unit vertical point force at x (contact force).
- ``drop_x_m``; ``contact_vector`` = ``rail_point(drop_x_m)``.
- ``nearest_support(x_m) -> int``; ``sleeper_dof_near(x_m)``, ``ballast_dof_near(x_m)``,
  ``node_dof_near(name, x_m)``.
- ``unit_vector(dof) -> ndarray`` (n_dof,).

Physics per support j at x_j (Hou et al. Sec. 2.2.3, Table 1), default stack: pad spring-damper
between the rail point at x_j and the half-sleeper mass; ballast spring-damper sleeper → ballast
mass (Zhai pyramid, :mod:`dropkit.sim._ballast`); shear spring-dampers between neighbouring ballast
masses; subgrade spring-damper ballast → ground, or with the mat: ballast → mat spring-damper →
series node → subgrade spring-damper → ground. The series node carries
``mat.interface_mass_kg`` (``mat.node="mass"``) or no mass (``"massless"``: exact series
connection; M is then singular, which the direct receptance accepts and the modal basis does not).
Other stacks (under-sleeper pad, deck or rigid base): :mod:`dropkit.sim.layers`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from dropkit.errors import ModelError
from dropkit.sim._ballast import (
    ballast_mass_kg,
    ballast_stiffness_n_m,
    mat_damping_n_s_m,
    mat_stiffness_n_m,
)
from dropkit.sim._rail import beam_element, displacement_shape, rail_damping
from dropkit.sim.layers import GROUND, RAIL, resolve_layers, support_chain
from dropkit.sim.params import RailParams, TrackParams


@dataclass(frozen=True)
class SupportProperties:
    """Per-support values after the site perturbation (all arrays of length n_sup, SI units)."""

    x_m: np.ndarray
    pad_k_n_m: np.ndarray
    pad_c_n_s_m: np.ndarray
    sleeper_mass_kg: np.ndarray
    ballast_k_n_m: np.ndarray
    ballast_c_n_s_m: np.ndarray
    ballast_mass_kg: np.ndarray
    shear_k_n_m: np.ndarray  # length n_sup − 1: between support j and j + 1
    shear_c_n_s_m: np.ndarray
    subgrade_k_n_m: np.ndarray
    subgrade_c_n_s_m: np.ndarray
    mat_k_n_m: np.ndarray
    mat_c_n_s_m: np.ndarray


def support_positions(params: TrackParams) -> np.ndarray:
    """Support positions x_j = first + spacing · j [m].

    ``supports.count`` given: j = 0 … count − 1 (the parameters' validation keeps them on the
    rail). Absent: every such x on the rail — strictly inside it for clamped or pinned ends
    (a support on a fixed end carries nothing), ends included for ``semi_infinite`` ones.
    """
    s, L = params.supports, params.rail.length_m
    if s.count is not None:
        return s.first_m + s.spacing_m * np.arange(s.count)
    n = math.floor((L - s.first_m) / s.spacing_m + 1e-9) + 1
    x = s.first_m + s.spacing_m * np.arange(n)
    if params.rail.boundary == "semi_infinite":
        return x[(x > -1e-9) & (x < L + 1e-9)]
    return x[(x > 1e-9) & (x < L - 1e-9)]


def end_ramp_n_s_m2(rail: RailParams, x_m: np.ndarray) -> np.ndarray:
    """Viscous damping per unit length of the end absorbers at x [N s/m²] (time domain of
    ``semi_infinite`` ends; zero otherwise).

    c(x) = c_max · (d / L_a)² over the last L_a = ``absorber_length_m`` of each end, d the
    distance from the ramp's inner edge and c_max = ``absorber_damping_n_s_m2`` at the rail
    end: a damping ramp growing smoothly from zero, so waves running out are damped away before
    the rail's end and hardly reflected by the ramp itself (dropkit choice of the exponent;
    Stampka's FDM ramp uses the 7th power of the same ratio).
    """
    x = np.asarray(x_m, dtype=float)
    if rail.boundary != "semi_infinite":
        return np.zeros_like(x)
    la, length = rail.absorber_length_m, rail.length_m
    d = np.clip(np.maximum(la - x, x - (length - la)), 0.0, None) / la
    return rail.absorber_damping_n_s_m2 * d**2


def _site_factors(values: tuple[float, ...], scatter: float, rng: np.random.Generator, n: int,
                  name: str) -> np.ndarray:
    """Mean-one log-normal factors with coefficient of variation ``scatter`` × explicit ones."""
    z = rng.standard_normal(n)  # always drawn, so one scatter never shifts another's draws
    sigma = math.sqrt(math.log1p(scatter * scatter))
    f = np.exp(sigma * z - 0.5 * sigma * sigma)
    if values:
        if len(values) != n:
            raise ModelError(f"parameter site.{name}: {len(values)} factors for {n} supports")
        f = f * np.asarray(values, dtype=float)
    return f


def support_properties(params: TrackParams) -> SupportProperties:
    """Per-support spring, damper and mass values, with the ``site`` perturbation applied."""
    x = support_positions(params)
    n = len(x)
    ones = np.ones(n)
    site = params.site
    children = np.random.SeedSequence(site.seed).spawn(4)
    rngs = [np.random.default_rng(c) for c in children]
    f_pad = _site_factors(site.pad_stiffness_factor, site.pad_stiffness_scatter, rngs[0], n,
                          "pad_stiffness_factor")
    f_bal = _site_factors(site.ballast_stiffness_factor, site.ballast_stiffness_scatter, rngs[1],
                          n, "ballast_stiffness_factor")
    f_sub = _site_factors(site.subgrade_stiffness_factor, site.subgrade_stiffness_scatter,
                          rngs[2], n, "subgrade_stiffness_factor")
    f_mat = _site_factors(site.mat_stiffness_factor, site.mat_stiffness_scatter, rngs[3], n,
                          "mat_stiffness_factor")
    b = params.ballast
    ls = params.supports.spacing_m
    mat_k = mat_stiffness_n_m(params.mat, b, spacing_m=ls) * f_mat
    return SupportProperties(
        x_m=x,
        pad_k_n_m=params.pad.stiffness_n_m * f_pad,
        pad_c_n_s_m=params.pad.damping_n_s_m * ones,
        sleeper_mass_kg=params.sleeper.mass_kg * ones,
        ballast_k_n_m=ballast_stiffness_n_m(b, spacing_m=params.supports.spacing_m) * f_bal,
        ballast_c_n_s_m=b.damping_n_s_m * ones,
        ballast_mass_kg=ballast_mass_kg(b, spacing_m=params.supports.spacing_m) * ones,
        shear_k_n_m=params.shear.stiffness_n_m * np.ones(max(n - 1, 0)),
        shear_c_n_s_m=params.shear.damping_n_s_m * np.ones(max(n - 1, 0)),
        subgrade_k_n_m=params.subgrade.stiffness_n_m * f_sub,
        subgrade_c_n_s_m=params.subgrade.damping_n_s_m * ones,
        mat_k_n_m=mat_k,
        mat_c_n_s_m=np.array([mat_damping_n_s_m(params.mat, float(k)) for k in mat_k]),
    )


@dataclass(frozen=True)
class TrackModel:
    """The assembled linear track (see the module docstring for the API).

    Built by :func:`build_track`; the equation of motion is ``M ü + C u̇ + K u = f`` in SI
    units (u positive up).

    Attributes
    ----------
    params : TrackParams
        The parameter set it was built from.
    mat : bool
        The stack has a ballast mat.
    M, C, K : scipy.sparse.csr_array
        Mass (kg), damping (N s/m) and stiffness (N/m) matrices, n_dof × n_dof, banded.
    node_x_m : ndarray
        Rail node positions (m).
    rail_w_dof, rail_theta_dof : ndarray of int
        DOF of each rail node's deflection and rotation, −1 where the boundary removes it.
    element_length_m : float
        Rail element length used (m), at most the requested one.
    element_phi : float
        Timoshenko shear parameter Φ = 12 EI / (κ G A l²) of the elements (0 for Euler).
    support_x_m : ndarray
        Support positions (m).
    sleeper_dof, ballast_dof, mat_dof : ndarray of int
        DOF of each support's node of that name, −1 where the stack has none.
    supports : SupportProperties
        The per-support values (stiffness N/m, damping N s/m, mass kg).
    drop_x_m : float
        Drop position along the rail (m).
    layers : tuple of str
        The resolved stack, top down (:mod:`dropkit.sim.layers`).
    node_dof : dict
        Node name → DOF per support (``sleeper``, ``ballast``, ``deck``, ``mat``, ``usp``).
    node_position : dict
        Node name → recording position, or None.
    base_w : scipy.sparse.csr_array
        (n_sup, n_dof) weights of the link landing on the base: its compression is w_j · u.
    base_k_n_m, base_c_n_s_m : ndarray
        Stiffness (N/m) and damping (N s/m) of that link per support.
    base_link : str
        Its name (``"subgrade"``, ``"mat"``, ``"deck_bed"``, …).
    H : scipy.sparse.csr_array
        Hysteretic stiffness (N/m) of the rail's loss factor: the frequency domain's dynamic
        stiffness is K + iH + iω(C − C_approx) − ω²M.
    C_approx : scipy.sparse.csr_array
        The part of C (N s/m) that stands in, in the time domain, for what the frequency domain
        models exactly: the loss factor's stiffness-proportional damping and the end ramps of
        ``semi_infinite`` ends.

    Examples
    --------
    The static deflection under a unit force at the drop point, b · K⁻¹ b (m/N): the
    receptance's limit as f → 0 (:func:`dropkit.sim.receptance`):

    >>> from scipy.sparse.linalg import spsolve
    >>> from dropkit.sim import build_track, load_params
    >>> model = build_track(load_params())
    >>> b = model.contact_vector  # w(x_drop) = b · u; also the load vector of a unit force
    >>> print(f"{b @ spsolve(model.K.tocsc(), b):.3e} m/N")
    1.239e-08 m/N
    >>> float(b[model.rail_w_dof[model.rail_w_dof >= 0]].sum())  # shape functions sum to 1
    1.0
    >>> model.nearest_support(30.0), model.base_force_rows(30.0)[0].shape == (model.n_dof,)
    (49, True)
    """

    params: TrackParams
    mat: bool
    M: sp.csr_array
    C: sp.csr_array
    K: sp.csr_array
    node_x_m: np.ndarray
    rail_w_dof: np.ndarray
    rail_theta_dof: np.ndarray
    element_length_m: float
    element_phi: float
    support_x_m: np.ndarray
    sleeper_dof: np.ndarray
    ballast_dof: np.ndarray
    mat_dof: np.ndarray
    supports: SupportProperties
    drop_x_m: float
    layers: tuple[str, ...]
    node_dof: dict[str, np.ndarray]
    node_position: dict[str, str | None]
    #: (n_sup, n_dof) weights w_j of the base link: its compression is w_j · u (u up-positive)
    base_w: sp.csr_array
    #: stiffness [N/m] and damping [N s/m] of the base link per support
    base_k_n_m: np.ndarray
    base_c_n_s_m: np.ndarray
    #: name of the link landing on the base (``"subgrade"``, ``"mat"``, ``"deck_bed"``, …)
    base_link: str
    #: hysteretic stiffness [N/m]: the frequency-domain dynamic stiffness is
    #: K + i H + iω (C − C_approx) − ω² M (the rail's loss factor and the loss-factor springs
    #: of ``build_track(causal=False)``; zero without them)
    H: sp.csr_array | None = None
    #: the part of C that stands in, in the time domain, for what the exact frequency domain
    #: models otherwise [N s/m]: the rail loss factor's stiffness-proportional damping and the
    #: end absorbers of ``semi_infinite`` ends (:mod:`dropkit.sim._ends`)
    C_approx: sp.csr_array | None = None
    #: (n_sup, n_dof) damping rows [N s/m] of the base link's Maxwell-branch dashpots: their
    #: force, added to the base force, is base_branch_c_j · u̇ (None: no branches)
    base_branch_c: sp.csr_array | None = None
    #: relaxation frequencies 1/(2πτ_i) of the Maxwell branches, Hz (ascending; the reduction
    #: puts a Krylov shift on each, :func:`dropkit.sim._reduction.reduce_track`)
    relaxation_freq_hz: tuple[float, ...] = ()
    #: built for the time domain (``build_track(causal=True)``: the Maxwell branches' internal
    #: masses, no hysteretic springs) or for the exact frequency domain (False)
    causal: bool = True

    @property
    def semi_infinite(self) -> bool:
        """The rail continues beyond both ends (``rail.boundary = "semi_infinite"``)."""
        return self.params.rail.boundary == "semi_infinite"

    def dof_x_m(self) -> np.ndarray:
        """Position along the rail of every DOF [m] (a rail node's, or its support's)."""
        x = np.empty(self.n_dof)
        for dofs, xs in ((self.rail_w_dof, self.node_x_m), (self.rail_theta_dof, self.node_x_m),
                         *((d, self.support_x_m) for d in self.node_dof.values())):
            ok = dofs >= 0
            x[dofs[ok]] = xs[ok]
        return x

    @property
    def n_dof(self) -> int:
        """Number of DOFs."""
        return self.K.shape[0]

    @property
    def bandwidth(self) -> int:
        """Half bandwidth max |i − j| over the non-zeros of M, C, K."""
        b = 0
        for a in (self.M, self.C, self.K):
            coo = a.tocoo()
            if coo.nnz:
                b = max(b, int(np.max(np.abs(coo.row - coo.col))))
        return b

    def unit_vector(self, dof: int) -> np.ndarray:
        """e_dof (n_dof,)."""
        e = np.zeros(self.n_dof)
        e[dof] = 1.0
        return e

    def rail_point(self, x_m: float) -> np.ndarray:
        """Interpolation vector b (n_dof,) with rail deflection w(x) = b · u [m].

        Friedman–Kosmatka w-interpolation of the element containing x (cubic Hermite for the
        Euler beam). Also the consistent nodal load of a unit upward point force at x.
        """
        L = self.params.rail.length_m
        if not (0.0 <= x_m <= L):
            raise ModelError(f"rail point x = {x_m} m is not on the rail [0, {L}] m")
        dofs, w = _rail_interpolation(np.array([float(x_m)]), self.node_x_m,
                                      self.element_length_m, self.element_phi,
                                      self.rail_w_dof, self.rail_theta_dof)
        b = np.zeros(self.n_dof)
        keep = dofs[0] >= 0
        np.add.at(b, dofs[0][keep], w[0][keep])
        return b

    @property
    def contact_vector(self) -> np.ndarray:
        """``rail_point(drop_x_m)``: the rail deflection / load vector at the drop point."""
        return self.rail_point(self.drop_x_m)

    def nearest_support(self, x_m: float) -> int:
        """Index of the support nearest to x (the lower one on a tie)."""
        return int(np.argmin(np.abs(self.support_x_m - x_m) + 1e-12 * self.support_x_m))

    def sleeper_dof_near(self, x_m: float) -> int:
        """DOF of the half-sleeper nearest to x."""
        return int(self.sleeper_dof[self.nearest_support(x_m)])

    def ballast_dof_near(self, x_m: float) -> int:
        """DOF of the ballast mass under the sleeper nearest to x."""
        return self.node_dof_near("ballast", x_m)

    def node_dof_near(self, name: str, x_m: float) -> int:
        """DOF of node ``name`` (``sleeper``, ``ballast``, ``deck``, …) at the support nearest
        to x."""
        if name not in self.node_dof:
            raise ModelError(f"the track has no {name!r} node (stack: {', '.join(self.layers)})")
        return int(self.node_dof[name][self.nearest_support(x_m)])

    def base_force_rows(self, x_m: float) -> tuple[np.ndarray, np.ndarray]:
        """(k w_j, c w_j) of the support j nearest to x: the compression force of the link
        landing on the base is F = (k w_j) · u + (c w_j) · u̇ [N] (u positive up; F > 0 pushes
        the base down)."""
        j = self.nearest_support(x_m)
        w = self.base_w[[j]].toarray().ravel()
        branches = 0.0 if self.base_branch_c is None else self.base_branch_c[[j]].toarray().ravel()
        return self.base_k_n_m[j] * w, self.base_c_n_s_m[j] * w + branches

    def base_force_total_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """(Σ k_j w_j, Σ c_j w_j): the base force summed over all supports (rows as in
        :meth:`base_force_rows`)."""
        wt = self.base_w.T
        branches = (0.0 if self.base_branch_c is None
                    else np.asarray(self.base_branch_c.sum(axis=0)).ravel())
        return (np.asarray(wt @ self.base_k_n_m).ravel(),
                np.asarray(wt @ self.base_c_n_s_m).ravel() + branches)

    def midspan_x_m(self, x_m: float) -> float:
        """Mid-point of the support bay that contains x [m] (receptance "midspan")."""
        xs = self.support_x_m
        j = int(np.searchsorted(xs, x_m, side="right")) - 1
        if j < 0 or j >= len(xs) - 1:
            raise ModelError(f"x = {x_m} m is not between two supports")
        return float(0.5 * (xs[j] + xs[j + 1]))


def _rail_interpolation(x_m: np.ndarray, node_x: np.ndarray, le: float, phi: float,
                        w_dof: np.ndarray, t_dof: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """DOFs (n, 4; −1 where fixed) and Friedman–Kosmatka weights (n, 4) of the rail deflection
    w(x) at each x of ``x_m`` (:func:`dropkit.sim._rail.displacement_shape` of the element
    containing x; ξ within 1e-9 of a node snaps to it)."""
    n_el = len(node_x) - 1
    e = np.minimum(np.floor(x_m / le + 1e-9).astype(int), n_el - 1)
    xi = (x_m - node_x[e]) / le
    xi = np.where(np.abs(xi) < 1e-9, 0.0, np.where(np.abs(xi - 1.0) < 1e-9, 1.0, xi))
    dofs = np.column_stack([w_dof[e], t_dof[e], w_dof[e + 1], t_dof[e + 1]])
    return dofs, displacement_shape(xi, le, phi)


class _Triplets:
    """COO triplets of M, C, K, added block by block (all supports at once)."""

    def __init__(self) -> None:
        self.parts: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {
            "M": [], "C": [], "K": [], "H": [], "A": []}

    def add(self, which: str, rows: np.ndarray, cols: np.ndarray, vals: np.ndarray) -> None:
        """Entries (any equal shapes); those on a fixed DOF (< 0) or equal to 0 are dropped."""
        rows, cols, vals = (np.ravel(a) for a in np.broadcast_arrays(rows, cols, vals))
        ok = (rows >= 0) & (cols >= 0) & (vals != 0)
        self.parts[which].append((rows[ok], cols[ok], vals[ok]))

    def links(self, dofs: np.ndarray, weights: np.ndarray, k: np.ndarray,
              c: np.ndarray, h: np.ndarray | None = None) -> None:
        """Spring-dampers (one per row) on the relative displacements weights_j · u[dofs_j]:
        K += k_j w_j w_jᵀ, C += c_j w_j w_jᵀ (and the hysteretic H += h_j w_j w_jᵀ) on dofs_j
        (dofs, weights: (n, m); k, c, h: (n,))."""
        ww = weights[:, :, None] * weights[:, None, :]
        r, cl = dofs[:, :, None], dofs[:, None, :]
        self.add("K", r, cl, k[:, None, None] * ww)
        self.add("C", r, cl, c[:, None, None] * ww)
        if h is not None:
            self.add("H", r, cl, h[:, None, None] * ww)

    def matrix(self, which: str, n: int) -> sp.csr_array:
        parts = self.parts[which]
        if not parts:
            return sp.csr_array((n, n))
        rows, cols, vals = (np.concatenate(x) for x in zip(*parts, strict=True))
        a = sp.coo_array((vals, (rows, cols)), shape=(n, n)).tocsr()
        a.sum_duplicates()
        return a


def build_track(params: TrackParams, *, mat: bool | None = None,
                causal: bool = True) -> TrackModel:
    """Assemble M, C, K of the track (rail FE + discrete supports of layers).

    Parameters
    ----------
    params : TrackParams
        The parameter set (:func:`dropkit.sim.params.load_params`).
    mat : bool, optional
        Shorthand for the stack (:func:`dropkit.sim.layers.resolve_layers`): True inserts the
        ballast mat above the base, False removes it; None (default) uses
        ``params.stack.layers`` as listed.
    causal : bool
        The time-domain model (default): every Maxwell branch of a viscoelastic spring is an
        internal node with the small mass :data:`dropkit.sim.layers.INTERNAL_MASS_FRACTION`
        k τ², and a frequency-independent loss factor is refused. False: the frequency-domain
        model (massless internal nodes, loss factors in ``H``), exact for the receptance.

    Returns
    -------
    TrackModel
        Sparse matrices and DOF maps; see the module docstring.

    Notes
    -----
    The number of elements is ``ceil(L / element_length_m)``, so the element length used is at
    most the requested one (``model.element_length_m``). Supports need not sit on nodes: the top
    layer acts on the interpolated rail deflection ``rail_point(x_j)``.

    Examples
    --------
    The shipped set: a 60 m rail in 0.1 m elements on 100 supports 0.6 m apart; the mat adds
    one interface node per support:

    >>> import numpy as np
    >>> from dropkit.sim import build_track, load_params
    >>> params = load_params()
    >>> model = build_track(params)
    >>> model.n_dof, len(model.support_x_m), model.element_length_m, model.layers
    (1398, 100, 0.1, ('pad', 'sleeper', 'ballast', 'subgrade'))
    >>> np.allclose(np.diff(model.support_x_m), 0.6), (model.K != model.K.T).nnz == 0
    (True, True)
    >>> with_mat = build_track(params, mat=True)
    >>> with_mat.layers, with_mat.n_dof - model.n_dof
    (('pad', 'sleeper', 'ballast', 'mat', 'subgrade'), 100)
    """
    r = params.rail
    n_el = math.ceil(r.length_m / r.element_length_m - 1e-9)
    le = r.length_m / n_el
    node_x = np.linspace(0.0, r.length_m, n_el + 1)
    sup = support_properties(params)
    xs = sup.x_m
    n_sup = len(xs)
    if n_sup < 2:
        raise ModelError("the rail needs at least two supports")
    layers = resolve_layers(params, mat)
    chain = support_chain(params, sup, layers, causal=causal)
    names = [nd.name for nd in chain.nodes]

    # DOF numbering along x: rail node DOFs, then support DOFs just after the node before x_j
    n_nodes = n_el + 1
    fixed_w = np.zeros(n_nodes, bool)
    fixed_t = np.zeros(n_nodes, bool)
    if r.boundary != "semi_infinite":
        fixed_w[[0, -1]] = True
    if r.boundary == "clamped":
        fixed_t[[0, -1]] = True
    # sort keys: x rounded to 1 nm, group (rail 0, support 1), sub (w/θ, or node), index
    n_per_sup = len(chain.nodes)
    iw, it = np.flatnonzero(~fixed_w), np.flatnonzero(~fixed_t)
    sj, ss = np.repeat(np.arange(n_sup), n_per_sup), np.tile(np.arange(n_per_sup), n_sup)
    key_x = np.round(np.concatenate([node_x[iw], node_x[it], xs[sj]]), 9)
    key_group = np.concatenate([np.zeros(iw.size + it.size, int), np.ones(sj.size, int)])
    key_sub = np.concatenate([np.zeros(iw.size, int), np.ones(it.size, int), ss])
    key_idx = np.concatenate([iw, it, sj])
    order = np.lexsort((key_idx, key_sub, key_group, key_x))
    dof_of = np.empty(order.size, int)
    dof_of[order] = np.arange(order.size)
    w_dof = -np.ones(n_nodes, int)
    t_dof = -np.ones(n_nodes, int)
    w_dof[iw] = dof_of[:iw.size]
    t_dof[it] = dof_of[iw.size:iw.size + it.size]
    sup_dof = dof_of[iw.size + it.size:].reshape(n_sup, n_per_sup)
    n = order.size
    node_dof = {nm: sup_dof[:, i].copy() for i, nm in enumerate(names)}
    none = -np.ones(n_sup, int)

    asm = _Triplets()
    el = beam_element(r, le)
    # every element at once, element by element in x
    edofs = np.column_stack([w_dof[:-1], t_dof[:-1], w_dof[1:], t_dof[1:]])  # (n_el, 4)
    for which, emat in (("K", el.stiffness), ("M", el.mass)):
        asm.add(which, edofs[:, :, None], edofs[:, None, :], emat[None, :, :])
    # rail damping: viscous + end ramp + stiffness-proportional (time domain); the frequency
    # domain replaces the ramp by the exact continuation and the last by the loss factor (H)
    ramp = end_ramp_n_s_m2(r, 0.5 * (node_x[:-1] + node_x[1:]))
    c_el, h_el = rail_damping(r, el, ramp)
    approx = c_el - rail_damping(dataclasses.replace(r, loss_factor=0.0), el)[0]
    for which, emat in (("C", c_el), ("H", h_el), ("A", approx)):
        asm.add(which, edofs[:, :, None], edofs[:, None, :], np.broadcast_to(emat, (n_el, 4, 4)))

    # supports, all at once: each end of a link is up to 4 DOFs with weights (−1: none)
    rail_dofs, rail_w = _rail_interpolation(xs, node_x, le, el.phi, w_dof, t_dof)
    no_dofs = -np.ones((n_sup, 1), int)

    def end(idx: int, sign: float) -> tuple[np.ndarray, np.ndarray]:
        if idx == RAIL:
            return rail_dofs, sign * rail_w
        if idx == GROUND:
            return no_dofs, np.zeros((n_sup, 1))
        return sup_dof[:, [idx]], np.full((n_sup, 1), sign)

    for i, nd in enumerate(chain.nodes):
        d = sup_dof[:, i]
        asm.add("M", d, d, np.asarray(nd.mass_kg, float))
        if nd.shear_k_n_m is not None:
            c_sh = np.zeros(n_sup - 1) if nd.shear_c_n_s_m is None else nd.shear_c_n_s_m
            asm.links(np.column_stack([d[:-1], d[1:]]), np.tile([1.0, -1.0], (n_sup - 1, 1)),
                      np.asarray(nd.shear_k_n_m, float), np.asarray(c_sh, float))
    branch_c = None
    for li, (link, upper, lower) in enumerate(chain.links):
        (du, wu), (dl, wl) = end(upper, 1.0), end(lower, -1.0)
        dofs, wts = np.hstack([du, dl]), np.hstack([wu, wl])
        asm.links(dofs, wts, np.asarray(link.k_n_m, float), np.asarray(link.c_n_s_m, float),
                  None if link.hysteretic_n_m is None or not np.any(link.hysteretic_n_m)
                  else np.asarray(link.hysteretic_n_m, float))
        if li == chain.base_link or li in chain.base_branches:
            # compression = u_lower − u_upper = −(weights · u)
            ok = (dofs >= 0) & (wts != 0)
            w_li = sp.csr_array((-wts[ok], (np.nonzero(ok)[0], dofs[ok])), shape=(n_sup, n))
            if li == chain.base_link:
                base_w = w_li
            else:
                w_li = sp.csr_array(sp.diags_array(np.asarray(link.c_n_s_m, float)) @ w_li)
                branch_c = w_li if branch_c is None else branch_c + w_li
    base_link = chain.links[chain.base_link][0]
    fields = dict(
        params=params, mat="mat" in layers, node_x_m=node_x, rail_w_dof=w_dof,
        rail_theta_dof=t_dof, element_length_m=le, element_phi=el.phi, support_x_m=xs,
        sleeper_dof=node_dof.get("sleeper", none), ballast_dof=node_dof.get("ballast", none),
        mat_dof=node_dof.get("mat", none), supports=sup, drop_x_m=params.drop.position_m,
        layers=layers, node_dof=node_dof,
        node_position={nd.name: nd.position for nd in chain.nodes},
    )
    return TrackModel(
        M=asm.matrix("M", n), C=asm.matrix("C", n), K=asm.matrix("K", n), base_w=base_w,
        H=asm.matrix("H", n), C_approx=asm.matrix("A", n),
        base_k_n_m=np.asarray(base_link.k_n_m, float).copy(),
        base_c_n_s_m=np.asarray(base_link.c_n_s_m, float).copy(), base_link=base_link.layer,
        base_branch_c=branch_c,
        relaxation_freq_hz=tuple(1 / (2 * math.pi * t) for t in chain.relaxation_times_s[::-1]),
        causal=causal, **fields,
    )
