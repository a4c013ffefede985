"""MCAP reader on files written by the real writers (mcap, mcap_protobuf, mcap_ros2).

Every file is generated in ``tmp_path`` from samples drawn here with numpy; the expected values
are those samples (times the unit factor: g = 9.80665 m/s² exactly, CGPM 1901), so each check
compares the reader against the data that went in, not against an earlier output.
"""

from __future__ import annotations

import base64
import json
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.writer import CompressionType, Writer
from mcap_protobuf.writer import Writer as ProtobufWriter
from mcap_ros2.writer import Writer as Ros2Writer

from dropkit.errors import ReaderError
from dropkit.io import mcap as reader
from dropkit.io.mcap_export import write_batched_mcap
from dropkit.recording import Channel, Recording
from dropkit.units import STANDARD_GRAVITY_M_S2

FS = 10_000.0
T0_NS = 1_772_323_200_000_000_000  # 2026-03-01T00:00:00Z
NS = 1_000_000_000


def _rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def _json_writer(path: Path, chunk_size: int = 1 << 20) -> tuple[Writer, object]:
    fh = open(path, "wb")
    w = Writer(fh, chunk_size=chunk_size, compression=CompressionType.ZSTD)
    w.start()
    return w, fh


def _write_json_blocks(
    path: Path, channels: dict[str, np.ndarray], *, block: int = 500, t0_ns: dict | None = None,
    order: list[int] | None = None, drop: set[int] = frozenset(), jitter_ns: int = 0,
    fields: tuple[str, str, str] = ("t0_ns", "sample_rate_hz", "samples"), unit: str = "m/s^2",
    metadata: dict[str, dict[str, str]] | None = None,
) -> None:
    """Batched JSON messages; ``order``/``drop`` permute/remove message indices; ``log_time``
    gets uniform jitter of ±``jitter_ns`` and is otherwise the block-end time."""
    rng = _rng(99)
    w, fh = _json_writer(path)
    sid = w.register_schema("acme.Block", "jsonschema", b"{}")
    for topic, x in channels.items():
        cid = w.register_channel(topic, "json", sid, (metadata or {}).get(topic, {}))
        start_ns = (t0_ns or {}).get(topic, T0_NS)
        n_blocks = -(-x.size // block)
        idx = order if order is not None else list(range(n_blocks))
        for k in idx:
            if k in drop:
                continue
            seg = x[k * block : (k + 1) * block]
            t0 = start_ns + round(k * block * NS / FS)
            msg = {fields[0]: t0, fields[1]: FS, fields[2]: seg.tolist(), "unit": unit}
            log = t0 + round(block * NS / FS) + int(rng.integers(-jitter_ns, jitter_ns + 1))
            w.add_message(cid, log_time=max(log, 0), data=json.dumps(msg).encode(),
                          publish_time=t0)
    w.finish()
    fh.close()


# -- protobuf --------------------------------------------------------------------------------
def _proto_class(name: str, fields: list[tuple[str, int, int, int, str | None]]) -> type:
    """A protobuf class built from a descriptor (no protoc); fields: (name, number, type,
    label, type_name)."""
    fdp = descriptor_pb2.FileDescriptorProto(name=f"{name}.proto", package="acme",
                                             syntax="proto3")
    if any(f[4] == ".google.protobuf.Timestamp" for f in fields):
        fdp.dependency.append("google/protobuf/timestamp.proto")
    msg = fdp.message_type.add(name=name)
    for fname, number, ftype, label, type_name in fields:
        fd = msg.field.add(name=fname, number=number, type=ftype, label=label)
        if type_name:
            fd.type_name = type_name
    pool = descriptor_pool.DescriptorPool()
    if fdp.dependency:
        from google.protobuf import timestamp_pb2

        ts = descriptor_pb2.FileDescriptorProto()
        timestamp_pb2.DESCRIPTOR.CopyToProto(ts)
        pool.Add(ts)
    pool.Add(fdp)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(f"acme.{name}"))


F = descriptor_pb2.FieldDescriptorProto


def test_protobuf_batched_other_spellings_out_of_order_jittered_log_time(tmp_path):
    """Fields ``t0`` (float seconds) / ``fs`` / ``values``, messages written in shuffled
    order with log_time jittered by ±3 ms (30 samples): the samples must come back in device
    order, exactly as drawn (float64 round trip is exact)."""
    cls = _proto_class("Packet", [
        ("t0", 1, F.TYPE_DOUBLE, F.LABEL_OPTIONAL, None),
        ("fs", 2, F.TYPE_DOUBLE, F.LABEL_OPTIONAL, None),
        ("values", 3, F.TYPE_DOUBLE, F.LABEL_REPEATED, None),
        ("unit", 4, F.TYPE_STRING, F.LABEL_OPTIONAL, None),
    ])
    x = _rng(1).standard_normal(8000)
    order = _rng(2).permutation(16)
    path = tmp_path / "pb.mcap"
    rng = _rng(3)
    t0_s = 1_772_323_200.0
    with open(path, "wb") as fh:
        w = ProtobufWriter(fh, chunk_size=4096)
        for k in order:
            seg = x[k * 500 : (k + 1) * 500]
            t0 = t0_s + k * 500 / FS
            log = int(t0 * NS) + int(rng.integers(-3_000_000, 3_000_000))
            w.write_message("/accel/rail", cls(t0=t0, fs=FS, values=seg, unit="g"),
                            log_time=log, publish_time=log)
        w.finish()
    rec = reader.read(path)
    assert rec.fs_hz == FS
    assert rec.channels[0].position == "rail"  # from the topic name
    assert rec.channels[0].unit_in == "g"
    np.testing.assert_allclose(rec.data[0], x * STANDARD_GRAVITY_M_S2, rtol=1e-15, atol=0)
    # t0 as float seconds is exact to ~0.2 µs at epoch 1.77e9 s (float64 spacing 2.4e-7 s)
    assert abs(rec.meta["t0_ns"] - int(t0_s * NS)) < 1_000
    assert rec.meta["topics"]["/accel/rail"]["fields"]["t0"] == "t0"
    assert "gaps" not in rec.flags


def test_protobuf_timestamp_and_raw_float32_bytes_interleaved(tmp_path):
    """Foxglove-RawAudio-like layout: google.protobuf.Timestamp ``timestamp``, ``data`` bytes
    of interleaved little-endian float32, ``sample_rate``, ``number_of_channels`` and no format
    field: float32 must be inferred from the time steps (1000 frames of 2 × 4 bytes = 0.1 s =
    the step between messages)."""
    cls = _proto_class("Audioish", [
        ("timestamp", 1, F.TYPE_MESSAGE, F.LABEL_OPTIONAL, ".google.protobuf.Timestamp"),
        ("data", 2, F.TYPE_BYTES, F.LABEL_OPTIONAL, None),
        ("sample_rate", 3, F.TYPE_UINT32, F.LABEL_OPTIONAL, None),
        ("number_of_channels", 4, F.TYPE_UINT32, F.LABEL_OPTIONAL, None),
    ])
    x = _rng(4).standard_normal((5000, 2)).astype(np.float32)
    path = tmp_path / "raw.mcap"
    with open(path, "wb") as fh:
        w = ProtobufWriter(fh)
        for k in range(5):
            t = T0_NS + k * 100_000_000
            frames = x[k * 1000 : (k + 1) * 1000]
            msg = cls(data=frames.astype("<f4").tobytes(), sample_rate=10000,
                      number_of_channels=2)
            msg.timestamp.seconds, msg.timestamp.nanos = t // NS, t % NS
            w.write_message("/daq", msg, log_time=t, publish_time=t)
        w.finish()
    rec = reader.read(path, units="m/s^2", channel_map={"/daq[0]": "rail", "/daq[1]": "ballast"})
    assert rec.data.shape == (2, 5000)
    np.testing.assert_array_equal(rec.data, x.T.astype(np.float64))  # float32 → float64 exact
    assert rec.positions == ("rail", "ballast")
    assert rec.meta["t0_ns"] == T0_NS


@pytest.mark.parametrize("large_chunk_bytes", [0, 1 << 40], ids=["worker", "inline"])
def test_protobuf_sample_blocks_of_the_export(tmp_path, monkeypatch, large_chunk_bytes):
    """dropkit's SampleBlock (int64 t0_ns, double rate, packed doubles) read back exactly,
    with chunks inflated on the worker thread and inline; one topic of three alone too."""
    from dropkit.io import _mcap_scan as mcap_scan

    monkeypatch.setattr(mcap_scan, "LARGE_CHUNK_BYTES", large_chunk_bytes)
    rec = Recording(_rng(8).standard_normal((3, 12_345)), FS,
                    tuple(Channel(n, p) for n, p in (("a", "rail"), ("b", "sleeper"),
                                                     ("c", "ballast"))))
    path = write_batched_mcap(rec, tmp_path / "sb.mcap", block_size=1000, chunk_size=20_000)
    np.testing.assert_array_equal(reader.read(path).data, rec.data)
    one = reader.read(path, topics=["/accel/rail"])
    np.testing.assert_array_equal(one.data, rec.data[:1])


def test_protobuf_float_samples_and_unpacked_proto2(tmp_path):
    """repeated float (packed on the wire, proto3) and a proto2 repeated double (unpacked on
    the wire): the same samples."""
    x = _rng(9).standard_normal(4000).astype(np.float32)
    for syntax, ftype in (("proto3", F.TYPE_FLOAT), ("proto2", F.TYPE_DOUBLE)):
        fdp = descriptor_pb2.FileDescriptorProto(name=f"{syntax}.proto", package="acme",
                                                 syntax=syntax)
        msg = fdp.message_type.add(name="Blk")
        for fname, number, t, label in (("t0_ns", 1, F.TYPE_INT64, F.LABEL_OPTIONAL),
                                        ("fs", 2, F.TYPE_DOUBLE, F.LABEL_OPTIONAL),
                                        ("samples", 3, ftype, F.LABEL_REPEATED)):
            msg.field.add(name=fname, number=number, type=t, label=label)
        pool = descriptor_pool.DescriptorPool()
        pool.Add(fdp)
        cls = message_factory.GetMessageClass(pool.FindMessageTypeByName("acme.Blk"))
        path = tmp_path / f"{syntax}.mcap"
        with open(path, "wb") as fh:
            w = ProtobufWriter(fh, chunk_size=8192)
            for k in range(8):
                t = T0_NS + k * 50_000_000
                w.write_message("/accel/rail", cls(t0_ns=t, fs=FS,
                                                   samples=x[k * 500 : (k + 1) * 500].tolist()),
                                log_time=t, publish_time=t)
            w.finish()
        got = reader.read(path, units="m/s^2")
        np.testing.assert_array_equal(got.data[0], x.astype(np.float64))


# -- JSON --------------------------------------------------------------------------------------
def test_json_batched_metadata_position_and_units(tmp_path):
    """Topic name says nothing; the position comes from Channel.metadata; mm/s² → m/s² (1e-3)."""
    x = _rng(5).standard_normal(3000)
    path = tmp_path / "j.mcap"
    _write_json_blocks(path, {"/ch7": x}, unit="mm/s^2",
                       metadata={"/ch7": {"position": "sleeper"}})
    rec = reader.read(path)
    assert rec.channels[0].position == "sleeper"
    assert rec.channels[0].unit_in == "mm/s^2"
    np.testing.assert_allclose(rec.data[0], x * 1e-3, rtol=1e-15)


def test_channel_map_wins_over_metadata_and_topic(tmp_path):
    path = tmp_path / "j.mcap"
    _write_json_blocks(path, {"/accel/rail": np.zeros(1000)},
                       metadata={"/accel/rail": {"position": "rail"}})
    rec = reader.read(path, channel_map={"rail": "ballast"})  # last topic segment as key
    assert rec.channels[0].position == "ballast"


def test_json_base64_interleaved_with_channel_names_and_format(tmp_path):
    """JSON carries bytes as base64 (as Foxglove's JSON RawAudio does); ``format`` pcm-s16,
    ``channel_names`` names the interleaved channels; int16 counts come back unchanged."""
    x = _rng(6).integers(-30000, 30000, size=(2000, 3)).astype("<i2")
    path = tmp_path / "b64.mcap"
    w, fh = _json_writer(path)
    cid = w.register_channel("/daq", "json", 0)
    for k in range(4):
        t = T0_NS + k * 50_000_000
        frames = x[k * 500 : (k + 1) * 500]
        msg = {"timestamp": {"sec": t // NS, "nsec": t % NS}, "format": "pcm-s16",
               "sample_rate": 10000, "channel_names": ["rail_z", "sleeper_z", "ballast_z"],
               "data": base64.b64encode(frames.tobytes()).decode()}
        w.add_message(cid, log_time=t, data=json.dumps(msg).encode(), publish_time=t)
    w.finish()
    fh.close()
    rec = reader.read(path, units="m/s^2")
    assert rec.names == ("rail_z", "sleeper_z", "ballast_z")
    assert rec.positions == ("rail", "sleeper", "ballast")  # inferred from channel_names
    np.testing.assert_array_equal(rec.data, x.T.astype(np.float64))


def test_gaps_are_nan_filled_and_reported(tmp_path):
    """Messages 3 and 7 (500 samples each) never arrive: 2 gaps, 1000 samples missing, NaN
    exactly there, every other sample in place (the time base after a gap stays right)."""
    x = _rng(7).standard_normal(5000)
    path = tmp_path / "gaps.mcap"
    _write_json_blocks(path, {"/accel/rail": x}, drop={3, 7}, jitter_ns=2_000_000)
    rec = reader.read(path)
    assert "gaps" in rec.flags and "nan" in rec.flags
    gaps = rec.meta["gaps"]
    assert gaps["count"] == 2 and gaps["total_missing_samples"] == 1000
    assert [g["start_s"] for g in gaps["where"]] == [0.15, 0.35]  # 1500/fs, 3500/fs
    expect = x.copy()
    expect[1500:2000] = np.nan
    expect[3500:4000] = np.nan
    np.testing.assert_array_equal(rec.data[0], expect)
    assert "nan" in rec.channels[0].flags
    with pytest.raises(ReaderError, match="missing"):
        reader.read(path, strict=True)


def test_duplicate_message_dropped_overlap_refused(tmp_path):
    x = _rng(8).standard_normal(2000)
    path = tmp_path / "dup.mcap"
    _write_json_blocks(path, {"/accel/rail": x}, order=[0, 1, 1, 2, 3])  # block 1 re-sent
    rec = reader.read(path)
    np.testing.assert_array_equal(rec.data[0], x)
    assert rec.meta["duplicates"] == {"/accel/rail": 1}
    # same t0 but different samples: time going backwards → error naming the topic
    w, fh = _json_writer(tmp_path / "ovl.mcap")
    cid = w.register_channel("/accel/rail", "json", 0)
    for k, t in enumerate((T0_NS, T0_NS + 50_000_000, T0_NS + 30_000_000)):
        msg = {"t0_ns": t, "fs": FS, "data": [float(k)] * 500, "unit": "g"}
        w.add_message(cid, log_time=t, data=json.dumps(msg).encode(), publish_time=t)
    w.finish()
    fh.close()
    with pytest.raises(ReaderError, match=r"/accel/rail.*overlaps.*200 sample"):
        reader.read(tmp_path / "ovl.mcap")


def test_channels_with_different_t0_are_aligned(tmp_path):
    """Sleeper logger starts 2.5 ms (25 samples) after the rail one and both log 0.5 s.
    Intersection keeps 4975 samples from the sleeper start: rail[25:], sleeper[:4975].
    Union keeps 5025 samples with NaN at the sleeper start and the rail end."""
    a = _rng(9).standard_normal(5000)
    b = _rng(10).standard_normal(5000)
    path = tmp_path / "align.mcap"
    _write_json_blocks(path, {"/accel/rail": a, "/accel/sleeper": b},
                       t0_ns={"/accel/rail": T0_NS, "/accel/sleeper": T0_NS + 2_500_000})
    rec = reader.read(path)
    assert rec.n_samples == 4975
    assert rec.meta["t0_ns"] == T0_NS + 2_500_000
    assert rec.t0 == datetime(2026, 3, 1, 0, 0, 0, 2500, tzinfo=UTC)
    np.testing.assert_array_equal(rec.signal("rail"), a[25:])
    np.testing.assert_array_equal(rec.signal("sleeper"), b[:4975])
    al = rec.meta["alignment"]["channels"]
    assert al["/accel/rail"]["trimmed_leading"] == 25
    assert al["/accel/sleeper"]["trimmed_trailing"] == 25
    u = reader.read(path, align="union")
    assert u.n_samples == 5025 and "nan" in u.flags
    np.testing.assert_array_equal(u.signal("rail")[:5000], a)
    assert np.isnan(u.signal("sleeper")[:25]).all()


def test_unrecognised_schema_lists_fields_and_fields_hint_maps_them(tmp_path):
    x = _rng(11).standard_normal(1500)
    path = tmp_path / "odd.mcap"
    _write_json_blocks(path, {"/accel/rail": x}, fields=("stamp_ns", "rate", "payload"))
    with pytest.raises(ReaderError) as err:
        reader.read(path)
    msg = str(err.value)
    assert "payload" in msg and "rate" in msg and "the fields hint, e.g. fields={'samples': " in msg
    with pytest.raises(ReaderError, match="no device time.*log_time.*the fields hint.*'t0'"):
        reader.read(path, fields={"samples": "payload"})
    with pytest.raises(ReaderError, match="no sample rate"):
        reader.read(path, fields={"samples": "payload", "t0": "stamp_ns"})
    rec = reader.read(path, fields={"samples": "payload", "t0": "stamp_ns", "fs": "rate"})
    np.testing.assert_array_equal(rec.data[0], x)
    assert rec.meta["topics"]["/accel/rail"]["fields"]["t0"] == "stamp_ns"


def test_unrecognised_topic_skipped_when_others_are_read(tmp_path):
    path = tmp_path / "mixed.mcap"
    w, fh = _json_writer(path)
    c1 = w.register_channel("/accel/rail", "json", 0)
    c2 = w.register_channel("/rosout", "json", 0)
    w.add_message(c2, log_time=1, data=b'{"msg": "logger up"}', publish_time=1)
    w.add_message(c1, log_time=2, publish_time=2, data=json.dumps(
        {"t0_ns": T0_NS, "fs": FS, "samples": [1.0, 2.0], "unit": "m/s^2"}).encode())
    w.finish()
    fh.close()
    rec = reader.read(path)
    assert rec.names == ("/accel/rail",)
    assert rec.meta["skipped_topics"][0]["topic"] == "/rosout"
    with pytest.raises(ReaderError, match="/rosout"):
        reader.read(path, strict=True)
    assert reader.read(path, topics=["/accel/rail"]).meta.get("skipped_topics") is None


# -- ROS 2 ---------------------------------------------------------------------------------
def _make_files_module():  # noqa: ANN202
    """tests/data/mcap/make_files.py, the script that writes the committed MCAP files."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "mcap_make_files", Path(__file__).parent / "data" / "mcap" / "make_files.py")
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


#: sensor_msgs/msg/Imu with its dependencies, as ROS 2 loggers register it (one definition,
#: shared with the script that makes the committed files)
IMU_MSGDEF = _make_files_module().IMU_MSGDEF


def _imu(t_ns: int, ax: float, ay: float, az: float) -> dict:
    v0 = {"x": 0.0, "y": 0.0, "z": 0.0}
    return {
        "header": {"stamp": {"sec": t_ns // NS, "nanosec": t_ns % NS}, "frame_id": "imu"},
        "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
        "orientation_covariance": [0.0] * 9, "angular_velocity": v0,
        "angular_velocity_covariance": [0.0] * 9,
        "linear_acceleration": {"x": ax, "y": ay, "z": az},
        "linear_acceleration_covariance": [0.0] * 9,
    }


def test_ros2_imu_per_sample_stamp_order_gravity_kept(tmp_path):
    """1000 IMU messages at 1 kHz, z = 9.80665 + noise (gravity reaction of a level sensor),
    written with 20 pairs swapped and log_time jittered by up to ±5 ms; one message dropped.
    Expect the z values in stamp order, gravity kept (mean ≈ 9.80665, the reader does no DC
    removal), the sample rate from the stamps (1 kHz exactly: integer-ns stamps 1 ms apart)
    and the dropped sample as a 1-sample gap."""
    n, fs = 1000, 1000.0
    rng = _rng(12)
    z = STANDARD_GRAVITY_M_S2 + 0.1 * rng.standard_normal(n)
    xs = rng.standard_normal(n)
    order = list(range(n))
    for i in rng.choice(np.arange(0, n - 1, 2), 20, replace=False):
        order[i], order[i + 1] = order[i + 1], order[i]
    path = tmp_path / "imu.mcap"
    with open(path, "wb") as fh:
        w = Ros2Writer(fh, chunk_size=8192)
        schema = w.register_msgdef("sensor_msgs/msg/Imu", IMU_MSGDEF)
        for i in order:
            if i == 500:
                continue
            t = T0_NS + i * 1_000_000
            log = t + int(rng.integers(0, 5_000_000))
            w.write_message("/imu/rail", schema, _imu(t, xs[i], 0.0, z[i]), log_time=log,
                            publish_time=log)
        w.finish()
    rec = reader.read(path)
    assert rec.fs_hz == pytest.approx(fs, rel=1e-12)
    assert rec.channels[0].position == "rail" and rec.channels[0].unit_in == "m/s^2"
    expect = z.copy()
    expect[500] = np.nan
    np.testing.assert_array_equal(rec.data[0], expect)
    assert rec.meta["gaps"]["total_missing_samples"] == 1
    assert np.nanmean(rec.data[0]) == pytest.approx(STANDARD_GRAVITY_M_S2, abs=0.02)
    rx = reader.read(path, axis="x", fs_hz=fs)
    np.testing.assert_array_equal(rx.data[0][:500], xs[:500])
    assert rx.meta["fs_source"]["/imu/rail"] == "fs_hz hint"


def test_sniff():
    assert reader.sniff(Path(__file__)) is False
    assert reader.sniff(Path("/nonexistent/x.mcap")) is False


RAW_AUDIO_MSGDEF = """# foxglove_msgs/msg/RawAudio (Foxglove schema docs)
builtin_interfaces/Time timestamp
uint8[] data
string format
uint32 sample_rate
uint32 number_of_channels
"""


def _pcm_blocks(n_msgs: int, frames: int, m: int, seed: int) -> np.ndarray:
    return _rng(seed).integers(-32768, 32767, size=(n_msgs * frames, m)).astype("<i2")


def test_foxglove_raw_audio_json(tmp_path):
    """Foxglove's JSON RawAudio exactly as its schema defines it (timestamp {sec, nsec}, data
    base64 of interleaved little-endian pcm-s16, format, sample_rate, number_of_channels);
    counts come back unchanged (units hint = the unit of one count here)."""
    x = _pcm_blocks(3, 400, 2, seed=20)
    path = tmp_path / "fox.mcap"
    w, fh = _json_writer(path)
    sid = w.register_schema("foxglove.RawAudio", "jsonschema", b"{}")
    cid = w.register_channel("/accel/rail_and_sleeper", "json", sid,
                             {"positions": "rail,sleeper"})
    for k in range(3):
        t = T0_NS + k * 40_000_000  # 400 frames / 10 kHz
        msg = {"timestamp": {"sec": t // NS, "nsec": t % NS},
               "data": base64.b64encode(x[k * 400 : (k + 1) * 400].tobytes()).decode(),
               "format": "pcm-s16", "sample_rate": 10000, "number_of_channels": 2}
        w.add_message(cid, log_time=t, data=json.dumps(msg).encode(), publish_time=t)
    w.finish()
    fh.close()
    rec = reader.read(path, units="mm/s^2")
    assert rec.positions == ("rail", "sleeper")  # from metadata "positions"
    np.testing.assert_allclose(rec.data, x.T * 1e-3, rtol=1e-15)


def test_ros2_raw_audio_cdr_batched(tmp_path):
    """The ROS 2 flavour (foxglove_msgs/msg/RawAudio, CDR): batched ROS 2 messages with a
    uint8[] payload, 1 channel, gap of one message detected from the stamps."""
    x = _pcm_blocks(4, 500, 1, seed=21)[:, 0]
    path = tmp_path / "ros_audio.mcap"
    with open(path, "wb") as fh:
        w = Ros2Writer(fh)
        schema = w.register_msgdef("foxglove_msgs/msg/RawAudio", RAW_AUDIO_MSGDEF)
        for k in (0, 1, 3):
            t = T0_NS + k * 50_000_000
            w.write_message("/accel/ballast", schema, {
                "timestamp": {"sec": t // NS, "nanosec": t % NS},
                "data": list(x[k * 500 : (k + 1) * 500].tobytes()),
                "format": "pcm-s16", "sample_rate": 10000, "number_of_channels": 1,
            }, log_time=t)
        w.finish()
    rec = reader.read(path, units="m/s^2")
    expect = x.astype(np.float64)
    expect[1000:1500] = np.nan
    np.testing.assert_array_equal(rec.data[0], expect)
    assert rec.channels[0].position == "ballast" and rec.meta["gaps"]["count"] == 1


def test_nan_flag_from_samples_huge_and_infinite_values_are_not_nan(tmp_path):
    """A channel with ±inf or values whose square overflows is not flagged ``nan`` (and no
    warning); a channel with one NaN sample is."""
    import warnings

    x = _rng(10).standard_normal((3, 2000))
    x[0, 5], x[0, 6] = np.inf, -np.inf
    x[1, 7] = 1e200
    x[2, 1999] = np.nan
    rec = Recording(x, FS, tuple(Channel(n, p) for n, p in (("a", "rail"), ("b", "sleeper"),
                                                          ("c", "ballast"))))
    path = write_batched_mcap(rec, tmp_path / "v.mcap", block_size=500)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = reader.read(path)
    assert ["nan" in c.flags for c in got.channels] == [False, False, True]
    np.testing.assert_array_equal(got.data, x)
