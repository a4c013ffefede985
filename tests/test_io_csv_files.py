"""The committed CSV files of tests/data/csv (made by make_csv.py, whose docstring states their
content — the truths checked here)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dropkit.errors import ReaderError
from dropkit.io import csv
from dropkit.units import STANDARD_GRAVITY_M_S2 as G


@pytest.fixture()
def csv_dir(data_dir):
    return data_dir / "csv"


def test_dewesoft_gbk(csv_dir):
    path = csv_dir / "dewesoft_gbk.csv"
    assert csv.sniff(path)
    rec = csv.read(path)
    assert rec.meta["encoding"] == "gb18030" and rec.meta["decimal"] == ","
    assert rec.positions == ("rail", "sleeper", "ballast")
    assert rec.meta["header"]["操作员"] == "张工"
    assert rec.meta["header_notes"] == ["DEWESoft X3 数据导出"]
    assert rec.t0.isoformat() == "2026-03-01T01:30:00+00:00"  # 09:30 at UTC+8
    assert rec.fs_hz == pytest.approx(10_000.0)  # time column and 采样频率 agree
    k = np.arange(200)
    np.testing.assert_allclose(rec.signal("rail"), 2 * np.sin(2 * math.pi * 0.1 * k) * G,
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(rec.signal("sleeper"), 0.5 * G)
    np.testing.assert_allclose(rec.signal("ballast"), -k / 100.0)  # already m/s²
    assert [c.unit_in for c in rec.channels] == ["g", "g", "m/s^2"]


@pytest.mark.parametrize(("name", "line", "words"), [
    ("broken_time_backwards.csv", 152, "time goes backwards"),
    ("broken_non_numeric.csv", 122, "non-numeric value 'OVER' in column 'rail'"),
    ("header_only.csv", 3, "no data rows (header only)"),
    ("binary.csv", 1, "binary data"),
])
def test_broken_files(csv_dir, name, line, words):
    path = csv_dir / name
    with pytest.raises(ReaderError) as err:
        csv.read(path)
    assert err.value.line == line and words in str(err.value)
    assert str(err.value).startswith(f"{path}:{line}: ")
