"""write_batched_mcap: read back with the plain ``mcap`` reader (independent of dropkit's reader)
and with dropkit's reader; the shipped .proto agrees with the descriptor built in code."""

from __future__ import annotations

import json
import re
from datetime import UTC, datetime
from importlib import resources

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from dropkit.errors import DropkitError
from dropkit.io import mcap as reader
from dropkit.io.mcap_export import block_message_class, write_batched_mcap
from dropkit.recording import Channel, Recording
from dropkit.units import STANDARD_GRAVITY_M_S2

FS = 10_000.0
T0 = datetime(2026, 3, 1, 12, 0, 0, tzinfo=UTC)
T0_NS = 1_772_366_400_000_000_000  # 2026-03-01T12:00:00Z = 20513.5 days × 86400 s


def _rec(n: int = 2500) -> Recording:
    rng = np.random.default_rng(3)
    return Recording(rng.standard_normal((3, n)) * 50.0, FS,
                     (Channel("ch1", "rail"), Channel("ch2", "sleeper"), Channel("ch3", "ballast")),
                     t0=T0)


def test_protobuf_export_read_by_mcap_library(tmp_path):
    """Decoded with mcap's own reader + mcap_protobuf's DecoderFactory: topics per position,
    t0 of block k = T0 + k·block/fs, samples in g = m/s² / 9.80665, last block shorter."""
    rec = _rec()
    p = write_batched_mcap(rec, tmp_path / "x.mcap", block_size=1000, units="g")
    with open(p, "rb") as fh:
        r = make_reader(fh, decoder_factories=[DecoderFactory()])
        got: dict[str, list] = {}
        for _schema, channel, _msg, block in r.iter_decoded_messages():
            got.setdefault(channel.topic, []).append(block)
            assert channel.metadata["position"] in ("rail", "sleeper", "ballast")
    assert sorted(got) == ["/accel/ballast", "/accel/rail", "/accel/sleeper"]
    rail = got["/accel/rail"]
    assert [len(b.samples) for b in rail] == [1000, 1000, 500]
    assert [b.t0_ns for b in rail] == [T0_NS, T0_NS + 100_000_000, T0_NS + 200_000_000]
    assert all(b.unit == "g" and b.sample_rate_hz == FS for b in rail)
    samples = np.concatenate([np.asarray(b.samples) for b in rail])
    np.testing.assert_allclose(samples, rec.data[0] / STANDARD_GRAVITY_M_S2, rtol=1e-15)


@pytest.mark.parametrize("encoding", ["protobuf", "json"])
def test_round_trip_through_reader(tmp_path, encoding):
    rec = _rec()
    p = write_batched_mcap(rec, tmp_path / f"x_{encoding}.mcap", encoding=encoding,
                           block_size=300, units="g")
    back = reader.read(p)
    assert back.positions == rec.positions
    assert back.t0 == T0 and back.meta["t0_ns"] == T0_NS
    # g → m/s² → g → m/s²: two float64 roundings, relative error ≤ a few ulp
    np.testing.assert_allclose(back.data, rec.data, rtol=1e-14)
    assert {c.unit_in for c in back.channels} == {"g"}


def test_json_messages_are_plain_json(tmp_path):
    rec = _rec(10)
    p = write_batched_mcap(rec, tmp_path / "j.mcap", encoding="json", block_size=4)
    with open(p, "rb") as fh:
        msgs = [json.loads(m.data) for _s, _c, m in make_reader(fh).iter_messages()]
    assert {m["unit"] for m in msgs} == {"m/s^2"}
    assert msgs[0]["samples"] == rec.data[0, :4].tolist()


def test_proto_file_matches_descriptor():
    """Every field of the descriptor built in code appears in the shipped .proto with the same
    type and number, and vice versa."""
    text = resources.files("dropkit.io").joinpath("dropkit_sample_block.proto").read_text()
    in_file = {m.group(3): (m.group(2), int(m.group(4))) for m in re.finditer(
        r"^\s*(repeated\s+)?(\w+)\s+(\w+)\s*=\s*(\d+);", text, flags=re.M)}
    names = {1: "double", 3: "int64", 4: "uint64", 9: "string"}
    desc = block_message_class().DESCRIPTOR
    in_code = {f.name: (names[f.type], f.number) for f in desc.fields}
    assert in_file == in_code


def test_bad_arguments(tmp_path):
    with pytest.raises(DropkitError, match="encoding"):
        write_batched_mcap(_rec(10), tmp_path / "x.mcap", encoding="cbor")
    with pytest.raises(DropkitError, match="block_size"):
        write_batched_mcap(_rec(10), tmp_path / "x.mcap", block_size=0)


def test_topics_for_repeated_and_other_positions(tmp_path):
    """Unique positions name the topic; repeated or 'other' positions use the channel name; the
    reader maps them back through the channel metadata ``position``."""
    from dropkit.io.mcap_export import topics_for

    rec = Recording(np.zeros((4, 10)), FS, (
        Channel("R left", "rail"), Channel("R right", "rail"), Channel("S", "sleeper"),
        Channel("hammer", "other", quantity="force", unit_in="N"),
    ))
    assert topics_for(rec) == ["/accel/R_left", "/accel/R_right", "/accel/sleeper",
                               "/force/hammer"]
    back = reader.read(write_batched_mcap(rec, tmp_path / "t.mcap", block_size=5))
    assert back.positions == ("rail", "rail", "sleeper", "other")
    assert back.channels[3].quantity == "force" and back.channels[3].unit_in == "N"
