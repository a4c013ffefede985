"""The catalog: campaigns, recordings, channels, flags, sections, saved results, history.

SQLite in the store by default (WAL journal, ``synchronous=FULL``: a committed row survives
power loss; a generous busy timeout so concurrent ingests queue instead of failing), or a
PostgreSQL server (``postgresql://…``), through :mod:`dropkit.store._sqlconn`; one schema
(:mod:`dropkit.store._schema`), migrated on open. Writers use :meth:`Catalog.transaction`, which
serialises them: the duplicate check, publishing the files and the insert happen under one
write lock, and ``UNIQUE (campaign_id, sha256)`` makes one recording of one source per
campaign whatever the hosts. Every statement takes its values as parameters.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from datetime import datetime
from pathlib import Path
from typing import Any

from dropkit.errors import StoreError
from dropkit.recording import Channel
from dropkit.store import _schema as schema
from dropkit.store._jsonable import dumps, loads
from dropkit.store._results import RecordingInfo
from dropkit.store._sqlconn import (
    BUSY_TIMEOUT_S,
    Connection,
    connect_postgresql,
    connect_sqlite,
    is_url,
)

__all__ = ["BUSY_TIMEOUT_S", "Catalog", "raw_relpath"]


def _like_prefix(key: str) -> str:
    return key.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_") + "%"


class Catalog:
    """One connection to the catalog: a SQLite file (``path``) or a PostgreSQL URL."""

    def __init__(self, path: Path | str, *, read_only: bool = False) -> None:
        self.read_only = read_only
        if is_url(path):
            self.path = None
            self._con = connect_postgresql(str(path), read_only=read_only)
        else:
            self.path = Path(path)
            self._con = connect_sqlite(self.path, read_only=read_only)
        #: where the catalog is, safe to print (a file, or the URL without its password)
        self.where = self._con.where
        self.dialect = self._con.dialect
        self._migrate()

    def _migrate(self) -> None:
        """Create the latest schema, or migrate an older one (:mod:`dropkit.store._schema`)."""
        con = self._con
        found = schema.version(con)
        if found == schema.LATEST and not self._lacks_parquet_column():
            return
        if found > schema.LATEST:
            raise StoreError(f"{self.where}: catalog schema version {found} is newer than this "
                             f"dropkit's ({schema.LATEST}); upgrade dropkit")
        if self.read_only:
            raise StoreError(f"{self.where}: catalog schema version {found} needs a migration "
                             f"to {schema.LATEST}; open the store writable once")
        sqlite = self.dialect == "sqlite"
        if sqlite:
            con.execute("PRAGMA foreign_keys = OFF")  # tables are rebuilt (no cascades)
        try:
            with self.transaction():
                found = schema.version(con)  # another process may have migrated meanwhile
                if found == 0:
                    schema.create_latest(con)
                    return
                if self._lacks_parquet_column():
                    self._add_parquet_column()
                for step in range(found + 1, schema.LATEST + 1):
                    schema.MIGRATIONS[step](con)
                con.execute("UPDATE schema_info SET value = ? WHERE key = 'version'",
                            (str(schema.LATEST),))
        finally:
            if sqlite:
                con.execute("PRAGMA foreign_keys = ON")

    def _lacks_parquet_column(self) -> bool:
        """A SQLite catalog written before ``channels.parquet_column`` existed."""
        return self.dialect == "sqlite" and not any(
            r["name"] == "parquet_column"
            for r in self._con.execute("PRAGMA table_info(channels)").fetchall())

    def _add_parquet_column(self) -> None:
        """Catalogs written before ``channels.parquet_column`` existed get it, filled in by the
        same naming rule the Parquet writer uses (inside the migration transaction)."""
        from dropkit.store._parquet import column_names

        con = self._con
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
                    ) -> Iterator[Connection]:
        """A write transaction (the catalog's write lock held) … ``COMMIT``; on any exception,
        the commit's included, ``on_abort`` runs while the write lock is still held (e.g. to
        remove files published for the transaction: nobody else can reference them yet), then
        ``ROLLBACK``."""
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

    @contextmanager
    def snapshot(self) -> Iterator[Connection]:
        """One consistent view for several reads (a read transaction, writers not blocked;
        also on a read-only catalog); yields the connection, to read from."""
        self._con.begin()
        try:
            yield self._con
        finally:
            self._con.rollback()

    def store_lock(self, *, exclusive: bool, blocking: bool = True) -> Any:
        """The store lock held on a PostgreSQL catalog's connection (a context manager yielding
        whether it is held; :meth:`dropkit.store._sqlconn.Connection.store_lock`)."""
        return self._con.store_lock(exclusive=exclusive, blocking=blocking)

    def begin(self) -> None:
        """Take the write lock (SQLite waits up to :data:`BUSY_TIMEOUT_S`)."""
        self._con.begin_write()

    def commit(self) -> None:
        self._con.commit()

    def rollback(self) -> None:
        self._con.rollback()

    # -- recordings --------------------------------------------------------------------------
    def id_of_sha(self, sha256: str, campaign: str) -> str | None:
        """The recording of these source bytes in ``campaign``, or None."""
        row = self._con.execute("SELECT id FROM recordings WHERE campaign_id = ? AND sha256 = ?",
                                (campaign, sha256)).fetchone()
        return None if row is None else row["id"]

    def has_sha(self, sha256: str) -> bool:
        """True when a recording of any campaign has these source bytes."""
        row = self._con.execute("SELECT 1 FROM recordings WHERE sha256 = ? LIMIT 1",
                                (sha256,)).fetchone()
        return row is not None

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
        """Insert one recording with its channels and flags (inside a :meth:`transaction`);
        its campaign is registered when new."""
        con = self._con
        self.ensure_campaign(row["campaign_id"], now=row["ingested_at"])
        cols = ", ".join(row)
        marks = ", ".join("?" for _ in row)
        con.execute(f"INSERT INTO recordings ({cols}) VALUES ({marks})", tuple(row.values()))
        self._insert_channels(row["id"], channels)
        for f in flags:
            con.execute("INSERT INTO flags VALUES (?, NULL, ?)", (row["id"], f))

    def _insert_channels(self, rid: str, channels: Sequence[Channel]) -> None:
        from dropkit.store._parquet import column_names

        con = self._con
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

    def set_parquet_sha256(self, rec_id: str, sha256: str) -> None:
        """Record the hash of a rebuilt Parquet file (inside a transaction)."""
        self._con.execute("UPDATE recordings SET parquet_sha256 = ? WHERE id = ?", (sha256, rec_id))

    def retag_recording(self, rec_id: str, *, section: str, drop: int | None, parquet_path: str,
                        parquet_sha256: str, meta: Mapping[str, Any],
                        positions: Mapping[int, str]) -> None:
        """New section, drop, Parquet file and channel positions of one recording (inside a
        transaction)."""
        self._con.execute(
            "UPDATE recordings SET section = ?, drop_no = ?, parquet_path = ?, "
            "parquet_sha256 = ?, meta_json = ? WHERE id = ?",
            (section, drop, parquet_path, parquet_sha256, dumps(dict(meta)), rec_id))
        for idx, position in positions.items():
            self._con.execute("UPDATE channels SET position = ? WHERE recording_id = ? AND "
                              "idx = ?", (position, rec_id, idx))

    def delete_recordings(self, ids: Sequence[str]) -> None:
        """Remove recordings with their channels and flags (inside a transaction)."""
        for rid in ids:
            self._con.execute("DELETE FROM flags WHERE recording_id = ?", (rid,))
            self._con.execute("DELETE FROM channels WHERE recording_id = ?", (rid,))
            self._con.execute("DELETE FROM recordings WHERE id = ?", (rid,))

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

    def _info(self, r: Any) -> RecordingInfo:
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
        self, *, section: str | None = None, position: str | None = None,
        campaign: str | None = None,
    ) -> list[RecordingInfo]:
        """Catalog rows sorted by section, drop (unnumbered drops last), source; ``campaign``
        None: of every campaign."""
        sql = "SELECT * FROM recordings WHERE 1 = 1"
        args: list[Any] = []
        for column, value in (("campaign_id", campaign), ("section", section)):
            if value is not None:
                sql += f" AND {column} = ?"
                args.append(value)
        if position is not None:
            sql += " AND id IN (SELECT recording_id FROM channels WHERE position = ?)"
            args.append(position)
        sql += " ORDER BY section, drop_no IS NULL, drop_no, source, id"
        return [self._info(r) for r in self._con.execute(sql, args).fetchall()]

    def get(self, key: str, *, campaign: str | None = None) -> RecordingInfo:
        """The recording whose id is ``key`` or starts with ``key`` (unique prefix), in
        ``campaign`` when given."""
        sql = "SELECT * FROM recordings WHERE (id = ? OR id LIKE ? ESCAPE '\\')"
        args = [key, _like_prefix(key)]
        if campaign is not None:
            sql += " AND campaign_id = ?"
            args.append(campaign)
        rows = self._con.execute(sql + " ORDER BY id", args).fetchall()
        exact = [r for r in rows if r["id"] == key]
        if exact:
            return self._info(exact[0])
        if not rows:
            where = f"campaign {campaign!r}" if campaign is not None else "the store"
            raise StoreError(f"no recording with id {key!r} in {where}")
        if len(rows) > 1:
            ids = ", ".join(r["id"] for r in rows[:5])
            raise StoreError(f"id prefix {key!r} is ambiguous ({ids}…)")
        return self._info(rows[0])

    def sections(self, *, campaign: str | None = None) -> list[str]:
        """Sections that hold recordings (of ``campaign``), sorted."""
        if campaign is None:
            rows = self._con.execute("SELECT DISTINCT section FROM recordings ORDER BY section")
        else:
            rows = self._con.execute("SELECT DISTINCT section FROM recordings WHERE "
                                     "campaign_id = ? ORDER BY section", (campaign,))
        return [r[0] for r in rows.fetchall()]

    def has_parquet_prefix(self, prefix: str) -> bool:
        """Whether a recording's Parquet path starts with ``prefix``."""
        return self._con.execute("SELECT 1 FROM recordings WHERE parquet_path LIKE ? ESCAPE '\\' "
                                 "LIMIT 1", (_like_prefix(prefix),)).fetchone() is not None

    def referenced_files(self) -> set[str]:
        """Store-relative paths of every file the catalog references (raw + Parquet, saved
        results, studies)."""
        out: set[str] = set()
        for r in self._con.execute("SELECT raw_path, parquet_path FROM recordings").fetchall():
            out.update((r[0], r[1]))
        out.update(r[0] for r in self._con.execute("SELECT parquet_path FROM studies")
                   .fetchall())
        out.update(r[0] for r in self._con.execute("SELECT path FROM results").fetchall())
        for r in self._con.execute(
            "SELECT manifest_sha256 FROM campaigns WHERE manifest_sha256 IS NOT NULL"
        ).fetchall():
            out.add(raw_relpath(r[0]))
        return out

    def file_hashes(self) -> list[tuple[str, str, str]]:
        """(recording id, store-relative path, expected SHA-256) of every referenced file."""
        out: list[tuple[str, str, str]] = []
        for r in self._con.execute("SELECT id, sha256, raw_path, parquet_path, parquet_sha256 "
                                   "FROM recordings ORDER BY id").fetchall():
            out.append((r["id"], r["raw_path"], r["sha256"]))
            out.append((r["id"], r["parquet_path"], r["parquet_sha256"]))
        for r in self._con.execute(
            "SELECT id, manifest_sha256 FROM campaigns WHERE manifest_sha256 IS NOT NULL "
            "ORDER BY id"
        ).fetchall():
            out.append((f"campaign {r[0]}", raw_relpath(r[1]), r[1]))
        return out

    def count(self) -> int:
        return int(self._con.execute("SELECT count(*) FROM recordings").fetchone()[0])

    def integrity(self) -> str:
        if self.dialect != "sqlite":
            return "ok"  # the server checks its own pages
        return str(self._con.execute("PRAGMA integrity_check").fetchone()[0])

    # -- campaigns ---------------------------------------------------------------------------
    def campaigns(self) -> list[str]:
        """Ids of the campaigns in the catalog, sorted."""
        return [r[0] for r in self._con.execute("SELECT id FROM campaigns ORDER BY id")
                .fetchall()]

    def ensure_campaign(self, campaign_id: str, *, now: str) -> None:
        """Register a campaign known by its id only (inside a transaction)."""
        self._con.execute(
            "INSERT INTO campaigns (id, data_json, ingested_at) VALUES (?, ?, ?) "
            "ON CONFLICT (id) DO NOTHING", (campaign_id, dumps({"id": campaign_id}), now))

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
                "INSERT INTO sections VALUES (?, ?, ?, ?, ?) ON CONFLICT (campaign_id, name) "
                "DO UPDATE SET label = excluded.label, has_mat = excluded.has_mat, "
                "data_json = excluded.data_json",
                (campaign_id, name, sec.get("label"),
                 None if has_mat is None else int(bool(has_mat)), dumps(sec)),
            )

    def campaign(self, campaign_id: str | None = None) -> dict[str, Any] | None:
        """The manifest data of ``campaign_id`` (None: of the most recently ingested
        manifest), or None (a campaign of files ingested without a manifest has none)."""
        sql = "SELECT data_json FROM campaigns WHERE manifest_sha256 IS NOT NULL"
        if campaign_id is not None:
            row = self._con.execute(sql + " AND id = ?", (campaign_id,)).fetchone()
        else:
            row = self._con.execute(sql + " ORDER BY ingested_at DESC, id DESC LIMIT 1"
                                    ).fetchone()
        return None if row is None else loads(row[0])

    def manifest_path(self, campaign_id: str) -> str | None:
        """Store-relative path of the raw copy of the campaign's manifest, or None."""
        row = self._con.execute("SELECT manifest_sha256 FROM campaigns WHERE id = ?",
                                (campaign_id,)).fetchone()
        return None if row is None or row[0] is None else raw_relpath(row[0])

    def delete_campaign(self, campaign_id: str) -> None:
        """Remove a campaign's rows: sections, saved results, the campaign (inside a
        transaction; its recordings first, :meth:`delete_recordings`)."""
        for table in ("sections", "results", "studies"):
            self._con.execute(f"DELETE FROM {table} WHERE campaign_id = ?", (campaign_id,))
        self._con.execute("DELETE FROM campaigns WHERE id = ?", (campaign_id,))

    # -- studies -----------------------------------------------------------------------------
    def insert_study(self, row: Mapping[str, Any]) -> None:
        """Insert (or replace) a finished study's row (inside a transaction)."""
        cols = ", ".join(row)
        marks = ", ".join("?" for _ in row)
        updates = ", ".join(f"{c} = excluded.{c}" for c in row if c not in ("campaign_id", "id"))
        self._con.execute(f"INSERT INTO studies ({cols}) VALUES ({marks}) ON CONFLICT "
                          f"(campaign_id, id) DO UPDATE SET {updates}", tuple(row.values()))

    def study(self, campaign: str, study_id: str) -> Any:
        """The row of one study of ``campaign`` (readable by column name), or None."""
        return self._con.execute("SELECT * FROM studies WHERE campaign_id = ? AND id = ?",
                                 (campaign, study_id)).fetchone()

    def study_paths(self, campaign: str) -> list[str]:
        """Store-relative paths of the study files of ``campaign``."""
        return [r[0] for r in self._con.execute(
            "SELECT parquet_path FROM studies WHERE campaign_id = ? ORDER BY id",
            (campaign,)).fetchall()]

    def study_ids(self, campaign: str) -> list[str]:
        """Ids of the studies of ``campaign``, oldest first."""
        return [r[0] for r in self._con.execute(
            "SELECT id FROM studies WHERE campaign_id = ? ORDER BY created_at, id",
            (campaign,)).fetchall()]

    # -- saved results and history -----------------------------------------------------------
    def save_result(self, *, campaign: str, kind: str, analysis_id: str, path: str,
                    recordings: Sequence[str], now: str, version: str) -> None:
        """Register (or re-register) a saved result table and the recordings it used; an
        upsert, so two processes saving at once lose nothing."""
        self._con.execute(
            "INSERT INTO results VALUES (?, ?, ?, ?, ?, ?, ?) ON CONFLICT (campaign_id, kind, "
            "analysis_id) DO UPDATE SET path = excluded.path, recordings_json = "
            "excluded.recordings_json, saved_at = excluded.saved_at, dropkit_version = "
            "excluded.dropkit_version",
            (campaign, kind, analysis_id, path, dumps(sorted(recordings)), now, version))

    def delete_result(self, *, campaign: str, kind: str, analysis_id: str) -> None:
        """Remove one saved result's row (inside a transaction; its file after the commit)."""
        self._con.execute("DELETE FROM results WHERE campaign_id = ? AND kind = ? AND "
                          "analysis_id = ?", (campaign, kind, analysis_id))

    def results(self, *, campaign: str | None = None) -> list[dict[str, Any]]:
        """Saved result tables (of ``campaign``): campaign, kind, analysis id, path,
        recordings."""
        sql, args = "SELECT * FROM results", []
        if campaign is not None:
            sql, args = sql + " WHERE campaign_id = ?", [campaign]
        return [{"campaign": r["campaign_id"], "kind": r["kind"],
                 "analysis_id": r["analysis_id"], "path": r["path"],
                 "recordings": loads(r["recordings_json"]), "saved_at": r["saved_at"]}
                for r in self._con.execute(sql + " ORDER BY saved_at, path", args).fetchall()]

    def add_history(self, *, action: str, campaign: str | None, target: str,
                    detail: Mapping[str, Any], now: str, version: str) -> None:
        """One provenance row of a change to the store (inside the change's transaction)."""
        self._con.execute(
            "INSERT INTO history (at, action, campaign_id, target, detail_json, "
            "dropkit_version) VALUES (?, ?, ?, ?, ?, ?)",
            (now, action, campaign, target, dumps(dict(detail)), version))

    def history(self) -> list[dict[str, Any]]:
        """Every change ``rm`` and ``retag`` made, oldest first."""
        return [{"at": r["at"], "action": r["action"], "campaign": r["campaign_id"],
                 "target": r["target"], "detail": loads(r["detail_json"]),
                 "dropkit_version": r["dropkit_version"]}
                for r in self._con.execute("SELECT * FROM history ORDER BY id").fetchall()]


def raw_relpath(sha256: str) -> str:
    """Store-relative path of the raw copy of the bytes with this SHA-256."""
    return f"raw/{sha256[:2]}/{sha256}"
