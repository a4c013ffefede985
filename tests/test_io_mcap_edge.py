"""MCAP reader edge cases: time-unit recognition, raw-byte formats, units, rates, encodings,
unchunked and lz4 files. Files are written with mcap.writer from samples drawn here."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer

from dropkit.errors import ReaderError
from dropkit.io import _mcap_fields as mf
from dropkit.io import mcap as reader

FS = 10_000.0
T0_NS = 1_772_323_200_000_000_000  # 2026-03-01T00:00:00Z


def _write(path: Path, messages: dict[str, list[dict]], *, chunking: bool = True,
           compression: CompressionType = CompressionType.ZSTD, encoding: str = "json",
           metadata: dict[str, dict[str, str]] | None = None) -> Path:
    """JSON messages per topic; log_time is a constant 0 (the reader must not need it)."""
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=2048, compression=compression, use_chunking=chunking)
        w.start()
        for topic, msgs in messages.items():
            cid = w.register_channel(topic, encoding, 0, (metadata or {}).get(topic, {}))
            for m in msgs:
                data = m if isinstance(m, bytes) else json.dumps(m).encode()
                w.add_message(cid, log_time=0, data=data, publish_time=0)
        w.finish()
    return path


def _blocks(x: np.ndarray, *, t0, step, block: int = 250, **extra) -> list[dict]:
    return [{"t0": t0 + k * step, "sample_rate_hz": FS, "unit": "m/s^2",
             "samples": x[k * block : (k + 1) * block].tolist(), **extra}
            for k in range(x.size // block)]


def test_unsuffixed_t0_unit_from_time_steps(tmp_path):
    """``t0`` in ns since boot (5 ms … ): by magnitude alone it would be taken as seconds,
    making blocks 25 ms apart look 2.5e7 s apart; the step between blocks (25 ms = 250/fs)
    identifies ns."""
    x = np.random.default_rng(1).standard_normal(2000)
    p = _write(tmp_path / "boot.mcap", {"/accel/rail": _blocks(x, t0=5_000_000,
                                                                step=25_000_000)})
    rec = reader.read(p)
    np.testing.assert_array_equal(rec.data[0], x)
    assert rec.meta["t0_ns"] == 5_000_000 and rec.flags == ()
    assert rec.t0 is None and rec.meta["clock"].startswith("relative")  # not a UTC time


def test_t0_in_microseconds_and_iso_strings(tmp_path):
    x = np.random.default_rng(2).standard_normal(1000)
    us = _write(tmp_path / "us.mcap", {"/accel/rail": _blocks(x, t0=T0_NS // 1000,
                                                              step=25_000)})
    assert reader.read(us).meta["t0_ns"] == T0_NS
    iso = [{"timestamp": f"2026-03-01T00:00:00.{k * 25000:06d}Z", "fs": FS, "unit": "g",
            "data": x[k * 250 : (k + 1) * 250].tolist()} for k in range(4)]
    rec = reader.read(_write(tmp_path / "iso.mcap", {"/accel/sleeper": iso}))
    assert rec.meta["t0_ns"] == T0_NS
    np.testing.assert_allclose(rec.data[0], x * 9.80665, rtol=1e-15)


def test_magnitude_rule():
    """Thresholds between epoch s (1.7e9), ms (1.7e12), µs (1.7e15) and ns (1.7e18)."""
    assert mf.t0_scale_from_magnitude(1.7e9) == 10**9
    assert mf.t0_scale_from_magnitude(1.7e12) == 10**6
    assert mf.t0_scale_from_magnitude(1.7e15) == 10**3
    assert mf.t0_scale_from_magnitude(1.7e18) == 1
    assert mf.t0_scale_from_name("stamp_ms") == 10**6 and mf.t0_scale_from_name("t0") is None


def test_per_sample_json_values_fs_estimated(tmp_path):
    """One sample per message, ``timestamp`` in epoch ms (floats, 0.1 ms apart) and ``value``:
    the rate is estimated from the stamps (10 kHz to 1e-6; float ms carry ~2e-4 ms spacing
    error at 1.77e12, far below the 0.1 ms step)."""
    x = np.random.default_rng(3).standard_normal(500)
    t0_ms = T0_NS / 1e6
    msgs = [{"timestamp": t0_ms + i * 0.1, "value": float(v), "unit": "m/s^2"}
            for i, v in enumerate(x)]
    msgs[10], msgs[11] = msgs[11], msgs[10]
    rec = reader.read(_write(tmp_path / "ps.mcap", {"/accel/ballast": msgs}))
    assert rec.fs_hz == pytest.approx(FS, rel=1e-6)
    assert rec.meta["fs_source"]["/accel/ballast"] == "estimated from the stamps"
    np.testing.assert_array_equal(rec.data[0], x)


def test_raw_bytes_single_message_needs_dtype(tmp_path):
    """One message of 8000 bytes could be 2000 float32 or 1000 float64: refused without the
    dtype hint (no time step to tell), read with it."""
    x = np.random.default_rng(4).standard_normal(2000).astype("<f4")
    import base64

    msg = {"t0_ns": T0_NS, "sample_rate": FS, "unit": "g",
           "data": base64.b64encode(x.tobytes()).decode()}
    p = _write(tmp_path / "raw1.mcap", {"/accel/rail": [msg]})
    with pytest.raises(ReaderError, match="dtype"):
        reader.read(p)
    rec = reader.read(p, dtype="float32")
    np.testing.assert_allclose(rec.data[0], x.astype(np.float64) * 9.80665, rtol=1e-15)


def test_units_missing_unknown_and_changing(tmp_path):
    x = np.zeros(500)
    no_unit = [{"t0_ns": T0_NS + k * 25_000_000, "fs": FS, "samples": x[:250].tolist()}
               for k in range(2)]
    p = _write(tmp_path / "nounit.mcap", {"/accel/rail": no_unit})
    with pytest.raises(ReaderError, match="units hint"):
        reader.read(p)
    assert reader.read(p, units="g").channels[0].unit_in == "g"
    meta = _write(tmp_path / "metaunit.mcap", {"/accel/rail": no_unit},
                  metadata={"/accel/rail": {"unit": "mm/s^2"}})
    assert reader.read(meta, units="g").channels[0].unit_in == "mm/s^2"  # file wins over hint
    bad = [dict(m, unit="furlong/fortnight") for m in no_unit]
    with pytest.raises(ReaderError, match="/accel/rail.*unknown unit"):
        reader.read(_write(tmp_path / "badunit.mcap", {"/accel/rail": bad}))
    mixed = [dict(no_unit[0], unit="g"), dict(no_unit[1], unit="m/s^2")]
    with pytest.raises(ReaderError, match="unit changes"):
        reader.read(_write(tmp_path / "mixed.mcap", {"/accel/rail": mixed}))


def test_different_rates_and_disjoint_topics(tmp_path):
    x = np.zeros(500)
    a = _blocks(x, t0=T0_NS, step=25_000_000)
    b = [dict(m, sample_rate_hz=5000.0) for m in _blocks(x, t0=T0_NS, step=50_000_000)]
    with pytest.raises(ReaderError, match="different sample rates.*topics hint"):
        reader.read(_write(tmp_path / "rates.mcap", {"/accel/rail": a, "/accel/sleeper": b}))
    later = _blocks(x, t0=T0_NS + 10**9, step=25_000_000)
    p = _write(tmp_path / "disjoint.mcap", {"/accel/rail": a, "/accel/sleeper": later})
    with pytest.raises(ReaderError, match="do not overlap"):
        reader.read(p)
    assert reader.read(p, topics=["/accel/sleeper"]).names == ("/accel/sleeper",)
    assert reader.read(p, align="union").n_samples == 10_500  # 1 s + 500 samples


def test_unchunked_truncated_keeps_complete_messages(tmp_path):
    """Messages outside chunks: a cut inside message k keeps messages 0 … k-1 exactly."""
    x = np.random.default_rng(5).standard_normal(2500)
    p = _write(tmp_path / "flat.mcap", {"/accel/rail": _blocks(x, t0=T0_NS, step=25_000_000)},
               chunking=False)
    b = p.read_bytes()
    cut = tmp_path / "flat_cut.mcap"
    cut.write_bytes(b[: int(len(b) * 0.55)])
    with pytest.warns(reader.McapSalvageWarning):
        rec = reader.read(cut)
    k = rec.n_samples
    assert k % 250 == 0 and 0 < k < 2500
    np.testing.assert_array_equal(rec.data[0], x[:k])
    assert rec.meta["salvage"]["chunks_kept"] == 0 and "MESSAGE" in rec.meta["salvage"]["reason"]


def test_lz4_file(tmp_path):
    x = np.random.default_rng(6).standard_normal(1000)
    p = _write(tmp_path / "lz4.mcap", {"/accel/rail": _blocks(x, t0=T0_NS, step=25_000_000)},
               compression=CompressionType.LZ4)
    np.testing.assert_array_equal(reader.read(p).data[0], x)


def test_corrupt_message_and_unsupported_encoding(tmp_path):
    good = _blocks(np.zeros(500), t0=T0_NS, step=25_000_000)
    p = _write(tmp_path / "badjson.mcap", {"/accel/rail": [good[0], b"{not json"]})
    with pytest.warns(reader.McapSalvageWarning, match=r"/accel/rail: 1 message.*first 2"):
        rec = reader.read(p)  # the bad message is skipped and said, the good one kept
    assert rec.n_samples == 250 and "undecodable_messages" in rec.flags
    assert "cannot decode json" in rec.meta["undecodable_messages"]["/accel/rail"]["first_reason"]
    with pytest.raises(ReaderError, match=r"strict.*/accel/rail: 1 message.*cannot decode json"):
        reader.read(p, strict=True)
    q = _write(tmp_path / "cbor.mcap", {"/accel/rail": [b"\xa0"]}, encoding="cbor")
    with pytest.raises(ReaderError, match="cbor.*not supported"):
        reader.read(q)


def test_hint_errors(tmp_path):
    p = _write(tmp_path / "ok.mcap", {"/accel/rail": _blocks(np.zeros(500), t0=T0_NS,
                                                             step=25_000_000)})
    with pytest.raises(ReaderError, match="unknown role"):
        reader.read(p, fields={"sampels": "samples"})
    with pytest.raises(ReaderError, match="'payload' .hinted for samples. is in no topic.*t0"):
        reader.read(p, fields={"samples": "payload"})
    with pytest.raises(ReaderError, match="axis"):
        reader.read(p, axis="w")
    with pytest.raises(ReaderError, match="channel_map"):
        reader.read(p, channel_map={"/accel/rail": "bogie"})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a complete file gives no warning
        assert reader.read(p, topics=["/accel/rail"]).n_samples == 500
    with pytest.raises(ReaderError, match="no messages on topics"):
        reader.read(p, topics=["/nothing"])


def test_nan_and_null_samples(tmp_path):
    """NaN written by the logger is kept and flagged; JSON null (JSON has no NaN) becomes NaN
    the same way; a message with a string in its sample array is skipped and flagged, naming
    the topic and message."""
    x = np.arange(500, dtype=np.float64)
    x[123] = np.nan
    p = _write(tmp_path / "nan.mcap", {"/accel/rail": _blocks(x, t0=T0_NS, step=25_000_000)})
    rec = reader.read(p)
    assert "nan" in rec.flags and "nan" in rec.channels[0].flags and "gaps" not in rec.flags
    np.testing.assert_array_equal(rec.data[0], x)
    nulls = _blocks(np.zeros(500), t0=T0_NS, step=25_000_000)
    nulls[1]["samples"][3] = None
    rec = reader.read(_write(tmp_path / "null.mcap", {"/accel/rail": nulls}))
    assert np.flatnonzero(np.isnan(rec.data[0])).tolist() == [253] and "nan" in rec.flags
    bad = _blocks(np.zeros(500), t0=T0_NS, step=25_000_000)
    bad[1]["samples"][3] = "overload"
    with pytest.warns(reader.McapSalvageWarning, match=r"/accel/rail: 1 message.*first 2 .unread"):
        rec = reader.read(_write(tmp_path / "str.mcap", {"/accel/rail": bad}))
    assert rec.n_samples == 250 and rec.flags == ("undecodable_messages",)


def test_constant_t0_and_jittery_stamps_explained(tmp_path):
    same = [dict(m, t0=T0_NS) for m in _blocks(np.arange(500.0), t0=T0_NS, step=1)]
    with pytest.raises(ReaderError, match="same time"):
        reader.read(_write(tmp_path / "same.mcap", {"/accel/rail": same}))
    # per-sample stamps 1 ms apart, one of them 0.7 ms late → lands on its neighbour's slot
    msgs = [{"t0_ns": T0_NS + i * 1_000_000, "value": float(i), "unit": "g"} for i in range(50)]
    msgs[20]["t0_ns"] += 700_000
    with pytest.raises(ReaderError, match="jittering by more than half a period"):
        reader.read(_write(tmp_path / "jit.mcap", {"/accel/rail": msgs}), fs_hz=1000.0)


def test_two_channels_on_one_topic_get_distinct_names(tmp_path):
    """Two Channel records with the same topic (e.g. two logger processes)."""
    p = tmp_path / "dup_topic.mcap"
    with open(p, "wb") as fh:
        w = Writer(fh)
        w.start()
        for k in range(2):
            cid = w.register_channel("/accel/rail", "json", 0)
            w.add_message(cid, log_time=0, publish_time=0, data=json.dumps(
                {"t0_ns": T0_NS, "fs": FS, "samples": [float(k)] * 10, "unit": "g"}).encode())
        w.finish()
    rec = reader.read(p)
    assert rec.names == ("/accel/rail", "/accel/rail#2")
    assert rec.data[:, 0].tolist() == [0.0, 9.80665]


def test_repeated_topic_skips_a_label_another_topic_has(tmp_path):
    """Topics ``/d``, ``/d#2``, ``/d``: the second ``/d`` becomes ``/d#3``; all three kept."""
    p = tmp_path / "dup3.mcap"
    with open(p, "wb") as fh:
        w = Writer(fh)
        w.start()
        for k, topic in enumerate(("/d", "/d#2", "/d")):
            cid = w.register_channel(topic, "json", 0)
            w.add_message(cid, log_time=0, publish_time=0, data=json.dumps(
                {"t0_ns": T0_NS, "fs": FS, "samples": [float(k)] * 10, "unit": "g"}).encode())
        w.finish()
    rec = reader.read(p)
    assert rec.names == ("/d", "/d#2", "/d#3") and list(rec.meta["topics"]) == list(rec.names)
    assert rec.data[:, 0].tolist() == [0.0, 9.80665, 2 * 9.80665]


def test_fields_hint_applies_where_the_field_exists(tmp_path):
    """A custom topic needs ``fields``; an IMU-like topic in the same file does not and must
    still be recognised (the hint is for the topic that has the field)."""
    x = np.random.default_rng(7).standard_normal(100)
    custom = [{"stamp_ns": T0_NS + k * 5_000_000, "rate": 1000.0, "payload":
               x[k * 5 : (k + 1) * 5].tolist(), "unit": "g"} for k in range(20)]
    imu = [{"header": {"stamp": {"sec": (T0_NS + i * 1_000_000) // 10**9,
                                 "nanosec": (T0_NS + i * 1_000_000) % 10**9}},
            "linear_acceleration": {"x": 0.0, "y": 0.0, "z": float(v)}} for i, v in enumerate(x)]
    p = _write(tmp_path / "mixed.mcap", {"/accel/rail": custom, "/imu/sleeper": imu})
    rec = reader.read(p, fields={"samples": "payload", "t0": "stamp_ns", "fs": "rate"},
                      units="m/s^2")
    assert rec.positions == ("rail", "sleeper")
    np.testing.assert_allclose(rec.signal("rail"), x * 9.80665, rtol=1e-15)
    np.testing.assert_array_equal(rec.signal("sleeper"), x)
