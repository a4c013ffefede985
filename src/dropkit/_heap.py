"""Keep freed heap memory for reuse in this process (glibc ``mallopt``).

A Dask nanny starts each worker with ``MALLOC_TRIM_THRESHOLD_=65536``
(``distributed.nanny.pre-spawn-environ``) so that a worker hands freed memory back to the OS at
once. Setting any malloc threshold explicitly also switches off glibc's dynamic mmap threshold
(mallopt(3), "M_MMAP_THRESHOLD": the threshold otherwise rises to the size of each freed
mmapped block), so every array above 128 KiB is mapped afresh and each of its pages is
faulted in and zeroed by the kernel when first touched. A simulation and its DSP allocate and
free arrays of 0.1–10 MB thousands of times, so a calibration in such a worker spends almost as
much CPU time in the kernel as in its own code (``benchmarks/worker_heap.py``).

:func:`keep_freed_memory` sets the two thresholds to glibc's own 64-bit ceilings
(``DEFAULT_MMAP_THRESHOLD_MAX`` = 32 MiB, trimming at twice that, as its dynamic rule does):
freed blocks stay in the heap and are reused. The cost is resident memory up to the process's
peak plus 64 MiB, which a simulation worker holds anyway. dropkit choice: applied in the
processes that run studies (the study engine's client and every worker it uses); elsewhere the
C library's defaults stand.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

#: mallopt(3) parameter numbers (glibc ``malloc.h``)
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
#: blocks at least this large are mmapped (glibc's ``DEFAULT_MMAP_THRESHOLD_MAX`` on 64 bit), B
MMAP_THRESHOLD_B = 32 * 2**20
#: free memory at the top of the heap kept before trimming (twice the mmap threshold), B
TRIM_THRESHOLD_B = 2 * MMAP_THRESHOLD_B


def keep_freed_memory() -> bool:
    """Raise glibc's mmap and trim thresholds in this process (module docstring).

    Returns
    -------
    bool
        True when both were set; False where the C library is not glibc (nothing changed).

    Examples
    --------
    >>> from dropkit._heap import keep_freed_memory
    >>> keep_freed_memory() in (True, False)
    True
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc (musl has no mallopt)
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_B)) and bool(
        mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_B))
