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
mass (Zhai pyramid, :mod:`dropkit.sim.ballast`); shear spring-dampers between neighbouring ballast
masses; subgrade spring-damper ballast → ground, or with the mat: ballast → mat spring-damper →
series node → subgrade spring-damper → ground. The series node carries
``mat.interface_mass_kg`` (``mat.node="mass"``) or no mass (``"massless"``: exact series
connection; M is then singular, which the direct receptance accepts and the modal basis does not).
Other stacks (under-sleeper pad, deck or rigid base): :mod:`dropkit.sim.layers`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from dropkit.errors import ModelError
from dropkit.sim.ballast import (
    ballast_mass_kg,
    ballast_stiffness_n_m,
    mat_damping_n_s_m,
    mat_stiffness_n_m,
)
from dropkit.sim.layers import GROUND, RAIL, resolve_layers, support_chain
from dropkit.sim.params import TrackParams
from dropkit.sim.rail import beam_element, displacement_shape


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
    """x_j = first + spacing · j for all supports strictly inside the rail [m]."""
    s, L = params.supports, params.rail.length_m
    n = math.floor((L - s.first_m) / s.spacing_m + 1e-9) + 1
    x = s.first_m + s.spacing_m * np.arange(n)
    return x[(x > 1e-9) & (x < L - 1e-9)]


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
    """The assembled linear track (see the module docstring for the API)."""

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
        le = self.element_length_m
        n_el = len(self.node_x_m) - 1
        e = min(int(math.floor(x_m / le + 1e-9)), n_el - 1)
        xi = (x_m - self.node_x_m[e]) / le
        if abs(xi) < 1e-9:
            xi = 0.0
        elif abs(xi - 1.0) < 1e-9:
            xi = 1.0
        w = displacement_shape(xi, le, self.element_phi)
        dofs = (self.rail_w_dof[e], self.rail_theta_dof[e], self.rail_w_dof[e + 1],
                self.rail_theta_dof[e + 1])
        b = np.zeros(self.n_dof)
        for d, wi in zip(dofs, w, strict=True):
            if d >= 0:
                b[d] += wi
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
        return self.base_k_n_m[j] * w, self.base_c_n_s_m[j] * w

    def base_force_total_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """(Σ k_j w_j, Σ c_j w_j): the base force summed over all supports (rows as in
        :meth:`base_force_rows`)."""
        wt = self.base_w.T
        return np.asarray(wt @ self.base_k_n_m).ravel(), np.asarray(wt @ self.base_c_n_s_m).ravel()

    def midspan_x_m(self, x_m: float) -> float:
        """Mid-point of the support bay that contains x [m] (receptance "midspan")."""
        xs = self.support_x_m
        j = int(np.searchsorted(xs, x_m, side="right")) - 1
        if j < 0 or j >= len(xs) - 1:
            raise ModelError(f"x = {x_m} m is not between two supports")
        return float(0.5 * (xs[j] + xs[j + 1]))


class _Assembler:
    """COO triplets for M, C, K."""

    def __init__(self) -> None:
        self.rows: dict[str, list[np.ndarray]] = {"M": [], "C": [], "K": []}
        self.cols: dict[str, list[np.ndarray]] = {"M": [], "C": [], "K": []}
        self.vals: dict[str, list[np.ndarray]] = {"M": [], "C": [], "K": []}

    def add(self, which: str, dofs: np.ndarray, mat: np.ndarray) -> None:
        """``mat`` on ``dofs`` (rows and columns; DOFs < 0 are fixed and dropped)."""
        keep = dofs >= 0
        d, m = (dofs, mat) if keep.all() else (dofs[keep], mat[keep][:, keep])
        self.add_entries(which, np.repeat(d, d.size), np.tile(d, d.size), m.ravel())

    def add_entries(self, which: str, rows: np.ndarray, cols: np.ndarray,
                    vals: np.ndarray) -> None:
        """COO entries, in order (duplicates are summed in the order they were added)."""
        self.rows[which].append(rows)
        self.cols[which].append(cols)
        self.vals[which].append(vals)

    def link(self, dofs: np.ndarray, weights: np.ndarray, k: float, c: float) -> None:
        """Spring-damper acting on the relative displacement weights · u[dofs]."""
        ww = np.outer(weights, weights)
        self.add("K", dofs, k * ww)
        if c:
            self.add("C", dofs, c * ww)

    def matrix(self, which: str, n: int) -> sp.csr_array:
        if not self.rows[which]:
            return sp.csr_array((n, n))
        a = sp.coo_array((np.concatenate(self.vals[which]),
                          (np.concatenate(self.rows[which]), np.concatenate(self.cols[which]))),
                         shape=(n, n))
        a = a.tocsr()
        a.sum_duplicates()
        return a


def build_track(params: TrackParams, *, mat: bool | None = None) -> TrackModel:
    """Assemble M, C, K of the track (rail FE + discrete supports of layers).

    Parameters
    ----------
    params : TrackParams
        The parameter set (:func:`dropkit.sim.params.load_params`).
    mat : bool, optional
        Shorthand for the stack (:func:`dropkit.sim.layers.resolve_layers`): True inserts the
        ballast mat above the base, False removes it; None (default) uses
        ``params.stack.layers`` as listed.

    Returns
    -------
    TrackModel
        Sparse matrices and DOF maps; see the module docstring.

    Notes
    -----
    The number of elements is ``ceil(L / element_length_m)``, so the element length used is at
    most the requested one (``model.element_length_m``). Supports need not sit on nodes: the top
    layer acts on the interpolated rail deflection ``rail_point(x_j)``.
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
    chain = support_chain(params, sup, layers)
    names = [nd.name for nd in chain.nodes]

    # DOF numbering along x: rail node DOFs, then support DOFs just after the node before x_j
    n_nodes = n_el + 1
    fixed_w = np.zeros(n_nodes, bool)
    fixed_t = np.zeros(n_nodes, bool)
    fixed_w[[0, -1]] = True
    if r.boundary == "clamped":
        fixed_t[[0, -1]] = True
    keys: list[tuple[float, int, int, int]] = []  # (x rounded to 1 nm, group, sub, index)
    for i, x in enumerate(node_x):
        if not fixed_w[i]:
            keys.append((round(x, 9), 0, 0, i))
        if not fixed_t[i]:
            keys.append((round(x, 9), 0, 1, i))
    n_per_sup = len(chain.nodes)
    for j, x in enumerate(xs):
        for s_ in range(n_per_sup):
            keys.append((round(x, 9), 1, s_, j))
    keys.sort()
    w_dof = -np.ones(n_nodes, int)
    t_dof = -np.ones(n_nodes, int)
    sup_dof = -np.ones((n_sup, n_per_sup), int)
    for dof, (_, group, sub, idx) in enumerate(keys):
        if group == 0:
            (w_dof if sub == 0 else t_dof)[idx] = dof
        else:
            sup_dof[idx, sub] = dof
    n = len(keys)
    node_dof = {nm: sup_dof[:, i].copy() for i, nm in enumerate(names)}
    none = -np.ones(n_sup, int)

    asm = _Assembler()
    el = beam_element(r, le)
    # every element at once, element by element in x (the order the entries are summed in)
    edofs = np.column_stack([w_dof[:-1], t_dof[:-1], w_dof[1:], t_dof[1:]])  # (n_el, 4)
    er, ec = np.repeat(edofs, 4, axis=1), np.tile(edofs, (1, 4))  # entry (a, b) at 4a + b
    ok = (er >= 0) & (ec >= 0)
    for which, emat in (("K", el.stiffness), ("M", el.mass)):
        ev = np.broadcast_to(emat.ravel(), er.shape)
        asm.add_entries(which, er[ok], ec[ok], ev[ok])

    fields = dict(
        params=params, mat="mat" in layers, node_x_m=node_x, rail_w_dof=w_dof,
        rail_theta_dof=t_dof, element_length_m=le, element_phi=el.phi, support_x_m=xs,
        sleeper_dof=node_dof.get("sleeper", none), ballast_dof=node_dof.get("ballast", none),
        mat_dof=node_dof.get("mat", none), supports=sup, drop_x_m=params.drop.position_m,
        layers=layers, node_dof=node_dof,
        node_position={nd.name: nd.position for nd in chain.nodes},
    )
    empty = sp.csr_array((n, n))
    proto = TrackModel(M=empty, C=empty, K=empty, base_w=sp.csr_array((n_sup, n)),  # rail_point
                       base_k_n_m=np.zeros(n_sup), base_c_n_s_m=np.zeros(n_sup), base_link="",
                       **fields)
    base_rows, base_cols, base_vals = [], [], []
    for j in range(n_sup):
        rp = proto.rail_point(float(xs[j]))
        nz = np.flatnonzero(rp)

        def end(idx: int, sign: float, j: int = j, nz: np.ndarray = nz, rp: np.ndarray = rp
                ) -> tuple[np.ndarray, np.ndarray]:
            if idx == RAIL:
                return nz, sign * rp[nz]
            if idx == GROUND:
                return np.zeros(0, int), np.zeros(0)
            return np.array([sup_dof[j, idx]]), np.array([sign])

        for i, nd in enumerate(chain.nodes):
            if nd.mass_kg[j]:
                asm.add("M", np.array([sup_dof[j, i]]), np.array([[nd.mass_kg[j]]]))
            if nd.shear_k_n_m is not None and j + 1 < n_sup:
                c_sh = 0.0 if nd.shear_c_n_s_m is None else nd.shear_c_n_s_m[j]
                asm.link(np.array([sup_dof[j, i], sup_dof[j + 1, i]]), np.array([1.0, -1.0]),
                         nd.shear_k_n_m[j], c_sh)
        for li, (link, upper, lower) in enumerate(chain.links):
            du, wu = end(upper, 1.0)
            dl, wl = end(lower, -1.0)
            dofs, wts = np.append(du, dl), np.append(wu, wl)
            asm.link(dofs, wts, link.k_n_m[j], link.c_n_s_m[j])
            if li == chain.base_link:  # compression = u_lower − u_upper = −(weights · u)
                base_rows.append(np.full(dofs.size, j))
                base_cols.append(dofs)
                base_vals.append(-wts)
    base_link = chain.links[chain.base_link][0]
    base_w = sp.csr_array((np.concatenate(base_vals),
                           (np.concatenate(base_rows), np.concatenate(base_cols))),
                          shape=(n_sup, n))
    return TrackModel(
        M=asm.matrix("M", n), C=asm.matrix("C", n), K=asm.matrix("K", n), base_w=base_w,
        base_k_n_m=np.asarray(base_link.k_n_m, float).copy(),
        base_c_n_s_m=np.asarray(base_link.c_n_s_m, float).copy(), base_link=base_link.layer,
        **fields,
    )
