"""`dropkit receptance` through typer's CliRunner and as a subprocess (exit codes)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.sim.params import load_params
from dropkit.sim.receptance import receptance

SHORT = ["--set", "rail.length_m=12", "--set", "drop.position_m=6"]


def test_json_matches_the_api() -> None:
    """--json prints the Receptance.to_dict() of the same call (plus runtime_s)."""
    res = CliRunner().invoke(app, ["receptance", "--json", "--n", "50", "--fmin", "20",
                                   "--fmax", "400", *SHORT])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert {"freq_hz", "magnitude_m_per_n", "phase_deg", "peaks_hz", "runtime_s"} <= set(d)
    p = load_params(overrides={"rail.length_m": "12", "drop.position_m": "6"})
    r = receptance(p, mat=False, freq_hz=np.geomspace(20, 400, 50))
    np.testing.assert_allclose(d["magnitude_m_per_n"], r.magnitude_m_per_n, rtol=1e-12)
    np.testing.assert_allclose(d["phase_deg"], r.phase_deg, rtol=1e-12, atol=1e-12)
    assert d["peaks_hz"] == pytest.approx(r.peaks_hz, abs=1e-3)
    assert d["params_hash"] == p.params_hash()


def test_at_position_in_metres() -> None:
    res = CliRunner().invoke(app, ["receptance", "--json", "--n", "4", "--at", "5.85", *SHORT])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["at"] == "x=5.85" and d["x_m"] == 5.85


def test_table_modal_sleeper_and_plot(tmp_path: Path) -> None:
    png = tmp_path / "r.png"
    res = CliRunner().invoke(app, ["receptance", "--mat", "--at", "sleeper", "--modes", "80",
                                   "--residual", "--n", "200", "--plot", str(png), *SHORT])
    assert res.exit_code == 0, res.output
    assert "modal, 80 modes + residual" in res.output.replace("\n", " ")
    # 80 modes of the short track: valid below a quarter of the highest; --fmax beyond: a warning
    assert "(valid below" in res.output.replace("\n", " ")
    assert "the modal receptance is valid below" in " ".join(res.output.split())
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--set", "pad.foo=1"], "unknown parameter 'pad.foo'"),
        (["--set", "pad.stiffness_n_m"], "expected section.key=value"),
        (["--at", "rail"], "--at 'rail'"),
        (["--fmin", "10", "--fmax", "5"], "--fmin"),
        (["--params", "/nonexistent/p.toml"], "cannot read parameter file"),
    ],
)
def test_errors_are_one_line(args: list[str], message: str) -> None:
    res = CliRunner().invoke(app, ["receptance", *args])
    assert res.exit_code == 1
    assert message in res.output and "Traceback" not in res.output


@pytest.mark.plumbing
def test_subprocess_exit_codes() -> None:
    ok = subprocess.run([sys.executable, "-m", "dropkit", "receptance", "--json", "--n", "3",
                         *SHORT], capture_output=True, text=True, check=False)
    assert ok.returncode == 0, ok.stderr
    assert len(json.loads(ok.stdout)["freq_hz"]) == 3
    bad = subprocess.run([sys.executable, "-m", "dropkit", "receptance", "--set", "x.y=1"],
                         capture_output=True, text=True, check=False)
    assert bad.returncode == 1 and bad.stderr.strip().count("\n") == 0


def test_deck_stack_and_mat_shorthand() -> None:
    """A deck base through --set stack.layers: the same receptance as the API on that stack;
    --mat on it inserts the mat above the deck."""
    deck = ["--set", "stack.layers=pad,sleeper,ballast,deck"]
    res = CliRunner().invoke(app, ["receptance", "--json", "--n", "40", "--fmin", "10",
                                   "--fmax", "400", *SHORT, *deck])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["layers"] == ["pad", "sleeper", "ballast", "deck"] and d["mat"] is False
    p = load_params(overrides={"rail.length_m": 12, "drop.position_m": 6,
                               "stack.layers": "pad,sleeper,ballast,deck"})
    r = receptance(p, freq_hz=np.geomspace(10, 400, 40))
    np.testing.assert_allclose(d["magnitude_m_per_n"], r.magnitude_m_per_n, rtol=1e-12)
    withmat = CliRunner().invoke(app, ["receptance", "--json", "--n", "4", "--mat", *SHORT,
                                       *deck])
    assert json.loads(withmat.stdout)["layers"] == ["pad", "sleeper", "ballast", "mat", "deck"]
    table = CliRunner().invoke(app, ["receptance", "--n", "40", *SHORT, *deck])
    assert table.exit_code == 0 and "deck" in table.output
