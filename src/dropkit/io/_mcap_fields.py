"""Recognise which message field holds what: loggers spell the same things differently.

A *role* is what the reader needs from a message; each role has the spellings found in the wild
(:data:`SPELLINGS`), tried in order (``fields`` hint first). A decoded message may be a JSON
``dict``, a protobuf message or a ROS 2 message (``SimpleNamespace`` with ``__slots__``);
:func:`get_path` reads a dotted path from any of them. Foxglove's ``RawAudio`` (``timestamp``,
``data`` bytes interleaved little-endian, ``format``, ``sample_rate``, ``number_of_channels``)
and ROS 2 ``sensor_msgs/msg/Imu`` (``header.stamp``, ``linear_acceleration``) are recognised
without hints.
"""

from __future__ import annotations

import base64
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Any, NamedTuple

import numpy as np

MISSING: Any = object()

#: role → spellings, tried in this order (``{axis}`` is the ``axis`` hint, default ``z``)
SPELLINGS: Mapping[str, tuple[str, ...]] = {
    "t0": ("t0_ns", "t0", "timestamp", "header.stamp", "stamp", "time"),  # device time
    "fs": ("sample_rate_hz", "sample_rate", "fs", "fs_hz"),  # Hz
    "samples": ("samples", "data", "values"),  # numeric array, or raw little-endian bytes
    "value": ("value", "linear_acceleration.{axis}"),  # one sample per message
    "unit": ("unit", "units"),
    "channel_names": ("channel_names",),
    "number_of_channels": ("number_of_channels", "n_channels", "num_channels"),
    "format": ("format", "dtype", "sample_format"),  # of raw bytes, e.g. ``pcm-s16``
}
ROLES: tuple[str, ...] = tuple(SPELLINGS)

#: raw-bytes sample formats → little-endian numpy dtype (Foxglove RawAudio uses ``pcm-s16``)
RAW_FORMATS: Mapping[str, str] = {
    "pcm-s16": "<i2", "s16": "<i2", "s16le": "<i2", "int16": "<i2",
    "pcm-s32": "<i4", "s32": "<i4", "s32le": "<i4", "int32": "<i4",
    "pcm-f32": "<f4", "f32": "<f4", "f32le": "<f4", "float32": "<f4", "float": "<f4",
    "pcm-f64": "<f8", "f64": "<f8", "f64le": "<f8", "float64": "<f8", "double": "<f8",
}

_SEC_NAMES = ("sec", "seconds", "secs")
_NSEC_NAMES = ("nanosec", "nsec", "nanos", "nanoseconds")


def get_path(obj: Any, path: str) -> Any:
    """Value at dotted ``path`` in a dict / protobuf / ROS 2 message, else :data:`MISSING`."""
    for part in path.split("."):
        obj = obj.get(part, MISSING) if isinstance(obj, Mapping) else getattr(obj, part, MISSING)
        if obj is MISSING:
            return MISSING
    return obj


def _children(obj: Any) -> list[tuple[str, Any]] | None:
    """Named sub-fields of a composite value, None for a leaf."""
    if isinstance(obj, Mapping):
        return list(obj.items())
    desc = getattr(obj, "DESCRIPTOR", None)
    if desc is not None and hasattr(desc, "fields"):  # protobuf message
        return [(f.name, getattr(obj, f.name)) for f in desc.fields]
    slots = getattr(type(obj), "__slots__", None)
    if slots and not isinstance(obj, (str, bytes)):
        return [(s, getattr(obj, s, None)) for s in slots]
    return None


def field_paths(obj: Any, *, depth: int = 3) -> list[str]:
    """Dotted paths of every field of a decoded message (composites and their leaves)."""
    out: list[str] = []

    def walk(value: Any, prefix: str, level: int) -> None:
        kids = _children(value)
        if kids is None or level >= depth:
            return
        for name, child in kids:
            path = f"{prefix}{name}"
            out.append(path)
            walk(child, path + ".", level + 1)

    walk(obj, "", 0)
    return out


def timestamp_ns(value: Any) -> int | None:
    """Integer ns of a ``{sec, nanosec}``-like composite (ROS Time, protobuf Timestamp, JSON)."""
    for s_name in _SEC_NAMES:
        sec = get_path(value, s_name)
        if sec is not MISSING and not isinstance(sec, (dict, str)):
            nsec = next((v for n in _NSEC_NAMES if (v := get_path(value, n)) is not MISSING), 0)
            return int(sec) * 1_000_000_000 + int(nsec)
    return None


def t0_scale_from_name(path: str) -> int | None:
    """ns per unit of a numeric time field from its name suffix (``t0_ns`` → 1), else None."""
    leaf = path.rsplit(".", 1)[-1].lower()
    return next((scale for suffix, scale in (("_ns", 1), ("_us", 1_000), ("_ms", 1_000_000),
                                             ("_s", 1_000_000_000)) if leaf.endswith(suffix)), None)


def t0_scale_from_magnitude(value: float) -> int:
    """ns per unit of an unsuffixed numeric time: epoch ns ≈ 1.7e18, µs ≈ 1.7e15, ms ≈ 1.7e12,
    s ≈ 1.7e9 — the thresholds sit three decades apart between those."""
    v = abs(float(value))
    return next((scale for floor, scale in ((1e17, 1), (1e14, 1_000), (1e11, 1_000_000))
                 if v >= floor), 1_000_000_000)


@dataclass(frozen=True)
class FieldPlan:
    """Which field of a topic's messages plays which role (dotted paths, None when absent)."""

    t0: str | None
    fs: str | None
    samples: str | None
    value: str | None
    unit: str | None
    channel_names: str | None
    number_of_channels: str | None
    format: str | None
    hints_used: tuple[str, ...] = ()  # roles whose ``fields`` hint matched a field here

    @property
    def batched(self) -> bool:
        return self.samples is not None

    def to_dict(self) -> dict[str, str]:
        return {r: getattr(self, r) for r in ROLES if getattr(self, r) is not None}

    def missing_hints(self, fields: Mapping[str, str] | None) -> list[str]:
        return [r for r in (fields or {}) if r not in self.hints_used]


class FieldError(Exception):
    """The message layout is not recognised; ``str()`` lists the fields found (for ReaderError)."""


def make_plan(obj: Any, *, fields: Mapping[str, str] | None = None, axis: str = "z") -> FieldPlan:
    """Recognise the roles in a decoded message ``obj``.

    Parameters
    ----------
    obj : dict, protobuf message or ROS 2 message
        The first decoded message of a topic.
    fields : mapping role → dotted field name, optional
        Wins over recognition (the ``fields`` reader hint; CLI ``--field samples=payload``).
    axis : {"x", "y", "z"}
        Component of ``linear_acceleration`` used for ROS 2 IMU messages.

    Raises
    ------
    FieldError
        Neither samples nor a per-sample value is found, or the message has no device time.
        (A hinted field this message lacks is not an error here: the hint may be meant for
        another topic; :func:`dropkit.io.mcap.read` refuses a hint no topic matches.)
    """
    fields = dict(fields or {})
    unknown = set(fields) - set(ROLES)
    if unknown:
        raise FieldError(f"unknown role(s) {sorted(unknown)} in the fields hint (roles: "
                         f"{', '.join(ROLES)})")
    paths = field_paths(obj)
    lowered = {p.lower(): p for p in paths}
    chosen: dict[str, str | None] = {}
    used: list[str] = []
    for role in ROLES:
        if role in fields and get_path(obj, fields[role]) is not MISSING:
            chosen[role] = fields[role]
            used.append(role)
            continue
        # a hint that matches nothing here may be meant for another topic: recognise as usual
        # (the reader refuses a hint that matches no topic at all)
        spelt = (lowered.get(s.format(axis=axis).lower()) for s in SPELLINGS[role])
        chosen[role] = next((hit for hit in spelt if hit is not None), None)
    if chosen["samples"] is None and chosen["value"] is None:
        raise FieldError("no samples found (looked for samples/data/values or a per-sample value/"
                         f"linear_acceleration.{axis}); fields: {', '.join(paths) or 'none'}; "
                         "map them with the fields hint, e.g. fields={'samples': '<field>', "
                         "'t0': '<field>'}")
    if chosen["t0"] is None:
        raise FieldError("no device time found (looked for t0_ns/t0/timestamp/header.stamp; "
                         "log_time is the logger's receive time and is not used); fields: "
                         f"{', '.join(paths)}; map it with the fields hint, e.g. "
                         "fields={'t0': '<field>'}")
    return FieldPlan(**chosen, hints_used=tuple(used))


class Extracted(NamedTuple):
    """What one message contributed: its time, rate, samples (n,) or (n, m) and labels."""

    t0: Any  # int ns (composite timestamps) or the raw number (scale decided later)
    fs_hz: float | None
    values: np.ndarray
    unit: str | None
    names: tuple[str, ...] | None
    m: int = 1
    raw_pending: bool = False  # values are raw bytes (uint8), dtype decided after the scan
    t0_is_ns: bool = False  # t0 came from a composite/ISO timestamp, already integer ns


def _as_bytes(v: Any) -> bytes | None:
    if isinstance(v, (bytes, bytearray, memoryview)):
        return bytes(v)
    if isinstance(v, str):  # JSON carries bytes as base64 (Foxglove JSON schemas do)
        try:
            return base64.b64decode(v, validate=True)
        except ValueError:
            return None
    return None


def _getter(path: str | None) -> Callable[[Any], Any]:
    """``get_path`` bound to one path, with a fast route for a top-level field."""
    if path is None:
        return lambda obj: MISSING
    if "." in path:
        return lambda obj: get_path(obj, path)

    def get(obj: Any) -> Any:
        return obj.get(path, MISSING) if type(obj) is dict else getattr(obj, path, MISSING)

    return get


def make_extractor(plan: FieldPlan, *, dtype: str | None = None) -> Callable[[Any], Extracted]:
    """A function reading one decoded message with ``plan``.

    Raw bytes are decoded with the message's ``format`` field, else ``dtype`` (the reader hint);
    without either they are kept as bytes and :func:`~dropkit.io._mcap_timeline.decide_raw_dtype`
    picks float32 or float64 from the device time steps once all messages are in.
    """
    getters = {role: _getter(getattr(plan, role)) for role in ROLES}
    get_t0, get_samples, get_value = getters["t0"], getters["samples"], getters["value"]

    def time_of(obj: Any) -> tuple[Any, bool]:
        v = get_t0(obj)
        if v is MISSING:
            raise FieldError(f"message without its time field {plan.t0!r}")
        if isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool):
            return v, False
        ns = timestamp_ns(v)
        if ns is None:
            if isinstance(v, str):
                return _iso_ns(v, plan.t0), True  # type: ignore[arg-type]
            raise FieldError(f"time field {plan.t0!r} is not a number or a timestamp: {v!r}")
        return ns, True

    def opt(obj: Any, role: str) -> Any:
        v = getters[role](obj)
        return None if v is MISSING else v

    def extract(obj: Any) -> Extracted:
        try:
            return _extract(obj)
        except (TypeError, ValueError, OverflowError) as exc:  # e.g. null in a sample array
            raise FieldError(f"unreadable field value ({type(exc).__name__}: {exc})") from exc

    def _extract(obj: Any) -> Extracted:
        t0, is_ns = time_of(obj)
        fs = opt(obj, "fs")
        fs_hz = float(fs) if fs not in (None, 0, "") else None
        unit = opt(obj, "unit")
        unit = str(unit) if unit not in (None, "") else None
        names_v = opt(obj, "channel_names")
        names = tuple(str(n) for n in names_v) if names_v else None
        m_v = opt(obj, "number_of_channels")
        m = int(m_v) if m_v else (len(names) if names else 1)
        if plan.samples is not None:
            raw = get_samples(obj)
            if raw is MISSING:
                raise FieldError(f"message without its samples field {plan.samples!r}")
            buf = _as_bytes(raw)
            if buf is not None:
                code = _dtype_code(opt(obj, "format"), dtype)
                if code is None:
                    return Extracted(t0, fs_hz, np.frombuffer(buf, np.uint8), unit, names, m,
                                     True, is_ns)
                if len(buf) % (np.dtype(code).itemsize * m):
                    raise FieldError(f"{len(buf)} raw bytes are not whole {code} samples of "
                                     f"{m} channel(s)")
                values = np.frombuffer(buf, dtype=code)
            else:
                values = np.asarray(raw, dtype=np.float64).reshape(-1)
            if m > 1:
                if values.size % m:
                    raise FieldError(f"{values.size} samples do not split into {m} interleaved "
                                     "channels")
                values = values.reshape(-1, m)
        else:
            v = get_value(obj)
            if v is MISSING:
                raise FieldError(f"message without its value field {plan.value!r}")
            values = np.asarray([v], dtype=np.float64)
        return Extracted(t0, fs_hz, values, unit, names, m, False, is_ns)

    return extract


def _dtype_code(fmt: Any, hint: str | None) -> str | None:
    for source in (fmt, hint):
        if source not in (None, ""):
            code = RAW_FORMATS.get(str(source).strip().lower())
            if code is None:
                raise FieldError(f"unknown raw sample format {source!r} (known: "
                                 f"{', '.join(RAW_FORMATS)})")
            return code
    return None


def datetime_ns(t: datetime) -> int:
    """Integer ns since the Unix epoch of ``t`` (UTC when it has no zone), exact to the µs."""
    t = t if t.tzinfo is not None else t.replace(tzinfo=UTC)
    return (t - datetime(1970, 1, 1, tzinfo=UTC)) // timedelta(microseconds=1) * 1_000


def _iso_ns(text: str, path: str) -> int:
    try:
        return datetime_ns(datetime.fromisoformat(text.replace("Z", "+00:00")))
    except ValueError as exc:
        raise FieldError(f"time field {path!r}: {text!r} is not an ISO 8601 time") from exc


def names_from_metadata(meta: Mapping[str, str], m: int) -> tuple[str, ...] | None:
    """Sub-channel names from channel metadata ``channel_names`` (comma-separated)."""
    raw = meta.get("channel_names")
    if not raw:
        return None
    names = tuple(s.strip() for s in raw.split(","))
    return names if len(names) == m else None


def positions_from_metadata(meta: Mapping[str, str], m: int) -> Sequence[str | None]:
    """Per-sub-channel positions from metadata ``position`` (m = 1) or ``positions`` (CSV)."""
    if m == 1 and meta.get("position"):
        return (meta["position"].strip().lower(),)
    raw = meta.get("positions")
    if raw:
        parts = [s.strip().lower() for s in raw.split(",")]
        if len(parts) == m:
            return parts
    return (None,) * m
