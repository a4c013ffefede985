"""dropkit.io._mcap_timeline: block storage, grid placement, alignment (closed-form cases)."""

from __future__ import annotations

import numpy as np
import pytest

from dropkit.io import _mcap_timeline as tl
from dropkit.io.mcap_export import write_batched_mcap
from dropkit.recording import Channel, Recording


def test_block_store_rolls_over_slabs(monkeypatch):
    """Blocks of random length across many tiny slabs come back unchanged, in order."""
    monkeypatch.setattr(tl.BlockStore, "SLAB_BYTES_MIN", 256)
    monkeypatch.setattr(tl.BlockStore, "SLAB_BYTES_MAX", 1024)
    rng = np.random.default_rng(0)
    blocks = [rng.standard_normal((int(rng.integers(1, 300)), 2)) for _ in range(200)]
    store = tl.BlockStore()
    for b in blocks:
        store.append(b)
    assert len(store) == 200
    assert store.lengths().tolist() == [b.shape[0] for b in blocks]
    for a, b in zip(store, blocks, strict=True):
        np.testing.assert_array_equal(a, b)


def test_reader_across_slabs(monkeypatch, tmp_path):
    """Whole reader with 4 KiB slabs (512 float64 samples): the 20 000 samples per channel
    span ~40 slabs and must come back bit-identical."""
    from dropkit.io import mcap as reader

    monkeypatch.setattr(tl.BlockStore, "SLAB_BYTES_MIN", 4096)
    monkeypatch.setattr(tl.BlockStore, "SLAB_BYTES_MAX", 4096)
    rec = Recording(np.random.default_rng(1).standard_normal((2, 20_000)), 10_000.0,
                    (Channel("a", "rail"), Channel("b", "sleeper")))
    p = write_batched_mcap(rec, tmp_path / "x.mcap", block_size=300)
    np.testing.assert_array_equal(reader.read(p).data, rec.data)


def test_build_track_sorts_and_finds_gaps():
    """Blocks of 100 at t0 = 0, 10, 30 ms (fs 10 kHz), given out of order: the block at 30 ms
    starts at sample 300 and the previous ends at 200 → one 100-sample gap at 200."""
    blocks = [np.full(100, 2.0), np.full(100, 0.0), np.full(100, 3.0)]
    t0 = np.array([10_000_000, 0, 30_000_000], dtype=np.int64)
    tr = tl.build_track("/x", t0, blocks, 10_000.0, 1)
    assert tr.starts.tolist() == [0, 100, 300]
    assert tr.gaps == [(200, 100)] and tr.n_samples == 400 and tr.t0_ns == 0
    out = np.empty((1, 400))
    tl.fill(out, [(0, tr, 0, 2.0)])
    expect = np.r_[np.zeros(100), np.full(100, 4.0), np.full(100, np.nan), np.full(100, 6.0)]
    np.testing.assert_array_equal(out[0], expect)


def test_t0_rounding_residual_reported():
    """t0 off the grid by 30 µs = 0.3 sample at 10 kHz: placed on the nearest sample, the
    residual (0.3) reported."""
    blocks = [np.zeros(100), np.zeros(100)]
    t0 = np.array([0, 10_030_000], dtype=np.int64)
    tr = tl.build_track("/x", t0, blocks, 10_000.0, 1)
    assert tr.starts.tolist() == [0, 100]
    assert tr.max_residual == pytest.approx(0.3, abs=1e-9)


def test_align_intersection_and_union():
    """Track A: 1000 samples from t = 0; B: 1000 samples from 250 µs = 2.5 samples later,
    placed at round(2.5) = 2 (round half to even) with +0.5 sample residual reported.
    Intersection = [2, 1000) → 998 samples from 200 µs; union = [0, 1002)."""
    a = tl.Track("/a", 10_000.0, 0, 1000, 1, np.array([0]), [np.zeros(1000)])
    b = tl.Track("/b", 10_000.0, 250_000, 1000, 1, np.array([0]), [np.zeros(1000)])
    inter = tl.align([a, b], 10_000.0, mode="intersection")
    assert (inter.n_out, inter.offsets, inter.t0_ns) == (998, (-2, 0), 200_000)
    assert inter.phase_residual == (0.0, 0.5)
    union = tl.align([a, b], 10_000.0, mode="union")
    assert (union.n_out, union.offsets, union.t0_ns) == (1002, (0, 2), 0)


def test_estimate_fs_with_gap_and_jitter():
    """Stamps every 100 µs with ±10 µs jitter and 50 samples missing: the LS slope gives
    10 kHz to well under 1e-4 (jitter/span ≈ 1e-5/0.1 s · 1/√N)."""
    rng = np.random.default_rng(2)
    idx = np.r_[np.arange(500), np.arange(550, 1000)]
    t = idx * 100_000 + rng.integers(-10_000, 10_000, idx.size)
    assert tl.estimate_fs(t.astype(np.int64)) == pytest.approx(10_000.0, rel=1e-4)
