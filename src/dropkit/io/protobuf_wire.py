"""Read the top-level fields of a protobuf message straight from its wire bytes.

A batched accelerometer message is a few scalars and one packed array of about a thousand
doubles. Decoding it into a message object and converting the repeated field to numpy costs a
Python step per sample, yet a packed ``double`` field already *is* the little-endian array
(Protocol Buffers, "Encoding": packed repeated fields, wire type LEN). :class:`WireReader` walks
the record keys (varint tag = field number << 3 | wire type) and returns the named fields, the
packed numeric arrays as numpy views of the message bytes.

Only flat layouts are read: a field of message, group, enum or bool type, or a packed array of
varints, makes :func:`wire_reader` return None, and a message whose bytes do not match the
declared types (an unpacked repeated field, an unknown wire type, field number 0, a cut
record) makes :meth:`WireReader.read` return None; the caller then decodes it with the message
classes. Fields nobody asked for are skipped by their wire type and not validated (invalid
UTF-8 in an unused string is not an error here, as it is for the message classes).
"""

from __future__ import annotations

import struct
from collections.abc import Mapping
from typing import Any

import numpy as np

# wire types (Protocol Buffers, "Encoding", message structure)
WT_VARINT, WT_I64, WT_LEN, WT_I32 = 0, 1, 2, 5

# field types, google.protobuf.descriptor.FieldDescriptor.TYPE_* (descriptor.proto)
_DOUBLE, _FLOAT, _INT64, _UINT64, _INT32, _FIXED64, _FIXED32 = 1, 2, 3, 4, 5, 6, 7
_STRING, _BYTES, _UINT32, _SFIXED32, _SFIXED64, _SINT32, _SINT64 = 9, 12, 13, 15, 16, 17, 18
_LABEL_REPEATED = 3
_MASK64 = (1 << 64) - 1

#: fixed-width field types → (wire type, struct format, numpy dtype of a packed array)
_FIXED = {
    _DOUBLE: (WT_I64, "<d", "<f8"), _FIXED64: (WT_I64, "<Q", "<u8"),
    _SFIXED64: (WT_I64, "<q", "<i8"), _FLOAT: (WT_I32, "<f", "<f4"),
    _FIXED32: (WT_I32, "<I", "<u4"), _SFIXED32: (WT_I32, "<i", "<i4"),
}
_VARINT_TYPES = {_INT64: "signed", _INT32: "signed32", _UINT64: "unsigned",
                 _UINT32: "unsigned32", _SINT64: "zigzag", _SINT32: "zigzag32"}
#: valid field numbers are 1 … 2**29 - 1 (Protocol Buffers, "Field numbers")
_MAX_FIELD = (1 << 29) - 1


class _Cut(Exception):
    """The bytes end inside a record."""


def varint(buf: memoryview, i: int) -> tuple[int, int]:
    """(value, next offset) of the base-128 varint at ``buf[i]`` (little-endian groups of 7)."""
    out = shift = 0
    try:
        while True:
            b = buf[i]
            i += 1
            out |= (b & 0x7F) << shift
            if b < 0x80:
                return out, i
            shift += 7
            if shift > 63:
                raise _Cut
    except IndexError:
        raise _Cut from None


def encode_varint(n: int) -> bytes:
    """The base-128 varint of a non-negative integer (the inverse of :func:`varint`)."""
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if not n:
            out.append(b)
            return bytes(out)
        out.append(b | 0x80)


class _Field:
    __slots__ = ("name", "kind", "wire", "fmt", "dtype", "itemsize", "repeated", "default")

    def __init__(self, fd: Any) -> None:
        self.name = fd.name
        repeated = getattr(fd, "is_repeated", None)  # protobuf >= 6.31; ``label`` before
        self.repeated = bool(repeated) if repeated is not None else fd.label == _LABEL_REPEATED
        ftype = fd.type
        self.fmt = self.dtype = None
        self.itemsize = 0
        if ftype in _FIXED:
            self.kind = "fixed"
            self.wire, self.fmt, self.dtype = _FIXED[ftype]
            self.itemsize = 8 if self.wire == WT_I64 else 4
        elif ftype in _VARINT_TYPES and not self.repeated:  # packed varints: left to protobuf
            self.kind, self.wire = _VARINT_TYPES[ftype], WT_VARINT
        elif ftype in (_STRING, _BYTES):
            self.kind, self.wire = ("string" if ftype == _STRING else "bytes"), WT_LEN
        else:
            raise LookupError(ftype)
        self.default = None if self.repeated else fd.default_value


class WireReader:
    """Reads the named top-level fields of one protobuf message type from its wire bytes."""

    def __init__(self, fields: Mapping[int, _Field]) -> None:
        self._fields = dict(fields)
        self._defaults = {f.name: f.default for f in self._fields.values() if not f.repeated}
        self._repeated = [f for f in self._fields.values() if f.repeated]

    def read(self, buf: memoryview) -> dict[str, Any] | None:
        """``{field name: value}`` of the named fields (absent ones at their default, a
        repeated one as a tuple, or a numpy view of ``buf`` for packed numbers); None when the
        bytes are not a plain encoding of the declared types."""
        try:
            return self._read(buf)
        except (_Cut, IndexError, struct.error, UnicodeDecodeError, ValueError):
            return None

    def _read(self, buf: memoryview) -> dict[str, Any] | None:
        out = dict(self._defaults)
        parts: dict[str, list[Any]] = {f.name: [] for f in self._repeated}
        fields = self._fields
        n = len(buf)
        i = 0
        while i < n:
            key = buf[i]
            if key < 0x80:
                i += 1
            else:
                key, i = varint(buf, i)
            wt = key & 7
            number = key >> 3
            if not 0 < number <= _MAX_FIELD:
                return None  # corrupt bytes (an all-zero body would read as all defaults)
            f = fields.get(number)
            if wt == WT_VARINT:
                value, i = varint(buf, i)
                value &= _MASK64  # a 10-byte varint may carry bits above 64; protobuf drops them
            elif wt == WT_LEN:
                size = buf[i]
                if size < 0x80:
                    i += 1
                else:
                    size, i = varint(buf, i)
                start, i = i, i + size
            elif wt == WT_I64:
                start, i = i, i + 8
            elif wt == WT_I32:
                start, i = i, i + 4
            else:  # groups (3, 4) or invalid
                return None
            if i > n:
                raise _Cut
            if f is None:
                continue  # a field nobody asked for
            if f.kind == "fixed" and f.repeated:
                if wt != WT_LEN or size % f.itemsize:
                    return None  # a repeated number written unpacked: not for this path
                parts[f.name].append(
                    np.frombuffer(buf, dtype=f.dtype, count=size // f.itemsize, offset=start)
                )
                continue
            if wt != f.wire:
                return None
            if f.kind == "fixed":
                value = struct.unpack_from(f.fmt, buf, start)[0]
            elif f.kind == "string":
                value = str(buf[start:i], "utf-8")
            elif f.kind == "bytes":
                value = buf[start:i]
            elif f.kind == "signed":
                value = value - (1 << 64) if value >> 63 else value
            elif f.kind == "zigzag":
                value = (value >> 1) ^ -(value & 1)
            elif f.kind == "signed32":  # a 32-bit field keeps the low 32 bits of the varint
                value &= 0xFFFFFFFF
                value = value - (1 << 32) if value >> 31 else value
            elif f.kind == "unsigned32":
                value &= 0xFFFFFFFF
            elif f.kind == "zigzag32":
                value &= 0xFFFFFFFF
                value = (value >> 1) ^ -(value & 1)
            if f.repeated:
                parts[f.name].append(value)
            else:
                out[f.name] = value  # the last occurrence of a scalar wins
        for f in self._repeated:
            got = parts[f.name]
            if f.kind != "fixed":
                out[f.name] = tuple(got)
            elif len(got) == 1:
                out[f.name] = got[0]
            else:
                out[f.name] = np.concatenate(got) if got else np.empty(0, dtype=f.dtype)
        return out


def wire_reader(descriptor: Any, names: list[str]) -> WireReader | None:
    """A :class:`WireReader` for the top-level fields ``names`` of a message ``descriptor``
    (``google.protobuf.descriptor.Descriptor``), or None when one of them is not a flat field
    this module reads (a nested message, an enum, a bool, a packed varint array)."""
    by_name = getattr(descriptor, "fields_by_name", None)
    if by_name is None:
        return None
    fields: dict[int, _Field] = {}
    for name in names:
        fd = by_name.get(name)
        if fd is None:
            return None
        try:
            fields[fd.number] = _Field(fd)
        except (LookupError, AttributeError):  # a type not read here, or another descriptor API
            return None
    return WireReader(fields)
