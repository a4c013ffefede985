"""Running a study end to end: find it in the store, compute the missing samples on Dask, store.

A finished study (catalog row + file) is returned as stored: re-running it is a no-op. An
unfinished one resumes: the samples already in its parts are skipped. Before any cluster
starts, the study is planned from a pilot sample (:mod:`dropkit.studies._plan`) and refused when
it cannot fit in memory or would run longer than ``max_hours``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dropkit.errors import DropkitError, StudyError, StudyOptionError
from dropkit.studies._engine import (
    IN_FLIGHT_PER_WORKER,
    SCHEDULER_ENV,
    ClientInfo,
    chunk_indices,
    dashboard_of,
    dask_client,
    default_workers,
    map_chunks,
    n_workers_of,
    progress_bar,
)
from dropkit.studies._plan import (
    DEFAULT_MAX_HOURS,
    StudyPlan,
    available_memory_bytes,
    row_bytes,
)
from dropkit.studies.spec import study_id


@dataclass(frozen=True)
class StudyRun:
    """A study's stored rows and how this call got them.

    Attributes
    ----------
    study_id : str
    info : StudyInfo
        Catalog row (spec, params hash, seed, N, file, dropkit version, runtime of the run that
        finished it, workers).
    table : pyarrow.Table
        One row per sample (columns: :mod:`dropkit.studies._tasks`).
    meta : dict
        The stored description (bands, positions, sections, spec).
    computed : int
        Samples computed by this call (0: the study was already stored).
    resumed : int
        Samples found from an earlier, interrupted run.
    runtime_s : float
        Wall time of this call's computation, s (the stored runtime for a stored study).
    compute_s : float
        Sum of the task compute times of this call, s.
    workers : int
    """

    study_id: str
    info: Any
    table: Any
    meta: dict[str, Any]
    computed: int
    resumed: int
    runtime_s: float
    compute_s: float
    workers: int


@contextmanager
def _client(client: Any, workers: int | None, scheduler: str | None) -> Iterator[ClientInfo]:
    if client is not None:
        yield ClientInfo(client, n_workers_of(client), dashboard_of(client), local=False)
        return
    with dask_client(workers=workers, scheduler=scheduler) as info:
        yield info


def run_study(
    spec: Any,
    params: Any,
    *,
    chunk_fn: Callable[..., tuple[list[dict[str, Any]], float]],
    store: str | Path,
    client: Any = None,
    workers: int | None = None,
    scheduler: str | None = None,
    restrict_to: Sequence[str] | None = None,
    progress: bool = False,
    console: Any = None,
    on_client: Callable[[ClientInfo], None] | None = None,
    on_chunk: Callable[[list[dict[str, Any]]], None] | None = None,
    max_hours: float = DEFAULT_MAX_HOURS,
    meta: Mapping[str, Any] | None = None,
) -> StudyRun:
    """Compute (or find) the study ``spec`` (of any kind: :class:`~dropkit.studies.kind.
    StudySpec`) on ``params`` with ``chunk_fn`` and return its stored rows.

    ``client``: an existing Dask client (else one from ``workers`` / ``scheduler``,
    :func:`~dropkit.studies._engine.dask_client`); ``restrict_to``: worker addresses the tasks
    may run on; ``on_chunk(rows)`` is called after each chunk is stored (an exception there
    interrupts the study, keeping what is stored); ``max_hours``: the longest planned run, h
    (:mod:`dropkit.studies._plan`); ``meta``: the description stored with the table.
    """
    import os

    from dropkit.store._studies import StudyStore

    kind = spec.to_dict()["kind"]
    params_hash = params.params_hash()
    sid = study_id(spec, params_hash)
    ss = StudyStore(store)
    try:
        info = ss.get(sid)
        if info is not None:
            table, meta = ss.load(sid)
            return StudyRun(sid, info, table, meta, computed=0, resumed=0,
                            runtime_s=float(info.runtime_s or 0.0), compute_s=0.0,
                            workers=int(info.workers or 0))
        if not max_hours > 0:
            raise StudyOptionError("max_hours", f" {max_hours:g}: must be > 0")
        done = ss.done_samples(sid)
        todo = [i for i in range(spec.n) if i not in done]
        compute = [0.0, 0]
        pilot: tuple[list[dict[str, Any]], float] | None = None
        if todo:  # the plan, before any cluster starts; the pilot is stored once it passes
            try:
                pilot = chunk_fn(todo[:1], spec=spec, params=params)
            except DropkitError:
                raise
            except Exception as exc:  # as a failed task (map_chunks): one line
                raise StudyError(f"study pilot sample {todo[0]} failed: "
                                 f"{type(exc).__name__}: {exc}") from exc
            plan = StudyPlan(n=spec.n, todo=len(todo), bytes_per_sample=row_bytes(pilot[0]),
                             sample_s=pilot[1], available_bytes=available_memory_bytes())
            plan.check_memory()
            local = client is None and not scheduler and not (
                workers is None and os.environ.get(SCHEDULER_ENV))
            if local:
                plan.check_time(workers or default_workers(), max_hours)
        with _client(client, workers, scheduler) as ci:
            if pilot is not None:
                plan.check_time(ci.n_workers, max_hours)
            if on_client is not None:
                on_client(ci)
            with progress_bar(spec.n, done=len(done), enabled=progress, console=console,
                              description=kind) as advance:
                def got(rows: list[dict[str, Any]], compute_s: float) -> None:
                    ss.write_part(sid, rows)
                    compute[0] += compute_s
                    compute[1] += len(rows)
                    advance(len(rows))
                    if on_chunk is not None:
                        on_chunk(rows)

                wall = map_chunks(ci.client, chunk_fn, chunk_indices(todo[1:], ci.n_workers),
                                  key_prefix=f"{kind}-{sid}", on_chunk=got, workers=restrict_to,
                                  in_flight=IN_FLIGHT_PER_WORKER * ci.n_workers, first=pilot,
                                  spec=spec, params=params)
                wall += 0.0 if pilot is None else pilot[1]
            n_workers = ci.n_workers
        info = _finalize(ss, sid, spec, params_hash, meta, runtime_s=wall, workers=n_workers)
        table, stored_meta = ss.load(sid)
        return StudyRun(sid, info, table, stored_meta, computed=compute[1], resumed=len(done),
                        runtime_s=wall, compute_s=compute[0], workers=n_workers)
    finally:
        ss.close()


def _finalize(ss: Any, sid: str, spec: Any, params_hash: str, meta: Mapping[str, Any] | None,
              *, runtime_s: float, workers: int) -> Any:
    """Close a study whose parts are all written: its file and catalog row."""
    return ss.finalize(sid, kind=spec.to_dict()["kind"], spec=spec.to_dict(),
                       params_hash=params_hash, seed=getattr(spec, "seed", None), n=spec.n,
                       meta=dict(meta or {}), runtime_s=runtime_s, workers=workers)


def store_study(store: str | Path, spec: Any, params: Any, rows: list[dict[str, Any]], *,
                meta: Mapping[str, Any] | None = None, runtime_s: float = 0.0) -> str:
    """Store rows computed elsewhere (e.g. a chunk function in this process) as the finished
    study ``spec`` on ``params``, as :func:`run_study` stores them; returns the study id.

    Examples
    --------
    One sweep point computed here, stored, and listed in the store's catalog:

    >>> import tempfile
    >>> from dropkit.sim import load_params
    >>> from dropkit.store._studies import StudyStore
    >>> from dropkit.studies import SweepSpec, parse_range
    >>> from dropkit.studies._run import store_study
    >>> from dropkit.studies._tasks import sweep_chunk
    >>> spec = SweepSpec(params=(parse_range("pad.stiffness_n_m=1e8:1e8:1"),))
    >>> rows, _ = sweep_chunk([0], spec=spec, params=load_params(None))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     sid = store_study(d, spec, load_params(None), rows)
    ...     ss = StudyStore(d)
    ...     listed = [(s.id, s.kind, s.n) for s in ss.studies()]
    ...     ss.close()
    >>> listed == [(sid, "sweep", 1)]
    True
    """
    from dropkit.store._studies import StudyStore

    sid = study_id(spec, params.params_hash())
    ss = StudyStore(store)
    try:
        ss.write_part(sid, rows)
        _finalize(ss, sid, spec, params.params_hash(), meta, runtime_s=runtime_s, workers=1)
    finally:
        ss.close()
    return sid
