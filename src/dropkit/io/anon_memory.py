"""Arrays in their own anonymous memory maps, returned to the OS as soon as they are dropped.

Freed heap memory is rarely given back (glibc even raises its mmap threshold after each freed
large buffer), so a reader that decodes a file into many buffers and then copies them into one
output would hold both. A buffer in its own mapping is unmapped when the last view of it goes.
"""

from __future__ import annotations

import mmap

import numpy as np

_MAP_FLAGS = getattr(mmap, "MAP_PRIVATE", 0) | getattr(mmap, "MAP_ANONYMOUS", 0)
#: pages populated at once (Linux): one fault per buffer, not one per 4 KiB page
_MAP_POPULATE = getattr(mmap, "MAP_POPULATE", 0)


def mapped_array(
    shape: tuple[int, ...], dtype: np.dtype, min_bytes: int = 0, *, populate: bool = False
) -> np.ndarray:
    """An uninitialised array of at least ``shape[0]`` frames in its own anonymous mmap; the
    mapping is released when the last view of the array goes.

    Also used for the MCAP reader's output: numpy advises transparent huge pages for large
    arrays, and where the kernel then compacts memory on each fault (THP defrag "madvise")
    first touching 384 MB took 1.4–1.9 s against 0.5 s for a plain mapping and 0.3 s for a
    populated one on the development machine. ``populate`` only for buffers that are filled at
    once (chunks, slabs): the output is filled while the buffers are released, and populating
    it up front would hold both in memory. Where anonymous maps are not available, a plain
    numpy array.
    """
    frame = int(np.prod(shape[1:], dtype=np.int64)) * dtype.itemsize
    frames = max(shape[0], min_bytes // max(frame, 1))
    nbytes = max(frames * frame, 1)
    flags = _MAP_FLAGS | (_MAP_POPULATE if populate else 0)
    try:
        buf = mmap.mmap(-1, nbytes, flags=flags) if flags else mmap.mmap(-1, nbytes)
    except (OSError, TypeError, ValueError):
        return np.empty((frames, *shape[1:]), dtype=dtype)
    count = frames * int(np.prod(shape[1:], dtype=np.int64))
    return np.frombuffer(buf, dtype=dtype, count=count).reshape((frames, *shape[1:]))
