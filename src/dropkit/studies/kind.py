"""What a study kind is: a spec, a chunk function and a summary, behind one :data:`KINDS` table.

A kind is one module declaring ``KIND = StudyKind(...)``; the table is filled by
:func:`dropkit.plugins.discover` from the modules of :mod:`dropkit.studies.kinds`, the entry
points of group ``dropkit.kinds`` and the modules named in ``DROPKIT_PLUGINS``. The runner
(:func:`run_kind`: find the study in the store, plan it from a pilot sample, map the chunk
function over Dask, stream the parts into the study's Parquet file, catalog row) and the CLI
(``dropkit study run KIND``) are generic over it.

Examples
--------
>>> from dropkit.studies.kind import KINDS
>>> {"montecarlo", "posterior", "sweep"} <= set(KINDS)
True
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from dropkit.errors import StudyOptionError
from dropkit.plugins import discover
from dropkit.tables import Table

#: the package whose modules are the built-in kinds
KINDS_PACKAGE = "dropkit.studies.kinds"

#: ``chunk(indices, *, spec, params) -> (rows, compute_s)``: pure, picklable, no client disk
ChunkFn = Callable[..., tuple[list[dict[str, Any]], float]]


class StudySpec(Protocol):
    """What the runner needs of a kind's spec (a frozen, picklable dataclass)."""

    @property
    def n(self) -> int:
        """Number of samples (chunk indices ``0 … n-1``)."""
        ...

    @property
    def overrides(self) -> tuple[tuple[str, str], ...]:
        """``--set`` overrides of the base parameter set (sorted)."""
        ...

    def to_dict(self) -> dict[str, Any]:
        """Canonical JSON of the spec with ``"kind"``: hashed into the study id, stored."""
        ...


class StudySummary(Protocol):
    """A kind's summary of a stored study: its ``--json`` and what it prints."""

    def to_dict(self) -> dict[str, Any]: ...

    def summary(self) -> list[Table | str]: ...


def load_base_params(spec: StudySpec, params_file: str | Path | None) -> Any:
    """The default ``prepare``: the base parameter set (a calibration set is checked whole)
    with ``spec.overrides`` applied."""
    from dropkit.sim import load_params
    from dropkit.store._paramfiles import check_calibration_set

    if params_file is not None:
        check_calibration_set(params_file)
    return load_params(params_file, overrides=dict(spec.overrides))


def no_meta(_spec: Any) -> dict[str, Any]:
    """The default ``meta``: nothing beyond the spec."""
    return {}


def no_store_check(_spec: Any, _params: Any, _store: str | Path) -> None:
    """The default ``check_store``: any store will do."""


@dataclass(frozen=True)
class StudyKind:
    """One kind of study.

    Attributes
    ----------
    name : str
        The kind's name (``dropkit study run NAME``; the store's ``kind`` column).
    help : str
        One line for ``dropkit study kinds``.
    parse : callable
        ``parse(settings: Settings, overrides) -> spec``: the spec from named settings (the
        CLI's ``--opt NAME=VALUE``, or a TOML table) and the parameter overrides.
    chunk : callable
        ``chunk(indices, *, spec, params) -> (rows, compute_s)``: one flat row per sample
        (``sample`` and numbers or lists of numbers: the Parquet columns), pure, so it runs on
        any Dask worker; also the pilot of the plan (:mod:`dropkit.studies._plan`).
    summarize : callable
        ``summarize(run: StudyRun, spec) -> StudySummary`` over the stored table
        (``run.table``), e.g. a :class:`Summary`.
    prepare : callable
        ``prepare(spec, params_file) -> params``: the base parameters, checked before any
        cluster starts (default :func:`load_base_params`).
    meta : callable
        ``meta(spec) -> dict``: the description stored with the table (Parquet metadata).
    check_store : callable
        ``check_store(spec, params, store)``: refuse a store the study does not belong in
        (e.g. a posterior of another campaign), before any cluster starts (default: none).

    Examples
    --------
    The built-in kinds, and a spec parsed from named settings (as ``dropkit study run sweep
    --opt params=... --opt target=...``):

    >>> from dropkit.studies import KINDS
    >>> from dropkit.studies.kind import parse_spec
    >>> {"montecarlo", "posterior", "sweep"} <= set(KINDS)
    True
    >>> kind = KINDS["sweep"]
    >>> kind.name, kind.help
    ('sweep', 'Design sweep: IL and metrics on a grid of one or two parameters.')
    >>> spec = parse_spec(kind, {"params": "mat.bedding_modulus_n_m3=2e7:8e7:4",
    ...                          "target": "il_min:63:63>=5"})
    >>> type(spec).__name__, spec.n, spec.target.text
    ('SweepSpec', 4, 'il_min:63:63>=5')
    >>> parse_spec(kind, {"params": "pad.stiffness_n_m=1e8:4e8:4", "seed": 3})
    Traceback (most recent call last):
    ...
    dropkit.errors.StudyOptionError: seed: not a setting of a sweep study (settings: ...)
    """

    name: str
    help: str
    parse: Callable[[Settings, tuple[tuple[str, str], ...]], Any]
    chunk: ChunkFn
    summarize: Callable[[Any, Any], StudySummary]
    prepare: Callable[[Any, str | Path | None], Any] = load_base_params
    meta: Callable[[Any], dict[str, Any]] = no_meta
    check_store: Callable[[Any, Any, str | Path], None] = no_store_check


class Settings:
    """Named settings of a kind (strings from ``--opt NAME=VALUE``, or TOML values), read
    once each; :meth:`done` refuses the names no reader asked for.

    A refused value is a :class:`~dropkit.errors.StudyOptionError` naming the setting.
    """

    def __init__(self, values: Mapping[str, Any], kind: str) -> None:
        self._values = dict(values)
        self._kind = kind
        self._read: set[str] = set()

    def _get(self, name: str) -> Any:
        self._read.add(name)
        return self._values.get(name)

    def _bad(self, name: str, value: Any, expected: str) -> StudyOptionError:
        return StudyOptionError(name, f" {value!r}: expected {expected}")

    def text(self, name: str, default: str | None = None) -> str | None:
        v = self._get(name)
        return default if v is None else str(v)

    def number(self, name: str, default: float) -> float:
        v = self._get(name)
        if v is None:
            return default
        try:
            return float(v)
        except (TypeError, ValueError):
            raise self._bad(name, v, "a number") from None

    def integer(self, name: str, default: int) -> int:
        v = self._get(name)
        if v is None:
            return default
        if isinstance(v, bool) or (isinstance(v, float) and not v.is_integer()):
            raise self._bad(name, v, "an integer")
        try:
            return int(v)
        except (TypeError, ValueError):
            raise self._bad(name, v, "an integer") from None

    def flag(self, name: str, default: bool) -> bool:
        v = self._get(name)
        if v is None or isinstance(v, bool):
            return default if v is None else v
        text = str(v).strip().lower()
        if text in ("true", "yes", "1"):
            return True
        if text in ("false", "no", "0"):
            return False
        raise self._bad(name, v, "true or false")

    def items(self, name: str) -> list[str]:
        """A repeatable setting: a TOML list, repeated ``--opt``, or one value."""
        v = self._get(name)
        if v is None:
            return []
        return [str(x) for x in v] if isinstance(v, list | tuple) else [str(v)]

    def numbers(self, name: str) -> list[float]:
        out = []
        for x in self.items(name):
            try:
                out.append(float(x))
            except ValueError:
                raise self._bad(name, x, "numbers") from None
        return out

    def done(self) -> None:
        """Refuse a setting the kind does not read."""
        extra = sorted(set(self._values) - self._read)
        if extra:
            raise StudyOptionError(extra[0], f": not a setting of a {self._kind} study "
                                   f"(settings: {', '.join(sorted(self._read))})")


@dataclass(frozen=True)
class Summary:
    """A :class:`StudySummary` of plain data: ``data`` (JSON-ready) and ``tables`` (what is
    printed after the line naming the study).

    Attributes
    ----------
    run : StudyRun
        The stored study (:class:`dropkit.studies._run.StudyRun`).
    spec : StudySpec
        The study's spec.
    data : dict
        The kind's results, merged into ``to_dict()`` (the ``--json`` object).
    tables : sequence of Table or str
        What ``summary()`` prints after the line naming the study.

    Examples
    --------
    >>> from dropkit.studies import Summary, SweepSpec, parse_range
    >>> from dropkit.studies._run import StudyRun
    >>> spec = SweepSpec(params=(parse_range("pad.stiffness_n_m=1e8:4e8:4"),))
    >>> run = StudyRun("6c75cd5fab2347b6", info=None, table=None, meta={}, computed=4,
    ...                resumed=0, runtime_s=2.5, compute_s=4.8, workers=2)
    >>> s = Summary(run, spec, data={"stiffest_n_m": 4e8},
    ...             tables=["stiffest pad: 4e+08 N/m"])
    >>> for line in s.summary():
    ...     print(line)
    study 6c75cd5fab2347b6: sweep, n = 4 (4 samples computed; 2.5 s on 2 workers)
    stiffest pad: 4e+08 N/m
    >>> d = s.to_dict()
    >>> d["kind"], d["n"], d["stiffest_n_m"], d["workers"]
    ('sweep', 4, 400000000.0, 2)
    """

    run: Any
    spec: Any
    data: dict[str, Any]
    tables: Sequence[Table | str] = ()

    def summary(self) -> list[Table | str]:
        r = self.run
        how = "already stored" if r.computed == 0 else f"{r.computed} samples computed"
        kind = self.spec.to_dict()["kind"]
        return [f"study {r.study_id}: {kind}, n = {self.spec.n} ({how}; {r.runtime_s:.1f} s on "
                f"{r.workers} workers)", *self.tables]

    def to_dict(self) -> dict[str, Any]:
        return {"study_id": self.run.study_id, "kind": self.spec.to_dict()["kind"],
                "n": self.spec.n, "spec": self.spec.to_dict(), **self.data,
                "runtime_s": self.run.runtime_s, "workers": self.run.workers}


class _Kinds(Mapping[str, StudyKind]):
    """Name → :class:`StudyKind`, discovered on each look-up (the registry caches the import;
    a changed ``DROPKIT_PLUGINS`` is seen)."""

    def _table(self) -> dict[str, StudyKind]:
        found = discover("kinds", KINDS_PACKAGE, "KIND", entry_type=StudyKind, key="name")
        return {kind.name: kind for _, kind in found}

    def __getitem__(self, name: str) -> StudyKind:
        table = self._table()
        if name not in table:
            raise StudyOptionError("kind", f" {name!r}: not a study kind (kinds: "
                                   f"{', '.join(sorted(table))})")
        return table[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._table())

    def __len__(self) -> int:
        return len(self._table())


#: every study kind by name
KINDS: Mapping[str, StudyKind] = _Kinds()


def parse_spec(kind: StudyKind, settings: Mapping[str, Any],
               overrides: Mapping[str, str] | None = None) -> Any:
    """``kind``'s spec from named ``settings``; a setting the kind does not read is refused."""
    s = Settings(settings, kind.name)
    spec = kind.parse(s, tuple(sorted((overrides or {}).items())))
    s.done()
    return spec


def run_kind(kind: StudyKind, spec: Any, *, store: str | Path,
             params_file: str | Path | None = None, **engine: Any) -> StudySummary:
    """Run (or find) the study ``spec`` of ``kind`` and summarise it.

    Parameters
    ----------
    kind : StudyKind
        The kind (e.g. ``KINDS["montecarlo"]``).
    spec : StudySpec
        Its spec (:func:`parse_spec`, or the kind's spec class).
    store : path
        The store; the study is kept there (``studies/<id>.parquet`` + catalog row) and a study
        already stored there is returned without computing.
    params_file : path, optional
        Base parameter set (default: the shipped one), with ``spec.overrides`` applied.
    **engine
        Passed to :func:`dropkit.studies._run.run_study` (``client``, ``workers``,
        ``scheduler``, ``progress``, ``console``, ``on_client``, ``on_chunk``, ``max_hours``).

    Returns
    -------
    StudySummary
        ``kind.summarize`` of the stored study.

    Examples
    --------
    A study already in the store is found by its id (spec and parameter hash) and summarised;
    no cluster starts (here its one sample was computed in this process and stored with
    :func:`dropkit.studies._run.store_study`):

    >>> import tempfile
    >>> from dropkit.sim import load_params
    >>> from dropkit.studies import KINDS, MonteCarloSpec, run_kind
    >>> from dropkit.studies._run import store_study
    >>> from dropkit.studies._tasks import montecarlo_chunk, sim_meta
    >>> spec, params = MonteCarloSpec(n=1, seed=3), load_params(None)
    >>> rows, _ = montecarlo_chunk([0], spec=spec, params=params)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     sid = store_study(d, spec, params, rows, meta=sim_meta(spec))
    ...     summary = run_kind(KINDS["montecarlo"], spec, store=d)
    >>> type(summary).__name__, summary.run.computed, summary.run.study_id == sid
    ('MonteCarloResult', 0, True)
    >>> print(summary.summary()[0])
    study ...: n = 1, seed 3 (already stored; ... s on 1 workers)
    """
    from dropkit.studies._run import run_study

    params = kind.prepare(spec, params_file)
    kind.check_store(spec, params, store)
    run = run_study(spec, params, chunk_fn=kind.chunk, store=store, meta=kind.meta(spec),
                    **engine)
    return kind.summarize(run, spec)
