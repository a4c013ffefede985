-- The catalog schema (version 1) of dropkit before campaigns were first-class, as written by
-- store/catalog.py then: test data of the migration test (tests/test_store_migrate.py).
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
;
-- written by store/studies.py then, into the same file
CREATE TABLE IF NOT EXISTS studies (
    id TEXT PRIMARY KEY,
    kind TEXT NOT NULL,
    spec_json TEXT NOT NULL,
    params_hash TEXT NOT NULL,
    seed INTEGER,
    n INTEGER NOT NULL,
    parquet_path TEXT NOT NULL,
    parquet_sha256 TEXT NOT NULL,
    dropkit_version TEXT,
    runtime_s REAL,
    workers INTEGER,
    created_at TEXT NOT NULL
)
;
