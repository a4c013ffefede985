"""``dropkit ingest`` end to end: units from names, assumed units flagged in the catalog and
shown by ``ingest``/``ls``/``show``, the warning for recordings without positions, ``--channels``,
and non-acceleration channels that the analysis leaves alone."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.cli.app import console
from dropkit.dsp import analyze_recording
from dropkit.dsp.synthetic import synthetic_drop
from dropkit.errors import ReaderError
from dropkit.io import lvm
from dropkit.store import Store
from dropkit.units import STANDARD_GRAVITY_M_S2 as G

RUN = CliRunner()
DATA = Path(__file__).parent / "data"


def _csv(path: Path, names: list[str], n: int = 100) -> Path:
    k = np.arange(n)
    pd.DataFrame({"time": k / 1000.0, **{nm: 1.0 + 0 * k for nm in names}}).to_csv(
        path, index=False)
    return path


def _ingest(*args: str) -> tuple[int, list[dict], str]:
    r = RUN.invoke(app, ["ingest", *args, "--json"])
    return r.exit_code, json.loads(r.stdout), r.stderr


def test_units_in_names_reach_the_store(tmp_path):
    """``rail_acc_g`` etc.: 1.0 in the file is 9.80665 m/s² in the store."""
    src = _csv(tmp_path / "drop1.csv", ["rail_acc_g", "sleeper_acc_g", "ballast_acc_g"])
    store = tmp_path / "s"
    code, out, err = _ingest(str(src), "--store", str(store), "--section", "a")
    assert code == 0 and out[0]["status"] == "ingested"
    assert [c["unit_in"] for c in out[0]["channels"]] == ["g"] * 3
    assert "unit_assumed" not in out[0]["flags"] and not out[0]["warnings"]
    np.testing.assert_allclose(Store(store).load(out[0]["id"]).data, G)


def test_assumed_unit_is_flagged_in_catalog_and_shown(tmp_path, monkeypatch):
    monkeypatch.setattr(console, "width", 200)  # tables unfolded
    src = _csv(tmp_path / "drop1.csv", ["rail", "sleeper [g]"])
    store = tmp_path / "s"
    r = RUN.invoke(app, ["ingest", str(src), "--store", str(store), "--section", "a"])
    assert r.exit_code == 0
    assert "no unit stated for 'rail'" in r.stderr and "unit_assumed" in r.stderr
    assert "'rail (g)'" in r.stderr
    code, out, _ = _ingest(str(src), "--store", str(tmp_path / "s2"), "--section", "a")
    assert "unit_assumed" in out[0]["flags"]
    assert any("no unit stated for 'rail'" in w for w in out[0]["warnings"])
    rid = out[0]["id"]
    # the catalog holds it like every other flag: per channel and per recording
    with sqlite3.connect(tmp_path / "s2" / "catalog.sqlite") as con:
        rows = set(con.execute("SELECT channel_idx, flag FROM flags WHERE recording_id = ?",
                               (rid,)))
    assert (0, "unit_assumed") in rows and (None, "unit_assumed") in rows
    assert (1, "unit_assumed") not in rows
    ls = json.loads(RUN.invoke(app, ["ls", "--store", str(tmp_path / "s2"), "--json"]).stdout)
    assert "unit_assumed" in ls[0]["flags"]
    assert "unit_assumed" in RUN.invoke(app, ["ls", "--store", str(tmp_path / "s2")]).stdout
    assert "'rail (g)'" in RUN.invoke(app, ["show", rid, "--store", str(tmp_path / "s2")]).stdout
    show = json.loads(RUN.invoke(app, ["show", rid, "--store", str(tmp_path / "s2"),
                                       "--json"]).stdout)
    assert "unit_assumed" in show["flags"]
    assert any("unit_assumed" in w for w in show["meta"]["warnings"])
    assert "unit_assumed" in RUN.invoke(app, ["show", rid, "--store",
                                              str(tmp_path / "s2")]).stdout
    info = Store(tmp_path / "s2").info(rid)
    assert info.channels[0].flags == ("unit_assumed",) and info.channels[1].flags == ()


def test_no_known_position_is_warned_with_the_fix(tmp_path):
    src = _csv(tmp_path / "drop1.csv", ["CH1 [g]", "CH2 [g]"])
    code, out, err = _ingest(str(src), "--store", str(tmp_path / "s"), "--section", "a")
    assert code == 0
    (w,) = [w for w in out[0]["warnings"] if "position" in w]
    assert "'CH1', 'CH2' are all 'other'" in w and "--map CH1=rail" in w
    assert "no channel has a known position" in err
    code, out, err = _ingest(str(src), "--store", str(tmp_path / "s2"), "--section", "a",
                             "--map", "CH1=rail")
    assert not [w for w in out[0]["warnings"] if "position" in w] and "position" not in err


def test_channels_option_keeps_a_drop_with_an_unknown_unit_channel(tmp_path):
    src = tmp_path / "drop1.lvm"
    src.write_bytes((DATA / "lvm" / "trigger_channels.lvm").read_bytes().replace(
        b"\tMPa\t", b"\tCounts\t"))
    args = [str(src), "--store", str(tmp_path / "s"), "--section", "a"]
    code, out, _ = _ingest(*args)
    assert code == 1 and "'Pressure'" in out[0]["error"] and "--channels" in out[0]["error"]
    code, out, _ = _ingest(*args, "--channels", "Rail_Acc,Sleeper_Acc", "--channels", "Trigger")
    assert code == 0, out
    assert [(c["name"], c["quantity"]) for c in out[0]["channels"]] == [
        ("Rail_Acc", "acceleration"), ("Sleeper_Acc", "acceleration"), ("Trigger", "voltage")]
    code, out, _ = _ingest(*args[:1], "--store", str(tmp_path / "s3"), "--section", "a",
                           "--channels", "Nope")
    assert code == 1 and "no channel 'Nope'" in out[0]["error"]


def test_analysis_ignores_non_acceleration_channels(tmp_path):
    """A synthetic drop written as LVM in g, with a trigger (V), a load cell (N) and a
    temperature (°C) between the accelerometers: the analysis gives the same band levels as on
    the accelerations alone (rounding of the 9-digit print: < 1e-6 dB)."""
    ref = synthetic_drop(duration_s=1.2, seed=3)
    n = ref.n_samples
    names = ["rail_acc", "Trigger", "sleeper_acc", "Load", "Temp", "ballast_acc"]
    units = ["g", "Volts", "g", "Newtons", "Deg C", "g"]
    trig = np.where(np.arange(n) < 2000, 0.0, 5.0)
    cols = [ref.data[0] / G, trig, ref.data[1] / G, 100 + 0 * trig, 21.5 + 0 * trig,
            ref.data[2] / G]
    head = ("LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\n"
            "Decimal_Separator\t.\nMulti_Headings\tNo\nX_Columns\tNo\nTime_Pref\tRelative\n"
            "Date\t2026/03/01\nTime\t10:00:00\n***End_of_Header***\n\t\n"
            f"Channels\t{len(names)}\t\nY_Unit_Label\t" + "\t".join(units) + "\t\n"
            "Delta_X\t" + "\t".join(["0.000100"] * len(names)) + "\t\n***End_of_Header***\n"
            "X_Value\t" + "\t".join(names) + "\tComment\n")
    body = "\n".join("\t" + "\t".join(f"{v:.9e}" for v in row) for row in np.array(cols).T)
    path = tmp_path / "drop.lvm"
    path.write_text(head + body + "\n")
    rec = lvm.read(path)
    assert [c.quantity for c in rec.channels] == ["acceleration", "voltage", "acceleration",
                                                  "force", "temperature", "acceleration"]
    got = analyze_recording(rec)
    want = analyze_recording(ref)
    assert set(got.levels) == {"rail", "sleeper", "ballast"} == set(want.levels)
    for pos in want.levels:
        np.testing.assert_allclose(got.levels[pos].level_db, want.levels[pos].level_db,
                                   atol=1e-6)
    assert got.impacts.first_onset_s == pytest.approx(want.impacts.first_onset_s)


def test_channels_hint_applies_to_every_reader(tmp_path, monkeypatch):
    """Readers without their own channel selection (here a stand-in binary reader) get it from
    :func:`dropkit.io.read`."""
    import dropkit.io
    import test_ingest_fake_reader as fake

    monkeypatch.setattr(dropkit.io, "readers", lambda: (fake.READER,))
    path = fake.write(tmp_path / "d.fake", np.arange(6.0).reshape(3, 2),
                      names=["rail", "CH2", "sleeper"])
    rec = dropkit.io.read(path, channels=["sleeper", "rail"])
    assert rec.names == ("rail", "sleeper")
    np.testing.assert_array_equal(rec.data, [[0.0, 1.0], [4.0, 5.0]])
    assert dropkit.io.read(path, channels="rail,CH2,sleeper").history[-1].startswith("read(")
    with pytest.raises(ReaderError, match="no channel 'wheel'"):
        dropkit.io.read(path, channels=["wheel"])
