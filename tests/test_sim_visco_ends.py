"""A drop with a viscoelastic mat and non-reflecting rail ends, end to end: the shipped example
``mat_sls_semi_infinite.toml`` through ``dropkit simulate``, its energy balance
(:mod:`dropkit.sim._energy`) and its independence of the modelled rail length."""

from __future__ import annotations

import json
from importlib import resources

from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.sim import load_params, simulate_drop

EXAMPLE = resources.files("dropkit.sim") / "data" / "mat_sls_semi_infinite.toml"
#: the stated physical tolerance of the rail-length independence (first peak force, bounce)
LENGTH_TOL = 5e-3


def _peak_force_n(sim) -> float:
    return max(c["peak_force_n"] for c in sim.to_dict()["contacts"])


def test_simulate_sls_mat_with_semi_infinite_ends() -> None:
    """``dropkit simulate --params`` the example: it runs on the stack with the standard linear
    solid mat and the end ramps, and its energy balance closes within 1 % (measured 1.2e-4).
    60 m and 90 m of modelled rail (drop at mid-span, 20 m ramps) agree within 0.5 % in the
    first peak force (measured 0.05 %) and the first bounce (0.08 %); the same two lengths
    with clamped ends differ by 0.09 % and 0.12 % (30 m from the drop, the first impact hardly
    sees the ends either way), the stated tolerance is the physical one of the comparison."""
    res = CliRunner().invoke(app, ["simulate", "--params", str(EXAMPLE), "--no-store",
                                   "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["layers"] == ["pad", "sleeper", "ballast", "mat", "subgrade"]
    assert d["energy"]["relative_error"] < 1e-2
    params = load_params(EXAMPLE)
    assert params.rail.boundary == "semi_infinite" and params.mat.model == "sls"
    longer = simulate_drop(load_params(EXAMPLE, overrides={"rail.length_m": 90.0,
                                                           "drop.position_m": 45.0}))
    assert longer.energy.relative_error < 1e-2
    assert abs(_peak_force_n(longer) / d["peak_force_n"] - 1) < LENGTH_TOL
    assert abs(longer.first_bounce_mm / d["first_bounce_mm"] - 1) < LENGTH_TOL
