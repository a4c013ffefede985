"""The store: raw zone + canonical Parquet zone + SQLite catalog, in one folder or on S3.

Layout (a folder; an ``s3://bucket/prefix`` store holds the same ``raw/`` and ``data/`` keys
under its prefix, through :mod:`dropkit.store._objects`, and its catalog lives elsewhere)::

    <store>/catalog.sqlite                       recordings, channels, flags, campaigns, sections
    <store>/raw/ab/abcdef…                       immutable source bytes, named by SHA-256
    <store>/data/campaign=<c>/section=<s>/<id>.parquet   one file per recording (parquet.py)
    <store>/tmp/                                 temp files of in-flight writes (never read)
    <store>/.lock                                file lock: writers shared, cleanup exclusive

Crash safety. A recording is published in this order: decode the source; write the raw copy
and the Parquet file completely under ``tmp/`` and fsync them; take the catalog's write lock
(``BEGIN IMMEDIATE``), re-check the source hash is new, rename both files into place (atomic)
and fsync their folders, insert the rows, ``COMMIT`` (``synchronous=FULL``). A process killed
at any instant therefore leaves no catalog row without its files and no partial file at a
final path; what it can leave is a temp file or a published file without a row (an *orphan*).
Orphans are removed by the next ingest or by ``verify(repair=True)``, but only while no other
writer is active: every writer holds ``.lock`` shared for the whole ingest, cleanup needs it
exclusively, and the operating system drops a killed process's lock. The lock is filelock's
``ReadWriteLock`` (SQLite's file locking: ``fcntl`` locks on POSIX, ``LockFileEx`` on Windows),
so the same store works on every platform dropkit runs on.

Object storage. On an S3 store, "rename into place" is the upload (a PUT is atomic: the object
is visible whole or not at all) and "remove" a DELETE; the order is the same — objects first,
then the catalog row — so a crash between leaves only an orphan object. The catalog is a
separate location (``catalog=``: a local SQLite file; SQLite cannot run on an object store), and
the lock and the temp files live beside it (``<catalog>.lock``, ``<catalog>.tmp/``), so the lock
serialises the writers of that catalog.

Concurrency. Writers decode and write temp files in parallel and serialise only on the short
publish-and-insert step (the catalog's write lock: :mod:`dropkit.store._sqlconn`). The same bytes
ingested twice at once into one campaign produce one recording (``UNIQUE (campaign_id,
sha256)``); the second is reported ``duplicate``.

Campaigns. The catalog may be another SQLite file or a PostgreSQL server (``catalog``); every
recording belongs to a campaign, and reads work on one (:mod:`dropkit.store._campaigns`).

One module because :class:`Store` alone holds the lock and the publish order above (objects
first, catalog row second, orphans removed only under the exclusive lock); its ingest, load and
verify methods all keep that invariant, and a reader checks it in one place.
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
import signal
import tempfile
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from filelock import ReadWriteLock, Timeout

from dropkit.errors import DropkitError, ReaderError, StoreError
from dropkit.ingest import drop_from_name, prepare_recording, recording_id
from dropkit.io import check_regular_file
from dropkit.manifest import Manifest, ManifestEntry, load_manifest, section_name_problem
from dropkit.recording import Recording
from dropkit.store import _campaigns as camp
from dropkit.store import _sqlconn as sqlconn
from dropkit.store._catalog import Catalog, raw_relpath
from dropkit.store._files import (
    copy_and_hash,
    fsync_dir,
    fsync_file,
    remove,
    sha256_file,
    temp_file,
)
from dropkit.store._jsonable import dumps
from dropkit.store._objects import ObjectStore, is_url, open_objects
from dropkit.store._parquet import read_recording, write_recording
from dropkit.store._redaction import redact
from dropkit.store._results import IngestResult, Problem, RecordingInfo, VerifyReport
from dropkit.store._sanitize import path_component
from dropkit.store.tables import result_key

#: the two modes of the store lock ``.lock``: shared (writers) and exclusive (cleanup)
LOCK_SH, LOCK_EX = "shared", "exclusive"
LOCK_FILE = ".lock"

#: environment variable naming a failpoint at which the process SIGKILLs itself (crash tests)
FAILPOINT_ENV = "DROPKIT_FAILPOINT"

Progress = Callable[[IngestResult], None]


def _failpoint(name: str) -> None:
    """Test hook: die here, as a power cut or ``kill -9`` would, when asked to."""
    if os.environ.get(FAILPOINT_ENV) == name:
        if hasattr(signal, "SIGKILL"):
            os.kill(os.getpid(), signal.SIGKILL)
        os._exit(137)  # no SIGKILL (Windows): exit at once, nothing flushed or cleaned up


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _version() -> str:
    from dropkit import __version__

    return __version__


#: the catalog file of a folder store, inside the folder
CATALOG_FILE = "catalog.sqlite"


def _catalog_location(location: str | Path, catalog: str | Path | None) -> str | Path:
    """Where the catalog of a store lives: ``catalog`` when given (a SQLite file, or a
    ``postgresql://`` URL), else ``<folder>/catalog.sqlite`` (an object store has no default:
    SQLite cannot live on S3)."""
    if catalog is not None:
        if sqlconn.is_url(catalog):
            return str(catalog)
        if is_url(str(catalog)):
            raise StoreError(f"{redact(str(catalog))}: a catalog is a SQLite file or a "
                             "postgresql:// URL")
        return Path(catalog)
    if is_url(location):
        raise StoreError(f"{redact(str(location))}: an object store needs a separate catalog "
                         "(a postgresql:// URL or a local SQLite file)")
    return Path(location) / CATALOG_FILE


def _must_exist(where: str, catalog: str | Path) -> None:
    """Refuse a store whose catalog is not there (a PostgreSQL catalog is created on open)."""
    if not sqlconn.is_url(catalog) and not Path(catalog).is_file():
        raise StoreError(f"{where}: no dropkit store here (create one with `dropkit ingest`)")


#: the Parquet key prefix of a store written before campaigns (no campaign partition)
SECTION_ONLY_PREFIX = "data/section="


def parquet_relpath(meta: Mapping[str, Any], *, by_campaign: bool = True) -> str:
    """Store-relative path of a recording's Parquet file: hive-partitioned by campaign and
    section, ``data/campaign=<id>/section=<name>/<id>.parquet``; ``by_campaign=False``: by
    section only, ``data/section=<name>/<id>.parquet``, the layout of a store written before
    campaigns, which such a store keeps (:attr:`Store.by_campaign`: one partition depth per
    store, as DuckDB's hive partitioning requires)."""
    campaign = f"campaign={path_component(meta['campaign'])}/" if by_campaign else ""
    return f"data/{campaign}section={path_component(meta['section'])}/{meta['id']}.parquet"


def parquet_identity(meta: Mapping[str, Any]) -> dict[str, Any]:
    """The catalog identity written into a Parquet file's key-value metadata."""
    return {
        "id": meta["id"], "section": meta["section"], "drop": meta["drop"],
        "source_sha256": meta["sha256"], "reader": meta["reader"], "dropkit_version": _version(),
    }


class Store:
    """A dropkit store folder (created with its layout when missing).

    Parameters
    ----------
    path : path-like or str
        The store folder, e.g. ``dropkit-store``, or an ``s3://bucket/prefix`` URL
        (:func:`dropkit.store._objects.open_objects`; any other URL scheme is refused).
    read_only : bool
        Open an existing store without writing, creating or locking anything (ingesting is
        then an error).
    catalog : str or path-like, optional
        The catalog: a SQLite file or a ``postgresql://`` URL (default: ``catalog.sqlite`` in
        the folder, or the one of :func:`~dropkit.store._campaigns.store_scope`). Required for
        an S3 store.
    campaign : str, optional
        The campaign reads work on and recordings without a manifest go to: an id (or, to
        read, a unique prefix); default: the store's only campaign
        (:mod:`dropkit.store._campaigns`).

    Raises
    ------
    StoreError
        The folder cannot be created, the location is not a folder or an ``s3://`` URL, or
        (``read_only``) holds no store.

    Examples
    --------
    >>> import tempfile
    >>> from dropkit import Store
    >>> from dropkit.dsp import synthetic_drop
    >>> with tempfile.TemporaryDirectory() as d:
    ...     store = Store(d)
    ...     res = store.add(synthetic_drop(), section="nomat", drop=1,
    ...                     source_name="synthetic", source_bytes=b"seed 0")
    ...     rec = store.load(res.id)
    ...     store.close()
    >>> res.status, rec.meta["section"], rec.fs_hz
    ('ingested', 'nomat', 10000.0)
    """

    def __init__(self, path: str | Path, *, read_only: bool = False,
                 catalog: str | Path | None = None, campaign: str | None = None) -> None:
        scope = camp.current_scope()
        catalog = catalog if catalog is not None else scope.catalog
        #: the campaign asked for (None: the store's only one)
        self.wanted_campaign = campaign if campaign is not None else scope.campaign
        where = _catalog_location(path, catalog)
        local = not is_url(path)
        pg = sqlconn.is_url(where)
        self.read_only = read_only
        self._cleaned = False
        self._private_tmp: Path | None = None
        side = None  # an object store's local temp folder: beside its SQLite catalog, else
        if not local and not pg:  # (a PostgreSQL catalog) one of this Store's own
            side = Path(f"{where}.tmp")
        elif not local and not read_only:
            side = self._private_tmp = Path(tempfile.mkdtemp(prefix="dropkit-store-"))
        self.objects: ObjectStore = open_objects(path, tmp_dir=side)
        self.url = self.objects.url
        self._root = Path(path) if local else None
        self.tmp_dir = self.objects.tmp_dir
        # the store lock: the folder's file; an object store's beside its SQLite catalog, or
        # (a PostgreSQL catalog, writers on many hosts) the catalog's advisory lock
        self._lock_path = (self._root / LOCK_FILE if self._root is not None
                           else None if pg else Path(f"{where}.lock"))
        if read_only:  # nothing is created, locked or cleaned: the folder may be read-only
            _must_exist(self.url, where)
            self.catalog = Catalog(where, read_only=True)
            return
        dirs = ([self._root, self._root / "raw", self._root / "data"] if self._root is not None
                else [] if pg else [Path(where).parent])
        try:
            for d in (*dirs, self.tmp_dir):
                d.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise StoreError(f"{self.url}: cannot create store: {exc.strerror or exc}") from None
        self.catalog = Catalog(where)

    @property
    def root(self) -> Path:
        """The store folder; :class:`StoreError` for an object store, which has none."""
        if self._root is None:
            raise StoreError(f"{self.url}: this needs a folder store (an object store has no "
                             "local folder)")
        return self._root

    @property
    def is_local(self) -> bool:
        """Whether the store is a folder on this machine (not an object store)."""
        return self._root is not None

    @classmethod
    def existing(cls, path: str | Path, *, read_only: bool = False,
                 catalog: str | Path | None = None, campaign: str | None = None) -> Store:
        """Open a store that must already exist (for ``ls``, ``show``, ``verify``);
        ``read_only``: without writing anything, so a store on a read-only folder or medium
        opens (ingesting into it is then an error)."""
        catalog = catalog if catalog is not None else camp.current_scope().catalog
        _must_exist(redact(str(path)), _catalog_location(path, catalog))
        return cls(path, read_only=read_only, catalog=catalog, campaign=campaign)

    def __repr__(self) -> str:
        return f"<Store {self.url} ({self.catalog.count()} recordings)>"

    def close(self) -> None:
        self.catalog.close()
        if self._private_tmp is not None:
            shutil.rmtree(self._private_tmp, ignore_errors=True)

    def writing(self) -> Any:
        """Hold the store lock as a writer (shared with other writers, excluding cleanup) for
        the block: what every change of files and rows runs under."""
        return self._flock(LOCK_SH)

    # -- locking and cleanup -----------------------------------------------------------------
    @contextmanager
    def _flock(self, mode: str, *, blocking: bool = True) -> Iterator[bool]:
        """Hold ``.lock`` shared (writers) or exclusive (cleanup); yields whether it is held.

        One lock object per hold (``is_singleton=False``), so that holds of two threads or two
        Store objects in one process conflict exactly as two processes' do.
        """
        if self.read_only:  # every write and cleanup holds this lock
            raise StoreError(f"{self.url}: store opened read-only; open it writable to change it")
        if self._lock_path is None:  # the PostgreSQL catalog's advisory lock, for every host
            with self.catalog.store_lock(exclusive=mode == LOCK_EX, blocking=blocking) as got:
                yield got
            return
        lock = ReadWriteLock(self._lock_path, is_singleton=False)
        acquire = lock.acquire_read if mode == LOCK_SH else lock.acquire_write
        try:
            try:
                acquire(blocking=blocking)
                got = True
            except Timeout:
                got = False
            try:
                yield got
            finally:
                if got:
                    lock.release()
        finally:
            lock.close()

    def _orphans(self) -> list[str]:
        """Leftovers of interrupted writes (call under the EX lock): ``tmp/<name>`` for a local
        temp file, else the key of an object (``raw/…``, ``data/…``, a saved result table
        ``results/<kind>/<id>.parquet``) no catalog row names. A study's parts are its resumable
        state (:mod:`dropkit.store._studies`), never orphans."""
        refs = self.catalog.referenced_files()
        out = [f"tmp/{p.name}" for p in sorted(self.tmp_dir.iterdir())]
        out += [k for prefix in ("data", "results") for k in self.objects.list(prefix)
                if k.endswith(".parquet") and k not in refs]
        out += [k for k in self.objects.list("raw") if k.count("/") == 2 and k not in refs]
        return out

    def _remove_orphans(self, orphans: Iterable[str]) -> list[str]:
        removed = list(orphans)
        temps = [r for r in removed if r.startswith("tmp/")]
        for rel in temps:
            remove(self.tmp_dir / rel.removeprefix("tmp/"))
        if temps:
            fsync_dir(self.tmp_dir)
        self.objects.delete([r for r in removed if not r.startswith("tmp/")])
        return removed

    def _cleanup_if_idle(self) -> None:
        """Remove orphans once per Store object, when no other writer is active."""
        if self._cleaned:
            return
        with self._flock(LOCK_EX, blocking=False) as exclusive:
            if exclusive:
                self._remove_orphans(self._orphans())
                self._cleaned = True

    # -- writing -----------------------------------------------------------------------------
    def _duplicate(self, sha: str, source: str, campaign: str) -> IngestResult | None:
        rid = self.catalog.id_of_sha(sha, campaign)
        return None if rid is None else self.catalog.get(rid).as_result(
            source=source, status="duplicate"
        )

    def _new_id(self, sha: str, campaign: str | None = None) -> str:
        """A free id: the source hash's first 12 hex digits, else 24, else (the same bytes in
        several campaigns) 24 of the hash of campaign and source hash."""
        tried = (recording_id(sha), recording_id(sha, length=24),
                 recording_id(hashlib.sha256(f"{campaign}\0{sha}".encode()).hexdigest(),
                              length=24))
        return next((rid for rid in tried if not self.catalog.has_id(rid)), tried[-1])

    @functools.cached_property
    def by_campaign(self) -> bool:
        """Whether new Parquet files are partitioned by campaign and section (every store but
        one written before campaigns, whose files are by section only: it keeps that layout,
        so a reader of ``data/**/*.parquet`` sees one partition depth)."""
        return not self.catalog.has_parquet_prefix(SECTION_ONLY_PREFIX)

    def parquet_key(self, meta: Mapping[str, Any]) -> str:
        """The key of the Parquet file of a recording (``meta``: id, campaign, section) in this
        store's layout (:func:`parquet_relpath`, :attr:`by_campaign`)."""
        return parquet_relpath(meta, by_campaign=self.by_campaign)

    def _row(self, rec: Recording, *, sha: str, source_size: int, pq_sha: str) -> dict[str, Any]:
        meta = rec.meta
        return {
            "id": meta["id"], "sha256": sha, "section": meta["section"],
            "drop_no": meta["drop"], "source": meta["source"], "source_size": source_size,
            "reader": meta["reader"], "fs_hz": float(rec.fs_hz), "n_samples": rec.n_samples,
            "n_channels": len(rec.channels),
            "t0": rec.t0.isoformat() if rec.t0 is not None else None,
            "salvaged": int("salvaged" in rec.flags), "flags_json": dumps(list(rec.flags)),
            "raw_path": raw_relpath(sha), "parquet_path": self.parquet_key(meta),
            "parquet_sha256": pq_sha, "campaign_id": meta["campaign"],
            "meta_json": dumps(dict(meta)), "dropkit_version": _version(), "ingested_at": _now(),
        }

    def _commit(
        self, rec: Recording, *, raw_tmp: Path, sha: str, source: str, source_size: int
    ) -> IngestResult:
        """Write the Parquet file, then publish raw + Parquet and insert the rows atomically.

        The raw copy is published only when no campaign holds these bytes yet (content
        addressed: the file there is the same); an id another campaign's recording of the same
        bytes took meanwhile means a new id and the Parquet file written again (rare).
        """
        campaign = rec.meta["campaign"]
        with temp_file(self.tmp_dir, suffix=".parquet") as pq_tmp:
            pq_sha = write_recording(rec, pq_tmp, identity=parquet_identity(rec.meta))
            _failpoint("parquet-written")
            published: list[str] = []

            def unpublish() -> None:
                self.objects.delete(published)

            with self.catalog.transaction(on_abort=unpublish):
                dup = self._duplicate(sha, source, campaign)
                if dup is not None:  # the same bytes, committed meanwhile by another writer
                    return dup
                if self.catalog.has_id(rec.meta["id"]):
                    rec = rec.replace(meta={**rec.meta, "id": self._new_id(sha, campaign)})
                    pq_sha = write_recording(rec, pq_tmp, identity=parquet_identity(rec.meta))
                row = self._row(rec, sha=sha, source_size=source_size, pq_sha=pq_sha)
                if not self.catalog.has_sha(sha):
                    self.objects.put(row["raw_path"], raw_tmp)
                    published.append(row["raw_path"])
                _failpoint("raw-published")
                self.objects.put(row["parquet_path"], pq_tmp)
                published.append(row["parquet_path"])
                _failpoint("parquet-published")
                self.catalog.insert_recording(row, rec.channels, rec.flags)
                _failpoint("before-commit")
        rid = row["id"]
        _failpoint("after-commit")
        return self.catalog.get(rid).as_result(source=source)

    def ingest(
        self,
        path: str | Path,
        *,
        section: str | None = None,
        drop: int | None = None,
        hints: Mapping[str, Any] | None = None,
        manifest_entry: ManifestEntry | None = None,
        expected_fs_hz: float | None = None,
        campaign_id: str | None = None,
    ) -> IngestResult:
        """Ingest one source file: raw copy, Parquet, catalog row — or ``duplicate``.

        Parameters
        ----------
        path : path-like
            Source file (any format :func:`dropkit.io.read` knows).
        section : str
            Track section (e.g. ``"nomat"``); defaults to the manifest entry's.
        drop : int, optional
            Drop number; defaults to the manifest entry's, else a number in the file name.
        hints : mapping, optional
            Reader hints (``fs_hz`` in Hz, ``units``, ``channel_map``, ``fields``, ``format``…).
        manifest_entry : ManifestEntry, optional
            Channel map, sensor ranges (g), reader options and extra metadata from a manifest.
        expected_fs_hz : float, optional
            The campaign's ``sample_rate_hz``: a file whose rate is far from it is refused.
        campaign_id : str, optional
            The campaign (default: :meth:`campaign_to_write`).

        Raises
        ------
        DropkitError
            Bad input (naming the file); the store is left as it was.
        """
        path = Path(path)
        source = str(path)
        entry = manifest_entry
        section = section if section is not None else (entry.section if entry else None)
        if section is None:
            raise StoreError(f"{source}: no section given")
        if problem := section_name_problem(section):
            raise StoreError(f"{source}: section name {section!r} {problem}")
        if drop is None:
            drop = entry.drop if entry is not None else drop_from_name(path.name)
        all_hints: dict[str, Any] = {**(entry.hints() if entry else {}), **(hints or {})}
        fmt = all_hints.pop("format", None)
        check_regular_file(path)
        campaign_id = campaign_id if campaign_id is not None else self.campaign_to_write()
        self._cleanup_if_idle()
        with self._flock(LOCK_SH):
            try:
                before = path.stat()
                size = before.st_size
                # hash up front only when a stored source has this size (a likely duplicate:
                # skip decoding it); otherwise the hash is taken while copying, in parallel
                # with decoding, and the duplicate check happens at commit
                if self.catalog.has_size(size):
                    dup = self._duplicate(sha256_file(path), source, campaign_id)
                    if dup is not None:
                        return dup
            except OSError as exc:
                raise ReaderError(path, f"cannot read: {exc.strerror or exc}") from None
            from dropkit.io import read

            with (temp_file(self.tmp_dir, suffix=".raw") as raw_tmp,
                  ThreadPoolExecutor(max_workers=1) as pool):
                # the raw copy (in the kernel) and its hash, while decoding: the hash is the
                # stored copy's own, so the raw zone always matches its names
                copy = pool.submit(copy_and_hash, path, raw_tmp)
                try:
                    # reader warnings (e.g. a salvaged MCAP) become part of the result
                    with warnings.catch_warnings(record=True) as caught:
                        warnings.simplefilter("always")
                        rec = read(path, format=fmt, **all_hints)
                finally:
                    sha, copied_size = copy.result()
                after = path.stat()
                # ctime too: a rewrite in place that restores the mtime still moves it
                if copied_size != size or (
                    after.st_size, after.st_mtime_ns, after.st_ctime_ns
                ) != (before.st_size, before.st_mtime_ns, before.st_ctime_ns):
                    raise ReaderError(path, "file changed while it was being ingested")
                rec = prepare_recording(
                    rec,
                    rec_id=self._new_id(sha, campaign_id),
                    section=section,
                    drop=drop,
                    source=path.name,
                    sha256=sha,
                    reader=str(rec.meta.get("reader", fmt or "unknown")),
                    channel_map=all_hints.get("channel_map"),
                    sensor_range_g=entry.sensor_range_g if entry else None,
                    expected_fs_hz=expected_fs_hz,
                    extras={**(dict(entry.extra) if entry else {}),
                            "source_path": str(path.resolve()),
                            **({"manifest_file": entry.file_as_written} if entry else {}),
                            # how it was read, so `verify --repair` can rebuild the Parquet file
                            "ingest_options": {
                                "hints": {**all_hints, "format": fmt},
                                "sensor_range_g": dict(entry.sensor_range_g) if entry else {},
                            },
                            **({"warnings": [str(w.message) for w in caught]} if caught else {})},
                    campaign_id=campaign_id,
                )
                return self._commit(rec, raw_tmp=raw_tmp, sha=sha, source=source,
                                    source_size=size)

    def add(
        self,
        rec: Recording,
        *,
        section: str,
        drop: int | None,
        source_name: str,
        source_bytes: bytes,
    ) -> IngestResult:
        """Store a Recording that has no source file (e.g. simulator output).

        ``source_bytes`` (e.g. the canonical JSON of the simulator's parameter set) goes to the
        raw zone; its SHA-256 is the source hash, so adding the same parameters twice is a
        ``duplicate``.
        """
        path_component(section)
        sha = hashlib.sha256(source_bytes).hexdigest()
        campaign = self.campaign_to_write()
        self._cleanup_if_idle()
        with self._flock(LOCK_SH):
            dup = self._duplicate(sha, source_name, campaign)
            if dup is not None:
                return dup
            with temp_file(self.tmp_dir, suffix=".raw") as raw_tmp:
                raw_tmp.write_bytes(source_bytes)
                fsync_file(raw_tmp)
                rec = prepare_recording(
                    rec, rec_id=self._new_id(sha, campaign), section=section, drop=drop,
                    source=source_name, sha256=sha, reader=str(rec.meta.get("reader", "api")),
                    campaign_id=campaign,
                )
                return self._commit(
                    rec, raw_tmp=raw_tmp, sha=sha, source=source_name,
                    source_size=len(source_bytes),
                )

    def _try(self, fn: Callable[[], IngestResult], *, source: str, section: str | None,
             drop: int | None) -> IngestResult:
        """Run one ingest; a failure becomes a ``failed`` result so the other files go on."""
        try:
            return fn()
        except DropkitError as exc:
            error = str(exc)
        except Exception as exc:  # noqa: BLE001 - a reader bug must not stop the batch; named below
            error = f"{source}: unexpected {type(exc).__name__}: {exc}"
        return IngestResult(source=source, status="failed", error=error, section=section, drop=drop)

    def ingest_files(
        self,
        paths: Iterable[str | Path],
        *,
        section: str,
        drop: int | None = None,
        hints: Mapping[str, Any] | None = None,
        progress: Progress | None = None,
    ) -> list[IngestResult]:
        """Ingest several files into one section; ``drop`` numbers them ``drop, drop+1, …``."""
        results = []
        for i, p in enumerate(paths):
            d = None if drop is None else drop + i
            res = self._try(
                lambda p=p, d=d: self.ingest(p, section=section, drop=d, hints=hints),
                source=str(p), section=section, drop=d,
            )
            results.append(res)
            if progress is not None:
                progress(res)
        return results

    def ingest_manifest(
        self, manifest_path: str | Path | Manifest, *, progress: Progress | None = None
    ) -> list[IngestResult]:
        """Ingest every file a campaign manifest lists; one bad file does not stop the others.

        The campaign (``[campaign]``, ``[sections.*]``, unknown keys) is stored when at least one
        file is in the store afterwards. Raises :class:`~dropkit.errors.ManifestError` for a
        malformed manifest (nothing is ingested then).
        """
        m = manifest_path if isinstance(manifest_path, Manifest) else load_manifest(manifest_path)
        if self.wanted_campaign not in (None, m.id):
            raise StoreError(f"{m.path}: the manifest's campaign is {m.id!r}, not the "
                             f"{self.wanted_campaign!r} named")
        results = []
        for e in m.recordings:
            res = self._try(
                lambda e=e: self.ingest(
                    e.file, manifest_entry=e, expected_fs_hz=m.sample_rate_hz, campaign_id=m.id
                ),
                source=str(e.file), section=e.section, drop=e.drop,
            )
            results.append(res)
            if progress is not None:
                progress(res)
        if any(r.ok for r in results):
            self._store_campaign(m)
        return results

    def _store_campaign(self, m: Manifest) -> None:
        raw_rel = raw_relpath(m.sha256)
        with self._flock(LOCK_SH), temp_file(self.tmp_dir, suffix=".toml") as tmp:
            tmp.write_bytes(m.source_bytes)
            fsync_file(tmp)
            published = False

            def unpublish() -> None:
                if published and raw_rel not in self.catalog.referenced_files():
                    self.objects.delete([raw_rel])

            with self.catalog.transaction(on_abort=unpublish):
                self.objects.put(raw_rel, tmp)
                published = True
                self.catalog.upsert_campaign(
                    m.id, data=m.to_dict(), sections=m.sections, manifest_sha256=m.sha256,
                    manifest_source=str(m.path), now=_now(),
                )

    # -- campaigns ---------------------------------------------------------------------------
    def campaigns(self) -> list[str]:
        """Ids of the store's campaigns, sorted."""
        return self.catalog.campaigns()

    @property
    def campaign_id(self) -> str | None:
        """The campaign reads work on (None in a store without campaigns).

        Raises :class:`~dropkit.errors.CampaignError` when the store holds several and none
        was named, or the one named is not there (:func:`~dropkit.store._campaigns.for_reading`).
        """
        return camp.for_reading(self.campaigns(), self.wanted_campaign,
                                where=f"store {self.url}")

    def campaign_to_write(self) -> str:
        """The campaign a recording without a manifest goes to
        (:func:`~dropkit.store._campaigns.for_writing`)."""
        return camp.for_writing(self.campaigns(), self.wanted_campaign,
                                where=f"store {self.url}")

    def campaign_for_results(self) -> str:
        """The campaign a saved result or a study belongs to: the one reads work on, else (a
        store without campaigns) the one a recording would go to."""
        return self.campaign_id or self.campaign_to_write()

    def _id_scope(self) -> str | None:
        """The campaign an id lookup is limited to: the one named, else none (ids are unique
        in the store)."""
        return None if self.wanted_campaign is None else self.campaign_id

    # -- reading -----------------------------------------------------------------------------
    def recordings(
        self, *, section: str | None = None, position: str | None = None
    ) -> list[RecordingInfo]:
        """Catalog entries (no samples) of the campaign (:attr:`campaign_id`), sorted by
        section, drop; optionally filtered."""
        campaign = self.campaign_id
        if campaign is None:
            return []
        return self.catalog.recordings(section=section, position=position, campaign=campaign)

    def info(self, rec_id: str) -> RecordingInfo:
        """Catalog entry of one recording (``rec_id`` may be a unique prefix)."""
        return self.catalog.get(rec_id, campaign=self._id_scope())

    def load(self, rec_id: str) -> Recording:
        """The stored Recording (SI units); ``meta`` has id, section, drop, source, sha256,
        reader, campaign and the manifest's extra keys."""
        info = self.catalog.get(rec_id, campaign=self._id_scope())
        return load_stored(self.objects, info.parquet_path, info)

    def sections(self) -> list[str]:
        """Names of the sections of the campaign that hold recordings, sorted."""
        campaign = self.campaign_id
        return [] if campaign is None else self.catalog.sections(campaign=campaign)

    def campaign(self) -> dict[str, Any] | None:
        """The campaign's manifest data: its ``[campaign]`` keys (incl. ``reference_section``
        / ``treated_section`` when given), ``sections`` and unknown top-level keys (a campaign
        of files without a manifest: its ``id`` only); or None."""
        campaign = self.campaign_id
        return None if campaign is None else self.catalog.campaign(campaign)

    def record_result(self, kind: str, path: Path | str, *, recordings: Iterable[str]
                      ) -> Path | str:
        """Register a saved result table (``path``: its file or URL in the store, named by its
        analysis id, :func:`~dropkit.store.tables.save_band_levels`)
        in the campaign with the recordings it used, so ``rm`` and ``retag`` know what it
        depends on; returns ``path``."""
        campaign = self.campaign_for_results()
        analysis = Path(str(path)).stem
        with self.catalog.transaction():
            self.catalog.save_result(
                campaign=campaign, kind=kind, analysis_id=analysis,
                path=result_key(kind, analysis), recordings=list(recordings), now=_now(),
                version=_version())
        return path

    # -- checking ----------------------------------------------------------------------------
    def verify(self, *, repair: bool = False) -> VerifyReport:
        """Re-hash every raw and Parquet file against the catalog; list (and with ``repair``
        remove) orphans of interrupted writes.

        Hashing needs no lock; orphans are listed only while no writer is active (``repair``
        waits for that, otherwise ``orphan_check`` is False when a writer is busy).
        """
        problems: list[Problem] = []
        integrity = self.catalog.integrity()
        if integrity != "ok":
            problems.append(Problem("catalog", "catalog.sqlite", integrity))
        checked = 0
        for owner, rel, expected in self.catalog.file_hashes():
            if not self.objects.exists(rel):
                problems.append(Problem("missing", rel, f"{owner}: file is missing"))
                continue
            actual = self.objects.sha256(rel)
            checked += 1
            if actual != expected:
                problems.append(Problem(
                    "mismatch", rel,
                    f"{owner}: SHA-256 is {actual[:16]}…, catalog says {expected[:16]}…",
                ))
        rebuilt: list[str] = []
        with self._flock(LOCK_EX, blocking=repair) as exclusive:
            orphans = self._orphans() if exclusive else []
            removed = self._remove_orphans(orphans) if (repair and exclusive) else []
            if repair and exclusive:
                problems, rebuilt = self._rebuild(problems)
        return VerifyReport(
            n_recordings=self.catalog.count(),
            n_files_checked=checked,
            problems=tuple(problems),
            orphans=tuple(orphans),
            removed=tuple(removed),
            orphan_check=exclusive,
            rebuilt=tuple(rebuilt),
        )

    def _rebuild(self, problems: list[Problem]) -> tuple[list[Problem], list[str]]:
        """Re-derive missing or damaged Parquet files from their intact raw sources (under the
        exclusive lock). Returns the problems left and the rebuilt paths."""
        bad_raw = {p.path for p in problems}
        by_pq = {i.parquet_path: i for i in self.catalog.recordings()}
        left, rebuilt = [], []
        for p in problems:
            info = by_pq.get(p.path)
            if info is None or info.raw_path in bad_raw:
                left.append(p)
                continue
            try:
                self._rebuild_one(info)
            except DropkitError as exc:
                left.append(Problem(p.kind, p.path, f"{p.detail}; cannot rebuild: {exc}"))
                continue
            rebuilt.append(p.path)
        return left, rebuilt

    def _rebuild_one(self, info: RecordingInfo) -> None:
        from dropkit.ingest import RESERVED_META
        from dropkit.io import read

        opts = info.meta.get("ingest_options")
        if not isinstance(opts, Mapping):
            raise StoreError(f"no reader options recorded for {info.id} (reader {info.reader})")
        hints = dict(opts.get("hints") or {})
        fmt = hints.pop("format", None) or info.reader
        with warnings.catch_warnings(), temp_file(self.tmp_dir, suffix=".raw") as raw_tmp:
            warnings.simplefilter("ignore")  # reported when the file was first ingested
            src = self.objects.local_path(info.raw_path)
            if src is None:  # an object store: the raw source comes down to a temp file
                self.objects.get_file(info.raw_path, raw_tmp)
                src = raw_tmp
            rec = read(src, format=fmt, **hints)
        rec = prepare_recording(
            rec, rec_id=info.id, section=info.section, drop=info.drop, source=info.source,
            sha256=info.sha256, reader=info.reader, channel_map=hints.get("channel_map"),
            sensor_range_g=opts.get("sensor_range_g"),
            extras={k: v for k, v in info.meta.items() if k not in RESERVED_META},
            campaign_id=info.campaign_id,
        )
        with temp_file(self.tmp_dir, suffix=".parquet") as tmp:
            sha = write_recording(rec, tmp, identity=parquet_identity(rec.meta))
            with self.catalog.transaction():
                self.objects.put(info.parquet_path, tmp)
                self.catalog.set_parquet_sha256(info.id, sha)


def load_stored(objects: ObjectStore, key: str, info: RecordingInfo) -> Recording:
    """The Recording stored as ``key`` with its catalog entry's identity in ``meta``: what
    :meth:`Store.load` returns, from the objects alone (no catalog), so a Dask worker given
    the store's location and the catalog entry loads it without the client's disk."""
    path = objects.local_path(key)
    if path is not None:
        if not path.is_file():
            raise StoreError(f"{path}: Parquet file of recording {info.id} is missing "
                             "(run `dropkit verify`)")
        rec = read_recording(path)
    else:
        import pyarrow as pa

        rec = read_recording(pa.BufferReader(objects.get(key)), name=objects.url_of(key))
    meta = {**info.meta, **rec.meta, "id": info.id, "section": info.section,
            "drop": info.drop, "sha256": info.sha256}
    return rec.replace(meta=meta, step=f"load({info.id})")
