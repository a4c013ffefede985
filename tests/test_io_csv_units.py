"""CSV units from column names and units rows, assumed units, sample counters, cut last lines and
the channels hint — on files written with pandas and the stdlib csv module."""

from __future__ import annotations

import csv as stdcsv
import warnings

import numpy as np
import pandas as pd
import pytest

from dropkit.errors import ReaderError
from dropkit.io import csv
from dropkit.units import STANDARD_GRAVITY_M_S2 as G

FS = 1000.0
N = 50
K = np.arange(N)


def _frame(columns: dict[str, np.ndarray]) -> pd.DataFrame:
    return pd.DataFrame({"time": K / FS, **columns})


def test_g_in_the_name_suffix_is_not_stored_as_m_s2(tmp_path):
    """``rail_acc_g`` without a units row: 1 g = 9.80665 m/s², not 1 m/s²."""
    path = tmp_path / "suffix.csv"
    _frame({"rail_acc_g": 1.0 + 0 * K, "sleeper_acc_g": 0.5 + 0 * K,
            "ballast_acc_g": 0.1 * K}).to_csv(path, index=False)
    rec = csv.read(path)
    assert rec.names == ("rail_acc_g", "sleeper_acc_g", "ballast_acc_g")  # as in the file
    assert rec.positions == ("rail", "sleeper", "ballast")
    assert [c.unit_in for c in rec.channels] == ["g"] * 3
    np.testing.assert_allclose(rec.signal("rail"), G)
    np.testing.assert_allclose(rec.signal("sleeper"), 0.5 * G)
    np.testing.assert_allclose(rec.signal("ballast"), 0.1 * K * G)
    assert "unit_assumed" not in rec.flags


@pytest.mark.parametrize(("heading", "name", "unit_in", "factor", "quantity"), [
    ("Rail [g]", "Rail", "g", G, "acceleration"),
    ("rail (m/s²)", "rail", "m/s²", 1.0, "acceleration"),
    ("CH1_ms2", "CH1_ms2", "ms2", 1.0, "acceleration"),
    ("a_rail/g", "a_rail", "g", G, "acceleration"),
    ("a_rail / (m/s^2)", "a_rail", "m/s^2", 1.0, "acceleration"),
    ("accel_m_s2", "accel_m_s2", "m/s2", 1.0, "acceleration"),
    ("rail_acc_mg", "rail_acc_mg", "mg", 1e-3 * G, "acceleration"),
    ("rail_vel_mm_s", "rail_vel_mm_s", "mm/s", 1e-3, "velocity"),
    ("rail vel [µm/s]", "rail vel", "µm/s", 1e-6, "velocity"),
    ("load [kN]", "load", "kN", 1e3, "force"),
])
def test_unit_forms_in_names(tmp_path, heading, name, unit_in, factor, quantity):
    path = tmp_path / "u.csv"
    _frame({heading: 2.0 + 0 * K}).to_csv(path, index=False, encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a stated unit: no "assumed" warning
        rec = csv.read(path)
    ch = rec.channels[0]
    assert (ch.name, ch.unit_in, ch.quantity) == (name, unit_in, quantity)
    np.testing.assert_allclose(rec.data[0], 2.0 * factor, rtol=1e-12)
    assert ch.flags == ()


def test_direction_suffixes_are_not_units(tmp_path):
    """``rail_v`` is a vertical rail accelerometer, not volts: unit assumed and flagged."""
    path = tmp_path / "v.csv"
    _frame({"rail_v": 1.0 + 0 * K}).to_csv(path, index=False)
    with pytest.warns(UserWarning, match="no unit stated for 'rail_v'"):
        rec = csv.read(path)
    assert rec.channels[0].quantity == "acceleration" and rec.channels[0].unit_in == "m/s^2"


@pytest.mark.parametrize(("cell", "factor", "quantity"), [
    ("m/s/s", 1.0, "acceleration"), ("m s-2", 1.0, "acceleration"),
    ("ms-2", 1.0, "acceleration"), ("mm/s²", 1e-3, "acceleration"),
    ("µm/s", 1e-6, "velocity"), ("um/s", 1e-6, "velocity"), ("mm/s", 1e-3, "velocity"),
])
def test_units_row_spellings(tmp_path, cell, factor, quantity):
    """The stdlib csv writer, a names row and a units row with spellings once refused."""
    path = tmp_path / "row.csv"
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = stdcsv.writer(f, delimiter=";")
        w.writerow(["time", "rail", "sleeper"])
        w.writerow(["s", cell, cell])
        for k in range(N):
            w.writerow([f"{k / FS:.4f}", "3.0", f"{k}"])
    rec = csv.read(path)
    assert rec.meta["units_source"] == "file"
    for ch in rec.channels:
        assert ch.unit_in == cell and ch.quantity == quantity and "unit_assumed" not in ch.flags
    np.testing.assert_allclose(rec.signal("rail", quantity=None), 3.0 * factor, rtol=1e-12)
    np.testing.assert_allclose(rec.signal("sleeper", quantity=None), K * factor, rtol=1e-12)


def test_no_unit_anywhere_is_flagged_and_warned(tmp_path):
    path = tmp_path / "bare.csv"
    _frame({"rail": 1.0 + 0 * K, "sleeper [g]": 1.0 + 0 * K}).to_csv(path, index=False)
    with pytest.warns(UserWarning, match=r"no unit stated for 'rail': stored as m/s\^2 "
                      r"\(flag unit_assumed\).*the units hint"):
        rec = csv.read(path)
    assert rec.channel("rail").flags == ("unit_assumed",)
    assert rec.channel("sleeper").flags == ()
    assert "unit_assumed" in rec.flags
    # the units hint is the user's statement, not an assumption
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rec = csv.read(path, units="g")
    assert "unit_assumed" not in rec.flags
    np.testing.assert_allclose(rec.signal("rail"), G)


def _counter_file(path, first_column: str, header: str | None) -> None:
    with open(path, "w", newline="") as f:
        if header:
            f.write(header + "\n")
        w = stdcsv.writer(f)
        w.writerow([first_column, "a_z"])
        for k in range(200):
            w.writerow([k, f"{np.sin(2 * np.pi * 50 * k / 2000.0):.6f}"])


def test_sample_counter_is_an_index_and_the_header_gives_the_rate(tmp_path):
    """``count`` = 0, 1, 2, … is a sample index: the rate is the header's 2000 Hz, not 1 Hz."""
    path = tmp_path / "imu.csv"
    _counter_file(path, "count", "# Config: data_rate = 2000.0 Hz")
    rec = csv.read(path, units="g")
    assert rec.fs_hz == pytest.approx(2000.0)
    assert rec.meta["fs_source"] == "header 'Config: data_rate'"
    assert rec.meta["index_columns"] == ["count"] and rec.meta["time_column"] is None
    assert rec.names == ("a_z",) and rec.n_samples == 200


def test_counter_without_a_rate_and_rate_disagreement_are_refused(tmp_path):
    path = tmp_path / "imu.csv"
    _counter_file(path, "count", None)
    with pytest.raises(ReaderError, match="'count' counts samples.*the fs_hz hint"):
        csv.read(path, units="g")
    assert csv.read(path, units="g", fs_hz=2000.0).fs_hz == 2000.0
    # a column named like time is time: 1 s steps against the header's 2000 Hz disagree
    _counter_file(path, "t", "# Config: data_rate = 2000.0 Hz")
    with pytest.raises(ReaderError, match="1 Hz from the time column 't' disagrees with 2000 Hz"
                       ".*the time_column hint"):
        csv.read(path, units="g")


def test_cut_last_line_is_warned_and_flagged(tmp_path):
    """A decimal-comma export cut in the last number (``0,019;0,6`` for ``0,019;0,625``)."""
    rows = [f"{k / 1000:.3f};{0.625:.3f}".replace(".", ",") for k in range(20)]
    whole = "time;rail [g]\n" + "\n".join(rows) + "\n"
    path = tmp_path / "whole.csv"
    path.write_text(whole)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert "truncated_last_line" not in csv.read(path).flags
    cut = tmp_path / "cut.csv"
    cut.write_text(whole[:-3])  # "0,019;0,6": still a number, no line end
    assert whole[:-3].endswith("0,019;0,6")
    with pytest.warns(UserWarning, match=r"'0,019;0,6'.*no line end.*truncated_last_line"):
        rec = csv.read(cut)
    assert "truncated_last_line" in rec.flags
    assert rec.n_samples == 20 and rec.signal("rail")[-1] == pytest.approx(0.6 * G)  # kept


def test_strict_refusal_comes_without_the_cut_last_line_warning(tmp_path):
    """A file strict mode refuses (a NaN) is not read: no warning about its last row first."""
    path = tmp_path / "n.csv"
    path.write_text("time;a\n0;1\n0.001;\n0.002;3\n0.003;4")  # a NaN, no final line end
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        with pytest.raises(ReaderError, match="NaN/empty values in column 'a' \\(strict\\)"):
            csv.read(path, strict=True, units="g")
    assert [str(w.message) for w in got] == []
    with pytest.warns(UserWarning, match="no line end"):
        assert "truncated_last_line" in csv.read(path, units="g").flags

def test_cut_last_line_in_utf16(tmp_path):
    path = tmp_path / "u16.csv"
    body = "time,rail [g]\n" + "".join(f"{k / 100},{k}\n" for k in range(20))
    path.write_bytes(body.encode("utf-16"))
    assert "truncated_last_line" not in csv.read(path).flags
    path.write_bytes(body[:-1].encode("utf-16"))
    with pytest.warns(UserWarning, match="no line end"):
        assert "truncated_last_line" in csv.read(path).flags


def test_channels_hint_leaves_out_a_column_in_an_unknown_unit(tmp_path):
    path = tmp_path / "mixed.csv"
    _frame({"rail [g]": 1.0 + 0 * K, "strain [ustrain]": 5.0 + 0 * K,
            "sleeper [g]": 2.0 + 0 * K}).to_csv(path, index=False)
    # "ustrain" is no unit dropkit knows, so the heading stays the name and the unit is assumed
    with pytest.warns(UserWarning, match="strain"):
        csv.read(path)
    rec = csv.read(path, channels=["Rail [g]", "sleeper"])
    assert rec.names == ("rail", "sleeper")
    np.testing.assert_allclose(rec.signal("sleeper"), 2.0 * G)
    with pytest.raises(ReaderError, match="no channel 'ballast'"):
        csv.read(path, channels=["ballast"])


def test_time_unit_suffix(tmp_path):
    """pandas' ``time_ms`` (milliseconds) gives 1 kHz, not 1 Hz; ``rail_ms`` is no time column."""
    path = tmp_path / "ms.csv"
    pd.DataFrame({"time_ms": K * 1.0, "rail_ms": 1.0 + 0 * K,
                  "sleeper_acc_g": 1.0 + 0 * K}).to_csv(path, index=False)
    with pytest.warns(UserWarning, match="no unit stated for 'rail_ms'"):
        rec = csv.read(path)
    assert rec.meta["time_column"] == "time_ms" and rec.fs_hz == pytest.approx(1000.0)
    assert rec.names == ("rail_ms", "sleeper_acc_g")
