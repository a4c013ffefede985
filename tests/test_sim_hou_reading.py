"""The shipped reading of Hou et al. (sim/data/hou_reading.toml): what it departs from, and the
paper's drop numbers it reproduces (Hou et al. Sec. 3.1, Figs. 8–9), with stated tolerances."""

from __future__ import annotations

import math

import pytest

from dropkit.sim import load_params, simulate_drop
from dropkit.sim.params import HOU_READING, shipped_path


def test_reading_departs_only_where_it_argues() -> None:
    """Against the shipped set, the reading changes exactly the keys it marks "READING:" (the
    wheel mass on one rail, the base damping); everything else — including the geometry
    defaults, overlap pyramid and bounded mat area — is the shipped set's."""
    path = shipped_path(HOU_READING)
    reading, shipped = load_params(path).to_dict(), load_params().to_dict()
    changed = {f"{sec}.{k}" for sec, tab in reading.items() for k, v in tab.items()
               if shipped[sec][k] != v}
    assert changed == {"wheel.mass_kg", "subgrade.damping_n_s_m"}
    assert reading["wheel"]["mass_kg"] == 1200.0  # Table 1: 1.2e3 kg on the one rail
    assert reading["subgrade"]["damping_n_s_m"] == pytest.approx(3.115e4 / 10)
    text = path.read_text(encoding="utf-8")
    assert text.count("READING:") == len(changed)


def test_reading_reproduces_the_paper_drop() -> None:
    """Hou et al.: 4 impacts without and 2 with the mat; the first bounce as the paper plots the
    wheel displacement (lowest point to apex) 9.33 / 3.82 mm — here within 20 % (measured
    ≈ 10.7 / 3.95 mm: the deck-less model rebounds a little higher); the second impact earlier
    with the mat by ≈ 0.03 s (here 0.03 ± 0.01 s). The gap bounce (wheel above the rail) is
    lower than the plotted rise by the track's compression."""
    p = load_params(shipped_path(HOU_READING), overrides={"rail.element_length_m": 0.3})
    sims = {m: simulate_drop(p, mat=m, duration_s=0.4) for m in (False, True)}
    assert (sims[False].n_impacts, sims[True].n_impacts) == (4, 2)
    for mat, paper in ((False, 9.33), (True, 3.82)):
        s = sims[mat]
        assert s.first_rise_mm == pytest.approx(paper, rel=0.20)
        assert s.first_bounce_mm < s.first_rise_mm
    earlier = sims[False].impacts[1].t_s - sims[True].impacts[1].t_s
    assert earlier == pytest.approx(0.03, abs=0.01)
    assert math.isfinite(sims[True].to_dict()["first_rise_mm"])
