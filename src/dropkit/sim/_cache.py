"""The in-process cache of reduced tracks: a cold drop's reduction (:mod:`dropkit.sim._reduction`)
is the expensive part of a simulation, and a study repeats the same track many times.

Keys are :func:`reduction_key` (the track's parameter hash, the mat flag and every reduction
setting: drops of one track from other heights or with another wheel share an entry); entries
live in a :class:`cachetools.LRUCache`, their numpy arrays made read-only.
"""

from __future__ import annotations

import hashlib
import json
import threading
from collections.abc import Callable, Hashable
from typing import TYPE_CHECKING, TypeVar

import numpy as np
from cachetools import LRUCache

from dropkit.errors import ModelError

if TYPE_CHECKING:
    from dropkit.sim.params import TrackParams

T = TypeVar("T")

#: at most this many reduced tracks are kept in process (least recently used dropped first);
#: one is a few tens of kB (≈ 100–130 complex modes × (4 + n_outputs) vectors)
CACHE_SIZE = 128


class ReductionCache:
    """In-process LRU cache of reduced tracks, keyed by :func:`reduction_key`
    (:class:`cachetools.LRUCache` holds the entries; this adds the lock and the counters).

    Thread-safe; a value is built outside the lock (two threads asking for the same new key
    may both build it, and one result is kept). Cached numpy arrays are made read-only.
    """

    def __init__(self, maxsize: int = CACHE_SIZE) -> None:
        if maxsize < 0:
            raise ModelError("cache size must be >= 0")
        self.maxsize = maxsize
        self.hits = 0
        self.misses = 0
        self._data: LRUCache[Hashable, object] = LRUCache(maxsize=max(maxsize, 1))
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._data)

    def clear(self) -> None:
        """Drop every entry and reset the hit / miss counters."""
        with self._lock:
            self._data.clear()
            self.hits = self.misses = 0

    def get_or_make(self, key: Hashable, make: Callable[[], T]) -> T:
        """The value cached for ``key``, or ``make()`` (then cached)."""
        with self._lock:
            if key in self._data:
                self.hits += 1
                return self._data[key]  # type: ignore[return-value]  # a hit refreshes it
            self.misses += 1
        value = make()
        _freeze(value)
        if self.maxsize:
            with self._lock:
                self._data[key] = value
        return value


def _freeze(value: object) -> None:
    """Make the numpy arrays held by a (dataclass) value read-only."""
    for attr in getattr(value, "__dataclass_fields__", {}):
        a = getattr(value, attr)
        if isinstance(a, np.ndarray):
            a.setflags(write=False)


#: parameters the reduced track does not read (section → fields): the wheel and its release
#: (height, gravity) enter the contact loop only (:mod:`dropkit.sim._integrate`), the track is
#: assembled without them (:func:`dropkit.sim._track.build_track` reads ``drop.position_m``
#: alone); drops of one track from several heights (a calibration's drop-height ensemble, a
#: study at another height) share one reduction
NOT_IN_TRACK: dict[str, tuple[str, ...] | None] = {"wheel": None,
                                                   "drop": ("height_m", "gravity_m_s2")}


def track_hash(params: TrackParams) -> str:
    """SHA-256 (hex) of the canonical JSON of ``params`` without :data:`NOT_IN_TRACK`: equal
    for two sets that build the same track."""
    d = params.to_dict()
    for section, fields in NOT_IN_TRACK.items():
        if fields is None:
            d.pop(section, None)
        else:
            d[section] = {k: v for k, v in d.get(section, {}).items() if k not in fields}
    text = json.dumps(d, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def reduction_key(params: TrackParams, *, mat: bool, **settings: Hashable) -> tuple:
    """Cache key of a reduced track: the track's parameter hash (:func:`track_hash`, SHA-256 of
    the canonical parameter JSON without the wheel and its release), the mat flag and every
    reduction setting (basis, f_max, shifts, depth, mode cut-off, outputs …) by name."""
    return (track_hash(params), bool(mat), tuple(sorted(settings.items())))


#: the process-wide cache :func:`dropkit.sim.drop.simulate_drop` uses
REDUCTION_CACHE = ReductionCache()
