"""Moving a store elsewhere: a folder store to S3 + PostgreSQL (or any store to any other), its
campaigns whole, the source untouched.

What a store holds and what moves, per campaign (what the catalog names):

- ``raw/ab/<sha256>``: the recordings' source bytes and the campaign's manifest (content
  addressed: the key is the SHA-256 of the bytes);
- ``data/…/<id>.parquet``: the recordings;
- ``results/<kind>/<analysis id>.parquet``: the saved result tables (``analyze --save``,
  ``il --save``) registered in the catalog;
- ``studies/<id>.parquet``: the finished studies;
- the catalog rows of the campaign: ``campaigns``, ``sections``, ``recordings``,
  ``channels``, ``flags``, ``results``, ``studies`` and its ``history`` (the provenance of
  ``rm`` and ``retag``), copied as they are (ids, hashes, times, dropkit versions).

Not moved: what no catalog row names (orphans of interrupted writes, the parts of an
unfinished study, temp files, the lock). Calibrated parameter files and reports are not in a
store (they are written where ``--out`` says) and stay where they are.

Order and guarantees (those of an ingest, :mod:`dropkit.store._store`):

1. :func:`plan_migration` reads the source catalog in one snapshot and decides per campaign:
   *move* (the target lacks it), *present* (the target holds the same rows: nothing to do, so a
   re-run after a crash or a completed migration is a no-op), else a refusal in one line before
   anything is written — also for a recording id the target gives another campaign, a
   different Parquet layout, a catalog of another schema version, or a target that is the
   source.
2. :func:`migrate` copies the objects first, under the target's store lock held as a writer
   (its orphan cleanup cannot remove them before the commit): each through a local temp file,
   its SHA-256 checked against the catalog's, then uploaded, and the target's object hashed
   again after the upload. An object already there with the right hash is kept, so a re-run
   uploads nothing twice.
3. Then the rows, in one transaction of the target catalog, the campaigns re-checked under its
   write lock, with one ``history`` row ``migrate`` per campaign (from where, what, the
   dropkit version): the provenance of the move. Locations appear only redacted
   (:func:`~dropkit.store._redaction.redact`). A failure rolls back and removes the objects this
   run uploaded that no row of the target names; a crash leaves at most objects without rows
   (orphans: ``verify --repair`` removes those under ``raw/``, ``data/`` and ``results/``, and
   running the migration again completes it and uses the objects already there).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from contextlib import nullcontext
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from dropkit.errors import StoreError
from dropkit.store import _schema as schema
from dropkit.store import _sqlconn as sqlconn
from dropkit.store._campaigns import for_reading
from dropkit.store._catalog import raw_relpath
from dropkit.store._files import copy_and_hash, sha256_and_size, temp_file
from dropkit.store._objects import is_url
from dropkit.store._redaction import redact
from dropkit.store._sqlconn import Connection
from dropkit.store._store import CATALOG_FILE, SECTION_ONLY_PREFIX, Store, _failpoint

#: the catalog tables of one campaign, in the order rows are inserted (parents first): the
#: table, the rows of campaign ``?``, the columns that order them (engines sort differently)
CAMPAIGN_TABLES: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("campaigns", "id = ?", ("id",)),
    ("sections", "campaign_id = ?", ("name",)),
    ("recordings", "campaign_id = ?", ("id",)),
    ("channels", "recording_id IN (SELECT id FROM recordings WHERE campaign_id = ?)",
     ("recording_id", "idx")),
    ("flags", "recording_id IN (SELECT id FROM recordings WHERE campaign_id = ?)",
     ("recording_id", "channel_idx", "flag")),
    ("results", "campaign_id = ?", ("kind", "analysis_id")),
    ("studies", "campaign_id = ?", ("id",)),
)
#: the history action a migration records
ACTION = "migrate"

Rows = dict[str, list[dict[str, Any]]]
Progress = Callable[[str], None]


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _version() -> str:
    from dropkit import __version__

    return __version__


def _sort_key(cols: Sequence[str]) -> Callable[[Mapping[str, Any]], tuple]:
    return lambda row: tuple((row[c] is not None, row[c]) for c in cols)


def campaign_rows(con: Connection, campaign: str) -> Rows:
    """The catalog rows of ``campaign`` (:data:`CAMPAIGN_TABLES`), each as a dict, sorted."""
    out: Rows = {}
    for table, where, order in CAMPAIGN_TABLES:
        rows = [dict(zip(r.keys(), r, strict=True)) for r in
                con.execute(f"SELECT * FROM {table} WHERE {where}", (campaign,)).fetchall()]
        out[table] = sorted(rows, key=_sort_key(order))
    return out


def _history(con: Connection, campaign: str) -> list[dict[str, Any]]:
    """The campaign's history rows, oldest first, without their ids (the target numbers
    them)."""
    rows = con.execute("SELECT * FROM history WHERE campaign_id = ? ORDER BY id",
                       (campaign,)).fetchall()
    return [{k: v for k, v in zip(r.keys(), r, strict=True) if k != "id"} for r in rows]


@dataclass(frozen=True)
class StoredObject:
    """One object a campaign's rows name: its key, SHA-256 when the catalog has it (None: a
    saved result table, hashed from the source) and its zone (``raw``, ``data``, …)."""

    key: str
    sha256: str | None

    @property
    def zone(self) -> str:
        return self.key.split("/", 1)[0]


def campaign_objects(rows: Rows) -> list[StoredObject]:
    """The objects the rows of one campaign name, each once, sorted by key."""
    found: dict[str, str | None] = {}
    for r in rows["recordings"]:
        found[r["raw_path"]] = r["sha256"]
        found[r["parquet_path"]] = r["parquet_sha256"]
    for r in rows["campaigns"]:
        if r["manifest_sha256"] is not None:
            found[raw_relpath(r["manifest_sha256"])] = r["manifest_sha256"]
    for r in rows["studies"]:
        found[r["parquet_path"]] = r["parquet_sha256"]
    for r in rows["results"]:
        found.setdefault(r["path"], None)
    return [StoredObject(k, found[k]) for k in sorted(found)]


@dataclass(frozen=True)
class CampaignMove:
    """One campaign of a migration: ``status`` ``move`` (to copy) or ``present`` (the target
    holds the same rows already), its rows and objects."""

    id: str
    status: str
    rows: Rows = field(repr=False)
    history: list[dict[str, Any]] = field(repr=False)
    objects: tuple[StoredObject, ...] = field(repr=False)

    def counts(self) -> dict[str, int]:
        return {t: len(v) for t, v in self.rows.items()}


@dataclass(frozen=True)
class MigrationPlan:
    """What :func:`migrate` will do (:func:`plan_migration`); locations redacted."""

    source: Store = field(repr=False)
    target: Store | None = field(repr=False)
    source_where: str
    target_where: str
    campaigns: tuple[CampaignMove, ...]
    size_bytes: int | None

    @property
    def moving(self) -> list[CampaignMove]:
        return [c for c in self.campaigns if c.status == "move"]

    def objects(self) -> list[StoredObject]:
        """The objects of the campaigns to move, each once (raw bytes may be shared)."""
        return list({o.key: o for c in self.moving for o in c.objects}.values())

    def to_dict(self) -> dict[str, Any]:
        objs = self.objects()
        zones: dict[str, int] = {}
        for o in objs:
            zones[o.zone] = zones.get(o.zone, 0) + 1
        return {"source": self.source_where, "target": self.target_where,
                "campaigns": [{"id": c.id, "status": c.status, "rows": c.counts(),
                               "history": len(c.history), "objects": len(c.objects)}
                              for c in self.campaigns],
                "objects": len(objs), "objects_by_zone": zones, "size_bytes": self.size_bytes}


@dataclass(frozen=True)
class MigrationReport:
    """What a migration did: the plan, the objects uploaded and those already there (both
    SHA-256 verified in the target)."""

    plan: MigrationPlan
    uploaded: tuple[str, ...]
    kept: tuple[str, ...]
    dry_run: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {**self.plan.to_dict(), "dry_run": self.dry_run,
                "uploaded": len(self.uploaded), "kept": len(self.kept)}

    def lines(self) -> list[str]:
        p = self.plan
        head = "would migrate" if self.dry_run else "migrated"
        out = [f"{head} {p.source_where} -> {p.target_where}"]
        if not p.campaigns:
            return [*out, "nothing to migrate: the source holds no campaign"]
        for c in p.campaigns:
            n = c.counts()
            what = (f"recordings {n['recordings']}, saved results {n['results']}, "
                    f"studies {n['studies']}, objects {len(c.objects)}")
            if c.status == "present":
                out.append(f"campaign {c.id}: already in the target, identical ({what}): "
                           "nothing to do")
            else:
                out.append(f"campaign {c.id}: {'to move' if self.dry_run else 'moved'} "
                           f"({what})")
        d = p.to_dict()
        zones = ", ".join(f"{n} {z}" for z, n in sorted(d["objects_by_zone"].items()))
        size = "" if p.size_bytes is None else f", {p.size_bytes / 1e6:.1f} MB"
        if self.dry_run:
            out.append(f"objects to copy: {d['objects']}{size}" + (f" ({zones})" if zones else ""))
            rows = {t: sum(c.counts()[t] for c in p.moving) for t, *_ in CAMPAIGN_TABLES}
            out.append("catalog rows: " + ", ".join(f"{t} {n}" for t, n in rows.items()))
        elif p.moving:
            out.append(f"objects: {len(self.uploaded)} uploaded, {len(self.kept)} already "
                       "there (SHA-256 verified)")
        return out


def open_target(location: str | Path, *, catalog: str | Path | None = None,
                dry_run: bool = False) -> Store | None:
    """The target store, created when missing; for a dry run nothing is created: the target
    read-only, or None when it holds no store yet (every campaign moves).

    ``catalog``: a SQLite file or ``postgresql://`` URL (default: ``catalog.sqlite`` in a
    target folder; required for an ``s3://`` target)."""
    if catalog is None and is_url(str(location)):
        raise StoreError(f"{redact(str(location))}: an object store needs a separate catalog "
                         "(the to_catalog option: a postgresql:// URL or a local SQLite file)")
    where = catalog if catalog is not None else Path(location) / CATALOG_FILE
    where = str(where) if sqlconn.is_url(where) else where
    if not dry_run:
        return Store(location, catalog=where)
    if sqlconn.is_url(where):
        con = sqlconn.connect_postgresql(str(where), read_only=True)
        try:
            empty = schema.version(con) == 0
        finally:
            con.close()
    else:
        empty = not Path(where).is_file()
    return None if empty else Store(location, catalog=where, read_only=True)


def _same_objects(a: Store, b: Store) -> bool:
    if a.is_local and b.is_local:
        return a.root.resolve() == b.root.resolve()
    return a.url == b.url


def _identical(src: Rows, dst: Rows) -> bool:
    return all(len(src[t]) == len(dst[t]) and all(
        sorted(x.items()) == sorted(y.items()) for x, y in zip(src[t], dst[t], strict=True))
        for t, *_ in CAMPAIGN_TABLES)


def _check_target(target: Store, moving: Sequence[CampaignMove], src_by_section: bool) -> None:
    """Refuse what the target cannot take: a recording id it gives another campaign, or the
    other Parquet layout (one hive depth per store)."""
    for c in moving:
        for r in c.rows["recordings"]:
            if target.catalog.has_id(r["id"]):
                raise StoreError(f"recording {r['id']} of campaign {c.id!r} has an id the "
                                 f"target {target.url} gives a recording of another campaign")
    if moving and target.catalog.count() and (
            target.catalog.has_parquet_prefix(SECTION_ONLY_PREFIX) != src_by_section):
        raise StoreError(f"{target.url} and the source store have different Parquet layouts "
                         "(by campaign and section, by section only): migrate into a new "
                         "store")


def plan_migration(source: Store, target: Store | None, *, campaign: str | None = None,
                   new_target: str = "a new store") -> MigrationPlan:
    """Decide what moves from ``source`` to ``target`` (None: a target without a store yet).

    Parameters
    ----------
    source : Store
        The store to move (opened read-only is enough: it is only read).
    target : Store or None
        Where to (:func:`open_target`).
    campaign : str, optional
        Only this campaign (an id or a unique prefix); default: every campaign of the source.
    new_target : str
        How the plan names a target that is None (its location, to show).

    Returns
    -------
    MigrationPlan

    Raises
    ------
    StoreError
        One line, before anything is written: the target holds a campaign of the same id with
        other content, a recording id the target gives another campaign, another Parquet
        layout, another schema version, or the target is the source.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from dropkit.store._migrate import migrate, open_target, plan_migration
    >>> from dropkit import Store
    >>> from dropkit.dsp import synthetic_drop
    >>> with tempfile.TemporaryDirectory() as d:
    ...     src = Store(Path(d) / "a", campaign="site-a")
    ...     _ = src.add(synthetic_drop(), section="nomat", drop=1, source_name="s",
    ...                 source_bytes=b"s")
    ...     first = migrate(plan_migration(src, open_target(Path(d) / "b")))
    ...     again = migrate(plan_migration(src, open_target(Path(d) / "b")))
    ...     src.close()
    >>> [c.status for c in first.plan.campaigns], len(first.uploaded)
    (['move'], 2)
    >>> [c.status for c in again.plan.campaigns], len(again.uploaded)
    (['present'], 0)
    """
    src_where = f"{redact(source.url)} (catalog {source.catalog.where})"
    if target is not None and _same_objects(source, target):
        raise StoreError(f"{redact(target.url)}: the target's objects are the source's: "
                         "migrate to another location")
    with source.catalog.snapshot() as con:
        found = schema.version(con)
        if found != schema.LATEST:
            raise StoreError(f"{source.catalog.where}: catalog schema version {found}, not "
                             f"{schema.LATEST}: open the source store writable once to migrate "
                             "its schema")
        ids = source.catalog.campaigns()
        if campaign is not None:
            ids = [for_reading(ids, campaign, where=f"store {redact(source.url)}")]
        taken = {c: (campaign_rows(con, c), _history(con, c)) for c in ids}
        by_section = source.catalog.has_parquet_prefix(SECTION_ONLY_PREFIX)
    moves = []
    with (target.catalog.snapshot() if target is not None else nullcontext()) as tcon:
        there = set(target.catalog.campaigns()) if target is not None else set()
        for c, (rows, history) in taken.items():
            status = "move"
            if c in there:
                if not _identical(rows, campaign_rows(tcon, c)):
                    raise StoreError(f"the target {redact(target.url)} holds a campaign "
                                     f"{c!r} with other content: remove it there, or name "
                                     "another campaign (the campaign option)")
                status = "present"
            moves.append(CampaignMove(c, status, rows, history,
                                      tuple(campaign_objects(rows))))
    plan = MigrationPlan(
        source=source, target=target, source_where=src_where,
        target_where=new_target if target is None else
        f"{redact(target.url)} (catalog {target.catalog.where})",
        campaigns=tuple(moves), size_bytes=None)
    if target is not None:
        _check_target(target, plan.moving, by_section)
    sizes = [source.objects.local_path(o.key) for o in plan.objects()]
    if all(p is not None for p in sizes):  # a folder source: the bytes to copy, for the plan
        total = sum(p.stat().st_size for p in sizes if p is not None and p.is_file())
        plan = replace(plan, size_bytes=total)
    return plan


def _copy_one(source: Store, target: Store, obj: StoredObject, refs: set[str]) -> bool:
    """Copy one object, SHA-256 checked before and after the upload; False when the target
    holds it with the right bytes already (nothing uploaded)."""
    src, dst = source.objects, target.objects
    key = obj.key
    if not src.exists(key):
        raise StoreError(f"{redact(source.url)}: {key} is missing (run `dropkit verify` on "
                         "the source)")
    expected = obj.sha256
    if expected is None:  # a saved result table: the catalog keeps no hash of it
        expected = src.sha256(key)
    if dst.exists(key):
        have = dst.sha256(key)
        if have == expected:
            return False
        if key in refs:
            raise StoreError(f"{redact(target.url)}: {key} holds other bytes (SHA-256 "
                             f"{have[:16]}…) that the target's catalog names")
    with temp_file(target.tmp_dir, suffix=".migrate") as tmp:
        local = src.local_path(key)
        if local is not None:
            sha, _ = copy_and_hash(local, tmp)
        else:
            src.get_file(key, tmp)
            sha, _ = sha256_and_size(tmp)
        if sha != expected:
            raise StoreError(f"{redact(source.url)}: {key}: SHA-256 is {sha[:16]}…, the "
                             f"catalog says {expected[:16]}… (run `dropkit verify` on the "
                             "source)")
        dst.put(key, tmp)
    after = dst.sha256(key)
    if after != expected:
        raise StoreError(f"{redact(target.url)}: {key}: SHA-256 after the upload is "
                         f"{after[:16]}…, not {expected[:16]}…")
    return True


def _target_refs(target: Store) -> set[str]:
    """Every key the target's catalog names (recordings, manifests, studies, results)."""
    return target.catalog.referenced_files() | {r["path"] for r in target.catalog.results()}


def _insert(con: Connection, table: str, row: Mapping[str, Any]) -> None:
    cols = ", ".join(row)
    marks = ", ".join("?" for _ in row)
    con.execute(f"INSERT INTO {table} ({cols}) VALUES ({marks})", tuple(row.values()))


def _commit_rows(plan: MigrationPlan, target: Store, n_objects: int) -> None:
    """Insert the rows of the campaigns to move in one transaction, each re-checked under the
    write lock (a concurrent migration of the same campaign: identical → skipped)."""
    with target.catalog.transaction() as con:
        there = set(target.catalog.campaigns())
        for c in plan.moving:
            if c.id in there:
                if _identical(c.rows, campaign_rows(con, c.id)):
                    continue
                raise StoreError(f"the target {redact(target.url)} holds a campaign {c.id!r} "
                                 "with other content (written meanwhile)")
            for table, *_ in CAMPAIGN_TABLES:
                for row in c.rows[table]:
                    _insert(con, table, row)
            for row in c.history:
                _insert(con, "history", row)
            counts = c.counts()
            target.catalog.add_history(
                action=ACTION, campaign=c.id, target=f"campaign {c.id}",
                detail={**_location(plan.source),
                        "recordings": counts["recordings"], "results": counts["results"],
                        "studies": counts["studies"], "objects": len(c.objects),
                        "objects_moved": n_objects},
                now=_now(), version=_version())
        _failpoint("migrate-before-commit")


def _location(store: Store) -> dict[str, str]:
    """Where a store is, for provenance: a folder and a SQLite file by absolute path, URLs
    redacted."""
    cat = store.catalog
    return {"from_store": str(store.root.resolve()) if store.is_local else redact(store.url),
            "from_catalog": cat.where if cat.path is None else str(cat.path.resolve())}


def _first_line(exc: BaseException) -> str:
    first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
    return redact(f"{type(exc).__name__}: {first}")


def migrate(plan: MigrationPlan, *, progress: Progress | None = None) -> MigrationReport:
    """Carry out ``plan`` (:func:`plan_migration`): the objects, then the catalog rows in one
    transaction (module docstring); the source is only read.

    Parameters
    ----------
    plan : MigrationPlan
        Made against an opened target (:func:`open_target` without ``dry_run``).
    progress : callable, optional
        Called with each object's key when it is done (copied or found in place).

    Returns
    -------
    MigrationReport

    Raises
    ------
    StoreError
        An object is missing or damaged in the source, the target's server fails, or the target
        changed meanwhile; the target's catalog is left as it was (see the module docstring
        for the objects).
    """
    target = plan.target
    if target is None:
        raise StoreError("a dry run's plan cannot be carried out: open the target writable")
    if not plan.moving:
        return MigrationReport(plan, (), ())
    objs = plan.objects()
    uploaded: list[str] = []
    kept: list[str] = []
    with target.writing():
        try:
            refs = _target_refs(target)
            for obj in objs:
                (uploaded if _copy_one(plan.source, target, obj, refs) else kept).append(obj.key)
                if progress is not None:
                    progress(obj.key)
            try:
                _commit_rows(plan, target, len(objs))
            except StoreError:
                raise
            except Exception as exc:  # noqa: BLE001 - the engine's error (a constraint), one line
                raise StoreError(f"catalog {target.catalog.where}: {_first_line(exc)}") from None
        except BaseException:
            _remove_uploaded(target, uploaded)
            raise
    return MigrationReport(plan, tuple(uploaded), tuple(kept))


def _remove_uploaded(target: Store, uploaded: Sequence[str]) -> None:
    """After a failed migration: remove the objects it uploaded that no row of the target names
    (under the catalog's write lock, so no writer commits a row naming one meanwhile)."""
    if not uploaded:
        return
    try:
        with target.catalog.transaction():
            refs = _target_refs(target)
            target.objects.delete([k for k in uploaded if k not in refs])
    except Exception:  # noqa: BLE001,S110 - the first error is the one to report; orphans stay
        pass
