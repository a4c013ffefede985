"""The protobuf wire reader against the protobuf library's own encoder and decoder."""

from __future__ import annotations

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.message import DecodeError

from dropkit.io.protobuf_wire import encode_varint, varint, wire_reader

F = descriptor_pb2.FieldDescriptorProto

#: (name, number, type, label) of a message with every flat type the reader handles
FLAT_FIELDS = (
    ("i64", 1, F.TYPE_INT64, F.LABEL_OPTIONAL),
    ("i32", 2, F.TYPE_INT32, F.LABEL_OPTIONAL),
    ("u64", 3, F.TYPE_UINT64, F.LABEL_OPTIONAL),
    ("u32", 4, F.TYPE_UINT32, F.LABEL_OPTIONAL),
    ("s64", 5, F.TYPE_SINT64, F.LABEL_OPTIONAL),
    ("s32", 6, F.TYPE_SINT32, F.LABEL_OPTIONAL),
    ("d", 7, F.TYPE_DOUBLE, F.LABEL_OPTIONAL),
    ("f", 8, F.TYPE_FLOAT, F.LABEL_OPTIONAL),
    ("fx64", 9, F.TYPE_FIXED64, F.LABEL_OPTIONAL),
    ("sfx32", 10, F.TYPE_SFIXED32, F.LABEL_OPTIONAL),
    ("text", 11, F.TYPE_STRING, F.LABEL_OPTIONAL),
    ("blob", 12, F.TYPE_BYTES, F.LABEL_OPTIONAL),
    ("doubles", 13, F.TYPE_DOUBLE, F.LABEL_REPEATED),
    ("floats", 14, F.TYPE_FLOAT, F.LABEL_REPEATED),
    ("names", 15, F.TYPE_STRING, F.LABEL_REPEATED),
    ("big", 300, F.TYPE_INT64, F.LABEL_OPTIONAL),  # a two-byte tag
    ("other", 16, F.TYPE_STRING, F.LABEL_OPTIONAL),  # present in the bytes, not asked for
)
ASKED = [f[0] for f in FLAT_FIELDS if f[0] != "other"]


def message_class(fields=FLAT_FIELDS, *, syntax="proto3", name="Flat"):
    fdp = descriptor_pb2.FileDescriptorProto(name=f"t_{name}.proto", package="t", syntax=syntax)
    msg = fdp.message_type.add(name=name)
    for fname, number, ftype, label in fields:
        msg.field.add(name=fname, number=number, type=ftype, label=label)
    pool = descriptor_pool.DescriptorPool()
    pool.Add(fdp)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(f"t.{name}"))


def as_python(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, memoryview):
        return bytes(value)
    return list(value) if isinstance(value, tuple) else value


def test_every_flat_type_reads_as_the_library_decodes_it() -> None:
    cls = message_class()
    rng = np.random.default_rng(3)
    reader = wire_reader(cls.DESCRIPTOR, ASKED)
    assert reader is not None
    for k in range(50):
        msg = cls(
            i64=int(rng.integers(-2**63, 2**63 - 1)), i32=int(rng.integers(-2**31, 2**31 - 1)),
            u64=int(rng.integers(0, 2**63)) * 2 + 1, u32=int(rng.integers(0, 2**32)),
            s64=int(rng.integers(-2**63, 2**63 - 1)), s32=-k, d=float(rng.normal()),
            f=float(np.float32(rng.normal())), fx64=2**64 - 1 - k, sfx32=-(2**31) + k,
            text="钢轨 rail", blob=bytes(rng.integers(0, 256, k, dtype=np.uint8)),
            doubles=rng.normal(size=k).tolist(), floats=rng.normal(size=k).tolist(),
            names=[f"ch{i}" for i in range(k % 4)], big=k - 25, other="skip me",
        )
        data = memoryview(msg.SerializeToString())
        got = reader.read(data)
        back = cls.FromString(bytes(data))
        assert got is not None
        for name in ASKED:
            assert as_python(got[name]) == pytest.approx(list(getattr(back, name))) if name in (
                "doubles", "floats") else as_python(got[name]) == getattr(back, name), name


def test_packed_samples_are_views_of_the_message_bytes() -> None:
    cls = message_class()
    samples = np.linspace(-1, 1, 1000)
    data = memoryview(cls(doubles=samples.tolist(), text="x").SerializeToString())
    got = wire_reader(cls.DESCRIPTOR, ["doubles", "text"]).read(data)
    assert np.array_equal(got["doubles"], samples)
    assert np.shares_memory(got["doubles"], np.frombuffer(data, np.uint8))


def test_absent_fields_take_the_declared_defaults() -> None:
    cls = message_class()
    got = wire_reader(cls.DESCRIPTOR, ASKED).read(memoryview(b""))
    back = cls()
    for name in ASKED:
        assert as_python(got[name]) == list(getattr(back, name)) if name in (
            "doubles", "floats", "names") else as_python(got[name]) == getattr(back, name)


def test_split_packed_field_is_joined_and_last_scalar_wins() -> None:
    cls = message_class()
    a = cls(doubles=[1.0, 2.0], i64=5).SerializeToString()
    b = cls(doubles=[3.0], i64=7).SerializeToString()
    data = memoryview(a + b)  # concatenated messages merge (protobuf encoding rules)
    got = wire_reader(cls.DESCRIPTOR, ["doubles", "i64"]).read(data)
    back = cls.FromString(bytes(data))
    assert got["doubles"].tolist() == list(back.doubles) == [1.0, 2.0, 3.0]
    assert got["i64"] == back.i64 == 7


def test_unpacked_repeated_and_damaged_bytes_decline() -> None:
    fields = (("doubles", 1, F.TYPE_DOUBLE, F.LABEL_REPEATED),)
    cls2 = message_class(fields, syntax="proto2", name="P2")  # proto2: not packed by default
    data = memoryview(cls2(doubles=[1.0, 2.0]).SerializeToString())
    assert wire_reader(cls2.DESCRIPTOR, ["doubles"]).read(data) is None
    cls = message_class()
    full = cls(doubles=[1.0, 2.0, 3.0], text="abc").SerializeToString()
    reader = wire_reader(cls.DESCRIPTOR, ["doubles", "text"])
    for cut in range(1, len(full)):
        prefix = full[:cut]
        got = reader.read(memoryview(prefix))
        try:
            back = cls.FromString(prefix)
        except DecodeError:
            assert got is None, cut  # the library refuses it: so does the reader
            continue
        # a cut between two records is a valid shorter message
        assert got is not None and got["doubles"].tolist() == list(back.doubles)
        assert got["text"] == back.text
    assert reader.read(memoryview(b"\x0b\x00")) is None  # a group (wire type 3)
    assert reader.read(memoryview(b"\x00" * 8)) is None  # field number 0: zeroed bytes
    assert reader.read(memoryview(encode_varint((1 << 29) << 3) + b"\x00")) is None
    assert reader.read(memoryview(b"\x08" + b"\xff" * 11)) is None  # an over-long varint


def test_nested_enum_and_bool_fields_are_left_to_the_library() -> None:
    fields = (("flag", 1, F.TYPE_BOOL, F.LABEL_OPTIONAL), ("n", 2, F.TYPE_INT32, F.LABEL_REPEATED))
    cls = message_class(fields, name="Other")
    assert wire_reader(cls.DESCRIPTOR, ["flag"]) is None
    assert wire_reader(cls.DESCRIPTOR, ["n"]) is None  # packed varints
    assert wire_reader(cls.DESCRIPTOR, ["missing"]) is None
    assert wire_reader(None, ["flag"]) is None


@pytest.mark.parametrize("n", [0, 1, 127, 128, 300, 2**32, 2**64 - 1])
def test_varint_round_trip(n: int) -> None:
    data = memoryview(b"\x00" + encode_varint(n))
    assert varint(data, 1) == (n, len(data))


def test_flat_extractor_agrees_with_the_general_one() -> None:
    """Same Extracted for the layouts it takes; None (general path) for the rest."""
    from dropkit.io import mcap_fields as mf

    msg = {"t0_ns": 1_772_323_200_000_000_000, "sample_rate_hz": 10_000.0, "unit": "g",
           "samples": np.arange(5, dtype="<f4")}
    plan = mf.make_plan(msg)
    flat, general = mf.make_flat_extractor(plan), mf.make_extractor(plan)
    a, b = flat(msg), general(msg)
    assert a[:2] == b[:2] and a[3:] == b[3:] and a.values.dtype == b.values.dtype == np.float64
    assert np.array_equal(a.values, b.values)
    empty = flat({**msg, "unit": "", "sample_rate_hz": 0.0})
    assert empty.fs_hz is None and empty.unit is None
    assert flat({**msg, "samples": memoryview(b"\0" * 8)}) is None  # raw bytes: general path
    assert flat({**msg, "t0_ns": True}) is None
    assert flat({**msg, "sample_rate_hz": "10k"}) is None  # the general one raises FieldError
    with pytest.raises(mf.FieldError):
        general({**msg, "sample_rate_hz": "10k"})
    assert mf.make_flat_extractor(mf.make_plan({**msg, "channel_names": ["a"]})) is None


def test_32_bit_fields_keep_the_low_32_bits_of_a_wider_varint() -> None:
    """Protobuf parses a 64-bit varint sent to a 32-bit field as its low 32 bits (the
    int64 → int32 schema-change rule): so does the reader."""
    cls64 = message_class((("a", 1, F.TYPE_INT64, F.LABEL_OPTIONAL),
                           ("b", 2, F.TYPE_UINT64, F.LABEL_OPTIONAL),
                           ("c", 3, F.TYPE_SINT64, F.LABEL_OPTIONAL)), name="Wide")
    cls32 = message_class((("a", 1, F.TYPE_INT32, F.LABEL_OPTIONAL),
                           ("b", 2, F.TYPE_UINT32, F.LABEL_OPTIONAL),
                           ("c", 3, F.TYPE_SINT32, F.LABEL_OPTIONAL)), name="Narrow")
    reader = wire_reader(cls32.DESCRIPTOR, ["a", "b", "c"])
    for a, b, c in ((2**32 + 5, 2**40 + 7, -(2**33) - 3), (-1, 2**64 - 1, 2**40 + 1),
                    (2**31, 2**33, -(2**31) - 1)):
        data = cls64(a=a, b=b, c=c).SerializeToString()
        back = cls32.FromString(data)
        got = reader.read(memoryview(data))
        assert (got["a"], got["b"], got["c"]) == (back.a, back.b, back.c)
