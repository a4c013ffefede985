"""The height scatter of a measured mean of drops, against closed forms.

Truths: levels linear in the drop height, ``L = a + g (h − H)``, have the per-drop covariance
``g gᵀ · r² (n² − 1) / (3 n²)`` over the midpoints of n equal cells of ``H ± r`` (the discrete
uniform distribution's variance); the mean of n drops has 1/n of it.
"""

from __future__ import annotations

import numpy as np
import pytest

from dropkit.dsp.iec61260 import Bands
from dropkit.studies._noise import HEIGHTS, height_scatter_db2, scatter_heights_m
from dropkit.studies._targets import PositionTarget, SectionTargets, SimulatedTargets

H_M, R_M = 0.025, 0.001
SLOPE_DB_M = {"rail": np.array([80.0, 120.0, -40.0]), "sleeper": np.array([60.0, 90.0])}


def _targets(n_drops: int = 3) -> SectionTargets:
    pos = {p: PositionTarget(level_db=np.zeros(g.size), se_db=np.full(g.size, 0.05),
                             per_drop_db=np.zeros((n_drops, g.size)))
           for p, g in SLOPE_DB_M.items()}
    return SectionTargets(
        section="s", bands=Bands.from_index(np.arange(3)), positions=pos, flight_s=None,
        per_drop_flight_s=(None,) * n_drops, log_peak_ratio=None,
        per_drop_log_peak_ratio=(None,) * n_drops,
        drop_ids=tuple(f"d{i}" for i in range(n_drops)))


def _linear(batch: list[dict[str, float]]) -> list[SimulatedTargets]:
    return [SimulatedTargets(level_db={p: 90.0 + g * (o["drop.height_m"] - H_M)
                                       for p, g in SLOPE_DB_M.items()},
                             flight_s=None, log_peak_ratio=None) for o in batch]


def test_scatter_heights_are_cell_midpoints():
    h = scatter_heights_m(H_M, R_M, 4)
    assert h == pytest.approx(H_M + R_M * np.array([-0.75, -0.25, 0.25, 0.75]))


def test_height_scatter_of_linear_levels_is_the_closed_form():
    seen: list[float] = []

    def evaluate(batch):
        seen.extend(o["drop.height_m"] for o in batch)
        assert all(o["pad.stiffness_n_m"] == 1e8 for o in batch)
        return _linear(batch)

    t = _targets()
    c = height_scatter_db2(evaluate, {"pad.stiffness_n_m": 1e8}, t, height_m=H_M,
                           half_range_m=R_M)
    g = np.concatenate(list(SLOPE_DB_M.values()))
    n = HEIGHTS
    assert len(seen) == n
    expected = np.outer(g, g) * R_M ** 2 * (n * n - 1) / (3 * n * n)
    assert c == pytest.approx(expected, rel=1e-9, abs=1e-15)
    t = SectionTargets(**{**t.__dict__, "height_scatter_db2": c})
    assert t.height_noise_db2 == pytest.approx(expected / 3)
    assert t.without_drop(0).height_noise_db2 == pytest.approx(expected / 2)
