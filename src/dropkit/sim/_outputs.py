"""What a simulated drop records besides the wheel: the output rows of the reduction.

:func:`drop_outputs` names the displacement rows :mod:`dropkit.sim._reduction` must carry for a
drop on a track model (the rail at the contact point, every recorded level of the support
nearest to the drop, the base link's compression) and how the recorded channels follow from
them (:class:`DropOutputs`); :mod:`dropkit.sim.drop` records them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dropkit.sim._reduction import Observation
from dropkit.sim._track import TrackModel


@dataclass(frozen=True)
class DropOutputs:
    """What a simulated drop records besides wheel displacement and contact force.

    Attributes
    ----------
    observation : Observation
        Displacement rows for the reduction: ``rail`` (the contact point), one per recorded
        node at the support nearest to the drop (``sleeper``, ``ballast``, ``deck``, …), and
        ``base`` (the compression vector w of the link landing on the base) unless w is a
        multiple of one of those rows.
    levels : tuple of (str, str)
        (output row, recording position) of the acceleration channels, top down.
    base_row : str
        The row r with w = ``base_scale`` · r.
    base_scale : float
        α in w = α r.
    base_k_n_m, base_c_n_s_m : float
        Stiffness and damping of the link landing on the base: the base force is
        F = k w·u + c w·u̇ (compression positive, u positive up), + the observation's row
        ``base_branches`` · u̇ where that link has Maxwell branches (their dashpots' c rows).
    """

    observation: Observation
    levels: tuple[tuple[str, str], ...]
    base_row: str
    base_scale: float
    base_k_n_m: float
    base_c_n_s_m: float


def _multiple_of(w: np.ndarray, rows: list[np.ndarray]) -> tuple[int, float] | None:
    """(i, α) with w = α rows[i] to round-off, or None."""
    for i, r in enumerate(rows):
        rr = float(r @ r)
        if rr > 0:
            alpha = float(w @ r) / rr
            if np.allclose(w, alpha * r, rtol=0.0, atol=1e-12 * float(np.max(np.abs(w)))):
                return i, alpha
    return None


def drop_outputs(model: TrackModel) -> DropOutputs:
    """The outputs of a drop on ``model`` (:class:`DropOutputs`).

    Base force (dropkit choice): the force of the link that lands on the base (the subgrade
    spring, the link onto the deck mass, or the layer on the rigid base) at the support nearest
    to the drop point — what a load cell under that sleeper would read. Not the sum over all
    supports: every output row joins the Krylov block of the reduction, and the sum's row is a
    new direction at every output shift (:data:`dropkit.sim._reduction.OUTPUT_MAX_HZ`), while
    the nearest support's is the ballast DOF that is there anyway (or one interface node
    more). Rows that are multiples of others are not repeated (they would only add round-off
    directions to the basis).
    """
    x = model.drop_x_m
    names, rows, levels = ["rail"], [model.contact_vector], [("rail", "rail")]
    for name, pos in model.node_position.items():
        if pos is not None:
            names.append(name)
            rows.append(model.unit_vector(model.node_dof_near(name, x)))
            levels.append((name, pos))
    j = model.nearest_support(x)
    w = model.base_w[[j]].toarray().ravel()
    found = _multiple_of(w, rows)
    if found is None:
        names.append("base")
        rows.append(w)
        found = (len(rows) - 1, 1.0)
    if model.base_branch_c is not None:  # a viscoelastic base link (dropkit.viscoelastic)
        names.append("base_branches")
        rows.append(model.base_branch_c[[j]].toarray().ravel())
    return DropOutputs(Observation(tuple(names), np.stack(rows)), tuple(levels),
                       base_row=names[found[0]], base_scale=found[1],
                       base_k_n_m=float(model.base_k_n_m[j]),
                       base_c_n_s_m=float(model.base_c_n_s_m[j]))
