"""write_dewesoft_csv → csv.read round trip: the truth is the Recording that was written."""

from __future__ import annotations

import codecs
from datetime import UTC, datetime

import numpy as np
import pytest

from dropkit.errors import DropkitError
from dropkit.io import csv
from dropkit.io._csv_export import write_dewesoft_csv
from dropkit.recording import Channel, Recording
from dropkit.units import STANDARD_GRAVITY_M_S2 as G


def _rec(n=3000, fs=10_000.0) -> Recording:
    rng = np.random.default_rng(7)
    data = rng.standard_normal((4, n)) * np.array([[500.0], [50.0], [5.0], [1e4]])
    data[0, n // 2] = np.nan
    chans = (Channel("rail_acc", "rail"), Channel("sleeper_acc", "sleeper"),
             Channel("ballast_acc", "ballast"), Channel("wheel_force", "wheel", "force", "N"))
    return Recording(data, fs, chans, t0=datetime(2026, 3, 1, 10, 0, tzinfo=UTC))


@pytest.mark.parametrize(("kw", "enc_seen"), [
    ({}, "utf-8"),
    ({"delimiter": ",", "decimal": ".", "newline": "\n"}, "utf-8"),
    ({"encoding": "utf-16", "delimiter": "\t"}, "utf-16-le-bom"),
    ({"encoding": "utf-32"}, "utf-32-le-bom"),  # its BOM once, not again at each chunk
    ({"encoding": "UTF-8-SIG"}, "utf-8-bom"),
    ({"encoding": "gbk"}, "utf-8"),  # ASCII-only content: GBK bytes are valid UTF-8
])
def test_round_trip(tmp_path, kw, enc_seen):
    rec = _rec()
    path = write_dewesoft_csv(rec, tmp_path / "d.csv", **kw)
    assert csv.sniff(path)
    back = csv.read(path)
    assert back.meta["encoding"] == enc_seen
    assert back.names == rec.names and back.positions == rec.positions
    assert back.fs_hz == pytest.approx(rec.fs_hz, rel=1e-9)
    assert back.t0 == rec.t0
    assert back.channel("rail_acc").unit_in == "g"
    assert back.channel("wheel_force", quantity=None).unit_in == "N"  # force stays in its SI unit
    # shortest-repr decimals round trip float64 exactly; /g then ×g costs ≤ 2 ulp
    np.testing.assert_allclose(back.data, rec.data, rtol=4e-16, equal_nan=True)
    assert back.meta["nan_counts"] == {"rail_acc": 1}  # the NaN written as 'nan' reads as NaN


def test_no_time_column_and_decimals(tmp_path):
    rec = _rec(n=500)
    path = write_dewesoft_csv(rec, tmp_path / "d.txt", time_column=False, decimals=3,
                              units={"rail_acc": "m/s^2", "sleeper_acc": "g", "ballast_acc": "g"},
                              extra_header={"Operator": "dropkit test"})
    back = csv.read(path)
    assert back.meta["fs_source"] == "header 'Sample rate'"
    assert back.meta["header"]["Operator"] == "dropkit test"
    # 3 decimals in the written unit: error ≤ 0.0005 unit (m/s² for rail, g for sleeper)
    np.testing.assert_allclose(back.signal("rail"), rec.signal("rail"), atol=5e-4 + 1e-12)
    np.testing.assert_allclose(back.signal("sleeper"), rec.signal("sleeper"), atol=5e-4 * G)


def test_bad_arguments(tmp_path):
    with pytest.raises(DropkitError, match="equals the delimiter"):
        write_dewesoft_csv(_rec(10), tmp_path / "x.csv", delimiter=",", decimal=",")
    with pytest.raises(DropkitError, match="cannot write it in"):
        write_dewesoft_csv(_rec(10), tmp_path / "x.csv", units={"wheel_force": "g"})
    with pytest.raises(DropkitError, match="unknown encoding 'utf8-sig'"):
        write_dewesoft_csv(_rec(10), tmp_path / "x.csv", encoding="utf8-sig")


def test_codec_with_a_bom_of_its_own_is_refused(tmp_path):
    """A codec that starts its output with a mark that is no Unicode BOM cannot be written once
    and dropped per chunk: refused, not written with marks inside the text."""
    def encode(s, errors="strict"):
        return b"\x00M" + s.encode("ascii", errors), len(s)

    def decode(b, errors="strict"):
        return bytes(b).removeprefix(b"\x00M").decode("ascii", errors), len(b)

    def search(name):
        return codecs.CodecInfo(encode, decode, name="marked") if name == "marked" else None

    codecs.register(search)
    try:
        with pytest.raises(DropkitError, match="cannot write 'marked'"):
            write_dewesoft_csv(_rec(10), tmp_path / "x.csv", encoding="marked")
    finally:
        codecs.unregister(search)
