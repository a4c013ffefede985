"""`dropkit simulate` through typer's CliRunner and as a subprocess (exit codes)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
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


@pytest.mark.plumbing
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
    """With the default --duration the DSP's default event window (dropkit.dsp._window:
    DEFAULT_PRE_S before and DEFAULT_LENGTH_S from the detected first onset) fits in the
    simulated record without padding; --pre-trigger sets the record time before the touch."""
    from dropkit.cli.simulate import DEFAULT_DURATION_S
    from dropkit.dsp import detect_impacts, event_window
    from dropkit.dsp._window import DEFAULT_LENGTH_S, DEFAULT_PRE_S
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


def _one_line_error(args: list[str], cwd=None) -> str:
    """`dropkit simulate --no-store ARGS` in a subprocess (``cwd`` given) or through CliRunner:
    exit 1, one line, no traceback; returns that line."""
    if cwd is not None:
        proc = subprocess.run([sys.executable, "-m", "dropkit", "simulate", "--no-store",
                               *args], capture_output=True, text=True, cwd=cwd, timeout=300)
        code, out = proc.returncode, proc.stderr
    else:
        res = CliRunner().invoke(app, ["simulate", "--no-store", *args])
        code, out = res.exit_code, res.output
        assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    assert code == 1, out
    assert "Traceback" not in out
    assert out.strip().count("\n") == 0, out
    return out


@pytest.mark.plumbing
def test_absurd_durations_are_one_line_errors(tmp_path) -> None:
    """--duration 1e6 (a 373 GiB allocation) and inf (OverflowError) printed tracebacks; now
    each is refused in one line naming the value and the limit (4e6 internal steps, 80 s at
    the default 2e-5 s step); nan, 0 and a duration below the pre-trigger likewise."""
    err = _one_line_error(["--duration", "1e6"], tmp_path)
    assert "duration_s = 1e+06 s" in err and "4e+06" in err and "at most 80 s" in err
    err = _one_line_error(["--duration", "inf"])
    assert "duration_s = inf" in err and "< inf" in err
    for bad in ("nan", "0", "-1", "0.05"):
        assert "duration_s" in _one_line_error(["--duration", bad])


@pytest.mark.plumbing
def test_absurd_parameters_are_one_line_errors(tmp_path) -> None:
    """A 1e300 stiffness (RuntimeWarnings, then "non-positive step compliance nan"), a
    non-positive drop height and negative masses: one line with key, value and range."""
    for i, (kv, rng) in enumerate((
            ("pad.stiffness_n_m=1e300", "[0.001, 1e+18] N/m"),
            ("drop.height_m=0", "(0, 10] m"), ("drop.height_m=-0.025", "(0, 10] m"),
            ("sleeper.mass_kg=-125", "[1e-06, 1e+08] kg"),
            ("wheel.mass_kg=-600", "[1e-06, 1e+06] kg"))):
        err = _one_line_error(["--set", kv], tmp_path if i == 0 else None)
        key, value = kv.split("=")
        assert key in err and rng in err and f"got {float(value)!r}" in err, err


def test_light_wheel_is_simulated_on_its_own_step_and_conserves_energy() -> None:
    """--set wheel.mass_kg=0.1 bounced to 25.6, 27.3, 28.1 mm after a 25 mm drop (energy
    gained, exit 0): now the step resolves its contact, the --json balance closes within
    0.2 % and no flight reaches the drop height; a 1 g wheel over the default record is
    refused (exit 1, one line)."""
    res = CliRunner().invoke(app, ["simulate", "--no-store", "--no-mat", "--json", "--set",
                                   "wheel.mass_kg=0.1", "--duration", "0.5"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["energy"]["relative_error"] < 2e-3 and d["energy"]["tolerance"] == 0.01
    assert d["dt_s"] < 2e-6 and max(d["flights_mm"]) <= 25.0
    light = CliRunner().invoke(app, ["simulate", "--no-store", "--no-mat", "--set",
                                     "wheel.mass_kg=0.001"])
    assert light.exit_code == 1 and "internal steps" in light.output


def test_params_file_extending_the_shipped_set(tmp_path) -> None:
    """A file with `extends = "default"` and one changed key runs (it was refused: "missing
    parameter rail.E_pa") and gives the parameter hash of the same --set."""
    f = tmp_path / "soft_pad.toml"
    f.write_text('extends = "default"\n\n[pad]\nstiffness_n_m = 3.0e7\n')
    a = CliRunner().invoke(app, ["simulate", "--no-store", "--json", "--params", str(f), *FAST])
    assert a.exit_code == 0, a.output
    b = CliRunner().invoke(app, ["simulate", "--no-store", "--json", "--set",
                                 "pad.stiffness_n_m=3.0e7", *FAST])
    assert json.loads(a.stdout)["params_hash"] == json.loads(b.stdout)["params_hash"]
