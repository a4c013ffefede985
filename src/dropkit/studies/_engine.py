"""The study engine: a Dask distributed client, chunked task mapping, progress.

- :func:`dask_client` starts a ``LocalCluster`` of worker *processes* (one thread each: the
  simulator's BLAS calls are single-threaded (:mod:`dropkit.sim._blas`), and
  processes sidestep the GIL), or connects to a running scheduler by address (``--scheduler``,
  env ``DROPKIT_SCHEDULER``; e.g. one started by dask-jobqueue on SLURM or on Kubernetes). A
  scheduler that does not answer within :data:`CONNECT_TIMEOUT_S` (env
  ``DROPKIT_CONNECT_TIMEOUT_S``) is a :class:`StudyError`.
- :func:`map_chunks` maps a pure chunk function over chunks of sample indices with
  ``client.submit``, at most :data:`IN_FLIGHT_PER_WORKER` tasks per worker at a time, and
  collects them with ``as_completed``; every finished chunk is handed to the
  caller at once (which stores it), so an interruption loses only the chunks in flight. A worker
  that dies has its tasks re-run by the scheduler on another worker (Dask's
  ``distributed.scheduler.allowed-failures``); a task that still fails ends the study with a
  :class:`StudyError`, never with samples silently missing.
- Every worker a study uses, and the process running it, keep freed heap memory for reuse
  (:func:`dropkit._heap.keep_freed_memory`, a :class:`KeepFreedMemory` worker plugin, run again
  by a restarted or added worker): Dask's nanny starts workers with a malloc setting under
  which a simulation spends nearly half its CPU time in page faults.
- Chunks (:func:`chunk_indices`): at most :data:`MAX_CHUNK` samples and at least
  :data:`TASKS_PER_WORKER` tasks per worker, so the load balances while, for large N, the
  scheduler handles N / MAX_CHUNK tasks instead of N.
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

from dropkit import _progress
from dropkit._heap import keep_freed_memory
from dropkit.errors import StudyError, StudyOptionError

#: environment variable naming a running scheduler (as ``--scheduler``)
SCHEDULER_ENV = "DROPKIT_SCHEDULER"
#: seconds to wait for a scheduler to answer
CONNECT_TIMEOUT_S = 10.0
#: environment variable overriding :data:`CONNECT_TIMEOUT_S` (a slow link, or a quick refusal)
CONNECT_TIMEOUT_ENV = "DROPKIT_CONNECT_TIMEOUT_S"
#: where a LocalCluster's dashboard listens: loopback only, any free port (the link dropkit
#: prints is on 127.0.0.1; ``:0`` would listen on every interface)
LOCAL_DASHBOARD = "127.0.0.1:0"
#: samples per task at most
MAX_CHUNK = 8
#: tasks per worker at least (load balance)
TASKS_PER_WORKER = 4
#: tasks submitted per worker at a time (:func:`map_chunks`: the rest wait in this process as
#: chunk indices, never as scheduler tasks)
IN_FLIGHT_PER_WORKER = 2


@dataclass(frozen=True)
class ClientInfo:
    """Where the work runs: the Dask client, the number of workers and the dashboard (or None)."""

    client: Any
    n_workers: int
    dashboard: str | None
    local: bool

    def __str__(self) -> str:
        dash = self.dashboard or "none (the Dask dashboard needs bokeh)"
        where = "local cluster" if self.local else "scheduler"
        return f"dask {where}: {self.n_workers} workers, dashboard {dash}"


def default_workers() -> int:
    """Worker processes of a LocalCluster when ``--workers`` is not given: the usable cores."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


class KeepFreedMemory(WorkerPlugin):
    """Worker plugin: :func:`dropkit._heap.keep_freed_memory` in the worker's process."""

    name = "dropkit-keep-freed-memory"

    def setup(self, worker: Any) -> None:  # noqa: ARG002 - the plugin protocol's signature
        """Apply the heap setting when the worker starts (or at registration)."""
        keep_freed_memory()


def _prepared(client: Any) -> Any:
    """``client`` with :class:`KeepFreedMemory` on its workers and in this process."""
    keep_freed_memory()
    client.register_plugin(KeepFreedMemory())
    return client


@contextmanager
def dask_client(*, workers: int | None = None, scheduler: str | None = None,
                connect_timeout_s: float | None = None) -> Iterator[ClientInfo]:
    """A Dask client for a study, closed (with its LocalCluster) on exit.

    Parameters
    ----------
    workers : int, optional
        Worker processes of a new LocalCluster (default :func:`default_workers`).
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``); default env ``DROPKIT_SCHEDULER``
        when ``workers`` is not given either. Exclusive with ``workers``.
    connect_timeout_s : float, optional
        How long to wait for the scheduler, s (default :func:`connect_timeout_from_env`).
    """
    from distributed import Client, LocalCluster

    if scheduler is None and workers is None:
        scheduler = os.environ.get(SCHEDULER_ENV) or None
    if scheduler and workers is not None:
        raise StudyOptionError("workers", f" {workers}: give either workers (a local cluster) "
                               f"or a scheduler ({scheduler}), not both")
    if workers is not None and workers < 1:
        raise StudyOptionError("workers", f" {workers}: need at least one worker")
    if scheduler:
        if connect_timeout_s is None:
            connect_timeout_s = connect_timeout_from_env()
        deadline = time.monotonic() + connect_timeout_s
        probe_scheduler(scheduler, connect_timeout_s)
        try:
            client = Client(scheduler, timeout=max(1.0, deadline - time.monotonic()),
                            set_as_default=False)
        except Exception as exc:  # noqa: BLE001 - a bad address or a non-Dask peer: one line
            raise StudyError(f"scheduler {scheduler} did not answer within "
                             f"{connect_timeout_s:g} s ({type(exc).__name__})") from None
        try:
            yield ClientInfo(_prepared(client), n_workers_of(client), dashboard_of(client),
                             local=False)
        finally:
            client.close()
        return
    cluster = LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1,
                           processes=True, dashboard_address=LOCAL_DASHBOARD,
                           silence_logs=logging.ERROR)
    client = Client(cluster, set_as_default=False)
    try:
        yield ClientInfo(_prepared(client), n_workers_of(client), dashboard_of(client),
                         local=True)
    finally:
        client.close()
        cluster.close()


def connect_timeout_from_env() -> float:
    """The scheduler deadline, s: env ``DROPKIT_CONNECT_TIMEOUT_S`` if set, else
    :data:`CONNECT_TIMEOUT_S`; anything but a positive finite number is a :class:`StudyError`."""
    raw = os.environ.get(CONNECT_TIMEOUT_ENV, "").strip()
    if not raw:
        return CONNECT_TIMEOUT_S
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise StudyError(f"{CONNECT_TIMEOUT_ENV}={raw!r}: not a positive number of seconds")
    return value


#: address schemes of a Dask scheduler dropkit connects to
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss")


def probe_scheduler(address: str, timeout_s: float) -> None:
    """Check that ``address`` is a Dask scheduler: connect, handshake and ask its identity, all
    within one deadline of ``timeout_s`` seconds (dropkit choice: ``distributed``'s own connect
    bounds the TCP connect but not the handshake, so a listener that accepts and never answers,
    or an HTTP server, would hold the client for good).

    Raises :class:`StudyError` (one line) for a malformed address, a peer that refuses, does not
    answer in time, or answers as something else than a scheduler.
    """
    import asyncio
    import concurrent.futures

    from distributed.comm import connect
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.security import Security

    try:
        scheme, loc = parse_address(address, strict=False)
        if scheme not in SCHEDULER_SCHEMES:
            raise ValueError(f"scheme {scheme!r}")
        parse_host_port(loc)
    except ValueError as exc:
        raise StudyOptionError("scheduler", f" {address!r}: not a scheduler address ({exc}); "
                               "expected "
                         "tcp://HOST:PORT") from None
    url = f"{scheme}://{loc}"

    async def identity() -> Any:
        comm = await connect(url, timeout=timeout_s,
                             **Security().get_connection_args("client"))
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    def run() -> Any:  # its own event loop and thread: callable whether a loop runs or not
        return asyncio.run(asyncio.wait_for(identity(), timeout_s))

    pool = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="dropkit-probe")
    try:
        reply = pool.submit(run).result(timeout=timeout_s + 5.0)
    except (TimeoutError, concurrent.futures.TimeoutError):
        raise StudyError(f"scheduler {address} did not answer within {timeout_s:g} s (no "
                         "Dask handshake)") from None
    except Exception as exc:  # noqa: BLE001 - refused, reset, unresolvable, garbled: one line
        why = " ".join(str(exc).split())[:120]
        raise StudyError(f"scheduler {address} did not answer within {timeout_s:g} s "
                         f"({type(exc).__name__}{': ' + why if why else ''})") from None
    finally:
        pool.shutdown(wait=False, cancel_futures=True)
    if not (isinstance(reply, dict) and reply.get("type") == "Scheduler"):
        raise StudyError(f"scheduler {address}: the peer answered, but not as a Dask scheduler")


@contextmanager
def optional_client(scheduler: str | None = None, workers: int = 0) -> Iterator[Any]:
    """The client of :func:`dask_client` on ``scheduler`` or on a LocalCluster of ``workers``
    processes; None (work in this process) for ``workers=0`` without a scheduler."""
    if workers < 0:
        raise StudyOptionError("workers", f" {workers}: must be 0 or more")
    if scheduler is None and workers == 0:
        yield None
        return
    with dask_client(workers=None if scheduler else workers, scheduler=scheduler) as info:
        yield info.client


def n_workers_of(client: Any) -> int:
    return max(1, len(client.scheduler_info().get("workers", {})))


def dashboard_of(client: Any) -> str | None:
    """The dashboard link when the scheduler serves one (it needs bokeh), else None."""
    services = client.scheduler_info().get("services", {})
    return client.dashboard_link if "dashboard" in services else None


def chunk_indices(indices: Sequence[int], n_workers: int) -> list[list[int]]:
    """Split sample indices into consecutive chunks (module docstring)."""
    idx = list(indices)
    if not idx:
        return []
    size = max(1, min(MAX_CHUNK, len(idx) // (TASKS_PER_WORKER * max(1, n_workers))))
    return [idx[i:i + size] for i in range(0, len(idx), size)]


def map_chunks(client: Any, fn: Callable[..., tuple[list[dict[str, Any]], float]],
               chunks: Sequence[Sequence[int]], *, key_prefix: str,
               on_chunk: Callable[[list[dict[str, Any]], float], None],
               workers: Sequence[str] | None = None, in_flight: int = 16,
               first: tuple[list[dict[str, Any]], float] | None = None,
               **common: Any) -> float:
    """Run ``fn(chunk, **common)`` for every chunk on the cluster; ``on_chunk(rows, compute_s)``
    for each as it finishes. Returns the wall time, s.

    ``common`` (spec, parameters) is scattered once to every worker. At most ``in_flight``
    tasks are submitted at a time, the next one as each finishes, so the scheduler and this
    process hold a bounded number of tasks and results however many chunks there are.
    ``workers`` restricts the tasks to those worker addresses. ``first``: rows computed
    elsewhere (a pilot), handed to ``on_chunk`` once the tasks are submitted. An exception in
    a task cancels the rest and raises :class:`StudyError` (a
    :class:`~dropkit.errors.DropkitError` from the task keeps its message).
    """
    from itertools import islice

    from distributed import as_completed

    from dropkit.errors import DropkitError

    t0 = time.perf_counter()
    if not chunks:
        if first is not None:
            on_chunk(*first)
        return time.perf_counter() - t0
    shared = {k: client.scatter(v, broadcast=True, hash=False) for k, v in common.items()}
    pending = iter(chunks)

    def submit(k: int) -> list[Any]:
        return [client.submit(fn, list(c), key=f"{key_prefix}-{c[0]}-{c[-1]}", pure=False,
                              workers=workers, **shared) for c in islice(pending, k)]

    running = as_completed(submit(max(1, in_flight)), loop=client.loop)
    try:
        if first is not None:
            on_chunk(*first)
        for fut in running:
            try:
                rows, compute_s = fut.result()
            except DropkitError:
                raise
            except Exception as exc:
                raise StudyError(f"study task {fut.key} failed: {type(exc).__name__}: "
                                 f"{exc}") from exc
            del fut  # release the result on the cluster
            on_chunk(rows, compute_s)
            for f in submit(1):
                running.add(f)
    finally:
        client.cancel(list(running.futures))
        running.clear()
    return time.perf_counter() - t0


@contextmanager
def progress_bar(total: int, *, done: int = 0, enabled: bool = True, console: Any = None,
                 description: str = "samples") -> Iterator[Callable[[int], None]]:
    """A study's bar (:func:`dropkit._progress.progress_bar`: samples done / N, rate, ETA);
    yields ``advance(k)``."""
    if not enabled:
        yield lambda _k: None
        return
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        ProgressColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.text import Text

    class Rate(ProgressColumn):
        """Samples per second."""

        def render(self, task: Any) -> Text:
            s = task.finished_speed or task.speed
            return Text("" if s is None else f"{s:.2f} samples/s", style="progress.data.speed")

    with _progress.progress_bar(description, total, TextColumn("{task.description}"),
                                BarColumn(), MofNCompleteColumn(), Rate(), TimeElapsedColumn(),
                                TextColumn("ETA"), TimeRemainingColumn(), console=console,
                                completed=done) as update:
        yield lambda k: update(advance=k)
