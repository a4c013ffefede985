"""Assembly of the linear track: rail FE on discrete pad / sleeper / ballast (/ mat) supports.

TrackModel API (what the time integrator and the receptance use)
----------------------------------------------------------------
``model = build_track(params, mat=False)`` returns a frozen :class:`TrackModel` with

- ``M, C, K`` : ``scipy.sparse.csr_array`` (n_dof × n_dof) in SI units; equation of motion
  ``M ü + C u̇ + K u = f`` (u positive up, f positive up; gravity is not included — the track is
  linear, so its static sag under self-weight is irrelevant to the dynamic response).
- ``n_dof``; DOFs are ordered along x (rail node DOFs, then the support DOFs at that x), so the
  matrices are banded (``bandwidth``).
- rail: ``node_x_m`` (n_nodes,), ``rail_w_dof`` / ``rail_theta_dof`` (n_nodes,) DOF index or −1
  where the boundary condition removes it.
- supports: ``support_x_m`` (n_sup,), ``sleeper_dof``, ``ballast_dof`` (n_sup,), ``mat_dof``
  (n_sup,; −1 without mat), and ``supports`` (:class:`SupportProperties`, the per-support values).
- ``rail_point(x_m) -> ndarray (n_dof,)``: interpolation vector b with ``w(x) = b · u``; the same
  vector is the consistent load vector of a unit vertical point force at x (contact force).
- ``drop_x_m``; ``contact_vector`` = ``rail_point(drop_x_m)``.
- ``nearest_support(x_m) -> int``; ``sleeper_dof_near(x_m)``, ``ballast_dof_near(x_m)``.
- ``unit_vector(dof) -> ndarray`` (n_dof,).

Physics per support j at x_j (Hou et al. Sec. 2.2.3, Table 1): pad spring-damper between
the rail point at x_j and the half-sleeper mass; ballast spring-damper sleeper → ballast mass
(Zhai pyramid, :mod:`dropkit.sim.ballast`); shear spring-dampers between neighbouring ballast
masses; subgrade spring-damper ballast → ground, or with ``mat=True``: ballast → mat
spring-damper → series node → subgrade spring-damper → ground. The series node carries
``mat.interface_mass_kg`` (``mat.node="mass"``) or no mass (``"massless"``: exact series
connection; M is then singular, which the direct receptance accepts and the modal basis does not).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from dropkit.errors import ModelError
from dropkit.sim.ballast import ballast_mass_kg, ballast_stiffness_n_m, mat_stiffness_n_m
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
        mat_k_n_m=mat_stiffness_n_m(params.mat, b) * f_mat,
        mat_c_n_s_m=params.mat.damping_n_s_m * ones,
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
        return int(self.ballast_dof[self.nearest_support(x_m)])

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
        keep = dofs >= 0
        d = dofs[keep]
        m = mat[np.ix_(keep, keep)]
        r, c = np.meshgrid(d, d, indexing="ij")
        self.rows[which].append(r.ravel())
        self.cols[which].append(c.ravel())
        self.vals[which].append(m.ravel())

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


def build_track(params: TrackParams, *, mat: bool) -> TrackModel:
    """Assemble M, C, K of the track (rail FE + discrete supports).

    Parameters
    ----------
    params : TrackParams
        The parameter set (:func:`dropkit.sim.params.load_params`).
    mat : bool
        Insert the ballast mat between ballast and subgrade (keyword-only, no default: the two
        sections of a campaign differ exactly in this).

    Returns
    -------
    TrackModel
        Sparse matrices and DOF maps; see the module docstring.

    Notes
    -----
    The number of elements is ``ceil(L / element_length_m)``, so the element length used is at
    most the requested one (``model.element_length_m``). Supports need not sit on nodes: the pad
    acts on the interpolated rail deflection ``rail_point(x_j)``.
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
    n_per_sup = 3 if mat else 2
    for j, x in enumerate(xs):
        for s in range(n_per_sup):
            keys.append((round(x, 9), 1, s, j))
    keys.sort()
    w_dof = -np.ones(n_nodes, int)
    t_dof = -np.ones(n_nodes, int)
    sup_dof = -np.ones((n_sup, 3), int)
    for dof, (_, group, sub, idx) in enumerate(keys):
        if group == 0:
            (w_dof if sub == 0 else t_dof)[idx] = dof
        else:
            sup_dof[idx, sub] = dof
    n = len(keys)

    asm = _Assembler()
    el = beam_element(r, le)
    for e in range(n_el):
        dofs = np.array([w_dof[e], t_dof[e], w_dof[e + 1], t_dof[e + 1]])
        asm.add("K", dofs, el.stiffness)
        asm.add("M", dofs, el.mass)

    proto = TrackModel(
        params=params, mat=mat, M=sp.csr_array((n, n)), C=sp.csr_array((n, n)),
        K=sp.csr_array((n, n)), node_x_m=node_x, rail_w_dof=w_dof, rail_theta_dof=t_dof,
        element_length_m=le, element_phi=el.phi, support_x_m=xs, sleeper_dof=sup_dof[:, 0],
        ballast_dof=sup_dof[:, 1], mat_dof=sup_dof[:, 2], supports=sup,
        drop_x_m=params.drop.position_m,
    )
    interface_mass = params.mat.interface_mass_kg if params.mat.node == "mass" else 0.0
    for j in range(n_sup):
        s_dof, b_dof, m_dof = sup_dof[j]
        # pad: rail point at x_j minus sleeper
        rp = proto.rail_point(float(xs[j]))
        nz = np.flatnonzero(rp)
        asm.link(np.append(nz, s_dof), np.append(rp[nz], -1.0), sup.pad_k_n_m[j],
                 sup.pad_c_n_s_m[j])
        asm.link(np.array([s_dof, b_dof]), np.array([1.0, -1.0]), sup.ballast_k_n_m[j],
                 sup.ballast_c_n_s_m[j])
        asm.add("M", np.array([s_dof]), np.array([[sup.sleeper_mass_kg[j]]]))
        asm.add("M", np.array([b_dof]), np.array([[sup.ballast_mass_kg[j]]]))
        if j + 1 < n_sup:
            asm.link(np.array([b_dof, sup_dof[j + 1, 1]]), np.array([1.0, -1.0]),
                     sup.shear_k_n_m[j], sup.shear_c_n_s_m[j])
        if mat:
            asm.link(np.array([b_dof, m_dof]), np.array([1.0, -1.0]), sup.mat_k_n_m[j],
                     sup.mat_c_n_s_m[j])
            asm.link(np.array([m_dof]), np.array([1.0]), sup.subgrade_k_n_m[j],
                     sup.subgrade_c_n_s_m[j])
            if interface_mass:
                asm.add("M", np.array([m_dof]), np.array([[interface_mass]]))
        else:
            asm.link(np.array([b_dof]), np.array([1.0]), sup.subgrade_k_n_m[j],
                     sup.subgrade_c_n_s_m[j])

    return TrackModel(
        params=params, mat=mat, M=asm.matrix("M", n), C=asm.matrix("C", n),
        K=asm.matrix("K", n), node_x_m=node_x, rail_w_dof=w_dof, rail_theta_dof=t_dof,
        element_length_m=le, element_phi=el.phi, support_x_m=xs, sleeper_dof=sup_dof[:, 0],
        ballast_dof=sup_dof[:, 1], mat_dof=sup_dof[:, 2], supports=sup,
        drop_x_m=params.drop.position_m,
    )
