"""Channels of the text readers (:mod:`dropkit.io.csv`, :mod:`dropkit.io.lvm`).

- :func:`resolve_units`: each channel's unit — the file's, else the ``units`` hint, else
  :data:`DEFAULT_UNIT` (m/s², the SI unit: never a guessed g), then flagged
  :data:`UNIT_ASSUMED` with a :class:`ReaderWarning` naming the channels and the fix;
- :func:`select_columns`: the ``channels`` hint (the others are not read, so a channel in a
  unit dropkit does not know need not lose the drop);
- :func:`build_recording`: samples scaled to SI in place, the quantity from the unit (a trigger
  in volts stays a voltage channel, which the acceleration DSP ignores), positions, flags;
- :func:`agree_fs`: the sample-rate sources of a file must agree within :data:`FS_TOLERANCE`.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from dropkit.errors import DropkitError, ReaderError
from dropkit.io.naming import infer_position, match_names
from dropkit.recording import POSITIONS, Channel, Recording
from dropkit.units import STANDARD_GRAVITY_M_S2, Conversion, conversion

#: unit of every channel when neither the file nor the ``units`` hint says one (SI, no guess)
DEFAULT_UNIT = "m/s^2"
#: two sample-rate sources (time column, header, hint) must agree this closely
FS_TOLERANCE = 0.01
#: flag of a channel (and its recording) whose unit the file does not state
UNIT_ASSUMED = "unit_assumed"


class ReaderWarning(UserWarning):
    """The file was read, but something in it needs the engineer's eye (an assumed unit, a cut
    last line, …); the store keeps the message in ``meta["warnings"]``."""


@dataclass(frozen=True)
class ChannelUnit:
    """The unit of one channel: as the source spells it, its conversion to SI, and whether it
    was assumed (:data:`DEFAULT_UNIT`, no unit in the file or the hints)."""

    unit_in: str
    conv: Conversion
    assumed: bool = False


def resolve_units(path: Path, names: Sequence[str], file_units: Sequence[str | None],
                  fallback: str | None, *, line: int | None,
                  what: str = "column") -> tuple[list[ChannelUnit], str]:
    """Per channel its :class:`ChannelUnit`, and where the units came from (``"file"``,
    ``"hint"`` or ``"default"``: the last one any channel needed).

    Raises :class:`ReaderError` for a unit dropkit does not know (naming the channel); warns
    (:class:`ReaderWarning`) when a unit is assumed.
    """
    source = "file"
    out: list[ChannelUnit] = []
    for name, u in zip(names, file_units, strict=True):
        assumed = not u and not fallback
        if not u:
            u, source = (fallback, "hint") if fallback else (DEFAULT_UNIT, "default")
        try:
            conv = conversion(u)
        except DropkitError as exc:
            raise ReaderError(path, f"{what} {name!r}: {exc}; keep the other channels with the "
                              "channels hint", line=line) from None
        out.append(ChannelUnit(u, conv, assumed))
    guessed = [n for n, cu in zip(names, out, strict=True) if cu.assumed]
    if guessed:
        warnings.warn(ReaderWarning(
            f"{path.name}: no unit stated for {', '.join(map(repr, guessed))}: stored as "
            f"{DEFAULT_UNIT} (flag {UNIT_ASSUMED}); if that is wrong, state the unit in the file "
            "(a units row, or in the name: 'rail (g)', 'rail_acc_g') or give the units hint"),
            stacklevel=2)
    return out, source


def select_columns(path: Path, wanted: str | Sequence[str] | None, columns: Sequence[int],
                   names: Sequence[str], aliases: Sequence[str] = ()) -> list[int]:
    """The ``columns`` (indices into ``names``) whose channel the ``channels`` hint keeps, in
    file order. ``wanted``: names (a comma-separated string or a sequence), matched exactly,
    then case-insensitively, then against ``aliases`` (e.g. the heading ``Rail [g]``).
    """
    if wanted is None:
        return list(columns)
    if isinstance(wanted, str):
        wanted = [w for w in wanted.split(",") if w.strip()]
    pool = [names[j] for j in columns]
    rows, missing = match_names(wanted, pool, [aliases[j] for j in columns] if aliases else ())
    if missing:
        raise ReaderError(path, f"channels hint: no channel {', '.join(map(repr, missing))} "
                          f"(channels: {', '.join(pool)})")
    if not rows:
        raise ReaderError(path, "channels hint selects no channel")
    return [columns[i] for i in sorted(rows)]


def _name_of(key: str, names: Sequence[str]) -> str | None:
    """The channel of ``names`` that ``key`` names (:func:`match_names`), else None."""
    rows, _ = match_names([str(key)], names)
    return names[rows[0]] if rows else None


def _resolve_map(channel_map: Mapping[str, str] | None, names: Sequence[str], path: Path,
                 dropped: Sequence[str] = ()) -> dict[str, str]:
    """Channel name → position from ``channel_map`` (names matched case-insensitively too);
    keys naming a channel left out by the ``channels`` hint (``dropped``) are ignored."""
    out: dict[str, str] = {}
    for key, pos in (channel_map or {}).items():
        if pos not in POSITIONS:
            raise ReaderError(path, f"channel_map: position {pos!r} for {key!r} is not one of "
                              f"{', '.join(POSITIONS)}")
        name = _name_of(key, names)
        if name is None and _name_of(key, dropped) is None:
            raise ReaderError(path, f"channel_map names column {key!r}, which the file does not "
                              f"have (columns: {', '.join(names)})")
        if name is not None:
            out[name] = pos
    return out


def build_recording(path: Path, data: np.ndarray, names: Sequence[str],
                    units: Sequence[ChannelUnit], nan_counts: Sequence[int], *, fs_hz: float,
                    t0: datetime | None, meta: dict[str, Any], flags: Sequence[str],
                    channel_map: Mapping[str, str] | None,
                    sensor_range_g: Mapping[str, float] | None, strict: bool,
                    dropped: Sequence[str] = ()) -> Recording:
    """The recording of ``data`` (its rows scaled to SI in place: the reader's own array).

    NaN policy: flag the channels and the recording ``nan`` and count them per channel in
    ``meta["nan_counts"]``; with ``strict`` refuse. The recording also gets the flags ``flags``
    and :data:`UNIT_ASSUMED` when a channel has it. ``dropped``: channels the ``channels`` hint
    left out (a ``channel_map`` entry for one of them is not an error).
    """
    mapped = _resolve_map(channel_map, names, path, dropped)
    # sensor range, m/s², of the channels named like channel_map's (other names are ignored)
    ranges = {name: float(rng) * STANDARD_GRAVITY_M_S2 for key, rng in
              (sensor_range_g or {}).items()
              if rng is not None and (name := _name_of(key, names)) is not None}
    channels = []
    nan_by_name: dict[str, int] = {}
    for k, (name, cu, n_nan) in enumerate(zip(names, units, nan_counts, strict=True)):
        if n_nan and strict:
            raise ReaderError(path, f"{n_nan} NaN/empty values in column {name!r} (strict)")
        if n_nan:
            nan_by_name[name] = n_nan
        if cu.conv.factor != 1.0:
            data[k] *= cu.conv.factor
        if cu.conv.offset:
            data[k] += cu.conv.offset
        quantity = cu.conv.quantity
        channels.append(Channel(
            name=name, position=mapped.get(name) or infer_position(name), quantity=quantity,
            unit_in=cu.unit_in,
            flags=(("nan",) if n_nan else ()) + ((UNIT_ASSUMED,) if cu.assumed else ()),
            sensor_range=ranges.get(name) if quantity == "acceleration" else None))
    if nan_by_name:
        meta = {**meta, "nan_counts": nan_by_name}
    raised = [f for f in ("nan", UNIT_ASSUMED) if any(f in c.flags for c in channels)]
    return Recording(data=data, fs_hz=fs_hz, channels=tuple(channels), t0=t0, meta=meta,
                     flags=tuple(dict.fromkeys([*flags, *raised])))


def agree_fs(path: Path, sources: Sequence[tuple[str, float]], missing: str, *,
             hint: float | None = None, advice: str = "") -> tuple[str, float]:
    """The first (source, fs_hz) of ``sources`` and the ``fs_hz`` ``hint`` (Hz), after checking
    the others agree within 1 % (``missing``: the error when there is none; ``advice`` is
    appended to a disagreement's).

    A disagreement is a :class:`ReaderError`, not a warning (dropkit choice): one of the two
    rates is wrong and the file cannot say which, and every frequency downstream scales with it.
    """
    sources = [*sources, *([("fs_hz hint", float(hint))] if hint is not None else [])]
    if not sources:
        raise ReaderError(path, missing)
    fs_src, fs = sources[0]
    for name, other in sources[1:]:
        if not abs(other - fs) <= FS_TOLERANCE * fs:
            raise ReaderError(path, f"sample rate {fs:g} Hz from the {fs_src} disagrees with "
                              f"{other:g} Hz from the {name} (by more than "
                              f"{FS_TOLERANCE:.0%}): one of them is wrong{advice}")
    return fs_src, fs
