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


def test_default_record_holds_the_dsp_event_window(tmp_path) -> None:
    """With the default --duration the DSP's default event window (dropkit.dsp.window:
    DEFAULT_PRE_S before and DEFAULT_LENGTH_S from the detected first onset) fits in the
    simulated record without padding; --pre-trigger sets the record time before the touch."""
    from dropkit.cli.simulate import DEFAULT_DURATION_S
    from dropkit.dsp import detect_impacts, event_window
    from dropkit.dsp.window import DEFAULT_LENGTH_S, DEFAULT_PRE_S
    from dropkit.store import Store

    store = tmp_path / "st"
    res = CliRunner().invoke(app, ["simulate", "--store", str(store), "--json",
                                   "--set", "rail.element_length_m=0.3",
                                   "--pre-trigger", "0.08"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["pre_trigger_s"] == 0.08 and d["impacts"][0]["t_s"] == 0.08
    assert d["n_samples"] == round(DEFAULT_DURATION_S * 10_000)
    st = Store(store)
    rec = st.load(st.recordings(section="sim-nomat")[0].id)
    onset = detect_impacts(rec).impacts[0].onset_s
    win = event_window(rec, onset_s=onset, pre_s=DEFAULT_PRE_S, length_s=DEFAULT_LENGTH_S)
    assert "padded" not in win.flags and win.meta["window"]["n_padded"] == 0


def test_deck_stack_and_il_of_the_base_force(tmp_path) -> None:
    """`dropkit simulate` on a stack with a deck base (section named after it, the deck's
    acceleration and the base force recorded), then `dropkit il` between the default-stack
    sections without and with mat: the IL has the acceleration positions and the force
    channels (base_force, wheel_force) as keys of their own, and the base force's IL is its
    own (not the rail's repeated)."""
    from dropkit.store import Store

    store = tmp_path / "st"
    coarse = ["--set", "rail.element_length_m=0.3", "--store", str(store), "--json"]
    deck = CliRunner().invoke(app, ["simulate", *coarse, "--duration", "0.18", "--set",
                                    "stack.layers=pad,sleeper,ballast,deck"])
    assert deck.exit_code == 0, deck.output
    d = json.loads(deck.stdout)
    assert d["layers"] == ["pad", "sleeper", "ballast", "deck"]
    assert d["stored"]["section"] == "sim-nomat-deck" and d["peak_base_force_n"] > 0
    rec = Store(store).load(Store(store).recordings(section="sim-nomat-deck")[0].id)
    assert rec.channel("deck").quantity == "acceleration"
    assert rec.channel("base", quantity="force").name == "base_force"
    for flag in ("--no-mat", "--mat"):
        res = CliRunner().invoke(app, ["simulate", *coarse, flag])
        assert res.exit_code == 0, res.output
    il = CliRunner().invoke(app, ["il", "--store", str(store), "--reference", "sim-nomat",
                                  "--treated", "sim-mat", "--json"])
    assert il.exit_code == 0, il.output
    pos = json.loads(il.stdout)["positions"]
    assert {"rail", "sleeper", "ballast", "base_force", "wheel_force"} <= set(pos)
    base, rail = (np.array(pos[k]["il_db"], dtype=float) for k in ("base_force", "rail"))
    assert np.all(np.isfinite(base)) and np.max(np.abs(base - rail)) > 1.0
