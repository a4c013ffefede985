"""The one signal type of dropkit: a :class:`Recording` of channels sampled at ``fs_hz``, SI inside.

Readers (``dropkit.io``), the store and the simulator (``dropkit.sim``) all produce it, so the
same DSP runs on measured and predicted data. Objects are immutable: every processing step returns
a new ``Recording`` with one more line in ``history``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from types import MappingProxyType
from typing import Any

import numpy as np

from dropkit.errors import DropkitError

#: the positions a channel can have (DESIGN.md vocabulary; ``deck``: a bridge deck under the
#: ballast, ``base``: the substructure below the lowest resilient layer, e.g. a base force)
POSITIONS: tuple[str, ...] = ("rail", "sleeper", "ballast", "deck", "base", "wheel", "other")

#: physical quantity → SI unit of the stored samples
QUANTITY_UNITS: Mapping[str, str] = MappingProxyType(
    {
        "acceleration": "m/s^2",
        "velocity": "m/s",
        "displacement": "m",
        "force": "N",
        "voltage": "V",  # trigger and sensor supply channels, kept as recorded
        "temperature": "K",
        "pressure": "Pa",
    }
)


@dataclass(frozen=True)
class Channel:
    """Metadata of one channel.

    Parameters
    ----------
    name : str
        Channel name as in the source (column, field or topic name).
    position : str
        One of :data:`POSITIONS`.
    quantity : str
        Key of :data:`QUANTITY_UNITS`; the samples are in that SI unit.
    unit_in : str
        The unit the source file used (kept for provenance; samples are already SI).
    sensor_range : float or None
        Full-scale range of the sensor in the SI unit of the channel (e.g. 1000 g → 9806.65 m/s²).
    clipped, n_clipped : bool, int
        Sensor overload: samples found at the range (or flat-topped at the file maximum).
    flags : tuple of str
        Further per-channel flags (``"nan"``, …).

    Raises
    ------
    DropkitError
        ``position`` or ``quantity`` outside its vocabulary.

    Examples
    --------
    >>> from dropkit import Channel
    >>> ch = Channel("rail_acc", position="rail", unit_in="g", sensor_range=9806.65)
    >>> ch.unit, ch.sensor_range
    ('m/s^2', 9806.65)
    >>> Channel("x", position="roof")
    Traceback (most recent call last):
    ...
    dropkit.errors.DropkitError: channel 'x': position 'roof' is not one of (...)
    """

    name: str
    position: str = "other"
    quantity: str = "acceleration"
    unit_in: str = "m/s^2"
    sensor_range: float | None = None
    clipped: bool = False
    n_clipped: int = 0
    flags: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.position not in POSITIONS:
            raise DropkitError(
                f"channel {self.name!r}: position {self.position!r} is not one of {POSITIONS}"
            )
        if self.quantity not in QUANTITY_UNITS:
            raise DropkitError(
                f"channel {self.name!r}: quantity {self.quantity!r} is not one of "
                f"{tuple(QUANTITY_UNITS)}"
            )

    @property
    def unit(self) -> str:
        """SI unit of the stored samples."""
        return QUANTITY_UNITS[self.quantity]

    def to_dict(self) -> dict[str, Any]:
        """The channel as JSON-serialisable values (with its SI ``unit``)."""
        return {
            "name": self.name,
            "position": self.position,
            "quantity": self.quantity,
            "unit": self.unit,
            "unit_in": self.unit_in,
            "sensor_range": self.sensor_range,
            "clipped": self.clipped,
            "n_clipped": self.n_clipped,
            "flags": list(self.flags),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Channel:
        """The channel :meth:`to_dict` wrote (missing keys take the defaults)."""
        return cls(
            name=d["name"],
            position=d.get("position", "other"),
            quantity=d.get("quantity", "acceleration"),
            unit_in=d.get("unit_in", QUANTITY_UNITS[d.get("quantity", "acceleration")]),
            sensor_range=d.get("sensor_range"),
            clipped=bool(d.get("clipped", False)),
            n_clipped=int(d.get("n_clipped", 0)),
            flags=tuple(d.get("flags", ())),
        )


@dataclass(frozen=True)
class Recording:
    """Channels × samples in SI units, sampled uniformly at ``fs_hz``.

    Parameters
    ----------
    data : ndarray, shape (n_channels, n_samples)
        Samples, float64, in each channel's SI unit (acceleration in m/s²).
    fs_hz : float
        Sample rate, Hz.
    channels : tuple of Channel
        One entry per row of ``data``.
    t0 : datetime or None
        UTC time of the first sample, when the source says it.
    meta : mapping
        Free metadata: ``section``, ``drop``, ``source``, ``sha256``, ``reader``, manifest keys,
        simulator parameters, … (JSON-serialisable values).
    flags : tuple of str
        Recording-level flags (``"salvaged"``, ``"gaps"``, ``"simulated"``, …).
    history : tuple of str
        Processing steps applied so far, oldest first.

    Raises
    ------
    DropkitError
        ``data`` not 2-D, its rows not one per channel, or ``fs_hz`` not a positive number.

    Examples
    --------
    >>> import numpy as np
    >>> from dropkit import Channel, Recording
    >>> rec = Recording(np.zeros((2, 500)), fs_hz=1000.0,
    ...                 channels=(Channel("a1", "rail"), Channel("a2", "sleeper")))
    >>> rec.duration_s, rec.positions
    (0.5, ('rail', 'sleeper'))
    >>> rec.select(["sleeper"]).history
    ('select(sleeper)',)
    """

    data: np.ndarray
    fs_hz: float
    channels: tuple[Channel, ...]
    t0: datetime | None = None
    meta: Mapping[str, Any] = field(default_factory=dict)
    flags: tuple[str, ...] = ()
    history: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        data = np.asarray(self.data, dtype=np.float64)
        if data.ndim != 2:
            raise DropkitError(f"Recording.data must be 2-D (channels × samples): {data.ndim}-D")
        if data.shape[0] != len(self.channels):
            raise DropkitError(
                f"Recording has {data.shape[0]} data rows but {len(self.channels)} channels"
            )
        if not (np.isfinite(self.fs_hz) and self.fs_hz > 0):
            raise DropkitError(f"Recording.fs_hz must be positive, got {self.fs_hz!r}")
        data.setflags(write=False)
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "channels", tuple(self.channels))
        object.__setattr__(self, "meta", MappingProxyType(dict(self.meta)))
        object.__setattr__(self, "flags", tuple(self.flags))
        object.__setattr__(self, "history", tuple(self.history))

    # -- shape -------------------------------------------------------------------------------
    @property
    def n_samples(self) -> int:
        """Samples per channel."""
        return int(self.data.shape[1])

    @property
    def duration_s(self) -> float:
        """``n_samples / fs_hz``, s."""
        return self.n_samples / self.fs_hz

    @property
    def time_s(self) -> np.ndarray:
        """Sample times from the first sample, s."""
        return np.arange(self.n_samples) / self.fs_hz

    @property
    def names(self) -> tuple[str, ...]:
        """Channel names, in channel order."""
        return tuple(c.name for c in self.channels)

    @property
    def positions(self) -> tuple[str, ...]:
        """Positions of the channels, in channel order (may repeat)."""
        return tuple(c.position for c in self.channels)

    # -- access ------------------------------------------------------------------------------
    def index(self, key: str, *, quantity: str | None = "acceleration") -> int:
        """Row of the channel named ``key``, else of the first channel at position ``key``.

        ``quantity`` restricts a position lookup (default acceleration; ``None`` = any).
        """
        for i, c in enumerate(self.channels):
            if c.name == key:
                return i
        for i, c in enumerate(self.channels):
            if c.position == key and (quantity is None or c.quantity == quantity):
                return i
        raise DropkitError(
            f"recording has no channel or position {key!r} (channels: {', '.join(self.names)})"
        )

    def channel(self, key: str, *, quantity: str | None = "acceleration") -> Channel:
        """The :class:`Channel` found as by :meth:`index`."""
        return self.channels[self.index(key, quantity=quantity)]

    def signal(self, key: str, *, quantity: str | None = "acceleration") -> np.ndarray:
        """Samples of one channel (read-only view), in its SI unit."""
        return self.data[self.index(key, quantity=quantity)]

    # -- derivation --------------------------------------------------------------------------
    def replace(self, *, step: str | None = None, **changes: Any) -> Recording:
        """A new Recording with ``changes`` applied and ``step`` appended to the history."""
        if step is not None:
            changes["history"] = (*self.history, step)
        return dataclasses.replace(self, **changes)

    def select(self, keys: Sequence[str]) -> Recording:
        """A new Recording holding only the channels named (or at the positions) ``keys``."""
        rows = [self.index(k, quantity=None) for k in keys]
        return self.replace(
            data=self.data[rows],
            channels=tuple(self.channels[i] for i in rows),
            step=f"select({', '.join(keys)})",
        )

    def plot(self, ax: Any = None, *, channels: Sequence[str] | None = None) -> Any:
        """Time history of the channels (names or positions; default all), in their SI units,
        on ``ax`` or a new matplotlib figure; returns the Axes (see
        :func:`dropkit.plot.recording`)."""
        from dropkit.plot import recording

        return recording(self, ax, channels=channels)

    def __repr__(self) -> str:
        sec = self.meta.get("section", "?")
        drop = self.meta.get("drop", "?")
        return (
            f"<Recording section={sec} drop={drop} {len(self.channels)} ch × {self.n_samples} "
            f"@ {self.fs_hz:g} Hz: {', '.join(f'{c.name}({c.position})' for c in self.channels)}>"
        )
