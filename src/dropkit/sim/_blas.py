"""The one BLAS thread guard of dropkit: dense linear algebra on one BLAS thread.

dropkit choice: the simulator's matrices are small (a few hundred to ~1500 rows), where one
BLAS thread is close to the best, and several processes share a machine (pytest-xdist, a Dask
process pool over sites); multi-threaded OpenBLAS then oversubscribes the cores and the small
complex matrix-vector products of the contact loop and the eigen-solutions become many times
slower (measured 10× slower with 2 threads per process on a busy 2-core machine).
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable
from typing import ParamSpec, TypeVar

from threadpoolctl import ThreadpoolController

#: BLAS threads inside :func:`one_blas_thread`
BLAS_THREADS = 1

P = ParamSpec("P")
R = TypeVar("R")


@functools.cache
def _controller() -> ThreadpoolController:
    """One controller per process: its scan of the loaded libraries is the costly part of
    ``threadpoolctl.threadpool_limits`` (numpy's and scipy's BLAS are loaded by now)."""
    return ThreadpoolController()


def one_blas_thread() -> contextlib.AbstractContextManager:
    """Context in which BLAS runs :data:`BLAS_THREADS` threads (threadpoolctl).

    Examples
    --------
    >>> import numpy as np
    >>> with one_blas_thread():
    ...     float(np.linalg.norm(np.eye(3)) ** 2)
    3.0
    """
    return _controller().limit(limits=BLAS_THREADS, user_api="blas")


def on_one_blas_thread(fn: Callable[P, R]) -> Callable[P, R]:
    """Decorator: run ``fn`` inside :func:`one_blas_thread`."""
    @functools.wraps(fn)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with one_blas_thread():
            return fn(*args, **kwargs)

    return wrapper
