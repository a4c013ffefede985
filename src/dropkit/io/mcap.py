"""MCAP reader: accelerometer logs written by ROS 2, Foxglove-style or custom loggers.

What it reads
-------------
* message encodings ``json``, ``protobuf`` (schema = FileDescriptorSet) and ``cdr`` (ROS 2,
  schema = ros2msg), decoded with ``mcap-protobuf-support`` / ``mcap-ros2-support``;
* **batched** messages, a block of samples with its start time and rate (``t0_ns`` +
  ``sample_rate_hz`` + ``samples``, Foxglove ``RawAudio``-like raw bytes, …), possibly several
  interleaved channels per message (``channel_names`` / ``number_of_channels``);
* **per-sample** messages, e.g. ROS 2 ``sensor_msgs/msg/Imu``: one sample per message at
  ``header.stamp``; ``linear_acceleration.z`` unless the ``axis`` hint says otherwise.

Field spellings are recognised by :mod:`dropkit.io._mcap_fields`; the ``fields`` hint maps the
rest. Time and gaps are handled by :mod:`dropkit.io._mcap_timeline`: sample time is the device's
(``t0 + n/fs`` or ``header.stamp``), never ``log_time``; messages are sorted by it; missing
messages leave NaN-filled gaps, flagged ``"gaps"`` and described in ``meta["gaps"]``.

Gravity: a ROS 2 IMU reports the specific force, so a level sensor's ``linear_acceleration.z``
reads about +9.81 m/s² at rest. The reader keeps what the sensor said — the store holds the raw
signal and DC removal is the DSP's job (``dropkit.dsp.event_window`` removes the mean).

Faulty input is read as far as it is sound, flagged, described in ``meta`` and warned about
(:class:`McapSalvageWarning`); ``strict=True`` refuses it (:mod:`dropkit.io._mcap_faults` lists
the flags): a truncated file (power loss while logging) is salvaged up to the last complete
chunk or message (``"salvaged"``); a damaged chunk (CRC mismatch, unknown compression, data that
does not inflate or inflates to more than its header states or ``max_chunk_bytes`` allows) is
skipped and reading goes on after it (``"damaged_chunks"``); a message that does not decode (a
cut-off first message, a garbled one) is skipped and counted per topic
(``"undecodable_messages"``), and a topic none of whose first messages decode
(:data:`~dropkit.io._mcap_faults.FIRST_MESSAGE_ATTEMPTS`) is skipped whole
(``meta["skipped_topics"]``). Their samples are missing: a NaN gap (``"gaps"``) where later
samples of the topic follow. A file with nothing complete in it is always refused.
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import numpy as np

from dropkit.errors import DropkitError, ReaderError
from dropkit.io import _mcap_faults as faults
from dropkit.io import _mcap_fields as mf
from dropkit.io import _mcap_timeline as tl
from dropkit.io._mcap_faults import McapSalvageWarning
from dropkit.io._mcap_inflate import max_chunk_bytes_from_env
from dropkit.io._mcap_scan import NotMcapError, ScanResult, has_magic, scan
from dropkit.io.naming import infer_position, uniquify
from dropkit.recording import POSITIONS, Channel, Recording
from dropkit.units import SI_QUANTITY, to_si

#: ROS 2 IMU schema names; REP-103 / sensor_msgs define linear_acceleration in m/s²
_IMU_SCHEMAS = ("sensor_msgs/msg/Imu", "sensor_msgs/Imu")
#: device times before 2000-01-01T00:00:00Z are taken as a relative clock (since boot), not UTC
_EPOCH_CLOCK_FROM_NS = 946_684_800 * 1_000_000_000


def sniff(path: str | Path) -> bool:
    """True when ``path`` starts with the MCAP magic bytes. Never raises."""
    return has_magic(Path(path))


@dataclass
class _Source:
    """Messages of one MCAP channel, as extracted (converted to a Track at the end). The
    ``first`` message's rate, unit, labels and layout hold for every message of the channel."""

    channel_id: int
    topic: str
    schema_name: str
    encoding: str
    metadata: dict[str, str]
    plan: mf.FieldPlan
    decode: Callable[[bytes], Any]
    extract: Callable[[Any], mf.Extracted]
    first: mf.Extracted
    # raw bytes of undecided dtype stay a list (re-viewed later); the rest is packed
    blocks: tl.BlockStore | list[np.ndarray]
    field_names: tuple[str, ...] = ()
    t0: list[Any] = field(default_factory=list)
    seq: list[int] = field(default_factory=list)  # arrival number of each block (file order)
    undecodable: faults.Undecodable = field(default_factory=faults.Undecodable)

    def add(self, ex: mf.Extracted, seq: int) -> None:
        """Append one message's samples."""
        f = self.first
        if ex is not f and not math.isclose(ex.fs_hz or 0.0, f.fs_hz or 0.0, rel_tol=1e-9):
            raise DropkitError(f"sample rate changes within the topic ({f.fs_hz} → "
                               f"{ex.fs_hz} Hz)")
        if ex.unit != f.unit:
            raise DropkitError(f"unit changes within the topic ({f.unit} → {ex.unit})")
        if ex.m != f.m:
            raise DropkitError(f"number of channels changes ({f.m} → {ex.m})")
        self.t0.append(ex.t0)
        self.seq.append(seq)
        self.blocks.append(ex.values)


def _decoder_for(channel: Any, schema: Any) -> Callable[[bytes], Any]:
    """The channel's message decoder; a message it cannot decode raises
    :class:`~dropkit.io._mcap_faults.UndecodableError`."""
    enc = channel.message_encoding
    lib: Callable[[Any], Any] | None = json.loads
    if enc == "protobuf":
        from mcap_protobuf.decoder import DecoderFactory as ProtobufFactory

        lib = ProtobufFactory().decoder_for(enc, schema)
    elif enc == "cdr":
        from mcap_ros2.decoder import DecoderFactory as Ros2Factory

        lib = Ros2Factory().decoder_for(enc, schema)
    elif enc != "json":
        raise DropkitError(f"message encoding {enc!r} is not supported (json, protobuf, cdr)")
    if lib is None:
        raise DropkitError(f"no decoder for encoding {enc!r} with schema "
                           f"{getattr(schema, 'encoding', None)!r} {getattr(schema, 'name', '')!r}")

    def decode(data: Any) -> Any:
        try:  # protobuf parses the memoryview itself; json and cdr want bytes
            return lib(data if enc == "protobuf" else bytes(data))
        except Exception as exc:  # decoder libraries raise their own types; keep the cause
            raise faults.UndecodableError(f"cannot decode {enc} message "
                                          f"({type(exc).__name__}: {exc})") from exc

    return decode


def read(path: str | Path, *, fs_hz: float | None = None, units: str | None = None,
         channel_map: Mapping[str, str] | None = None, fields: Mapping[str, str] | None = None,
         strict: bool = False, topics: Sequence[str] | None = None, axis: str = "z",
         dtype: str | None = None, align: str = "intersection", validate_crcs: bool = True,
         max_gap_s: float | None = None, max_chunk_bytes: int | None = None,
         **_other_hints: Any) -> Recording:
    """Read an MCAP log into a :class:`~dropkit.recording.Recording` (SI units).

    Parameters
    ----------
    path : path-like
        The ``.mcap`` file.
    fs_hz : float, optional
        Sample rate, Hz, used only when the messages do not carry one (per-sample messages;
        estimated from the stamps when not given either — see ``meta["fs_source"]``).
    units : str, optional
        Unit of all channels when neither the messages (``unit``) nor the channel metadata
        (``unit``) say it. ROS 2 IMU data is m/s² by definition.
    channel_map : mapping name → position, optional
        Wins over the channel metadata ``position`` and over the topic name. Keys may be the
        channel name, the topic, or the topic's last segment.
    fields : mapping role → field name, optional
        Field names the recogniser does not know, e.g. ``{"samples": "payload"}``; roles are
        listed in :mod:`dropkit.io._mcap_fields`. A hint applies to the topics whose messages
        have that field (others are recognised as usual); a hint no topic matches is an error.
    strict : bool
        Refuse faulty files (:mod:`dropkit.io._mcap_faults`) and gaps instead of salvaging,
        skipping or NaN-filling.
    topics : sequence of str, optional
        Read only these topics.
    axis : {"x", "y", "z"}
        IMU ``linear_acceleration`` component (default ``z``); gravity is not removed (a level
        IMU's z reads ≈ +9.81 m/s² at rest, see the module docstring).
    dtype : str, optional
        Sample format of raw-bytes samples without a ``format`` field (``float32``,
        ``float64``, ``pcm-s16``, …); inferred from the time steps when not given.
    align : {"intersection", "union"}
        How channels with different start/end times share one grid (see
        :mod:`dropkit.io._mcap_timeline`).
    validate_crcs : bool
        Check chunk CRCs (a chunk whose CRC does not match is skipped as damaged).
    max_gap_s : float, optional
        Most NaN, s, a topic may need for its gaps (and, with ``align="union"``, its padding);
        default :func:`~dropkit.io._mcap_timeline.gap_limit_s`: 100 × the topic's duration,
        at least 60 s, at most 3600 s. More is refused as a device clock fault.
    max_chunk_bytes : int, optional
        Most bytes one chunk may inflate to (its memory while it is read); a chunk whose
        data inflates to more — or to more than its header states — is skipped as damaged,
        inflation stopping there. Default: the environment variable
        ``DROPKIT_MCAP_MAX_CHUNK_BYTES`` when set, else the larger of 256 MiB and 64 × the
        chunk's compressed size (:func:`dropkit.io._mcap_inflate.chunk_limit`).

    Returns
    -------
    Recording
        ``data`` in SI, ``t0`` = device time of the first sample (UTC), ``meta`` with
        ``header``, ``topics``, ``t0_ns`` and, when they apply, ``gaps``, ``alignment`` and
        the fault entries of :mod:`dropkit.io._mcap_faults`; flags ``"gaps"``, ``"nan"`` and
        those of the faults.

    Raises
    ------
    ReaderError
        Not an MCAP, empty, nothing complete, unrecognised messages, inconsistent times.
    """
    path = Path(path)
    if not path.is_file():
        raise ReaderError(path, "no such file")
    if path.stat().st_size == 0:
        raise ReaderError(path, "empty file (0 bytes): not an MCAP recording")
    if axis not in ("x", "y", "z"):
        raise ReaderError(path, f"axis must be x, y or z, not {axis!r}")
    if max_chunk_bytes is None:
        try:
            max_chunk_bytes = max_chunk_bytes_from_env()
        except ValueError as exc:
            raise ReaderError(path, str(exc)) from None
    elif isinstance(max_chunk_bytes, bool) or not isinstance(max_chunk_bytes, int) or (
            max_chunk_bytes <= 0):
        raise ReaderError(path, f"max_chunk_bytes must be a positive whole number of bytes, "
                                f"not {max_chunk_bytes!r}")
    wanted_topics = set(topics) if topics is not None else None
    res = ScanResult()
    sources, skipped = _collect(path, res, wanted_topics, fields=fields, axis=axis,
                                dtype=dtype, validate_crcs=validate_crcs,
                                max_chunk_bytes=max_chunk_bytes)
    meta: dict[str, Any] = {"header": res.header}
    if res.metadata:
        meta["mcap_metadata"] = res.metadata
    if res.unknown_records:  # application records, skipped (or a damaged record header)
        meta["mcap_unknown_records"] = {f"0x{k:02x}": v for k, v in res.unknown_records.items()}
    flags, notes = faults.check(path, res, sources, skipped, meta, strict=strict,
                                wanted_topics=wanted_topics)
    for role, name in (fields or {}).items():
        if all(role in src.plan.missing_hints(fields) for src in sources.values()):
            found = "; ".join(f"{s.topic}: {', '.join(s.field_names)}" for s in sources.values())
            raise ReaderError(path, f"field {name!r} (hinted for {role}) is in no topic — {found}")
    try:
        rec = _assemble(sources, meta, flags, fs_hz=fs_hz, units=units,
                        channel_map=channel_map, strict=strict, dtype=dtype, align=align,
                        max_gap_s=max_gap_s)
    except (tl.TimelineError, DropkitError) as exc:
        if isinstance(exc, ReaderError):
            raise
        raise ReaderError(path, str(exc)) from exc
    except MemoryError as exc:  # gaps are bounded, yet a long recording may not fit
        raise ReaderError(path, "not enough memory for the recording's samples (read fewer "
                                "topics with the topics hint)") from exc
    for note in notes:
        warnings.warn(McapSalvageWarning(note), stacklevel=2)
    return rec


def _collect(path: Path, res: ScanResult, wanted_topics: set[str] | None, *,
             fields: Mapping[str, str] | None, axis: str, dtype: str | None,
             validate_crcs: bool, max_chunk_bytes: int | None,
             ) -> tuple[dict[int, _Source], dict[int, dict[str, Any]]]:
    """Scan the file: one :class:`_Source` per recognised channel, reasons for the others."""
    sources: dict[int, _Source] = {}
    skipped: dict[int, dict[str, Any]] = {}
    undecodable: dict[int, faults.Undecodable] = {}

    def wanted(cid: int) -> bool:
        ch = res.channels.get(cid)
        return cid not in skipped and (wanted_topics is None or ch is None
                                       or ch.topic in wanted_topics)

    try:
        with open(path, "rb") as fh:
            for n, msg in enumerate(scan(fh, res, validate_crcs=validate_crcs, wanted=wanted,
                                              max_chunk_bytes=max_chunk_bytes)):
                cid = msg.channel_id
                if cid in skipped:  # messages of a chunk filtered before the topic was skipped
                    continue
                bad = undecodable.setdefault(cid, faults.Undecodable())
                bad.seen += 1
                src = sources.get(cid)
                if src is None:
                    src = _new_source(path, msg, n, res, skipped, bad, fields=fields,
                                      axis=axis, dtype=dtype)
                    if src is not None:
                        sources[cid] = src
                    continue
                try:
                    ex = src.extract(src.decode(msg.data))
                except (faults.UndecodableError, mf.FieldError) as exc:
                    bad.note(exc)  # a cut or garbled message: skipped and counted, not fatal
                    continue
                try:
                    src.add(ex, n)
                except DropkitError as exc:
                    raise ReaderError(path, f"topic {src.topic}, message {bad.seen}: "
                                            f"{exc}") from exc
    except NotMcapError:
        raise ReaderError(path, faults.not_mcap_reason(path)) from None
    except OSError as exc:
        raise ReaderError(path, f"cannot read: {exc.strerror or exc}") from exc
    for cid, bad in undecodable.items():
        if cid not in sources and cid not in skipped:  # fewer messages than the attempts
            skipped[cid] = faults.skip_entry(res.channels[cid], res, bad)
    # several MCAP channels on one topic (two logger processes): "/t", "/t#2", … as labels
    labels = uniquify([src.topic for src in sources.values()], "#")
    for src, label in zip(sources.values(), labels, strict=True):
        src.topic, src.undecodable = label, undecodable[src.channel_id]
    return sources, skipped


def _new_source(path: Path, msg: Any, n: int, res: ScanResult, skipped: dict[int, dict[str, Any]],
                bad: faults.Undecodable, *, fields: Mapping[str, str] | None, axis: str,
                dtype: str | None) -> _Source | None:
    """The source of a channel from its first message that decodes and fits a field plan;
    None while its first messages do not (each counted in ``bad``; after
    :data:`~dropkit.io._mcap_faults.FIRST_MESSAGE_ATTEMPTS` the channel is skipped)."""
    ch = res.channels.get(msg.channel_id)
    if ch is None:
        raise ReaderError(path, f"message on channel id {msg.channel_id} without its Channel "
                                "record")
    schema = res.schemas.get(ch.schema_id) if ch.schema_id else None
    schema_name = schema.name if schema is not None else ""
    try:
        decode = _decoder_for(ch, schema)
    except DropkitError as exc:  # no decoder for the encoding: no message of it will decode
        skipped[ch.id] = {"topic": ch.topic, "schema": schema_name, "reason": str(exc)}
        return None
    try:
        obj = decode(msg.data)
        plan = mf.make_plan(obj, fields=fields, axis=axis)
    except (faults.UndecodableError, mf.FieldError) as exc:
        bad.note(exc)
        if len(bad.numbers) >= faults.FIRST_MESSAGE_ATTEMPTS:
            skipped[ch.id] = faults.skip_entry(ch, res, bad)
        return None
    extract = mf.make_extractor(plan, dtype=dtype)
    try:
        first = extract(obj)
    except mf.FieldError as exc:  # fits the plan made from it, yet not readable: a bad message
        bad.note(exc)
        return None
    src = _Source(ch.id, ch.topic, schema_name, ch.message_encoding, dict(ch.metadata), plan,
                  decode, extract, first, [] if first.raw_pending else tl.BlockStore(),
                  field_names=tuple(mf.field_paths(obj)))
    src.add(first, n)
    return src


def _unit_of(src: _Source, units: str | None) -> tuple[str, str]:
    """(unit, where it came from) — message field, channel metadata, hint, IMU definition."""
    if src.first.unit:
        return src.first.unit, "message"
    if src.metadata.get("unit"):
        return src.metadata["unit"], "channel metadata"
    if units:
        return units, "units hint"
    if src.schema_name in _IMU_SCHEMAS:
        return "m/s^2", "sensor_msgs/Imu definition"
    raise DropkitError(f"topic {src.topic}: no unit in the messages or the channel metadata; "
                       "give the units hint")


def _track_of(src: _Source, fs_hint: float | None, dtype_hint: str | None,
              fs_source: dict[str, str], max_gap_s: float | None) -> tl.Track:
    blocks = src.blocks
    lengths = tl.block_lengths(blocks)
    fs = src.first.fs_hz
    if fs is not None:
        fs_source[src.topic] = "messages"
    elif src.plan.batched and fs_hint is None:
        raise DropkitError(f"topic {src.topic}: messages carry no sample rate; give fs_hz")
    elif fs_hint is not None:
        fs = float(fs_hint)
        fs_source[src.topic] = "fs_hz hint"
    # ns per time unit: composite stamps are ns, else from the name, block durations, magnitude
    scale = 1 if src.first.t0_is_ns else mf.t0_scale_from_name(src.plan.t0 or "")
    if scale is None and fs is not None and not src.first.raw_pending:
        scale = tl.choose_scale(src.t0, lengths, fs)
    if scale is None:
        scale = mf.t0_scale_from_magnitude(src.t0[0])
    try:
        t0_ns = tl.to_ns(src.t0, scale)
    except tl.TimelineError as exc:
        raise DropkitError(f"topic {src.topic}: {exc}") from exc
    if fs is None:
        fs = tl.estimate_fs(t0_ns)
        fs_source[src.topic] = "estimated from the stamps"
    if src.first.raw_pending:
        code = dtype_hint or tl.decide_raw_dtype(t0_ns, lengths, src.first.m, fs)
        if code is None:
            raise DropkitError(f"topic {src.topic}: raw sample bytes without a format field; "
                               "cannot tell float32 from float64 from the time steps — give the "
                               "dtype hint")
        code = mf.RAW_FORMATS.get(code, code)
        item = np.dtype(code).itemsize * src.first.m
        assert isinstance(blocks, list)
        if any(b.size % item for b in blocks):
            raise DropkitError(f"topic {src.topic}: raw bytes are not whole {code} frames")
        blocks = [np.frombuffer(b, dtype=code) for b in blocks]
        if src.first.m > 1:
            blocks = [b.reshape(-1, src.first.m) for b in blocks]
    track = tl.build_track(src.topic, t0_ns, blocks, fs, src.first.m, np.asarray(src.seq),
                           max_gap_s=max_gap_s)
    src.blocks = []
    return track


def _channels_of(src: _Source, unit: str, quantity: str,
                 channel_map: Mapping[str, str] | None) -> list[Channel]:
    m = src.first.m
    names = src.first.names or mf.names_from_metadata(src.metadata, m)
    if names is None or len(names) != m:
        names = (src.topic,) if m == 1 else tuple(f"{src.topic}[{j}]" for j in range(m))
    meta_pos = mf.positions_from_metadata(src.metadata, m)
    cmap = dict(channel_map or {})
    out = []
    for j, name in enumerate(names):
        topic = src.topic.split("#", 1)[0]
        keys = [name, f"{topic}/{name}", name.rsplit("/", 1)[-1]]
        if m == 1:
            keys += [topic, topic.rstrip("/").rsplit("/", 1)[-1]]
        mapped = next((cmap[k] for k in keys if k in cmap), None)
        if mapped is not None:
            pos = str(mapped).strip().lower()
            if pos not in POSITIONS:
                raise DropkitError(f"channel_map: {mapped!r} is not one of {POSITIONS}")
        elif meta_pos[j]:
            pos = infer_position(meta_pos[j])  # type: ignore[arg-type]
        else:
            pos = infer_position(name if m > 1 else src.topic)
        out.append(Channel(name=name, position=pos, quantity=quantity, unit_in=unit))
    return out


def _assemble(sources: dict[int, _Source], meta: dict[str, Any], flags: list[str], *,
              fs_hz: float | None, units: str | None, channel_map: Mapping[str, str] | None,
              strict: bool, dtype: str | None, align: str, max_gap_s: float | None) -> Recording:
    """Units and channels first (cheap errors first), then tracks, alignment and the data."""
    units_meta: dict[str, str] = {}
    per_source: list[tuple[list[Channel], float]] = []
    topics_meta: dict[str, Any] = {}
    for src in sources.values():
        unit, where = _unit_of(src, units)
        units_meta[src.topic] = where
        try:
            factor, si = to_si(unit)
        except DropkitError as exc:
            raise DropkitError(f"topic {src.topic}: {exc}") from exc
        per_source.append((_channels_of(src, unit, SI_QUANTITY[si], channel_map), factor))
        topics_meta[src.topic] = {
            "schema": src.schema_name, "encoding": src.encoding, "messages": len(src.blocks),
            "fields": src.plan.to_dict(), "metadata": src.metadata,
        }
    fs_source: dict[str, str] = {}
    tracks = [_track_of(src, fs_hz, dtype, fs_source, max_gap_s) for src in sources.values()]
    fs = tracks[0].fs_hz
    if any(abs(t.fs_hz / fs - 1.0) > 1e-6 for t in tracks):
        rates = ", ".join(f"{t.topic}: {t.fs_hz:g} Hz" for t in tracks)
        raise DropkitError(f"topics have different sample rates ({rates}); read them separately "
                           "with the topics hint")
    al = tl.align(tracks, fs, mode=align, max_gap_s=max_gap_s)
    # gaps on the output grid (sample 0 = the recording's t0)
    gaps = [(t.topic, off + start, n) for t, off in zip(tracks, al.offsets, strict=True)
            for start, n in t.gaps if off + start < al.n_out and off + start + n > 0]
    if gaps and strict:
        topic, start, n = gaps[0]
        raise DropkitError(f"topic {topic}: {n} sample(s) missing at {start / fs:.6f} s "
                           "(strict mode refuses gaps)")
    channels: list[Channel] = []
    for k, ((chs, _), track) in enumerate(zip(per_source, tracks, strict=True)):
        padded = al.offsets[k] > 0 or al.offsets[k] + track.n_samples < al.n_out
        if track.gaps or padded:
            chs = [dataclasses.replace(c, flags=(*c.flags, "nan")) for c in chs]
        channels += chs
        topics_meta[track.topic]["n_samples"] = track.n_samples
    data = np.empty((len(channels), al.n_out), dtype=np.float64)
    rows = np.cumsum([0] + [t.m for t in tracks])[:-1].tolist()
    tl.fill(data, [(row, track, off, factor) for row, track, (_, factor), off
                   in zip(rows, tracks, per_source, al.offsets, strict=True)])
    # equal channel_names in two interleaved topics would give equal names: "a", "a#2"
    names = uniquify([c.name for c in channels], "#")
    # NaN the logger itself wrote (sensor dropout): accepted, flagged like gaps. x·x is NaN
    # exactly when a sample is (±inf squares to +inf), and 5x faster than isnan(x).any()
    with np.errstate(over="ignore", invalid="ignore"):  # huge samples overflow to inf: fine
        channels = [dataclasses.replace(c, name=name, flags=c.flags if "nan" in c.flags
                                        or not np.isnan(np.dot(row, row)) else (*c.flags, "nan"))
                    for c, name, row in zip(channels, names, data, strict=True)]
    meta.update({
        "topics": topics_meta, "t0_ns": al.t0_ns, "fs_source": fs_source,
        "unit_source": units_meta,
        "time_source": "device time (t0 + n/fs or header.stamp); log_time not used",
        "max_t0_residual_samples": round(max(t.max_residual for t in tracks), 6),
    })
    if len(tracks) > 1:
        meta["alignment"] = {
            "mode": align,
            "channels": {t.topic: {"offset_samples": o, "phase_residual_samples": round(r, 6),
                                   "trimmed_leading": a, "trimmed_trailing": b}
                         for t, o, r, (a, b) in zip(tracks, al.offsets, al.phase_residual,
                                                    al.trimmed, strict=True)},
        }
    dup = {t.topic: t.duplicates for t in tracks if t.duplicates}
    if dup:
        meta["duplicates"] = dup
    if gaps:
        flags += ["gaps", "nan"]
        meta["gaps"] = {
            "count": len(gaps),
            "total_missing_samples": int(sum(n for _, _, n in gaps)),
            "policy": "NaN-filled",
            "where": [{"topic": topic, "start_s": round(start / fs, 9), "missing_samples": n}
                      for topic, start, n in gaps[:100]],
        }
    elif any("nan" in c.flags for c in channels):
        flags.append("nan")
    if al.t0_ns >= _EPOCH_CLOCK_FROM_NS:
        t0: datetime | None = datetime(1970, 1, 1, tzinfo=UTC) + timedelta(
            microseconds=al.t0_ns // 1000)
        meta["clock"] = "UTC"
    else:
        t0 = None
        meta["clock"] = "relative (device time before 2000, e.g. since boot); t0 left unset"
    return Recording(data=data, fs_hz=fs, channels=tuple(channels), t0=t0, meta=meta,
                     flags=tuple(flags))


# the reader's declaration for dropkit.io.readers() (kept last: one hunk)
from dropkit.io._spec import ReaderOption, ReaderSpec  # noqa: E402

READER = ReaderSpec(
    "mcap", sniff, read, suffixes=(".mcap",), priority=10, container=True,
    options=(ReaderOption("fields", "MCAP field ROLE=NAME (samples=payload).", form="pairs",
                          check=lambda fields: fields or None, flag="--field",
                          metavar="ROLE=NAME"),))
