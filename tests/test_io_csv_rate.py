"""The sample rate of a time column: a least-squares fit over the whole column, snapped to the
simplest rational multiple of the column's printed resolution when that lies within the fit's
error bound (rounding of the printed times carried through the fit, plus 3 standard errors).

Expected values are closed forms: a step of 0.1 ms is exactly 10 kHz; a step of 1/3 ms printed
with 4 decimals is exactly 3 kHz. A rate that is no such rational keeps the fit's value.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import dropkit
from dropkit.io import _text_block as text_block


def _write(path: Path, times: list[str], unit: str = "ms") -> Path:
    rows = "".join(f"{t};{np.sin(k):.4f}\n" for k, t in enumerate(times))
    path.write_text(f"time [{unit}];rail [g]\n{rows}", encoding="utf-8")
    return path


@pytest.mark.parametrize("n", [1000, 12345, 20000, 50000])
def test_ms_column_of_any_length_gives_exactly_ten_kilohertz(tmp_path: Path, n: int) -> None:
    """0.0, 0.1, 0.2 … ms: (n − 1)/(t_last − t_first) gave 9999.999999999998 Hz for 12345 and
    20000 rows, 10000.000000000002 Hz for 50000 (float ms → s)."""
    rec = dropkit.read(_write(tmp_path / "d.csv", [f"{k * 0.1:.1f}" for k in range(n)]))
    assert rec.fs_hz == 10000.0


@pytest.mark.parametrize("n", [3002, 10001])
def test_rounded_third_of_a_millisecond_gives_exactly_three_kilohertz(tmp_path: Path,
                                                                      n: int) -> None:
    """1/3 ms printed with 4 decimals (0.3333, 0.6667, …): the last time is off by up to
    0.5e-4 ms, so the span gave 3000 · (1 ± 5e-8) Hz; the fit snaps to 1/3 ms · 1e-4 ms."""
    rec = dropkit.read(_write(tmp_path / "d.csv", [f"{k / 3:.4f}" for k in range(n)]))
    assert rec.fs_hz == 3000.0


def test_a_rate_off_the_nominal_is_not_snapped_to_it(tmp_path: Path) -> None:
    """A logger running 37 ppm fast (10000.37 Hz), times printed in s with 9 decimals (1 ns):
    the fit's error bound over 20000 rows is ≈ 0.5 ns · 1.5 / 20000 = 4e-14 s on a 1e-4 s
    step (4e-10 relative), far below the 37 ppm, so the rate stays 10000.37 Hz within 1e-8."""
    fs = 10000.37
    rec = dropkit.read(_write(tmp_path / "d.csv", [f"{k / fs:.9f}" for k in range(20000)], "s"))
    assert rec.fs_hz == pytest.approx(fs, rel=1e-8)


def test_jittered_times_fit_the_whole_column(tmp_path: Path) -> None:
    """Sample times with ±2 % uniform jitter (σ = 0.02/√3 of a step): the endpoint estimate's
    error is ≈ σ·√2 / span; the slope's is σ·√(12/n³) — with n = 5000, 3e-7 of 10 kHz. The fit
    is within 5 of its standard errors of the truth (no snap: no rational within its bound)."""
    rng = np.random.default_rng(4)
    n, step = 5000, 1e-4
    t = np.arange(n) * step + rng.uniform(-0.02, 0.02, n) * step
    rec = dropkit.read(_write(tmp_path / "d.csv", [f"{v:.10f}" for v in t], "s"))
    sigma_slope = 0.02 / np.sqrt(3) * step * np.sqrt(12 / n**3)
    assert abs(1 / rec.fs_hz - step) < 5 * sigma_slope


def test_snap_needs_the_rational_within_the_error() -> None:
    """:func:`text_block.snapped_rate_hz` directly: 0.1 ms ± 1e-15 s snaps; a step 1e-12 s off
    0.1 ms with an error of 1e-15 s does not (p/d = 1000/1 in units of 1e-7 s is 1e-5 away)."""
    from fractions import Fraction

    res = Fraction(1, 10**7)
    assert text_block.snapped_rate_hz(1e-4 * (1 + 2e-16), 1e-15, res) == 10000.0
    assert text_block.snapped_rate_hz(1e-4 + 1e-12, 1e-15, res) == 1 / (1e-4 + 1e-12)
    assert text_block.snapped_rate_hz(1e-4 + 1e-12, 1e-15, None) == 1 / (1e-4 + 1e-12)
