"""`dropkit simulate` through typer's CliRunner and as a subprocess (exit codes)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
from typer.testing import CliRunner

from dropkit.cli import app

#: short, coarse runs: the paper's 0.3 m mesh and a 0.18 s record (0.1 s pre-trigger, then
#: the first impact and, ≈ 63 ms later, the second)
FAST = ["--set", "rail.element_length_m=0.3", "--duration", "0.18"]


def test_json_output_and_store_roundtrip(tmp_path) -> None:
    """--json prints the documented keys; the stored recording loads back bit-identical in
    the data that was simulated (same run, Parquet float64), under section sim-mat."""
    from dropkit.store import Store

    store = tmp_path / "st"
    res = CliRunner().invoke(app, ["simulate", "--mat", "--store", str(store), "--json", *FAST])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    for key in ("impacts", "n_impacts", "first_bounce_mm", "peak_rail_m_s2",
                "peak_sleeper_m_s2", "peak_ballast_m_s2", "runtime_s"):
        assert key in d
    assert d["n_impacts"] == len(d["impacts"]) >= 2
    assert set(d["impacts"][0]) >= {"t_s", "peak_force_n"}
    assert d["stored"]["status"] == "ingested" and d["stored"]["section"] == "sim-mat"
    st = Store(store)
    infos = st.recordings(section="sim-mat")
    assert len(infos) == 1
    rec = st.load(infos[0].id)
    assert "simulated" in rec.flags
    assert float(np.max(np.abs(rec.signal("rail")))) == d["peak_rail_m_s2"]
    # the same parameters and settings again: the same source → a duplicate, not a new record
    again = CliRunner().invoke(app, ["simulate", "--mat", "--store", str(store), "--json",
                                     *FAST])
    assert json.loads(again.stdout)["stored"]["status"] == "duplicate"
    # without mat is another source (section sim-nomat)
    other = CliRunner().invoke(app, ["simulate", "--store", str(store), "--json", *FAST])
    assert json.loads(other.stdout)["stored"]["section"] == "sim-nomat"


def test_table_output_without_store(tmp_path) -> None:
    res = CliRunner().invoke(app, ["simulate", "--no-store", *FAST])
    assert res.exit_code == 0, res.output
    assert "impacts" in res.output and "first bounce" in res.output


def test_bad_parameter_is_one_line_error_exit_1(tmp_path) -> None:
    """A domain error: exit 1, one line on stderr, no traceback (subprocess)."""
    proc = subprocess.run(
        [sys.executable, "-m", "dropkit", "simulate", "--no-store", "--set",
         "wheel.mass_kg=-5"],
        capture_output=True, text=True, cwd=tmp_path, timeout=120,
    )
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().count("\n") == 0 and "wheel.mass_kg" in proc.stderr
    bad = CliRunner().invoke(app, ["simulate", "--no-store", "--set", "nonsense"])
    assert bad.exit_code == 1
