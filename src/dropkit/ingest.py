"""The per-recording ingest step between ``io`` and ``store``: pure, so it can be mapped.

:func:`prepare_recording` takes a decoded :class:`~dropkit.recording.Recording` and what the
campaign says about it, and returns a new Recording ready for the store: positions from the
manifest / ``--map`` (they win over names), sensor ranges, clipping flags
(:mod:`dropkit.io._clipping`), the sample-rate check against the manifest, a warning when no
channel has a known position, and the catalog identity in ``meta``. It reads no file and writes
nothing.
"""

from __future__ import annotations

import dataclasses
import os
import re
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from dropkit.errors import DropkitError, ReaderError
from dropkit.io import options
from dropkit.io._clipping import ClipResult, detect_clipping
from dropkit.recording import POSITIONS, Channel, Recording
from dropkit.units import STANDARD_GRAVITY_M_S2

#: a file's sample rate may differ from the manifest's ``sample_rate_hz`` by this fraction
#: (1 %: rates estimated from device timestamps jitter by far less; a wrong rate is off by 2× or
#: more, e.g. 5 kHz vs 10 kHz)
FS_REL_TOL = 0.01

#: ``meta`` keys the store sets; manifest extras never override them
RESERVED_META = frozenset({"id", "section", "drop", "source", "sha256", "reader", "campaign"})

_DROP_RE = re.compile(r"(?:drop|run|test)[\s_\-]*0*(\d+)", re.IGNORECASE)


def recording_id(sha256: str, *, length: int = 12) -> str:
    """Catalog id of a recording: the first ``length`` hex digits of its source's SHA-256."""
    return sha256[:length]


def drop_from_name(name: str) -> int | None:
    """The drop number in a file name such as ``nomat_drop3.csv`` (None when there is none)."""
    m = _DROP_RE.search(name)
    return int(m.group(1)) if m else None


def _sensor_range_si(ch: Channel, ranges_g: Mapping[str, float]) -> float | None:
    """Sensor range of ``ch`` in its SI unit: the manifest's (by name, then position), else the
    reader's. Ranges in g apply to acceleration channels only."""
    for key in (ch.name, ch.position):
        if key in ranges_g and ch.quantity == "acceleration":
            return float(ranges_g[key]) * STANDARD_GRAVITY_M_S2
    return ch.sensor_range


def unplaced_warning(channels: Sequence[Channel], *, source: str) -> str | None:
    """The warning for a recording none of whose channels has a known position, else None.

    The analysis looks channels up by position (rail, sleeper, ballast): with every channel
    ``other`` it finds none, so the fix (``--map``) is given at ingest, not after the analysis
    fails.
    """
    if not channels or any(c.position != "other" for c in channels):
        return None
    known = ", ".join(p for p in POSITIONS if p != "other")
    names = ", ".join(repr(c.name) for c in channels)
    are = "is" if len(channels) == 1 else "are all"
    return (f"{source}: no channel has a known position ({known}): {names} {are} 'other', "
            "so the analysis will find no rail, sleeper or ballast channel; give the positions "
            f"with the channel_map hint NAME=POSITION (e.g. the channel_map hint "
            f"{channels[0].name}=rail), or in the "
            "manifest's channels table of the recording")


def check_sample_rate(rec: Recording, *, source: str, expected_fs_hz: float | None) -> None:
    """Raise :class:`ReaderError` when ``rec.fs_hz`` is far from the manifest's rate."""
    if expected_fs_hz is None:
        return
    if abs(rec.fs_hz - expected_fs_hz) > FS_REL_TOL * expected_fs_hz:
        raise ReaderError(
            source,
            f"sample rate {rec.fs_hz:g} Hz is far from the manifest's sample_rate_hz = "
            f"{expected_fs_hz:g} Hz (tolerance {FS_REL_TOL:.0%})",
        )


def file_hints(**given: Any) -> dict[str, Any]:
    """Checked reader hints for files ingested without a manifest (``dropkit ingest FILE…``).

    Keywords are the names of the reader options that have a CLI flag (:func:`dropkit.io.options`:
    ``channel_map``, ``fs_hz``, ``units``, ``channels``, ``fields``, ``encoding``, …), each
    checked by its declaration (``channel_map`` positions in
    :data:`~dropkit.recording.POSITIONS`, ``fs_hz`` positive in Hz, ``delimiter="tab"`` a tab,
    ``channels`` items comma-separated names, not none, ``time_column=True`` "detect"). Unset
    (``None``) values are left out, so the result is empty when nothing is given. A refused
    value is a :class:`DropkitError` naming the option's flag.
    """
    known = {opt.name: opt for opt in options() if opt.flag}
    hints: dict[str, Any] = {}
    for name, value in given.items():
        if name not in known:
            raise DropkitError(f"unknown reader option {name!r}; known: {', '.join(known)}")
        if value is not None and (hint := known[name].from_cli(value)) is not None:
            hints[name] = hint
    return hints


def prepare_recording(
    rec: Recording,
    *,
    rec_id: str,
    section: str,
    drop: int | None,
    source: str,
    sha256: str,
    reader: str,
    channel_map: Mapping[str, str] | None = None,
    sensor_range_g: Mapping[str, float] | None = None,
    expected_fs_hz: float | None = None,
    extras: Mapping[str, Any] | None = None,
    campaign_id: str | None = None,
) -> Recording:
    """A new Recording with positions, sensor ranges, clipping flags and catalog identity.

    Parameters
    ----------
    rec : Recording
        As decoded by a reader (SI units) or produced by the simulator. Not modified.
    rec_id, section, drop, source, sha256, reader
        Catalog identity, copied into ``meta``.
    channel_map : mapping, optional
        Channel name → position; overrides the reader's inference.
    sensor_range_g : mapping, optional
        Channel name or position → sensor full scale in g.
    expected_fs_hz : float, optional
        The manifest's ``sample_rate_hz`` (Hz); a rate off by more than :data:`FS_REL_TOL`
        raises :class:`~dropkit.errors.ReaderError`.
    extras : mapping, optional
        Manifest keys the schema does not know, kept in ``meta``.
    campaign_id : str, optional

    Returns
    -------
    Recording
        Same samples (no copy), updated channels, ``meta`` and ``flags``, one history line.
    """
    check_sample_rate(rec, source=source, expected_fs_hz=expected_fs_hz)
    cmap = dict(channel_map or {})
    ranges = dict(sensor_range_g or {})
    mapped = [dataclasses.replace(ch, position=cmap.get(ch.name, ch.position))
              for ch in rec.channels]
    rngs = [_sensor_range_si(ch, ranges) for ch in mapped]
    if "simulated" in rec.flags:
        # a model has no sensors to overload (a wheel held before release is flat, not clipped)
        clips = [ClipResult(clipped=False, n_clipped=0, method="none")] * len(mapped)
    else:
        # one channel per task: numpy releases the GIL, so long recordings use every core
        with ThreadPoolExecutor(max_workers=min(len(mapped), os.cpu_count() or 1) or 1) as pool:
            clips = list(pool.map(lambda i: detect_clipping(rec.data[i], sensor_range=rngs[i]),
                                  range(len(mapped))))
    channels: list[Channel] = []
    for ch, rng, clip in zip(mapped, rngs, clips, strict=True):
        flags = tuple(f for f in ch.flags if f != "clipped")
        if clip.clipped:
            flags += ("clipped",)
        channels.append(
            dataclasses.replace(
                ch, sensor_range=rng, clipped=clip.clipped, n_clipped=clip.n_clipped, flags=flags
            )
        )
    rec_flags = tuple(f for f in rec.flags if f != "clipped")
    if any(c.clipped for c in channels):
        rec_flags += ("clipped",)
    meta = dict(rec.meta)
    meta.update({k: v for k, v in (extras or {}).items() if k not in RESERVED_META})
    names = {c.name for c in rec.channels}
    unused = [k for k in cmap if k not in names]
    unused += [k for k in ranges if k not in names and k not in {c.position for c in channels}]
    if unused:  # a typo in the manifest or --map: say so, the file is still stored
        meta["warnings"] = [*meta.get("warnings", ()),
                            f"{source}: no channel named {', '.join(map(repr, unused))} "
                            f"(channels: {', '.join(sorted(names))})"]
    unplaced = unplaced_warning(channels, source=source)
    if unplaced:
        meta["warnings"] = [*meta.get("warnings", ()), unplaced]
    meta.update(
        id=rec_id, section=section, drop=drop, source=source, sha256=sha256, reader=reader,
        campaign=campaign_id,
    )
    return rec.replace(
        channels=tuple(channels),
        meta=meta,
        flags=rec_flags,
        step=f"ingest(section={section}, drop={drop}, id={rec_id})",
    )
