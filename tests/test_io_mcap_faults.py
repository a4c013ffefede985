"""MCAP files with faults that must never shorten or distort the data silently: messages that
do not decode, device clocks far off, damaged chunks. Files are written with ``mcap.writer``
from samples drawn here; the expectations are those samples, placed by their device time."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer

from dropkit.errors import ReaderError
from dropkit.io import mcap as reader

FS = 10_000.0
NS = 1_000_000_000
T0_NS = 1_772_323_200_000_000_000  # 2026-03-01T00:00:00Z
BLOCK = 500  # samples per message: 50 ms at 10 kHz
TOPICS = ("/accel/rail", "/accel/sleeper", "/accel/ballast")


def _signals(n: int = 20_000) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(12)
    return {t: rng.standard_normal(n) for t in TOPICS}


def _message(x: np.ndarray, k: int, t0_ns: int) -> bytes:
    seg = x[k * BLOCK : (k + 1) * BLOCK]
    return json.dumps({"t0_ns": t0_ns + round(k * BLOCK * NS / FS), "sample_rate_hz": FS,
                       "unit": "m/s^2", "samples": seg.tolist()}).encode()


def _write(path: Path, signals: dict[str, np.ndarray], *, cut: dict[str, set[int]] | None = None,
           t0_ns: dict[tuple[str, int], int] | None = None, chunk_size: int = 64 << 10,
           compression: CompressionType = CompressionType.ZSTD) -> Path:
    """Blocks of every topic interleaved in time order, as a logger writes them. ``cut``:
    message numbers (0-based, per topic) written cut to half their bytes, like a logger that
    lost the start of its buffer (the chunk CRCs are those of the bytes written, so valid);
    ``t0_ns``: device time of a block, overriding the regular one."""
    cut, t0_ns = cut or {}, t0_ns or {}
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=chunk_size, compression=compression)
        w.start()
        sid = w.register_schema("acme.Block", "jsonschema", b"{}")
        cids = {t: w.register_channel(t, "json", sid) for t in signals}
        n_blocks = next(iter(signals.values())).size // BLOCK
        for k in range(n_blocks):
            for t, x in signals.items():
                data = _message(x, k, T0_NS)
                if (t, k) in t0_ns:
                    msg = json.loads(data)
                    msg["t0_ns"] = t0_ns[(t, k)]
                    data = json.dumps(msg).encode()
                if k in cut.get(t, ()):
                    data = data[: len(data) // 2]
                log = T0_NS + (k + 1) * round(BLOCK * NS / FS)
                w.add_message(cids[t], log_time=log, data=data, publish_time=log)
        w.finish()
    return path


def _read(path: Path, **hints):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rec = reader.read(path, **hints)
    return rec, [str(w.message) for w in caught if issubclass(w.category,
                                                              reader.McapSalvageWarning)]


# -- messages that do not decode -------------------------------------------------------------
def test_cut_first_message_skips_the_message_not_the_topic(tmp_path):
    """The sleeper's first message is cut (JSON ends mid-array). Its 500 samples are lost,
    nothing else: the other topics lose only the 500 samples before the sleeper's first
    readable block to the intersection alignment, so 19 500 of 20 000 samples remain, every
    value in place. (Before, the topic was skipped, re-created by its next message and its
    later chunks filtered out: 2 000 samples and no flag.)"""
    x = _signals()
    path = _write(tmp_path / "cut_first.mcap", x, cut={"/accel/sleeper": {0}})
    rec, notes = _read(path)
    assert rec.n_samples == 20_000 - BLOCK
    for t in TOPICS:
        np.testing.assert_array_equal(rec.data[rec.names.index(t)], x[t][BLOCK:])
    assert "undecodable_messages" in rec.flags
    bad = rec.meta["undecodable_messages"]
    assert list(bad) == ["/accel/sleeper"] and bad["/accel/sleeper"]["count"] == 1
    assert bad["/accel/sleeper"]["messages"] == [1]
    assert "JSONDecodeError" in bad["/accel/sleeper"]["first_reason"]
    assert rec.meta["alignment"]["channels"]["/accel/rail"]["trimmed_leading"] == BLOCK
    assert "skipped_topics" not in rec.meta
    assert any("/accel/sleeper" in n and "do not decode" in n for n in notes)
    with pytest.raises(ReaderError, match="strict.*/accel/sleeper"):
        reader.read(path, strict=True)


def test_cut_message_inside_the_record_is_a_flagged_gap(tmp_path):
    """Message 10 of the ballast (samples 5 000–5 499) is cut: NaN exactly there, flagged
    both as a gap and as an undecodable message; everything else is the samples written."""
    x = _signals()
    path = _write(tmp_path / "cut_mid.mcap", x, cut={"/accel/ballast": {10}})
    rec, _ = _read(path)
    assert rec.n_samples == 20_000
    expect = x["/accel/ballast"].copy()
    expect[10 * BLOCK : 11 * BLOCK] = np.nan
    np.testing.assert_array_equal(rec.data[rec.names.index("/accel/ballast")], expect)
    np.testing.assert_array_equal(rec.data[rec.names.index("/accel/rail")], x["/accel/rail"])
    assert {"gaps", "undecodable_messages"} <= set(rec.flags)
    assert rec.meta["undecodable_messages"]["/accel/ballast"]["messages"] == [11]
    assert rec.meta["gaps"]["total_missing_samples"] == BLOCK


def test_topic_whose_messages_never_decode_is_dropped_whole(tmp_path):
    """Every rail message is cut: the topic is skipped once, consistently (no message of it
    comes back later), said in ``skipped_topics``, and the other two keep all their samples."""
    x = _signals(8000)
    path = _write(tmp_path / "all_cut.mcap", x, cut={"/accel/rail": set(range(16))})
    rec, _ = _read(path)
    assert rec.names == ("/accel/sleeper", "/accel/ballast")
    assert rec.n_samples == 8000
    np.testing.assert_array_equal(rec.data, np.stack([x["/accel/sleeper"],
                                                      x["/accel/ballast"]]))
    (skip,) = rec.meta["skipped_topics"]
    assert skip["topic"] == "/accel/rail" and "does not decode" in skip["reason"]
