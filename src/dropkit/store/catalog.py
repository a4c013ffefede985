"""The SQLite catalog: recordings, channels, flags, campaigns, sections.

WAL journal, ``synchronous=FULL`` (a committed row survives power loss), a generous busy
timeout so concurrent ingests queue instead of failing. Writers use :meth:`Catalog.transaction`
(``BEGIN IMMEDIATE``), which serialises them: the duplicate check, publishing the files and the
insert happen under one write lock.
"""

from __future__ import annotations

import sqlite3
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from datetime import datetime
from pathlib import Path
from typing import Any

from dropkit.errors import CatalogBusy, StoreError
from dropkit.recording import Channel
from dropkit.store.jsonable import dumps, loads
from dropkit.store.results import RecordingInfo

#: seconds a writer waits for another writer's transaction before giving up
BUSY_TIMEOUT_S = 120.0

SCHEMA_VERSION = 1

_SCHEMA = """
CREATE TABLE IF NOT EXISTS schema_info (key TEXT PRIMARY KEY, value TEXT);
CREATE TABLE IF NOT EXISTS campaigns (
    id TEXT PRIMARY KEY,
    manifest_sha256 TEXT,
    manifest_source TEXT,
    data_json TEXT NOT NULL,
    ingested_at TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS sections (
    name TEXT PRIMARY KEY,
    campaign_id TEXT,
    label TEXT,
    has_mat INTEGER,
    data_json TEXT
);
CREATE TABLE IF NOT EXISTS recordings (
    id TEXT PRIMARY KEY,
    sha256 TEXT NOT NULL UNIQUE,
    section TEXT NOT NULL,
    drop_no INTEGER,
    source TEXT NOT NULL,
    source_size INTEGER,
    reader TEXT,
    fs_hz REAL NOT NULL,
    n_samples INTEGER NOT NULL,
    n_channels INTEGER NOT NULL,
    t0 TEXT,
    salvaged INTEGER NOT NULL,
    flags_json TEXT NOT NULL,
    raw_path TEXT NOT NULL,
    parquet_path TEXT NOT NULL,
    parquet_sha256 TEXT NOT NULL,
    campaign_id TEXT,
    meta_json TEXT NOT NULL,
    dropkit_version TEXT,
    ingested_at TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS recordings_section ON recordings (section, drop_no);
CREATE TABLE IF NOT EXISTS channels (
    recording_id TEXT NOT NULL REFERENCES recordings (id) ON DELETE CASCADE,
    idx INTEGER NOT NULL,
    name TEXT NOT NULL,
    position TEXT NOT NULL,
    quantity TEXT NOT NULL,
    unit_in TEXT NOT NULL,
    sensor_range REAL,
    clipped INTEGER NOT NULL,
    n_clipped INTEGER NOT NULL,
    flags_json TEXT NOT NULL,
    parquet_column TEXT,
    PRIMARY KEY (recording_id, idx)
);
CREATE INDEX IF NOT EXISTS channels_position ON channels (position);
CREATE TABLE IF NOT EXISTS flags (
    recording_id TEXT NOT NULL REFERENCES recordings (id) ON DELETE CASCADE,
    channel_idx INTEGER,
    flag TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS flags_recording ON flags (recording_id);
"""


def _connect_read_only(path: Path) -> sqlite3.Connection:
    """A connection that never writes: SQLite's ``mode=ro`` URI, else ``immutable=1``.

    ``mode=ro`` still needs the WAL's shared-memory file (``-shm``), which it cannot create in
    a folder without write access; there ``immutable=1`` reads the database file alone, without
    locks (https://www.sqlite.org/uri.html). A writer always checkpoints and removes its WAL on
    a clean close, so only rows of a writer that crashed mid-way are not seen then.
    """
    uri = path.resolve().as_uri()
    problem: sqlite3.Error | None = None
    for query in ("mode=ro", "immutable=1"):
        try:
            con = sqlite3.connect(f"{uri}?{query}", uri=True, timeout=BUSY_TIMEOUT_S,
                                  isolation_level=None)
        except sqlite3.Error as exc:
            problem = exc
            continue
        try:
            con.execute("SELECT value FROM schema_info LIMIT 1").fetchall()  # opens the file
        except sqlite3.Error as exc:
            con.close()
            problem = exc
            continue
        return con
    raise StoreError(f"{path}: cannot open catalog read-only: {problem}")


class Catalog:
    """Thin wrapper over one SQLite connection to ``catalog.sqlite``."""

    def __init__(self, path: Path, *, read_only: bool = False) -> None:
        self.path = path
        self.read_only = read_only
        if read_only:
            self._con = _connect_read_only(path)
        else:
            self._con = sqlite3.connect(path, timeout=BUSY_TIMEOUT_S, isolation_level=None)
        self._con.row_factory = sqlite3.Row
        self._con.execute(f"PRAGMA busy_timeout = {int(BUSY_TIMEOUT_S * 1000)}")
        if not read_only:
            self._retry(self._setup)

    def _retry(self, fn: Any) -> Any:
        """Run ``fn``; retry while another process holds the database lock during its setup."""
        deadline = time.monotonic() + BUSY_TIMEOUT_S
        while True:
            try:
                return fn()
            except (sqlite3.OperationalError, CatalogBusy) as exc:
                if "locked" not in str(exc) or time.monotonic() > deadline:
                    raise StoreError(f"{self.path}: cannot open catalog: {exc}") from exc
                time.sleep(0.05)

    def _setup(self) -> None:
        con = self._con
        if con.execute("PRAGMA journal_mode").fetchone()[0].lower() != "wal":
            con.execute("PRAGMA journal_mode = WAL")
        con.execute("PRAGMA synchronous = FULL")
        con.execute("PRAGMA foreign_keys = ON")
        with self.transaction():
            for stmt in _SCHEMA.split(";"):
                if stmt.strip():
                    con.execute(stmt)
            con.execute(
                "INSERT OR IGNORE INTO schema_info VALUES ('version', ?)", (str(SCHEMA_VERSION),)
            )
            self._add_parquet_column()

    def _add_parquet_column(self) -> None:
        """Catalogs written before ``channels.parquet_column`` existed get it, filled in by the
        same naming rule the Parquet writer uses (inside the setup transaction)."""
        from dropkit.store.parquet import column_names

        con = self._con
        if any(r["name"] == "parquet_column"
               for r in con.execute("PRAGMA table_info(channels)").fetchall()):
            return
        con.execute("ALTER TABLE channels ADD COLUMN parquet_column TEXT")
        for (rid,) in con.execute("SELECT id FROM recordings").fetchall():
            for i, col in enumerate(column_names(self._channels(rid))):
                con.execute("UPDATE channels SET parquet_column = ? WHERE recording_id = ? "
                            "AND idx = ?", (col, rid, i))

    def close(self) -> None:
        self._con.close()

    # -- transactions ------------------------------------------------------------------------
    @contextmanager
    def transaction(self, *, on_abort: Callable[[], None] | None = None
                    ) -> Iterator[sqlite3.Connection]:
        """``BEGIN IMMEDIATE`` … ``COMMIT``; on any exception, the commit's included,
        ``on_abort`` runs while the write lock is still held (e.g. to remove files published
        for the transaction: nobody else can reference them yet), then ``ROLLBACK``."""
        self.begin()
        try:
            yield self._con
            self.commit()
        except BaseException:
            try:
                if on_abort is not None:
                    on_abort()
            finally:
                self.rollback()
            raise

    def begin(self) -> None:
        """``BEGIN IMMEDIATE``: take the write lock (waits up to :data:`BUSY_TIMEOUT_S`)."""
        try:
            self._con.execute("BEGIN IMMEDIATE")
        except sqlite3.OperationalError as exc:
            raise CatalogBusy(f"{self.path}: catalog busy: {exc}") from exc

    def commit(self) -> None:
        self._con.execute("COMMIT")

    def rollback(self) -> None:
        if self._con.in_transaction:
            self._con.execute("ROLLBACK")

    # -- recordings --------------------------------------------------------------------------
    def id_of_sha(self, sha256: str) -> str | None:
        row = self._con.execute("SELECT id FROM recordings WHERE sha256 = ?", (sha256,)).fetchone()
        return None if row is None else row["id"]

    def has_size(self, size: int) -> bool:
        """True when a stored source has exactly ``size`` bytes."""
        row = self._con.execute(
            "SELECT 1 FROM recordings WHERE source_size = ? LIMIT 1", (size,)
        ).fetchone()
        return row is not None

    def has_id(self, rec_id: str) -> bool:
        row = self._con.execute("SELECT 1 FROM recordings WHERE id = ?", (rec_id,)).fetchone()
        return row is not None

    def insert_recording(
        self, row: Mapping[str, Any], channels: tuple[Channel, ...], flags: tuple[str, ...]
    ) -> None:
        """Insert one recording with its channels and flags (inside a :meth:`transaction`)."""
        con = self._con
        cols = ", ".join(row)
        marks = ", ".join("?" for _ in row)
        con.execute(f"INSERT INTO recordings ({cols}) VALUES ({marks})", tuple(row.values()))
        from dropkit.store.parquet import column_names

        rid = row["id"]
        for i, (ch, col) in enumerate(zip(channels, column_names(channels), strict=True)):
            con.execute(
                "INSERT INTO channels (recording_id, idx, name, position, quantity, unit_in, "
                "sensor_range, clipped, n_clipped, flags_json, parquet_column) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (rid, i, ch.name, ch.position, ch.quantity, ch.unit_in, ch.sensor_range,
                 int(ch.clipped), int(ch.n_clipped), dumps(list(ch.flags)), col),
            )
            for f in ch.flags:
                con.execute("INSERT INTO flags VALUES (?, ?, ?)", (rid, i, f))
            if ch.clipped and "clipped" not in ch.flags:
                con.execute("INSERT INTO flags VALUES (?, ?, 'clipped')", (rid, i))
        for f in flags:
            con.execute("INSERT INTO flags VALUES (?, NULL, ?)", (rid, f))

    def set_parquet_sha256(self, rec_id: str, sha256: str) -> None:
        """Record the hash of a rebuilt Parquet file (inside a transaction)."""
        self._con.execute("UPDATE recordings SET parquet_sha256 = ? WHERE id = ?", (sha256, rec_id))

    def _channels(self, rec_id: str) -> tuple[Channel, ...]:
        rows = self._con.execute(
            "SELECT * FROM channels WHERE recording_id = ? ORDER BY idx", (rec_id,)
        ).fetchall()
        return tuple(
            Channel(
                name=r["name"], position=r["position"], quantity=r["quantity"],
                unit_in=r["unit_in"], sensor_range=r["sensor_range"], clipped=bool(r["clipped"]),
                n_clipped=int(r["n_clipped"]), flags=tuple(loads(r["flags_json"])),
            )
            for r in rows
        )

    def _info(self, r: sqlite3.Row) -> RecordingInfo:
        return RecordingInfo(
            id=r["id"], section=r["section"], drop=r["drop_no"], source=r["source"],
            sha256=r["sha256"], fs_hz=float(r["fs_hz"]), n_samples=int(r["n_samples"]),
            t0=datetime.fromisoformat(r["t0"]) if r["t0"] else None,
            channels=self._channels(r["id"]), flags=tuple(loads(r["flags_json"])),
            salvaged=bool(r["salvaged"]), reader=r["reader"], parquet_path=r["parquet_path"],
            raw_path=r["raw_path"], parquet_sha256=r["parquet_sha256"],
            campaign_id=r["campaign_id"], ingested_at=r["ingested_at"],
            meta=loads(r["meta_json"]),
        )

    def recordings(
        self, *, section: str | None = None, position: str | None = None
    ) -> list[RecordingInfo]:
        """Catalog rows sorted by section, drop (unnumbered drops last), source."""
        sql = "SELECT * FROM recordings WHERE 1 = 1"
        args: list[Any] = []
        if section is not None:
            sql += " AND section = ?"
            args.append(section)
        if position is not None:
            sql += " AND id IN (SELECT recording_id FROM channels WHERE position = ?)"
            args.append(position)
        sql += " ORDER BY section, drop_no IS NULL, drop_no, source, id"
        return [self._info(r) for r in self._con.execute(sql, args).fetchall()]

    def get(self, key: str) -> RecordingInfo:
        """The recording whose id is ``key`` or starts with ``key`` (unique prefix)."""
        rows = self._con.execute(
            "SELECT * FROM recordings WHERE id = ? OR id LIKE ? ESCAPE '\\' ORDER BY id",
            (key, key.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_") + "%"),
        ).fetchall()
        exact = [r for r in rows if r["id"] == key]
        if exact:
            return self._info(exact[0])
        if not rows:
            raise StoreError(f"no recording with id {key!r} in {self.path.parent}")
        if len(rows) > 1:
            ids = ", ".join(r["id"] for r in rows[:5])
            raise StoreError(f"id prefix {key!r} is ambiguous ({ids}…)")
        return self._info(rows[0])

    def sections(self) -> list[str]:
        rows = self._con.execute("SELECT DISTINCT section FROM recordings ORDER BY section")
        return [r[0] for r in rows.fetchall()]

    def referenced_files(self) -> set[str]:
        """Store-relative paths of every file the catalog references (raw + Parquet)."""
        out: set[str] = set()
        for r in self._con.execute("SELECT raw_path, parquet_path FROM recordings"):
            out.update((r[0], r[1]))
        for r in self._con.execute(
            "SELECT manifest_sha256 FROM campaigns WHERE manifest_sha256 IS NOT NULL"
        ):
            out.add(raw_relpath(r[0]))
        return out

    def file_hashes(self) -> list[tuple[str, str, str]]:
        """(recording id, store-relative path, expected SHA-256) of every referenced file."""
        out: list[tuple[str, str, str]] = []
        for r in self._con.execute("SELECT id, sha256, raw_path, parquet_path, parquet_sha256 "
                                   "FROM recordings ORDER BY id"):
            out.append((r["id"], r["raw_path"], r["sha256"]))
            out.append((r["id"], r["parquet_path"], r["parquet_sha256"]))
        for r in self._con.execute(
            "SELECT id, manifest_sha256 FROM campaigns WHERE manifest_sha256 IS NOT NULL"
        ):
            out.append((f"campaign {r[0]}", raw_relpath(r[1]), r[1]))
        return out

    def count(self) -> int:
        return int(self._con.execute("SELECT count(*) FROM recordings").fetchone()[0])

    def integrity(self) -> str:
        return str(self._con.execute("PRAGMA integrity_check").fetchone()[0])

    # -- campaigns ---------------------------------------------------------------------------
    def upsert_campaign(
        self,
        campaign_id: str,
        *,
        data: Mapping[str, Any],
        sections: Mapping[str, Mapping[str, Any]],
        manifest_sha256: str | None,
        manifest_source: str | None,
        now: str,
    ) -> None:
        con = self._con
        con.execute(
            "INSERT INTO campaigns VALUES (?, ?, ?, ?, ?) ON CONFLICT (id) DO UPDATE SET "
            "manifest_sha256 = excluded.manifest_sha256, manifest_source = "
            "excluded.manifest_source, data_json = excluded.data_json, "
            "ingested_at = excluded.ingested_at",
            (campaign_id, manifest_sha256, manifest_source, dumps(data), now),
        )
        for name, sec in sections.items():
            has_mat = sec.get("has_mat")
            con.execute(
                "INSERT INTO sections VALUES (?, ?, ?, ?, ?) ON CONFLICT (name) DO UPDATE SET "
                "campaign_id = excluded.campaign_id, label = excluded.label, "
                "has_mat = excluded.has_mat, data_json = excluded.data_json",
                (name, campaign_id, sec.get("label"),
                 None if has_mat is None else int(bool(has_mat)), dumps(sec)),
            )

    def campaign(self) -> dict[str, Any] | None:
        """The most recently ingested campaign's data, or None."""
        row = self._con.execute(
            "SELECT data_json FROM campaigns ORDER BY ingested_at DESC, rowid DESC LIMIT 1"
        ).fetchone()
        return None if row is None else loads(row[0])


def raw_relpath(sha256: str) -> str:
    """Store-relative path of the raw copy of the bytes with this SHA-256."""
    return f"raw/{sha256[:2]}/{sha256}"
