"""Clipping detection against signals whose clipped samples are known by construction."""

from __future__ import annotations

import numpy as np
import pytest

from dropkit.ingest import prepare_recording
from dropkit.io._clipping import RANGE_REL_TOL, detect_clipping
from dropkit.recording import Channel, Recording
from dropkit.units import STANDARD_GRAVITY_M_S2

FS_HZ = 10_000.0
RANGE = 100.0 * STANDARD_GRAVITY_M_S2  # a ±100 g sleeper accelerometer, m/s²


def _sine(amplitude: float, *, f_hz: float = 50.0, n: int = 10_000) -> np.ndarray:
    return amplitude * np.sin(2 * np.pi * f_hz * np.arange(n) / FS_HZ + 0.1)


def test_clipped_sine_at_sensor_range():
    """A 1.5×-range sine cut at ±range: the clipped samples are those of the uncut sine beyond
    the detection threshold (exact), and their share matches the closed form
    1 − (2/π)·arcsin(threshold/amplitude) (to a few samples per half period)."""
    raw = _sine(1.5 * RANGE)
    x = np.clip(raw, -RANGE, RANGE)
    res = detect_clipping(x, sensor_range=RANGE)
    threshold = RANGE * (1 - RANGE_REL_TOL)
    assert res.clipped and res.method == "range"
    assert res.n_clipped == int(np.sum(np.abs(raw) >= threshold))
    share = 1 - 2 / np.pi * np.arcsin(threshold / (1.5 * RANGE))
    n_half_periods = 2 * 50.0 * len(x) / FS_HZ
    assert abs(res.n_clipped - share * len(x)) <= 2 * n_half_periods


def test_flat_tops_without_range():
    """Range unknown: the samples held at the file's max/min are found as flat tops."""
    raw = _sine(1.5 * RANGE)
    x = np.clip(raw, -RANGE, RANGE)
    res = detect_clipping(x, sensor_range=None)
    assert res.clipped and res.method == "flat-top"
    assert res.n_clipped == int(np.sum(np.abs(raw) >= RANGE))


def test_asymmetric_flat_top_counts_one_side():
    raw = _sine(1.0)
    x = np.minimum(raw, 0.8)
    res = detect_clipping(x, sensor_range=None)
    assert res.n_clipped == int(np.sum(raw >= 0.8))


@pytest.mark.parametrize(
    "x",
    [
        _sine(0.5 * RANGE),  # well inside the range
        np.random.default_rng(0).normal(scale=RANGE / 10, size=10_000),
        np.full(1000, 3.0),  # a dead channel
        np.zeros(0),
        np.where(np.arange(10_000) % 2000 < 30, _sine(500.0, f_hz=200.0).clip(0), 0.0),  # one-sided
    ],
    ids=["sine", "noise", "constant", "empty", "one-sided"],
)
def test_not_clipped(x):
    for rng in (RANGE, None):
        res = detect_clipping(x, sensor_range=rng)
        assert not res.clipped and res.n_clipped == 0


def test_single_sample_at_range_is_not_a_run():
    x = _sine(0.5 * RANGE)
    x[500] = RANGE
    assert not detect_clipping(x, sensor_range=RANGE).clipped


def test_nans_are_ignored():
    raw = _sine(1.5 * RANGE)
    x = np.clip(raw, -RANGE, RANGE)
    expected = detect_clipping(x, sensor_range=RANGE).n_clipped
    x[::997] = np.nan
    got = detect_clipping(x, sensor_range=RANGE).n_clipped
    assert 0 < expected - got <= 20  # ≤ 11 NaNs, each removing at most one sample from a run


def test_prepare_applies_manifest_ranges_by_name_and_position():
    """sensor_range_g in g → m/s² (× 9.80665); channel names win, positions also match."""
    rail = np.clip(_sine(1200 * STANDARD_GRAVITY_M_S2), -1000 * STANDARD_GRAVITY_M_S2,
                   1000 * STANDARD_GRAVITY_M_S2)
    rec = Recording(
        np.vstack([rail, _sine(50 * STANDARD_GRAVITY_M_S2)]), FS_HZ,
        (Channel("ch1", "other"), Channel("ch2", "sleeper")),
    )
    out = prepare_recording(
        rec, rec_id="x", section="s", drop=1, source="f", sha256="0" * 64, reader="t",
        channel_map={"ch1": "rail"}, sensor_range_g={"ch1": 1000, "sleeper": 100},
    )
    ch1, ch2 = out.channels
    assert ch1.position == "rail" and ch1.clipped and "clipped" in ch1.flags
    assert ch1.sensor_range == pytest.approx(9806.65)
    assert ch2.sensor_range == pytest.approx(980.665) and not ch2.clipped
    assert "clipped" in out.flags
    assert rec.channels[0].position == "other"  # input not mutated
    assert np.shares_memory(out.data, rec.data)


def test_prepare_warns_about_unknown_channel_keys():
    rec = Recording(np.zeros((1, 10)), FS_HZ, (Channel("ch1", "rail"),))
    out = prepare_recording(
        rec, rec_id="x", section="s", drop=1, source="f.csv", sha256="0" * 64, reader="t",
        channel_map={"CH1": "rail"}, sensor_range_g={"rail": 1000, "ch9": 5},
    )
    assert out.meta["warnings"] == ["f.csv: no channel named 'CH1', 'ch9' (channels: ch1)"]
