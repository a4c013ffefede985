"""Bad input: every case is a :class:`ReaderError` naming the file, the line and the token.

Line numbers are 1-based as an editor shows them; each expected number is counted from the text
the test writes (header lines + data row index).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from dropkit.errors import DropkitError, ReaderError
from dropkit.io import _text as text
from dropkit.io import _text_block as text_block
from dropkit.io import csv


def _rows(n: int, fs: float = 1000.0, start: int = 0) -> list[str]:
    return [f"{k / fs},{k % 7},{-k % 5}" for k in range(start, start + n)]


def _write(path, rows, header="time,rail,sleeper"):
    path.write_text(header + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


def _err(path, **hints) -> ReaderError:
    with pytest.raises(ReaderError) as info:
        csv.read(path, **hints)
    err = info.value
    assert isinstance(err, DropkitError)
    assert str(path) in str(err)  # the file is named
    return err


def test_empty_file(tmp_path):
    p = tmp_path / "empty.csv"
    p.write_bytes(b"")
    assert "empty file" in str(_err(p))
    p.write_text("\n \r\n\n")
    assert "empty file" in str(_err(p))


def test_header_only(tmp_path):
    p = tmp_path / "h.csv"
    p.write_text("Sample rate;10000\ntime;rail\ns;g\n")
    err = _err(p)
    assert "no data rows (header only)" in str(err) and err.line == 3


@pytest.mark.parametrize("row", [5, 3000])  # in the sniffed head, and far beyond it (pyarrow)
def test_non_numeric_value(tmp_path, row):
    rows = _rows(4000)
    rows[row] = rows[row].replace(f",{row % 7},", ",12.5x,")
    err = _err(_write(tmp_path / "x.csv", rows))
    assert err.line == row + 2  # names row is line 1, data row k is line k + 2
    assert "'12.5x'" in str(err) and "'rail'" in str(err)


def test_ragged_row(tmp_path):
    rows = _rows(3000)
    rows[2500] += ",7"
    err = _err(_write(tmp_path / "x.csv", rows))
    assert err.line == 2502 and "ragged row: 4 fields" in str(err)


def test_time_going_backwards(tmp_path):
    rows = _rows(3000)
    rows[2000], rows[2001] = rows[2001], rows[2000]  # t[2001] < t[2000] after the swap
    err = _err(_write(tmp_path / "x.csv", rows))
    assert "time goes backwards" in str(err) and err.line == 2003  # row 2001 → line 2003


def test_duplicated_timestamps(tmp_path):
    rows = _rows(3000)
    rows[1500] = rows[1499]
    err = _err(_write(tmp_path / "x.csv", rows))
    assert "duplicated timestamp" in str(err) and err.line == 1502


def test_non_uniform_sampling(tmp_path):
    """A dropped sample (row 1200 missing) doubles one step: 2 ms where the file steps 1 ms."""
    rows = _rows(3000)
    del rows[1200]
    err = _err(_write(tmp_path / "x.csv", rows))
    assert "non-uniform sampling" in str(err) and err.line == 1202  # new row 1200 → line 1202


def test_nan_time(tmp_path):
    rows = _rows(100)
    rows[40] = ",1,2"
    err = _err(_write(tmp_path / "x.csv", rows))
    assert "NaN time" in str(err) and err.line == 42


def test_random_binary(tmp_path):
    p = tmp_path / "noise.csv"
    p.write_bytes(np.random.default_rng(1).bytes(100_000))
    err = _err(p)
    assert "binary" in str(err)
    p.write_bytes(b"\x89MCAP0\r\n" + bytes(1000))
    assert "MCAP" in str(_err(p))


def test_extremely_long_line_is_refused_without_reading_it(tmp_path):
    """8 MiB without a newline: refused after at most 1 MiB (MAX_LINE_BYTES) of the line."""
    p = tmp_path / "long.csv"
    p.write_bytes(b"1," * (4 << 20))
    t0 = time.perf_counter()
    err = _err(p)
    assert "longer than" in str(err) and err.line == 1
    assert time.perf_counter() - t0 < 5  # generous: it reads ≤ 4 MiB, never the whole line


def test_long_line_inside_the_data(tmp_path):
    rows = _rows(2000)
    rows[1000] = "1," * (5 << 19)  # 5 MiB line: longer than two pyarrow blocks, always refused
    err = _err(_write(tmp_path / "x.csv", rows))
    assert "longer than" in str(err) and err.line == 1002


def test_row_of_two_blocks_is_named_though_its_fields_are_fine(tmp_path, monkeypatch):
    """pyarrow refuses a row as long as two of its blocks (it would span three); the error names
    that row, not the block's first line."""
    monkeypatch.setattr(text_block, "BLOCK_SIZE", 1 << 12)
    rows = _rows(2000)
    rows[1500] = "1.5," + "1" * ((2 << 12) - 6) + ",1"  # three numbers, 8192 characters
    err = _err(_write(tmp_path / "x.csv", rows))
    assert "line of 8192 bytes, longer than the limit of 4096 bytes" in str(err)
    assert err.line == 1502

def test_long_row_pyarrow_read_is_not_blamed_for_a_later_bad_row(tmp_path):
    """A 1.2 MB row (a number of 1.2 million digits: longer than MAX_LINE_BYTES, within a
    pyarrow block) is read; when a later row is refused, the error names that row."""
    rows = _rows(30_000)
    rows[20_000] = "20.0," + "0" * 1_200_000 + "5,1"
    p = _write(tmp_path / "x.csv", rows)
    assert csv.read(p, units="m/s^2").signal("rail")[20_000] == 5.0
    rows[25_000] = "25.0,oops,1"
    err = _err(_write(p, rows))
    assert "non-numeric value 'oops' in column 'rail'" in str(err) and err.line == 25_002


def test_unknown_unit_in_units_row(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("time;rail;sleeper\ns;g;furlong\n" + "".join(f"{k};1;2\n" for k in range(5)))
    err = _err(p, fs_hz=None)
    assert "'sleeper'" in str(err) and "furlong" in str(err) and err.line == 2


@pytest.mark.parametrize("enc", ["utf-16", "utf-8-sig", "gbk"])
def test_line_numbers_in_other_encodings_with_crlf_and_blank_lines(tmp_path, enc):
    """The error line counts every physical line: metadata (2), names (1), a blank line."""
    rows = _rows(3000)
    rows[2200] = "2.2,坏,0"
    rows.insert(100, "")  # a blank line inside the data: skipped, but counted
    text = "采样频率,1000\n通道,钢轨\n" + "time,钢轨,轨枕\n" + "\n".join(rows) + "\n"
    p = tmp_path / "x.csv"
    p.write_bytes(text.replace("\n", "\r\n").encode(enc))
    err = _err(p)
    # row 2200 sits after 3 header lines and the blank line: line 3 + 1 + 2201 = 2205
    assert err.line == 2205 and "non-numeric value '坏' in column '钢轨'" in str(err)


def test_garbage_row_inside_the_sniffed_head(tmp_path):
    """Found by fuzzing: a garbled first-column token within the first 64 KiB once raised a
    bare ValueError while the time column was being guessed."""
    rows = _rows(100)
    rows[20] = "0.02:1,3,4"
    err = _err(_write(tmp_path / "x.csv", rows))
    assert err.line == 22 and "'0.02:1'" in str(err)


@pytest.mark.parametrize("row_bytes", [(1 << 20) + 5, 40 << 20])
def test_long_first_data_row_names_its_length_and_the_limit(tmp_path, row_bytes):
    """A header, then a first data row longer than MAX_LINE_BYTES (1 MiB; 40 MiB: beyond the
    4 MiB head too): the error names the line, its length in bytes and the limit — not "no
    numeric data rows" — and Python memory stays a few head buffers (tracemalloc peak < 24 MiB,
    the row itself is never held)."""
    import tracemalloc

    p = tmp_path / "x.csv"
    row = b"0," + b"1" * (row_bytes - 2)
    p.write_bytes(b"# Sample rate: 1000\ntime,rail\n" + row + b"\n0.001,2\n")
    tracemalloc.start()
    try:
        err = _err(p)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert f"line of {row_bytes} bytes, longer than the limit of {text.MAX_LINE_BYTES}" in str(err)
    assert err.line == 3
    assert peak < 24 << 20


def test_long_data_row_names_its_length(tmp_path):
    rows = _rows(2000)
    rows[1000] = "1," * (5 << 19)  # 5 MiB: beyond two pyarrow blocks
    err = _err(_write(tmp_path / "x.csv", rows))
    assert f"line of {5 << 20} bytes, longer than the limit of {text_block.BLOCK_SIZE}" in str(err)
