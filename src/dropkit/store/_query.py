"""Read-only SQL across every campaign of a store: DuckDB over views of the catalog and of the
saved result tables.

Views (every campaign of the store; ``DESCRIBE name`` lists a view's columns):

``campaigns``
    one row per campaign: ``campaign`` and every key of the manifest's ``[campaign]`` table and
    of its other top-level tables (a nested table as JSON text).
``sections``
    one row per section of a campaign: ``campaign``, ``section``, ``label``, ``has_mat`` and the
    section's free keys (e.g. a mat's bedding modulus, the substructure).
``recordings``
    one row per recording: ``campaign``, ``id``, ``section``, ``drop``, ``source``, ``sha256``,
    ``fs_hz``, ``n_samples``, ``duration_s``, ``t0``, ``positions``, ``channels``, ``flags``, …,
    then its section's fields and its campaign's (a name already taken is not repeated).
``channels``
    one row per channel of a recording (``recording_id``, ``position``, ``parquet_column``, …).
``band_levels``
    the ``analyze --save`` tables: ``campaign``, ``section``, ``drop``, ``position``,
    ``nominal_hz``, ``value`` (= ``level_db``, dB re 1e-6 m/s²) and every other stored column.
``insertion_loss``
    the ``il --save`` tables: ``campaign``, ``section`` (the treated one), ``reference``,
    ``position``, ``nominal_hz``, ``value`` (= ``il_db``, dB) and every other stored column.
``results``
    the saved result tables the catalog registers (``campaign``, ``kind``, ``analysis_id``,
    ``path``, ``saved_at``, ``n_recordings``).

The Parquet views read the registered files in place (DuckDB ``read_parquet``); the catalog
rows are loaded through :class:`~dropkit.store._catalog.Catalog` (SQLite or PostgreSQL, its
statements parameterised) into DuckDB tables (every value a parameter) — dropkit choice:
DuckDB's ``sqlite`` and ``postgres`` scanners would put the catalog's location and its
password inside the query's database, and the catalog of a thousand recordings loads in a
fraction of a second (``benchmarks/store_query.py``). Only the views a statement names are
built (:func:`_named_views`).

An S3 store's result tables are read in place too, through DuckDB's ``httpfs`` extension (from
its PyPI package) with an S3 secret from the store's own AWS environment and config
(:mod:`dropkit.store._duckdb_s3`); the catalog (a local SQLite file or PostgreSQL) is read as
for a folder store. No credential reaches the output: DuckDB shows a secret redacted, and a
result or a message that would contain one is refused or masked.

Nothing can be written: the statement must be one read (``SELECT``, ``WITH``, ``FROM``,
``VALUES``, ``DESCRIBE``, ``SHOW``, ``SUMMARIZE``, ``EXPLAIN``) by DuckDB's own parser, the
store is opened read-only, and once the views exist DuckDB's file system access is turned off
(only the registered result files stay readable) and its configuration locked, so ``COPY … TO``,
``ATTACH``, ``INSTALL`` and reading other files fail.
"""

from __future__ import annotations

import json
import math
import re
import sys
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import UTC, date, datetime, time
from decimal import Decimal
from typing import Any, NamedTuple

from dropkit.errors import QueryError
from dropkit.store._duckdb_s3 import attach_s3, load_httpfs, s3_access
from dropkit.store._jsonable import dumps, jsonable
from dropkit.store._objects import S3Objects
from dropkit.store._redaction import MASK, redact
from dropkit.store._results import RecordingInfo
from dropkit.store._store import Store
from dropkit.store.tables import RESULTS_DIR
from dropkit.tables import Col, Table

__all__ = ["READS", "VIEWS", "QueryResult", "run_query"]

#: the views a query sees
VIEWS = ("campaigns", "sections", "recordings", "channels", "band_levels", "insertion_loss",
         "results")
#: the DuckDB statement types a query may be (``WITH``, ``DESCRIBE``, ``SHOW`` parse as SELECT)
READS = ("SELECT", "EXPLAIN")

#: per result kind: the stored column shown as ``value``, the one shown as ``section`` and the
#: key columns put first (in this order)
_RESULT_VIEWS = {
    "band_levels": ("level_db", "section", ("campaign", "section", "drop", "position",
                                            "nominal_hz")),
    "insertion_loss": ("il_db", "treated", ("campaign", "section", "reference", "position",
                                            "nominal_hz")),
}
#: the columns of a result view when the store holds no such table yet
_EMPTY_TYPES = {"campaign": "VARCHAR", "section": "VARCHAR", "drop": "BIGINT",
                "reference": "VARCHAR", "position": "VARCHAR", "nominal_hz": "DOUBLE",
                "value": "DOUBLE"}


@dataclass(frozen=True)
class QueryResult:
    """The rows of a query.

    Attributes
    ----------
    columns : list of str
        Column names, in order.
    types : list of str
        DuckDB type of each column (``DOUBLE``, ``VARCHAR``, ``VARCHAR[]``, …).
    rows : list of tuple
        The rows (Python values: float, int, str, bool, list, datetime, None for NULL).
    notes : list of str
        What the views left out (a registered result file that is missing).

    Examples
    --------
    >>> from dropkit.store._query import QueryResult
    >>> r = QueryResult(["position", "value"], ["VARCHAR", "DOUBLE"], [("rail", 2.25)])
    >>> r.records()
    [{'position': 'rail', 'value': 2.25}]
    >>> t = r.table()
    >>> t.title, [c.header for c in t.cols], t.rows
    ('1 row', ['position', 'value'], [['rail', '2.25']])
    """

    columns: list[str]
    types: list[str]
    rows: list[tuple[Any, ...]]
    notes: list[str] = field(default_factory=list)

    def records(self) -> list[dict[str, Any]]:
        """One JSON-ready object per row (NaN and NULL as None, datetimes ISO 8601, DECIMAL
        as a number)."""
        return [dict(zip(self.columns, jsonable([_number(v) for v in r]), strict=True))
                for r in self.rows]

    def table(self) -> Table:
        """The rows as a :class:`~dropkit.tables.Table` (numbers right-aligned, floats in
        their shortest exact form, NULL empty)."""
        numeric = ("DOUBLE", "FLOAT", "REAL", "INTEGER", "BIGINT", "SMALLINT", "TINYINT",
                   "HUGEINT", "UBIGINT", "UINTEGER", "DECIMAL")
        cols = [Col(c, t.startswith(numeric)) for c, t in zip(self.columns, self.types,
                                                              strict=True)]
        n = len(self.rows)
        return Table(f"{n} row{'s' if n != 1 else ''}", cols,
                     [[_cell(v) for v in r] for r in self.rows], notes=self.notes)


def _number(v: Any) -> Any:
    return float(v) if isinstance(v, Decimal) else v


def _cell(v: Any) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    if isinstance(v, list | tuple):
        return " ".join(_cell(x) for x in v)
    if isinstance(v, datetime | date | time):
        return v.isoformat()
    return str(v)  # a float's shortest repr: the value exactly, never rounded for display


def _statement(sql: str) -> str:
    """The one read statement of ``sql`` (DuckDB's parser), else :class:`QueryError`."""
    import duckdb

    try:
        statements = duckdb.extract_statements(sql)
    except duckdb.Error as exc:
        raise QueryError(_one_line(exc)) from None
    if len(statements) != 1:
        raise QueryError(f"give one SQL statement (got {len(statements)})")
    kind = statements[0].type.name
    if kind not in READS:
        raise QueryError(f"only a read runs (SELECT, WITH, DESCRIBE, SHOW, EXPLAIN), not "
                         f"{kind}")
    return statements[0].query


@contextmanager
def _pandas_hidden() -> Iterator[None]:
    """While values go from Python to DuckDB: pandas hidden from DuckDB when it is not imported
    yet. DuckDB 1.5 imports pandas for every Python value it is given (to compare the value
    with ``pandas.NaT``); with ``None`` in :data:`sys.modules` that import fails at once, DuckDB
    takes pandas as absent for the call and tries again next time, so nothing stays changed.
    dropkit choice: importing pandas would be a fifth to a half of a query command's wall time
    (``benchmarks/store_query.py``), for values that are plain str, float, int and lists."""
    if "pandas" in sys.modules:
        yield
        return
    sys.modules["pandas"] = None  # type: ignore[assignment]
    try:
        yield
    finally:
        if sys.modules.get("pandas", False) is None:
            del sys.modules["pandas"]


#: a word of SQL (an identifier or a keyword)
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_$]*")
#: words of a statement that looks at the database's own catalog (it sees every view)
_META = frozenset({"information_schema", "pg_catalog", "show", "pragma", "sqlite_master"})


def _named_views(statement: str) -> tuple[str, ...]:
    """The views a statement names: each of :data:`VIEWS` whose name is a word of it
    (case-insensitive, strings too, so ``query_table('band_levels')`` counts); all of them
    when it names none or looks at the database's catalog (``SHOW``,
    ``information_schema``, ``duckdb_tables()`` …). dropkit choice: a view not asked for
    costs its catalog rows or its result files' footers (``benchmarks/store_query.py``); a
    view missed still appears, as :func:`run_query` then builds them all."""
    words = {w.lower() for w in _WORD.findall(statement)}
    named = tuple(v for v in VIEWS if v in words)
    if not named or words & _META or any(w.startswith("duckdb_") for w in words):
        return VIEWS
    return named


def _one_line(exc: BaseException, secrets: Iterable[str] = ()) -> str:
    """The first line of a DuckDB message, every credential in it masked."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    text = lines[0] if lines else type(exc).__name__
    for secret in secrets:
        text = text.replace(secret, MASK)
    return redact(text)


# -- the catalog's rows as tables ----------------------------------------------------------------
def _ident(name: str) -> str:
    """``name`` as a quoted SQL identifier (a manifest key names a column; DuckDB's quoting:
    double quotes, an inner one doubled)."""
    return '"' + name.replace('"', '""') + '"'


def _text(v: Any) -> str | None:
    if v is None or isinstance(v, str):
        return v
    plain = jsonable(v)
    return plain if isinstance(plain, str) else dumps(plain)


def _typed(values: Sequence[Any]) -> tuple[str, list[Any]]:
    """A column of manifest values and its DuckDB type: BOOLEAN, BIGINT, DOUBLE or VARCHAR
    (JSON text for tables, lists and mixed types), by what the non-null values are."""
    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return "BOOLEAN", list(values)
    if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return "BIGINT", list(values)
    if present and all(isinstance(v, int | float) and not isinstance(v, bool) for v in present):
        return "DOUBLE", [None if v is None else float(v) for v in values]
    return "VARCHAR", [_text(v) for v in values]


def _json(obj: Any) -> str:
    return json.dumps(obj, separators=(",", ":"), ensure_ascii=False, allow_nan=False)


def _json_value(v: Any) -> Any:
    """A value as JSON carries it to DuckDB: a time ISO 8601, a non-finite float as the text
    DuckDB reads as one (``nan``, ``inf``, ``-inf``)."""
    if isinstance(v, float) and not math.isfinite(v):
        return repr(v)
    if isinstance(v, datetime):
        return v.isoformat()
    return v


def _create_table(con: Any, name: str, rows: Sequence[Mapping[str, Any]],
                  fixed: Mapping[str, str]) -> None:
    """Table ``name`` of ``rows``: the ``fixed`` columns (name → DuckDB type) first, then every
    other key of any row in first-seen order (a name equal to one before it but for case is
    left out: DuckDB's names are case-insensitive).

    Every value is a parameter: the columns go as one JSON text (column ``k`` the array
    ``c<k>``) and its structure as another, decoded by DuckDB's ``json_transform_strict`` into
    the declared types and zipped by ``unnest``. dropkit choice: two parameters per table
    instead of one per value — DuckDB converts each Python value on its own, which for a
    thousand recordings costs more than the rest of the load (``benchmarks/store_query.py``).
    """
    names = list(fixed)
    taken = {n.lower() for n in names}
    for row in rows:
        for key in row:
            if key.lower() not in taken:
                taken.add(key.lower())
                names.append(key)
    columns = [_typed([r.get(n) for r in rows]) if n not in fixed
               else (fixed[n], [_text(r.get(n)) for r in rows]) if fixed[n] == "VARCHAR"
               else (fixed[n], [r.get(n) for r in rows]) for n in names]
    data = {f"c{k}": [_json_value(v) for v in values] for k, (_, values) in enumerate(columns)}
    structure = {f"c{k}": [[kind.removesuffix("[]")]] if kind.endswith("[]") else [kind]
                 for k, (kind, _) in enumerate(columns)}
    select = ", ".join(f"unnest(j.c{k}) AS {_ident(n)}" for k, n in enumerate(names))
    with _pandas_hidden():
        con.execute(f"CREATE TABLE {name} AS SELECT {select} "
                    "FROM (SELECT json_transform_strict(?, ?) AS j)",
                    [_json(data), _json(structure)])


def _free(data: Mapping[str, Any], leave: Iterable[str]) -> dict[str, Any]:
    skip = set(leave)
    return {k: v for k, v in data.items() if k not in skip}


def _first_wins(*parts: Mapping[str, Any]) -> dict[str, Any]:
    """The keys of ``parts`` merged, a key (case-insensitively) taken from the first part
    that has it: a manifest field never replaces a recording's own column."""
    out: dict[str, Any] = {}
    taken: set[str] = set()
    for part in parts:
        for k, v in part.items():
            if k.lower() not in taken:
                taken.add(k.lower())
                out[k] = v
    return out


def _catalog_tables(con: Any, store: Store, views: Iterable[str]) -> None:
    """The ``campaigns``, ``sections``, ``recordings`` and ``channels`` tables of every
    campaign, those of them in ``views``, through the catalog API (the recordings are read
    only when a table of them is wanted)."""
    wanted = set(views)
    if not wanted & {"campaigns", "sections", "recordings", "channels"}:
        return
    cat = store.catalog
    infos = cat.recordings() if wanted & {"sections", "recordings", "channels"} else []
    campaigns: dict[str, dict[str, Any]] = {}
    sections: dict[tuple[str, str], dict[str, Any]] = {}
    for cid in cat.campaigns() if wanted - {"channels"} else ():
        data = cat.campaign(cid) or {"id": cid}
        campaigns[cid] = _first_wins({"campaign": cid}, _free(data, ("id", "sections")))
        for name, sec in (data.get("sections") or {}).items():
            sections[(cid, name)] = _first_wins({"campaign": cid, "section": name}, sec)
    for info in infos:
        sections.setdefault((info.campaign_id or "", info.section),
                            {"campaign": info.campaign_id, "section": info.section})
    recs = [_first_wins(_recording_row(i), sections[(i.campaign_id or "", i.section)],
                        campaigns.get(i.campaign_id or "", {})) for i in infos]
    chans = [{"recording_id": i.id, "campaign": i.campaign_id, "idx": k, "name": c.name,
              "position": c.position, "quantity": c.quantity, "unit": c.unit,
              "unit_in": c.unit_in, "sensor_range": c.sensor_range, "clipped": c.clipped,
              "n_clipped": c.n_clipped, "parquet_column": col}
             for i in infos for k, (c, col) in enumerate(zip(i.channels, _columns(i),
                                                             strict=True))]
    text, number, whole, yes = "VARCHAR", "DOUBLE", "BIGINT", "BOOLEAN"
    tables = {
        "campaigns": (list(campaigns.values()), {"campaign": text}),
        "sections": (list(sections.values()),
                     {"campaign": text, "section": text, "label": text, "has_mat": yes}),
        "recordings": (recs, {
            "campaign": text, "id": text, "section": text, "drop": whole, "source": text,
            "sha256": text, "fs_hz": number, "n_samples": whole, "duration_s": number,
            "t0": "TIMESTAMP", "positions": "VARCHAR[]", "channels": "VARCHAR[]",
            "flags": "VARCHAR[]", "salvaged": yes, "reader": text, "parquet_path": text,
            "raw_path": text, "ingested_at": text}),
        "channels": (chans, {
            "recording_id": text, "campaign": text, "idx": whole, "name": text,
            "position": text, "quantity": text, "unit": text, "unit_in": text,
            "sensor_range": number, "clipped": yes, "n_clipped": whole,
            "parquet_column": text})}
    for name, (rows, fixed) in tables.items():
        if name in wanted:
            _create_table(con, name, rows, fixed)


def _columns(info: RecordingInfo) -> list[str]:
    from dropkit.store._parquet import column_names

    return column_names(info.channels)


def _utc(t: datetime | None) -> datetime | None:
    """A start time as a naive UTC timestamp (the ``t0`` column is UTC)."""
    if t is None or t.tzinfo is None:
        return t
    return t.astimezone(UTC).replace(tzinfo=None)


def _recording_row(i: RecordingInfo) -> dict[str, Any]:
    return {"campaign": i.campaign_id, "id": i.id, "section": i.section, "drop": i.drop,
            "source": i.source, "sha256": i.sha256, "fs_hz": i.fs_hz,
            "n_samples": i.n_samples, "duration_s": i.duration_s, "t0": _utc(i.t0),
            "positions": list(i.positions), "channels": [c.name for c in i.channels],
            "flags": list(i.flags), "salvaged": i.salvaged, "reader": i.reader,
            "parquet_path": i.parquet_path, "raw_path": i.raw_path,
            "ingested_at": i.ingested_at}


# -- the connection -------------------------------------------------------------------------------
def _existing(con: Any, store: Store, keys: Iterable[str]) -> dict[str, str | None]:
    """Per store key (``results/…``) where DuckDB reads it: the absolute path of a folder
    store's file, the ``s3://`` URL of an object (one listing of the store's results), None
    when it is missing."""
    objects = store.objects
    keys = list(keys)
    if not keys:
        return {}
    if store.is_local:
        paths = {k: objects.local_path(k) for k in keys}
        return {k: p.resolve().as_posix() if p is not None and p.is_file() else None
                for k, p in paths.items()}
    with _pandas_hidden():
        listed = con.execute("SELECT file FROM glob(?)",
                             [objects.url_of(RESULTS_DIR) + "/**"]).fetchall()
    found = {row[0] for row in listed}
    return {k: u if (u := objects.url_of(k)) in found else None for k in keys}


def _result_files(con: Any, store: Store, views: Iterable[str]
                  ) -> tuple[dict[str, list[str]], list[str]]:
    """The ``results`` table (when in ``views``); per kind of ``views`` the registered result
    files that exist, and a note per registered file of those kinds that is missing."""
    wanted = set(views)
    if not wanted & {"results", *_RESULT_VIEWS}:
        return {}, []
    saved = store.catalog.results()
    files: dict[str, list[str]] = {kind: [] for kind in _RESULT_VIEWS if kind in wanted}
    notes = []
    where = _existing(con, store, [r["path"] for r in saved if r["kind"] in files])
    for r in saved:
        if r["kind"] not in files:
            continue
        if where[r["path"]] is not None:
            files[r["kind"]].append(where[r["path"]])
        else:
            notes.append(f"saved result {r['path']} of campaign {r['campaign']} is missing "
                         "(left out)")
    if "results" in wanted:
        _create_table(con, "results", [{"n_recordings": len(r["recordings"]), **_free(
            r, ("recordings",))} for r in saved],
                      {"campaign": "VARCHAR", "kind": "VARCHAR", "analysis_id": "VARCHAR",
                       "path": "VARCHAR", "saved_at": "VARCHAR", "n_recordings": "BIGINT"})
    return files, notes


def _result_view(con: Any, kind: str, files: list[str]) -> None:
    value, section, first = _RESULT_VIEWS[kind]
    if not files:
        cols = ", ".join(f"NULL::{_EMPTY_TYPES[c]} AS {c}" for c in (*first, "value"))
        con.execute(f"CREATE VIEW {kind} AS SELECT {cols} LIMIT 0")
        return
    # the files reach DuckDB as a relation (read in place), never as SQL text
    with _pandas_hidden():
        con.read_parquet(files, union_by_name=True).create_view(f"_{kind}_files")
    keys = [f"{section} AS section" if c == "section" else c for c in first]
    stored = [c for c in first if c != "section"] + [section]
    con.execute(f"CREATE VIEW {kind} AS SELECT {', '.join(keys)}, {value} AS value, "
                f"* EXCLUDE ({', '.join(stored)}) FROM _{kind}_files")


class Views(NamedTuple):
    """A DuckDB connection with a store's views (:func:`connect`)."""

    #: the connection (file access off, configuration locked)
    con: Any
    #: what the views left out (a registered result file that is missing)
    notes: list[str]
    #: the credentials the connection holds (an S3 store's), never to be shown
    secrets: tuple[str, ...] = ()


def connect(store: Store, views: Iterable[str] = VIEWS) -> Views:
    """A DuckDB connection with the store's views (those of :data:`VIEWS` in ``views``), file
    access off and its configuration locked; the notes of what the views left out; the
    credentials it holds.

    An S3 store's objects are read through httpfs (:mod:`dropkit.store._duckdb_s3`), with a
    secret scoped to the store's prefix; :class:`QueryError` (one line, no credential) when
    the extension is missing or the server does not answer."""
    import duckdb

    views = tuple(views)
    con = duckdb.connect(":memory:", config={"autoinstall_known_extensions": False,
                                             "autoload_known_extensions": False,
                                             "allow_persistent_secrets": False})
    secrets: tuple[str, ...] = ()
    try:
        if isinstance(store.objects, S3Objects):
            access = s3_access(store.objects.loc, store.objects.url_of("") + "/")
            secrets = access.secrets
            with _pandas_hidden():
                load_httpfs(con)
                attach_s3(con, access)
        _catalog_tables(con, store, views)
        files, notes = _result_files(con, store, views)
        for kind, paths in files.items():
            _result_view(con, kind, paths)
        readable = [p for paths in files.values() for p in paths]
        if readable:
            with _pandas_hidden():
                con.execute("SET allowed_paths = ?", [readable])
        con.execute("SET enable_external_access = false")
        con.execute("SET lock_configuration = true")
    except duckdb.Error as exc:
        con.close()
        raise QueryError(f"{store.url}: {_one_line(exc, secrets)}") from None
    except BaseException:
        con.close()
        raise
    return Views(con, notes, secrets)


def _shows(rows: Iterable[tuple[Any, ...]], secrets: tuple[str, ...]) -> bool:
    """Whether a text value of ``rows`` contains one of ``secrets``."""
    return any(isinstance(v, str) and any(s in v for s in secrets)
               for row in rows for v in row)


def run_query(store: Store, sql: str) -> QueryResult:
    """Run one read-only SQL statement (DuckDB) over the views of every campaign of ``store``.

    Parameters
    ----------
    store : Store
        The store (opened read-only is enough); all its campaigns are seen, whatever campaign
        it was opened for.
    sql : str
        One ``SELECT`` (``WITH``, ``FROM``, ``DESCRIBE``, ``SHOW``, ``EXPLAIN``) statement over
        :data:`VIEWS`.

    Returns
    -------
    QueryResult
        The columns, their DuckDB types and the rows.

    Raises
    ------
    QueryError
        Not one read statement, or DuckDB refused it (its message, one line).

    Examples
    --------
    >>> import tempfile
    >>> from dropkit import Store
    >>> from dropkit.dsp import synthetic_drop
    >>> from dropkit.store._query import run_query
    >>> with tempfile.TemporaryDirectory() as d:
    ...     store = Store(d, campaign="site-a")
    ...     _ = store.add(synthetic_drop(), section="nomat", drop=1,
    ...                   source_name="synthetic", source_bytes=b"seed 0")
    ...     r = run_query(store, "select campaign, section, drop, positions[1] as first "
    ...                          "from recordings")
    ...     refused = None
    ...     try:
    ...         run_query(store, "delete from recordings")
    ...     except Exception as exc:
    ...         refused = str(exc)
    ...     store.close()
    >>> r.records()
    [{'campaign': 'site-a', 'section': 'nomat', 'drop': 1, 'first': 'rail'}]
    >>> refused
    'only a read runs (SELECT, WITH, DESCRIBE, SHOW, EXPLAIN), not DELETE'
    """
    import duckdb

    statement = _statement(sql)
    views = _named_views(statement)
    while True:
        con, notes, secrets = connect(store, views)
        try:
            cursor = con.execute(statement)
            rows = cursor.fetchall()
            columns = [d[0] for d in cursor.description]
            types = [str(d[1]) for d in cursor.description]
            break
        except duckdb.CatalogException as exc:
            if set(views) == set(VIEWS):
                raise QueryError(_one_line(exc, secrets)) from None
            views = VIEWS  # a view the statement names in a way the word match missed
        except duckdb.Error as exc:
            raise QueryError(_one_line(exc, secrets)) from None
        finally:
            con.close()
    if secrets and _shows([tuple(columns), *rows], secrets):
        raise QueryError("the result would show a credential of the store; not shown")
    return QueryResult(columns, types, rows, notes)

