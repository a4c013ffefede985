"""Recordings of one section at one rate: files with an ``ms`` time column of different lengths
ingest at the same rate and analyse together; rates within :data:`RATE_RTOL` count as one; a
real mismatch is an error that lists the rates, the recordings and the fix."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dropkit.dsp import analyze_recordings
from dropkit.dsp._campaign import RATE_RTOL
from dropkit.errors import AnalysisError
from dropkit.recording import Channel, Recording
from dropkit.store import Store

FS_HZ = 10_000.0


def _burst(n: int, fs_hz: float = FS_HZ, seed: int = 0) -> np.ndarray:
    """A decaying 80 Hz + 900 Hz burst at 0.1 s over white noise, m/s²."""
    t = np.arange(n) / fs_hz
    tau = np.clip(t - 0.1, 0.0, None)
    burst = np.where(t >= 0.1, np.exp(-tau / 0.05) * (2000 * np.sin(2 * np.pi * 80 * tau)
                                                     + 800 * np.sin(2 * np.pi * 900 * tau)), 0.0)
    return burst + np.random.default_rng(seed).normal(0.0, 0.05, n)


def _rec(fs_hz: float, rid: str, seed: int) -> Recording:
    return Recording(data=_burst(13_000, fs_hz, seed)[None, :], fs_hz=fs_hz,
                     channels=(Channel("rail", "rail"),), meta={"id": rid, "section": "mit"})


def test_ms_time_columns_of_different_lengths_analyse_together(tmp_path: Path) -> None:
    """12345 and 20000 rows of 0.1 ms steps gave 9999.999999999998 and 10000.0 Hz, and the
    section was refused; both are now exactly 10 kHz (the closed form of a 0.1 ms step)."""
    st = Store(tmp_path / "s")
    for drop, n in ((1, 12_345), (2, 20_000)):
        x = _burst(n, seed=drop)
        p = tmp_path / f"mit_drop{drop}.csv"
        p.write_text("time [ms];rail [m/s^2]\n" + "".join(
            f"{k * 0.1:.1f};{v:.6f}\n" for k, v in enumerate(x)), encoding="utf-8")
        assert st.ingest(p, section="mit").status == "ingested"
    recs = [st.load(i.id) for i in st.recordings()]
    assert [r.fs_hz for r in recs] == [FS_HZ, FS_HZ]
    assert analyze_recordings(recs, section="mit").fs_hz == FS_HZ


def test_rates_within_the_tolerance_are_one_rate() -> None:
    """0.1 ppm apart (a tenth of RATE_RTOL): one section, at the first recording's rate."""
    recs = [_rec(FS_HZ, "a", 1), _rec(FS_HZ * (1 + RATE_RTOL / 10), "b", 2)]
    assert analyze_recordings(recs, section="mit").fs_hz == FS_HZ


def test_a_real_rate_mismatch_says_how_to_fix_it() -> None:
    recs = [_rec(FS_HZ, "a", 1), _rec(FS_HZ, "b", 2), _rec(2 * FS_HZ, "c", 3)]
    with pytest.raises(AnalysisError) as info:
        analyze_recordings(recs, section="mit")
    msg = str(info.value)
    assert "10000 Hz: a, b; 20000 Hz: c" in msg and "more than 1e-06 apart" in msg
    assert "fs_hz" in msg and "section of their own" in msg
