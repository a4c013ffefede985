"""CSV reader on files written by other tools: pandas ``to_csv`` in each encoding, the stdlib
``csv`` module, hand-written DAQ-style headers.

The truth in every round trip is the array that was written: a sine of amplitude A g must read
back as A × 9.80665 m/s² (g_n, CGPM 1901), to the precision of the decimal text (pandas writes
the shortest repr of each float64, so the match is exact up to float64 rounding of the ×g_n
product: rel. 1e-12).
"""

from __future__ import annotations

import csv as stdcsv
import math

import numpy as np
import pandas as pd
import pytest

from dropkit.errors import ReaderError
from dropkit.io import csv
from dropkit.units import STANDARD_GRAVITY_M_S2 as G

FS = 10_000.0
N = 400
AMPS_G = {"钢轨加速度": 2.0, "轨枕加速度": 0.5, "道床加速度": 0.1}


def _frame(names=("钢轨加速度", "轨枕加速度", "道床加速度"), n=N, fs=FS) -> pd.DataFrame:
    """Time column + one 500 Hz sine per channel with the amplitudes of AMPS_G (in g)."""
    t = np.arange(n) / fs
    cols = {"Time": t}
    for name, amp in zip(names, AMPS_G.values(), strict=False):
        cols[name] = amp * np.sin(2 * math.pi * 500.0 * t)
    return pd.DataFrame(cols)


CASES = [
    # (delimiter, decimal, encoding, line terminator)
    (",", ".", "utf-8", "\n"),
    (";", ",", "utf-8-sig", "\r\n"),
    ("\t", ".", "utf-16", "\r\n"),
    (";", ",", "gbk", "\r\n"),
    (",", ".", "gb18030", "\n"),
    ("\t", ",", "utf-8", "\n"),
]


@pytest.mark.parametrize(("sep", "dec", "enc", "eol"), CASES)
def test_pandas_round_trip_every_encoding(tmp_path, sep, dec, enc, eol):
    """pandas writes names with units in brackets (``钢轨加速度 [g]``); everything is detected."""
    df = _frame()
    df.columns = ["Time [s]"] + [f"{c} [g]" for c in df.columns[1:]]
    path = tmp_path / "drop.csv"
    df.to_csv(path, sep=sep, decimal=dec, encoding=enc, lineterminator=eol, index=False)
    assert csv.sniff(path)
    rec = csv.read(path)
    assert rec.fs_hz == pytest.approx(FS, rel=1e-9)  # (n-1)/(t_last-t_first) of k/fs
    assert rec.names == tuple(AMPS_G)
    assert rec.positions == ("rail", "sleeper", "ballast")  # infer_position on 钢轨/轨枕/道床
    assert rec.meta["delimiter"] == sep and rec.meta["decimal"] == dec
    ref = _frame()
    for name, amp in AMPS_G.items():
        ch = rec.channel(name)
        assert ch.unit_in == "g" and ch.quantity == "acceleration"
        np.testing.assert_allclose(rec.signal(name), ref[name].to_numpy() * G, rtol=1e-12,
                                   atol=1e-12)
        # a sine of amplitude A g sampled at 20 points per period reaches A exactly (k=5)
        assert np.max(rec.signal(name)) == pytest.approx(amp * G, rel=1e-12)


def test_encoding_is_reported_and_overridable(tmp_path):
    """GBK bytes of 钢轨 decode as GB18030 (a superset) when sniffed; the hint forces gbk."""
    path = tmp_path / "gbk.csv"
    _frame().to_csv(path, index=False, encoding="gbk")
    assert csv.read(path).meta["encoding"] == "gb18030"
    assert csv.read(path, encoding="gbk").meta["encoding"] == "gbk"
    with pytest.raises(ReaderError, match="unknown encoding 'no-such-codec'"):
        csv.read(path, encoding="no-such-codec")


def test_undecodable_bytes_with_forced_encoding(tmp_path):
    """GBK bytes are not UTF-8: forcing utf-8 names the byte and the line."""
    path = tmp_path / "gbk.csv"
    path.write_bytes("x=1\ntime,钢轨\n0,1\n0.1,2\n0.2,3\n".encode("gbk"))
    with pytest.raises(ReaderError, match=r"cannot decode byte 0x[0-9a-f]{2}.*utf-8") as err:
        csv.read(path, encoding="utf-8")
    assert err.value.line == 2


def test_stdlib_csv_with_metadata_and_units_row(tmp_path):
    """The stdlib csv writer (excel-tab dialect): key/value lines, a names row, a units row."""
    path = tmp_path / "catman.txt"
    t = np.arange(50) / 2000.0
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = stdcsv.writer(f, dialect="excel-tab")
        w.writerow(["Operator", "J. Doe"])
        w.writerow(["Drop height", "25 mm"])
        w.writerow(["time", "rail", "sleeper", "force"])
        w.writerow(["ms", "m/s^2", "mm/s^2", "kN"])
        for ti in t:
            w.writerow([float(ti * 1e3), 1.5, 250, 2])
    rec = csv.read(path)
    # time in ms: steps of 0.5 ms → 2000 Hz
    assert rec.fs_hz == pytest.approx(2000.0, rel=1e-9)
    assert rec.meta["header"] == {"Operator": "J. Doe", "Drop height": "25 mm"}
    assert rec.channel("rail").unit_in == "m/s^2"
    np.testing.assert_allclose(rec.signal("rail"), 1.5)
    np.testing.assert_allclose(rec.signal("sleeper"), 0.25)  # 250 mm/s² = 0.25 m/s²
    force = rec.channel("force", quantity=None)
    assert force.quantity == "force" and force.unit_in == "kN"
    np.testing.assert_allclose(rec.signal("force", quantity=None), 2000.0)  # 2 kN = 2000 N


@pytest.mark.parametrize("line", ["# fs=2500", "Sample rate: 2500 Hz", "Sample rate;2500",
                                  "sample_rate,2500", "采样频率;2,5 kHz", "Delta_X;0,0004"])
def test_sample_rate_from_header_without_time_column(tmp_path, line):
    """No time column: the rate comes from the header, in any of the usual spellings."""
    path = tmp_path / "x.csv"
    path.write_text(f"{line}\nrail;sleeper\n" + "1;2\n" * 20, encoding="utf-8")
    rec = csv.read(path)
    assert rec.fs_hz == pytest.approx(2500.0)  # 2500, 2,5 kHz and 1/0.0004 s are all 2500 Hz
    assert rec.meta["time_column"] is None and rec.n_samples == 20


def test_header_forms_are_kept(tmp_path):
    path = tmp_path / "h.csv"
    path.write_text("Dewesoft export\n# operator = A. B.\nSite: Wuhan test line\n"
                    "Start time;2026-03-01T10:00:00+08:00\nfs,1000\nrail,sleeper\n"
                    + "1,2\n" * 5, encoding="utf-8")
    rec = csv.read(path)
    assert rec.meta["header"] == {"operator": "A. B.", "Site": "Wuhan test line",
                                  "Start time": "2026-03-01T10:00:00+08:00", "fs": "1000"}
    assert rec.meta["header_notes"] == ["Dewesoft export"]
    # 10:00 at UTC+8 is 02:00 UTC
    assert rec.t0.isoformat() == "2026-03-01T02:00:00+00:00"


def test_no_rate_anywhere_is_an_error_and_hint_fixes_it(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("rail,sleeper\n" + "1,2\n" * 10)
    with pytest.raises(ReaderError, match="no time column and no sample rate"):
        csv.read(path)
    assert csv.read(path, fs_hz=4000.0).fs_hz == 4000.0


def test_rate_sources_must_agree(tmp_path):
    """Time steps of 0.1 ms (10 kHz) against a header saying 5000 Hz: refused, both named."""
    path = tmp_path / "x.csv"
    _frame().to_csv(path, index=False)
    text = path.read_text()
    path.write_text("Sample rate;5000\n" + text)
    with pytest.raises(ReaderError, match=r"10000 Hz .*time column.* 5000 Hz .*header"):
        csv.read(path)
    path.write_text(text)
    with pytest.raises(ReaderError, match="fs_hz hint"):
        csv.read(path, fs_hz=9000.0)
    assert csv.read(path, fs_hz=10_000.0).fs_hz == pytest.approx(FS)


def test_units_hint_default_and_unknown(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("t,rail\n" + "".join(f"{k / 100},{1.0}\n" for k in range(10)))
    rec = csv.read(path)
    assert rec.channel("rail").unit_in == "m/s^2" and rec.meta["units_source"] == "default"
    rec = csv.read(path, units="g")
    np.testing.assert_allclose(rec.signal("rail"), G)  # 1 g = 9.80665 m/s²
    assert rec.meta["units_source"] == "hint"
    path.write_text("t,rail\ns,furlong\n" + "".join(f"{k / 100},{1.0}\n" for k in range(10)))
    # a units row with a unit dropkit does not know: not a units row, so not silently wrong …
    with pytest.raises(ReaderError):
        csv.read(path)
    path.write_text("t,rail [furlong/s]\n" + "".join(f"{k / 100},{1.0}\n" for k in range(10)))
    # … and a bracket that is not a unit stays part of the name
    assert csv.read(path).names == ("rail [furlong/s]",)


def test_channel_map_wins_over_names(tmp_path):
    """Swapped cables: the column named 钢轨 is really on the sleeper."""
    path = tmp_path / "x.csv"
    _frame().to_csv(path, index=False)
    rec = csv.read(path, channel_map={"钢轨加速度": "sleeper", "轨枕加速度": "rail"})
    assert rec.positions == ("sleeper", "rail", "ballast")
    with pytest.raises(ReaderError, match="does not have"):
        csv.read(path, channel_map={"ch9": "rail"})
    with pytest.raises(ReaderError, match="not one of"):
        csv.read(path, channel_map={"钢轨加速度": "roof"})


def test_nan_policy_flag_and_count(tmp_path):
    """Empty cells and 'NaN' stay NaN, the channel is flagged, meta counts them; strict refuses."""
    path = tmp_path / "x.csv"
    rows = [f"{k / 1000},{'' if k == 3 else 1},{'NaN' if k in (4, 5) else 2}" for k in range(20)]
    path.write_text("time,rail [g],sleeper [g]\n" + "\n".join(rows) + "\n")
    rec = csv.read(path)
    assert np.isnan(rec.signal("rail")[3]) and np.isnan(rec.signal("sleeper")[4:6]).all()
    assert np.count_nonzero(np.isnan(rec.data)) == 3
    assert rec.channel("rail").flags == ("nan",) and rec.channel("sleeper").flags == ("nan",)
    assert rec.meta["nan_counts"] == {"rail": 1, "sleeper": 2}
    assert "nan" in rec.flags
    with pytest.raises(ReaderError, match="strict"):
        csv.read(path, strict=True)


def test_trailing_delimiter_and_index_column(tmp_path):
    """pandas with index=True writes an unnamed index column; Excel leaves a trailing ';'."""
    path = tmp_path / "x.csv"
    _frame().to_csv(path)  # index column with an empty name
    rec = csv.read(path)
    assert rec.names == tuple(AMPS_G)
    assert rec.fs_hz == pytest.approx(FS)
    path.write_text("Sample rate;1000\nrail;sleeper;\n" + "1;2;\n" * 8)
    rec = csv.read(path)
    assert rec.names == ("rail", "sleeper") and rec.fs_hz == 1000.0


def test_time_column_hint(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("a,b\n" + "".join(f"{k * 0.5},{k}\n" for k in range(20)))
    rec = csv.read(path)  # column a increases in uniform steps: taken as time (2 Hz)
    assert rec.meta["time_column"] == "a" and rec.fs_hz == pytest.approx(2.0)
    rec = csv.read(path, time_column=False, fs_hz=100.0)
    assert rec.names == ("a", "b") and rec.fs_hz == 100.0


def test_large_file_beyond_the_head(tmp_path):
    """50 000 rows (≈ 1.5 MB, beyond the 64 KiB head and one pyarrow block): every sample read."""
    path = tmp_path / "big.csv"
    n = 50_000
    df = pd.DataFrame({"time": np.arange(n) / FS, "rail": np.arange(n, dtype=float)})
    df.to_csv(path, index=False, sep=";", decimal=",")
    rec = csv.read(path)
    assert rec.n_samples == n
    np.testing.assert_array_equal(rec.signal("rail"), np.arange(n))


def test_sniff_rejects_non_tabular(tmp_path):
    cases = {
        "empty.csv": b"",
        "random.bin": np.random.default_rng(0).bytes(5000),
        "fake.mcap": b"\x89MCAP0\r\n" + bytes(200),
        "prose.txt": b"Dear engineer,\nthe drop test went well.\nRegards\n",
        "header_only.csv": b"time;rail\ns;g\n",
    }
    for name, content in cases.items():
        p = tmp_path / name
        p.write_bytes(content)
        before = p.read_bytes()
        assert csv.sniff(p) is False, name
        assert p.read_bytes() == before
    assert csv.sniff(tmp_path / "missing.csv") is False


@pytest.mark.parametrize(("stamp", "key"), [
    ("2026-03-01 10:00:{s:09.6f}", "start_time_local"),
    ("2026-03-01T10:00:{s:09.6f}+00:00", None),
    ("10:00:{s:09.6f}", "start_time_of_day"),
])
def test_clock_time_column(tmp_path, stamp, key):
    """A time column of ISO 8601 stamps / times of day, 0.5 ms apart → 2000 Hz."""
    path = tmp_path / "clock.csv"
    rows = [f"{stamp.format(s=k * 0.0005)};{k}" for k in range(40)]
    path.write_text("Time;rail\n" + "\n".join(rows) + "\n")
    rec = csv.read(path)
    assert rec.fs_hz == pytest.approx(2000.0, rel=1e-9)
    np.testing.assert_array_equal(rec.signal("rail"), np.arange(40))
    if key is None:  # a zone in the stamp makes it a UTC t0
        assert rec.t0.isoformat() == "2026-03-01T10:00:00+00:00"
    else:
        assert rec.t0 is None and rec.meta[key].endswith("10:00:00")
    rows[30] = rows[29]
    path.write_text("Time;rail\n" + "\n".join(rows) + "\n")
    with pytest.raises(ReaderError, match="duplicated timestamp") as err:
        csv.read(path)
    assert err.value.line == 32


def test_cp1252_units_are_not_taken_for_chinese(tmp_path):
    """Excel on a German Windows: cp1252, ';', decimal comma, 'm/s²' in brackets. The single
    high byte of '²' (0xB2) must not be read as half of a GBK character."""
    path = tmp_path / "excel.csv"
    df = pd.DataFrame({"Zeit [s]": np.arange(20) / 1000.0, "Schiene [m/s²]": np.full(20, 1.5),
                       "Schwelle [µm]": np.full(20, 2.0)})
    df.to_csv(path, sep=";", decimal=",", encoding="cp1252", index=False)
    rec = csv.read(path)
    assert rec.meta["encoding"] == "cp1252"
    assert rec.channel("Schiene").unit_in == "m/s²"
    ch = rec.channel("Schwelle", quantity=None)
    assert ch.quantity == "displacement" and ch.position == "sleeper"  # "schwelle" → sleeper
    np.testing.assert_allclose(rec.signal("Schwelle", quantity=None), 2e-6)  # 2 µm


def test_extra_column_row_and_padded_fields(tmp_path):
    """A logger export (layout of the Macrolab Mp3 CSV docs): a title line, names with a
    trailing ';', a 'mode' row under the names, space-padded numbers, an index column."""
    path = tmp_path / "mp3.csv"
    rows = [f"{k:>9};{k * 0.5:>10.6f};{20 + k / 10:>11.6f};{-k:>11.6f};" for k in range(12)]
    path.write_text("DataFile;temp_log000\nIndex;Time;Rail;Sleeper;\n ; ;Filtered;Filtered;\n"
                    + "\n".join(rows) + "\n")
    rec = csv.read(path)
    assert rec.names == ("Rail", "Sleeper")  # Index dropped, Time is the time column
    assert rec.fs_hz == pytest.approx(2.0)  # 0.5 s steps
    assert rec.meta["header"] == {"DataFile": "temp_log000"}
    assert rec.meta["column_rows"] == [["", "", "Filtered", "Filtered", ""]]
    np.testing.assert_allclose(rec.signal("Rail"), 20 + np.arange(12) / 10)


@pytest.mark.parametrize(("value", "fs"), [
    ("10.000", 10_000.0),  # '.' is the thousands mark in a decimal-comma file
    ("10000,0", 10_000.0),
    ("2,5 kHz", 2_500.0),
    ("10,000", 10.0),  # … and ',' its decimal mark: ten hertz
])
def test_header_rate_in_a_decimal_comma_file(tmp_path, value, fs):
    path = tmp_path / "de.csv"
    path.write_text(f"Abtastrate;{value}\nSchiene;Schwelle\n" + "1,5;2,5\n" * 10)
    rec = csv.read(path)
    assert rec.meta["decimal"] == "," and rec.fs_hz == pytest.approx(fs)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(ReaderError, match="cannot read"):
        csv.read(tmp_path / "nope.csv")
    with pytest.raises(ReaderError, match="cannot read"):
        csv.read(tmp_path)


def test_sensor_range_hint(tmp_path):
    """sensor_range_g 1000 g on rail → Channel.sensor_range 1000 × 9.80665 m/s² (keys matched
    case-insensitively like channel_map; unknown keys are ignored: the range is only a check)."""
    path = tmp_path / "x.csv"
    _frame().to_csv(path, index=False)
    rec = csv.read(path, sensor_range_g={"钢轨加速度": 1000, "ghost": 5})
    assert rec.channel("rail").sensor_range == pytest.approx(1000 * G)
    assert rec.channel("sleeper").sensor_range is None


def test_duplicate_and_missing_names(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("Sample rate;100\nrail;rail;\n" + "1;2;3\n" * 5)
    rec = csv.read(path)
    assert rec.names == ("rail", "rail_2", "ch3")  # the third column has data but no name
    assert rec.positions == ("rail", "rail", "other")


def test_numbered_repeat_skips_a_name_the_file_has(tmp_path):
    """Columns ``a, a, a_2``: the second ``a`` becomes ``a_3``, ``a_2`` keeps its data."""
    path = tmp_path / "x.csv"
    path.write_text("time,a,a,a_2\n" + "".join(f"{k / 1000},{k},{k + 10},{k + 20}\n"
                                                 for k in range(5)))
    rec = csv.read(path, units="g")
    assert rec.names == ("a", "a_3", "a_2")
    np.testing.assert_allclose(rec.data[:, 4] / G, [4, 14, 24])
    assert rec.signal("a_2")[0] == pytest.approx(20 * G)


def test_delimiter_and_decimal_hints_override_detection(tmp_path):
    """One channel with a decimal comma is ambiguous: '1,5' also reads as two integer columns
    with ',' as delimiter (detection prefers more columns). The hints settle it: 1.5, 2.5, …"""
    path = tmp_path / "one.csv"
    path.write_text("Sample rate;100\n" + "".join(f"{k},5\n" for k in range(10)))
    guessed = csv.read(path)  # as two columns: an index 0, 1, 2, … (dropped) and a 5 column
    assert guessed.meta["delimiter"] == "," and guessed.meta["index_columns"] == ["ch1"]
    np.testing.assert_array_equal(guessed.data, np.full((1, 10), 5.0))
    rec = csv.read(path, delimiter=";", decimal=",")
    np.testing.assert_array_equal(rec.data[0], np.arange(10) + 0.5)
    assert rec.names == ("ch1",) and rec.fs_hz == 100.0


def test_stream_grows_when_the_row_estimate_is_short(tmp_path):
    """The preallocation is an estimate; a short one (16 rows for 30 000) must only cost a copy."""
    from dropkit.io import _text as text
    from dropkit.io import _text_block as text_block

    path = tmp_path / "x.csv"
    n = 30_000
    path.write_text("".join(f"{k},{2 * k}\n" for k in range(n)))
    enc = text.TextEncoding("utf-8")
    block = text_block.stream_columns(path, offset=0, encoding=enc, delimiter=",", decimal=".",
                                n_fields=2, keep=[1], time_col=0, time_scale=1.0, first_line=1,
                                names=["t", "x"], est_rows=16)
    np.testing.assert_array_equal(block.data[0], 2.0 * np.arange(n))
    assert block.time.fs_hz == pytest.approx(1.0)  # steps of 1 s
