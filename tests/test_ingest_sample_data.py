"""The synthetic sample campaign: its signals have the properties sample_data/README.md states."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import welch

SAMPLE_DIR = Path(__file__).parents[1] / "sample_data"


def _generate_module():
    spec = importlib.util.spec_from_file_location("sample_generate", SAMPLE_DIR / "generate.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


gen = _generate_module()


def _band_db(x: np.ndarray, fs_hz: float, lo_hz: float, hi_hz: float) -> float:
    f, p = welch(x - x.mean(), fs=fs_hz, nperseg=4096)
    band = (f >= lo_hz) & (f < hi_hz)
    return 10 * np.log10(np.sum(p[band]) * (f[1] - f[0]))


@pytest.mark.parametrize("position", ["rail", "sleeper", "ballast"])
def test_mat_moves_energy_below_40_hz(position):
    """Hou et al. §3.3: with the mat, less energy in 40–125 Hz, more below 40 Hz.
    Required margin 3 dB (the paper's effects are 5–17 dB), averaged over the five drops."""
    rng = np.random.default_rng(5)
    diffs = {"low": [], "mid": []}
    for drop in range(1, 6):
        nomat = gen.synthetic_drop(mat=False, drop=drop, rng=rng)
        mat = gen.synthetic_drop(mat=True, drop=drop, rng=rng)
        for key, (lo, hi) in {"low": (5.0, 40.0), "mid": (40.0, 125.0)}.items():
            diffs[key].append(_band_db(mat.signal(position), mat.fs_hz, lo, hi)
                              - _band_db(nomat.signal(position), nomat.fs_hz, lo, hi))
    assert np.mean(diffs["low"]) > 3.0
    assert np.mean(diffs["mid"]) < -3.0


def test_drop_layout_and_artefacts():
    """1 s at 10 kHz, first impact after the 0.1 s pre-trigger, DC offset and 50 Hz hum present."""
    rec = gen.synthetic_drop(mat=False, drop=1, rng=np.random.default_rng(1))
    assert rec.fs_hz == 10_000.0 and rec.n_samples == 10_000
    assert rec.positions == ("rail", "sleeper", "ballast")
    rail = rec.signal("rail")
    pre = rail[: int(0.1 * rec.fs_hz) - 5]
    onset = int(np.argmax(np.abs(rail) > 10 * pre.std()))
    assert 0.1 <= onset / rec.fs_hz < 0.102
    assert pre.mean() == pytest.approx(gen._DC[0], abs=0.3)  # DC offset, noise σ/√n ≈ 0.06
    # the 50 Hz hum dominates the pre-trigger spectrum below 1 kHz (white noise elsewhere)
    f, p = welch(pre - pre.mean(), fs=rec.fs_hz, nperseg=len(pre))
    assert abs(f[np.argmax(p[f < 1000])] - 50.0) <= rec.fs_hz / len(pre)
    first_peak = np.abs(rail[onset: onset + 100]).max()
    assert 1000.0 < first_peak < 5000.0  # paper Table 2: 2960 m/s² (order of magnitude)
