"""LVM reader on hand-laid-out files per NI's LVM specification (``tests/data/lvm/make_lvm.py``
wrote them; its docstring states the content they hold) and on variants built in tmp_path."""

from __future__ import annotations

import functools
import math
import mmap
import os
import warnings

import numpy as np
import pytest

from dropkit.errors import ReaderError
from dropkit.io import _text as text
from dropkit.io import _text_block as text_block
from dropkit.io import lvm
from dropkit.units import STANDARD_GRAVITY_M_S2 as G


@pytest.fixture()
def lvm_dir(data_dir):
    return data_dir / "lvm"


def test_two_segments_decimal_comma(lvm_dir):
    path = lvm_dir / "drop_two_segments.lvm"
    assert lvm.sniff(path)
    rec = lvm.read(path)
    assert rec.fs_hz == pytest.approx(10_000.0)  # 1 / Delta_X 0,000100
    assert rec.n_samples == 200  # two segments of 100 rows, concatenated
    assert rec.names == ("Rail_Acc", "Sleeper_Acc", "Ballast_Acc")
    assert rec.positions == ("rail", "sleeper", "ballast")
    assert rec.meta["decimal"] == "," and rec.meta["fs_source"] == "Delta_X"
    assert [s["n"] for s in rec.meta["segments"]] == [100, 100]
    assert "gaps" not in rec.flags  # segment 2 starts at X0 = 100/fs
    k = np.arange(200)
    for name, amp in zip(rec.names, (2.0, 0.5, 0.1), strict=True):
        assert rec.channel(name).unit_in == "g"
        # written as A sin(2π·500·k/fs) g with 6 decimals: ±5e-7 g of rounding
        want = amp * np.sin(2 * math.pi * 500.0 * k / 10_000.0) * G
        np.testing.assert_allclose(rec.signal(name), want, atol=5e-7 * G + 1e-12)


def test_segment_hint(lvm_dir):
    rec = lvm.read(lvm_dir / "drop_two_segments.lvm", segment=1)
    assert rec.n_samples == 100
    # segment 1 holds samples 100…199: sample 105 is 2 sin(2π·500·105/1e4) = 2 sin(10.5π) = 2 g
    assert rec.signal("rail")[5] == pytest.approx(2.0 * G, abs=5e-7 * G)
    with pytest.raises(ReaderError, match="segment 2 does not exist"):
        lvm.read(lvm_dir / "drop_two_segments.lvm", segment=2)


def test_no_x_column_lvm1(lvm_dir):
    rec = lvm.read(lvm_dir / "no_x_column.lvm")
    assert rec.fs_hz == pytest.approx(5000.0)  # 1 / 0.000200
    assert rec.names == ("accel rail", "accel sleeper") and rec.n_samples == 50
    np.testing.assert_array_equal(rec.signal("rail"), 1.25)  # m/s² as written
    np.testing.assert_array_equal(rec.signal("sleeper"), -3.5)


def _lvm(body_rows, *, delta_x="0.001000", units="g", extra_seg=""):
    head = ("LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\n"
            "Decimal_Separator\t.\nMulti_Headings\tNo\nX_Columns\tOne\nTime_Pref\tRelative\n"
            "Date\t2026/03/01\nTime\t10:00:00\n***End_of_Header***\n\t\n")
    seg = (f"Channels\t2\t\nSamples\t{len(body_rows)}\t{len(body_rows)}\t\n"
           f"Y_Unit_Label\t{units}\t{units}\t\nX0\t0.0\t0.0\t\nDelta_X\t{delta_x}\t{delta_x}\t\n"
           "***End_of_Header***\nX_Value\trail\tsleeper\tComment\n")
    return head + seg + "\n".join(body_rows) + "\n" + extra_seg


def test_x_column_is_checked(tmp_path):
    rows = [f"{k / 1000:.6f}\t{k}\t{-k}" for k in range(30)]
    p = tmp_path / "ok.lvm"
    p.write_text(_lvm(rows))
    rec = lvm.read(p)
    assert rec.fs_hz == pytest.approx(1000.0)
    np.testing.assert_allclose(rec.signal("rail"), np.arange(30) * G)  # k g
    rows[20] = rows[19]
    p.write_text(_lvm(rows))
    with pytest.raises(ReaderError, match="duplicated timestamp") as err:
        lvm.read(p)
    assert err.value.line == 19 + 21  # 19 header lines (12 file + 7 segment): row 20 → line 40


def test_delta_x_against_x_column(tmp_path):
    rows = [f"{k / 1000:.6f}\t{k}\t{-k}" for k in range(30)]
    p = tmp_path / "bad.lvm"
    p.write_text(_lvm(rows, delta_x="0.000500"))
    with pytest.raises(ReaderError, match="2000 Hz from the Delta_X disagrees with 1000 Hz"):
        lvm.read(p)


def test_non_numeric_and_nan(tmp_path):
    rows = [f"{k / 1000:.6f}\t{k}\t{-k}" for k in range(30)]
    rows[7] = "0.007000\t\t-7"
    p = tmp_path / "nan.lvm"
    p.write_text(_lvm(rows))
    rec = lvm.read(p)
    assert np.isnan(rec.signal("rail")[7]) and rec.meta["nan_counts"] == {"rail": 1}
    assert rec.channel("rail").flags == ("nan",)
    rows[9] = "0.009000\tabc\t-9"
    p.write_text(_lvm(rows))
    with pytest.raises(ReaderError, match="non-numeric value 'abc'") as err:
        lvm.read(p)
    assert err.value.line == 19 + 10  # row 9 → line 29


def test_gap_between_segments_is_flagged(tmp_path):
    rows = [f"{k / 1000:.6f}\t{k}\t{-k}" for k in range(10)]
    seg2 = ("Channels\t2\t\nSamples\t10\t10\t\nY_Unit_Label\tg\tg\t\nX0\t1.0\t1.0\t\n"
            "Delta_X\t0.001000\t0.001000\t\n***End_of_Header***\nX_Value\trail\tsleeper\tComment\n"
            + "\n".join(f"{1 + k / 1000:.6f}\t{k}\t{-k}" for k in range(10)) + "\n")
    p = tmp_path / "gap.lvm"
    p.write_text(_lvm(rows, extra_seg=seg2))
    rec = lvm.read(p)
    assert rec.n_samples == 20 and "gaps" in rec.flags  # segment 2 at 1.0 s, not 0.010 s
    assert [s["x0"] for s in rec.meta["segments"]] == [0.0, 1.0]


def test_lvm_bad_files(tmp_path):
    p = tmp_path / "e.lvm"
    p.write_bytes(b"")
    with pytest.raises(ReaderError, match="empty file"):
        lvm.read(p)
    p.write_text("LabVIEW Measurement\t\nWriter_Version\t2\n")
    with pytest.raises(ReaderError, match="End_of_Header"):
        lvm.read(p)
    p.write_text(_lvm([]))
    with pytest.raises(ReaderError, match="no data rows"):
        lvm.read(p)
    p.write_text(_lvm(["0\t1\t2", "0.001\t1\t2"], units="furlongs"))
    with pytest.raises(ReaderError, match="Y_Unit_Label"):
        lvm.read(p)
    assert not lvm.sniff(tmp_path / "missing.lvm")
    q = tmp_path / "x.csv"
    q.write_text("time,rail\n0,1\n")
    assert not lvm.sniff(q)


def test_multi_x_columns(tmp_path):
    """X_Columns Multi: one X_Value column before each channel; the first one is the time."""
    text = _lvm([f"{k / 1000:.6f}\t{k}\t{k / 1000:.6f}\t{-k}" for k in range(25)])
    text = text.replace("X_Columns\tOne", "X_Columns\tMulti").replace(
        "X_Value\trail\tsleeper\tComment", "X_Value\trail\tX_Value\tsleeper\tComment")
    p = tmp_path / "multi.lvm"
    p.write_text(text)
    rec = lvm.read(p)
    assert rec.names == ("rail", "sleeper") and rec.fs_hz == pytest.approx(1000.0)
    np.testing.assert_allclose(rec.signal("sleeper"), -np.arange(25) * G)  # −k g


def test_absolute_time_pref_gives_t0(tmp_path):
    """Time_Pref Absolute: X = seconds since 1904-01-01 UTC. 2026-03-10 00:00 UTC is 44629 days
    later (122 years × 365 d + 31 leap days 1904…2024 + 68 days into 2026) = 3855945600 s."""
    x0 = 44_629 * 86_400.0
    rows = [f"{x0 + k / 1000:.6f}\t{k}\t{-k}" for k in range(30)]
    p = tmp_path / "abs.lvm"
    p.write_text(_lvm(rows).replace("Time_Pref\tRelative", "Time_Pref\tAbsolute"))
    rec = lvm.read(p)
    assert rec.t0.isoformat() == "2026-03-10T00:00:00+00:00"
    assert rec.fs_hz == pytest.approx(1000.0, rel=1e-6)  # X printed to 1 µs at 3.9e9 s


def test_markers_only_count_at_line_start(tmp_path):
    """Found by fuzzing: three markers on one line once crashed the segment split. A marker is a
    line of its own; the rest of such a line is not a segment boundary."""
    rows = [f"{k / 1000:.6f}\t{k}\t{-k}" for k in range(10)]
    text = _lvm(rows).replace("***End_of_Header***\nX_Value",
                              "***End_of_Header******End_of_Header***\nX_Value")
    p = tmp_path / "m.lvm"
    p.write_text(text)
    rec = lvm.read(p)
    assert rec.n_samples == 10


def test_multi_x_columns_units_by_channel_column(lvm_dir):
    """LabVIEW writes each segment-header value in its channel's column (every other cell empty
    with X_Columns Multi): ay's label is the 4th cell. Read by position in the list, ay took the
    empty cell (m/s², 9.81× too small) and az took ax's g."""
    rec = lvm.read(lvm_dir / "multi_x_columns.lvm")
    assert rec.names == ("ax", "ay", "az") and rec.fs_hz == pytest.approx(4000.0)
    assert [c.unit_in for c in rec.channels] == ["g", "g", "m/s^2"]
    assert not any("unit_assumed" in c.flags for c in rec.channels)
    k = np.arange(40)
    np.testing.assert_allclose(rec.signal("ax"), 0.001 * k * G, atol=5e-7 * G)
    np.testing.assert_allclose(rec.signal("ay"), -0.002 * k * G, atol=5e-7 * G)
    np.testing.assert_allclose(rec.signal("az"), 0.5 * k, atol=5e-7)


def test_trigger_and_sensor_channels_keep_their_quantity(lvm_dir):
    """A trigger in Volts, a load cell in Newtons, a temperature in Deg C and a pressure in MPa
    no longer refuse the file: each keeps its quantity, in SI (0 °C = 273.15 K, 1 MPa = 1e6 Pa)."""
    rec = lvm.read(lvm_dir / "trigger_channels.lvm")
    q = {c.name: (c.quantity, c.unit, c.unit_in) for c in rec.channels}
    assert q == {"Rail_Acc": ("acceleration", "m/s^2", "g"),
                 "Sleeper_Acc": ("acceleration", "m/s^2", "g"),
                 "Trigger": ("voltage", "V", "Volts"), "Load": ("force", "N", "Newtons"),
                 "Temp": ("temperature", "K", "Deg C"), "Pressure": ("pressure", "Pa", "MPa")}
    k = np.arange(60)
    np.testing.assert_allclose(rec.signal("Rail_Acc"), 0.01 * k * G, atol=5e-7 * G)
    np.testing.assert_allclose(rec.signal("Trigger"), np.where(k < 30, 0.0, 5.0))
    np.testing.assert_allclose(rec.signal("Load"), 100.0 * k)
    np.testing.assert_allclose(rec.signal("Temp"), 21.5 + 273.15)
    np.testing.assert_allclose(rec.signal("Pressure"), 0.25e6)
    # the position lookup the DSP uses finds acceleration channels only
    assert rec.index("rail") == 0 and rec.index("sleeper") == 1


def test_channels_hint_keeps_a_drop_with_an_unknown_unit(lvm_dir, tmp_path):
    """A channel in a unit dropkit does not know refuses the file, naming the channel and the
    channels hint; with the hint the other channels are read (a map of a left-out channel is no
    error)."""
    p = tmp_path / "counts.lvm"
    p.write_bytes((lvm_dir / "trigger_channels.lvm").read_bytes().replace(b"\tMPa\t",
                                                                          b"\tCounts\t"))
    with pytest.raises(ReaderError, match="'Pressure'.*the channels hint"):
        lvm.read(p)
    rec = lvm.read(p, channels=["rail_acc", "Sleeper_Acc", "Trigger"],
                   channel_map={"Pressure": "other", "Trigger": "other"})
    assert rec.names == ("Rail_Acc", "Sleeper_Acc", "Trigger")
    assert lvm.read(p, channels="Rail_Acc,Load").names == ("Rail_Acc", "Load")
    with pytest.raises(ReaderError, match="no channel 'Nope'"):
        lvm.read(p, channels=["Rail_Acc", "Nope"])


def test_unlabelled_lvm_channel_is_flagged_unit_assumed(tmp_path):
    p = tmp_path / "nolabel.lvm"
    p.write_text(_lvm([f"{k / 1000:.6f}\t{k}\t{-k}" for k in range(10)], units=""))
    with pytest.warns(UserWarning, match="no unit stated for 'rail', 'sleeper'"):
        rec = lvm.read(p)
    assert all("unit_assumed" in c.flags for c in rec.channels)
    assert "unit_assumed" in rec.flags


def test_lvm_cut_last_line_is_flagged(lvm_dir, tmp_path):
    p = tmp_path / "cut.lvm"
    whole = (lvm_dir / "trigger_channels.lvm").read_bytes()
    p.write_bytes(whole[:-5])  # the last row loses its last digits and its CRLF
    with pytest.warns(UserWarning, match="no line end"):
        rec = lvm.read(p)
    assert "truncated_last_line" in rec.flags and rec.n_samples == 60
    assert "truncated_last_line" not in lvm.read(lvm_dir / "trigger_channels.lvm").flags


def test_strict_refusal_comes_without_the_cut_last_line_warning(tmp_path):
    rows = [f"{k / 1000:.6f}\t{k}\t{-k}" for k in range(10)]
    rows[3] = "0.003000\t\t-3"
    p = tmp_path / "nan_cut.lvm"
    p.write_text(_lvm(rows).removesuffix("\n"))
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        with pytest.raises(ReaderError, match="NaN/empty values in column 'rail'"):
            lvm.read(p, strict=True)
    assert [str(w.message) for w in got] == []


def test_header_scan_maps_no_memory(tmp_path, monkeypatch):
    """The marker scan reads the file: a memory map of a file a logger shortens meanwhile kills
    Python with SIGBUS instead of raising."""
    def no_map(*args, **kwargs):
        raise AssertionError("the LVM reader mapped the file")

    monkeypatch.setattr(mmap, "mmap", no_map)
    p = tmp_path / "ok.lvm"
    p.write_text(_lvm([f"{k / 1000:.6f}\t{k}\t{-k}" for k in range(30)]))
    assert lvm.read(p).n_samples == 30


class _WatchedFile:
    """A binary file that calls ``seen(n)`` after each read of ``n`` bytes."""

    def __init__(self, seen, path, mode):
        self._seen, self._f = seen, open(path, mode)

    def read(self, n=-1):
        got = self._f.read(n)
        self._seen(len(got))
        return got

    def readinto(self, buf):
        n = self._f.readinto(buf)
        self._seen(n)
        return n

    def __getattr__(self, name):
        return getattr(self._f, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._f.close()


def test_file_cut_while_it_is_read_is_a_reader_error(tmp_path, monkeypatch):
    p = tmp_path / "live.lvm"
    p.write_text(_lvm([f"{k / 1000:.6f}\t{k}\t{-k}" for k in range(300)]))
    # a logger rewriting the file cuts it to 100 bytes after the reader's first read
    cut = functools.partial(_WatchedFile, lambda n: os.truncate(p, 100))
    monkeypatch.setattr(lvm, "open", cut, raising=False)
    with pytest.raises(ReaderError):
        lvm.read(p)
    assert p.stat().st_size == 100  # the cut happened while the file was read


def test_refused_segment_is_parsed_and_scanned_in_bounded_reads(tmp_path, monkeypatch):
    """The rows of a segment go to pyarrow, and to the line scan that names a refused line, a
    block at a time: never the whole segment in one read (a segment can be most of the file)."""
    rows = [f"{k / 1000:.6f}\t{k}\t{-k}" for k in range(20_000)]  # ≈ 400 kB
    rows[19_000] = "19.000000\tQ\t1"
    seg2 = ("Channels\t2\t\nSamples\t1\t1\t\nY_Unit_Label\tg\tg\t\nX0\t20.0\t20.0\t\n"
            "Delta_X\t0.001000\t0.001000\t\n***End_of_Header***\nX_Value\trail\tsleeper\tComment\n"
            "20.000000\t0\t0\n")
    p = tmp_path / "big.lvm"
    p.write_text(_lvm(rows, extra_seg=seg2))
    monkeypatch.setattr(text_block, "BLOCK_SIZE", 1 << 16)  # pyarrow blocks of 64 KiB
    sizes: list[int] = []
    for module in (text, text_block):
        monkeypatch.setattr(module, "open", functools.partial(_WatchedFile, sizes.append),
                            raising=False)
    with pytest.raises(ReaderError, match="non-numeric value 'Q'") as err:
        lvm.read(p)
    assert err.value.line == 19 + 19_001  # 19 header lines, row 19000
    assert max(sizes) <= 1 << 16


@pytest.mark.parametrize(("segment", "line"), [
    (0, 15),  # 12 file-header lines, then Channels, Samples, Y_Unit_Label
    (1, 24),  # 19 header lines, 2 rows, then segment 2's Channels, Samples, Y_Unit_Label
])
def test_undecodable_segment_header_byte_is_reported_at_its_line(tmp_path, segment, line):
    body = _lvm(["0\t1\t2", "0.001\t1\t2"]).encode()
    body += body[body.index(b"Channels"):]  # a second segment, same header and rows
    at = [i for i in range(len(body)) if body.startswith(b"Y_Unit_Label\tg", i)][segment]
    p = tmp_path / "bad_byte.lvm"
    p.write_bytes(body[:at] + b"Y_Unit_Label\t\xff" + body[at + 14:])
    with pytest.raises(ReaderError, match="cannot decode byte 0xff as ascii") as err:
        lvm.read(p, encoding="ascii")
    assert err.value.line == line


def test_segment_without_channels_tag_is_refused_naming_the_tag(tmp_path):
    """NI's LVM specification requires Channels in a segment header, before the per-channel
    tags; without it in segment 2 where the rows of segment 1 end cannot be told."""
    rows = [f"{k / 1000:.6f}\t{k}\t{-k}" for k in range(10)]
    body = _lvm(rows)
    body += body[body.index("Channels"):].replace("X0\t0.0\t0.0", "X0\t0.01\t0.01")
    p = tmp_path / "no_channels.lvm"
    p.write_text(body.replace("Channels\t2\t\n", ""))
    with pytest.raises(ReaderError, match="segment 2 has no Channels tag") as err:
        lvm.read(p)
    # 12 file-header lines; segment 1: 4 tags, marker, names, 10 rows; segment 2: 4 tags, marker
    assert err.value.line == 12 + 5 + 1 + 10 + 5
    p.write_text(body)  # with the tag: both segments read
    assert lvm.read(p).n_samples == 20
