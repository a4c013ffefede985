"""The catalog schema, one for SQLite and PostgreSQL, and its versioned migrations.

``schema_info`` holds ``version``. A new catalog gets the latest schema (:data:`LATEST`); an
older one is brought forward by the steps of :data:`MIGRATIONS`, each inside the writers' lock
and one transaction (a crash leaves the old version intact), the version re-read inside it so
two processes opening an old store at once migrate it once.

Versions:

1. recordings, channels, flags, campaigns, sections (dropkit ≤ 0.x: SQLite only; a recording's
   campaign optional, a section name global, a source's SHA-256 unique in the store).
2. campaigns first-class: every recording and section belongs to one campaign (the manifest's
   id; a recording without one goes to the store's only campaign, else to
   :data:`DEFAULT_CAMPAIGN`); a source is unique per campaign; ``history`` (what ``rm`` and
   ``retag`` changed) and ``results`` (saved result tables, with the recordings they used);
   ``studies`` (created by the study store before) keyed by campaign and study id.
"""

from __future__ import annotations

import json
from collections.abc import Callable

from dropkit.store._sqlconn import TYPES, Connection

#: the campaign of a recording ingested without a manifest into a store without campaigns
#: (dropkit choice: a name a manifest can also use to add its files to it)
DEFAULT_CAMPAIGN = "default"

LATEST = 2

_TABLES = """
CREATE TABLE IF NOT EXISTS schema_info (key TEXT PRIMARY KEY, value TEXT);
CREATE TABLE IF NOT EXISTS campaigns (
    id TEXT PRIMARY KEY,
    manifest_sha256 TEXT,
    manifest_source TEXT,
    data_json TEXT NOT NULL,
    ingested_at TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS sections{new} (
    campaign_id TEXT NOT NULL REFERENCES campaigns (id),
    name TEXT NOT NULL,
    label TEXT,
    has_mat INTEGER,
    data_json TEXT,
    PRIMARY KEY (campaign_id, name)
);
CREATE TABLE IF NOT EXISTS recordings{new} (
    id TEXT PRIMARY KEY,
    sha256 TEXT NOT NULL,
    section TEXT NOT NULL,
    drop_no INTEGER,
    source TEXT NOT NULL,
    source_size {bigint},
    reader TEXT,
    fs_hz {real} NOT NULL,
    n_samples {bigint} NOT NULL,
    n_channels INTEGER NOT NULL,
    t0 TEXT,
    salvaged INTEGER NOT NULL,
    flags_json TEXT NOT NULL,
    raw_path TEXT NOT NULL,
    parquet_path TEXT NOT NULL,
    parquet_sha256 TEXT NOT NULL,
    campaign_id TEXT NOT NULL REFERENCES campaigns (id),
    meta_json TEXT NOT NULL,
    dropkit_version TEXT,
    ingested_at TEXT NOT NULL,
    UNIQUE (campaign_id, sha256)
);
CREATE TABLE IF NOT EXISTS channels{new} (
    recording_id TEXT NOT NULL REFERENCES recordings (id) ON DELETE CASCADE,
    idx INTEGER NOT NULL,
    name TEXT NOT NULL,
    position TEXT NOT NULL,
    quantity TEXT NOT NULL,
    unit_in TEXT NOT NULL,
    sensor_range {real},
    clipped INTEGER NOT NULL,
    n_clipped {bigint} NOT NULL,
    flags_json TEXT NOT NULL,
    parquet_column TEXT,
    PRIMARY KEY (recording_id, idx)
);
CREATE TABLE IF NOT EXISTS flags{new} (
    recording_id TEXT NOT NULL REFERENCES recordings (id) ON DELETE CASCADE,
    channel_idx INTEGER,
    flag TEXT NOT NULL
);
"""

_V2_ADDED = """
CREATE INDEX IF NOT EXISTS recordings_campaign ON recordings (campaign_id, section, drop_no);
CREATE INDEX IF NOT EXISTS recordings_size ON recordings (source_size);
CREATE INDEX IF NOT EXISTS channels_position ON channels (position);
CREATE INDEX IF NOT EXISTS flags_recording ON flags (recording_id);
CREATE TABLE IF NOT EXISTS history (
    id {serial},
    at TEXT NOT NULL,
    action TEXT NOT NULL,
    campaign_id TEXT,
    target TEXT NOT NULL,
    detail_json TEXT NOT NULL,
    dropkit_version TEXT
);
CREATE TABLE IF NOT EXISTS studies (
    campaign_id TEXT NOT NULL,
    id TEXT NOT NULL,
    kind TEXT NOT NULL,
    spec_json TEXT NOT NULL,
    params_hash TEXT NOT NULL,
    seed {bigint},
    n {bigint} NOT NULL,
    parquet_path TEXT NOT NULL,
    parquet_sha256 TEXT NOT NULL,
    dropkit_version TEXT,
    runtime_s {real},
    workers INTEGER,
    created_at TEXT NOT NULL,
    PRIMARY KEY (campaign_id, id)
);
CREATE TABLE IF NOT EXISTS results (
    campaign_id TEXT NOT NULL,
    kind TEXT NOT NULL,
    analysis_id TEXT NOT NULL,
    path TEXT NOT NULL,
    recordings_json TEXT NOT NULL,
    saved_at TEXT NOT NULL,
    dropkit_version TEXT,
    PRIMARY KEY (campaign_id, kind, analysis_id)
);
"""


def ddl(con: Connection, template: str, *, new: str = "") -> str:
    """``template`` with the engine's column types and a table-name suffix filled in."""
    return template.format(new=new, **TYPES[con.dialect])


def version(con: Connection) -> int:
    """The catalog's schema version (0: no catalog yet)."""
    if con.dialect == "sqlite":
        found = con.execute("SELECT 1 FROM sqlite_master WHERE type = 'table' AND "
                            "name = 'schema_info'").fetchone()
    else:
        found = con.execute("SELECT to_regclass('schema_info')").fetchone()[0]
    if not found:
        return 0
    row = con.execute("SELECT value FROM schema_info WHERE key = 'version'").fetchone()
    return int(row[0]) if row else 0


def create_latest(con: Connection) -> None:
    """The latest schema in an empty catalog (inside the caller's transaction)."""
    con.script(ddl(con, _TABLES))
    con.script(ddl(con, _V2_ADDED))
    con.execute("INSERT INTO schema_info (key, value) VALUES ('version', ?) "
                "ON CONFLICT (key) DO UPDATE SET value = excluded.value", (str(LATEST),))


def _columns(con: Connection, table: str) -> list[str]:
    return [r["name"] for r in con.execute(f"PRAGMA table_info({table})").fetchall()]


def _v1_to_v2(con: Connection) -> None:
    """Campaigns first-class (version 1 exists in SQLite only): the tables whose keys change
    are rebuilt and their rows copied; a recording or section without a campaign gets the
    store's only campaign, else :data:`DEFAULT_CAMPAIGN` (registered as a campaign)."""
    ids = [r[0] for r in con.execute("SELECT id FROM campaigns ORDER BY id").fetchall()]
    fallback = ids[0] if len(ids) == 1 else DEFAULT_CAMPAIGN
    orphaned = con.execute(
        "SELECT (SELECT count(*) FROM recordings WHERE campaign_id IS NULL) + "
        "(SELECT count(*) FROM sections WHERE campaign_id IS NULL)").fetchone()[0]
    if orphaned and fallback not in ids:
        con.execute("INSERT INTO campaigns (id, data_json, ingested_at) VALUES (?, ?, "
                    "(SELECT coalesce(min(ingested_at), '') FROM recordings))",
                    (fallback, json.dumps({"id": fallback})))
    con.execute("UPDATE recordings SET campaign_id = ? WHERE campaign_id IS NULL", (fallback,))
    con.execute("UPDATE sections SET campaign_id = ? WHERE campaign_id IS NULL", (fallback,))
    con.script(ddl(con, _TABLES, new="_v2"))  # schema_info, campaigns: kept as they are
    for table in ("sections", "recordings", "channels", "flags"):
        cols = ", ".join(c for c in _columns(con, f"{table}_v2") if c in _columns(con, table))
        con.execute(f"INSERT INTO {table}_v2 ({cols}) SELECT {cols} FROM {table}")
    for table in ("flags", "channels", "recordings", "sections"):
        con.execute(f"DROP TABLE {table}")
    for table in ("sections", "recordings", "channels", "flags"):
        con.execute(f"ALTER TABLE {table}_v2 RENAME TO {table}")
    con.execute("DROP INDEX IF EXISTS recordings_section")
    had_studies = con.execute("SELECT 1 FROM sqlite_master WHERE type = 'table' AND "
                              "name = 'studies'").fetchone()
    if had_studies:
        con.execute("ALTER TABLE studies RENAME TO studies_v1")
    con.script(ddl(con, _V2_ADDED))
    if had_studies:
        cols = ", ".join(c for c in _columns(con, "studies_v1") if c != "campaign_id")
        con.execute(f"INSERT INTO studies (campaign_id, {cols}) SELECT ?, {cols} FROM "
                    "studies_v1", (fallback,))
        con.execute("DROP TABLE studies_v1")


#: version → the step that brings a catalog of the version before it there
MIGRATIONS: dict[int, Callable[[Connection], None]] = {2: _v1_to_v2}
