"""Writes the committed CSV test files (run: ``python make_csv.py``; deterministic).

- ``dewesoft_gbk.csv``: a DEWESoft-style export from a Chinese Windows PC: GBK, ``;`` delimiter,
  decimal comma, CRLF, metadata lines (``采样频率;10000``, ``开始时间;…``), names row
  ``时间;钢轨加速度;轨枕加速度;道床加速度``, units row ``s;g;g;m/s^2``, 200 rows written by pandas
  ``to_csv``. Content: row k has time k/10000 s, rail 2·sin(2π·1000·k/fs) g, sleeper 0.5 g
  constant, ballast −k/100 m/s².
- ``broken_time_backwards.csv``: a time column where row 150 (line 152) repeats an earlier time.
- ``broken_non_numeric.csv``: ``OVER`` (a DAQ overload marker) in row 120 (line 122) of ``rail``.
- ``header_only.csv``: metadata, names and units, no data rows.
- ``binary.csv``: 4096 random bytes (numpy seed 0), misnamed ``.csv``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).parent
FS = 10_000.0


def dewesoft_gbk() -> bytes:
    k = np.arange(200)
    df = pd.DataFrame({
        "时间": k / FS,
        "钢轨加速度": 2.0 * np.sin(2 * math.pi * 1000.0 * k / FS),
        "轨枕加速度": np.full(200, 0.5),
        "道床加速度": -k / 100.0,
    })
    head = ("DEWESoft X3 数据导出\r\n采样频率;10000\r\n开始时间;2026-03-01T09:30:00+08:00\r\n"
            "操作员;张工\r\n\r\n")
    body = df.to_csv(sep=";", decimal=",", index=False, lineterminator="\r\n")
    names, rows = body.split("\r\n", 1)
    return (head + names + "\r\n" + "s;g;g;m/s^2\r\n" + rows).encode("gbk")


def _plain(rows: list[str]) -> bytes:
    return ("time,rail,sleeper\n" + "\n".join(rows) + "\n").encode("ascii")


def broken_time_backwards() -> bytes:
    rows = [f"{k / 1000},{k % 3},{k % 5}" for k in range(300)]
    rows[150] = f"{100 / 1000},0,0"
    return _plain(rows)


def broken_non_numeric() -> bytes:
    rows = [f"{k / 1000},{k % 3},{k % 5}" for k in range(300)]
    rows[120] = f"{120 / 1000},OVER,0"
    return _plain(rows)


if __name__ == "__main__":
    (HERE / "dewesoft_gbk.csv").write_bytes(dewesoft_gbk())
    (HERE / "broken_time_backwards.csv").write_bytes(broken_time_backwards())
    (HERE / "broken_non_numeric.csv").write_bytes(broken_non_numeric())
    (HERE / "header_only.csv").write_bytes(b"Sample rate;10000\r\ntime;rail\r\ns;g\r\n")
    (HERE / "binary.csv").write_bytes(np.random.default_rng(0).bytes(4096))
