"""Study results in the store: one Parquet table per study and a ``studies`` catalog table.

Layout (next to the recordings, see :mod:`dropkit.store._store`)::

    <store>/studies/<id>.parquet        one row per sample (factors, band levels, metrics)
    <store>/studies/<id>.parts/*.parquet  chunks of a study still running (or interrupted)
    catalog: studies                    campaign, id, kind, spec, params hash, seed, N, file, …

A chunk of samples is written as soon as it arrives (temp file → fsync → rename), so a killed
run loses at most the chunks in flight; the next run of the same study reads the parts and
computes only the missing samples. When every sample is there the parts are streamed into
``<id>.parquet`` (sorted by sample, in row groups of a fixed number of samples, so the bytes do
not depend on the chunks or on the order they arrived in),
the catalog row is inserted and the parts are removed. A study belongs to the store's campaign
(:meth:`dropkit.store.Store.campaign_for_results`); the same study asked for in another
campaign is computed there again (same id, same bytes). Readable without dropkit:
``duckdb -c "select * from 'dropkit-store/studies/*.parquet'"``.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from dropkit.errors import StoreError
from dropkit.store._files import fsync_dir, fsync_file, sha256_file, temp_file
from dropkit.store._jsonable import dumps, loads

#: the folder (key prefix) of the studies in a store
STUDIES_DIR = "studies"
#: key of the study description in the Parquet file's key-value metadata
META_KEY = b"dropkit.study"
#: samples per row group of a finished study's file (:meth:`StudyStore.finalize` streams the
#: parts into it one row group at a time)
ROW_GROUP_ROWS = 4096


@dataclass(frozen=True)
class StudyInfo:
    """One row of the ``studies`` catalog table (``parquet_path`` relative to the store)."""

    id: str
    kind: str
    spec: dict[str, Any]
    params_hash: str
    seed: int | None
    n: int
    parquet_path: str
    parquet_sha256: str
    dropkit_version: str | None
    runtime_s: float | None
    workers: int | None
    created_at: str


class StudyStore:
    """The studies of one store (a folder or an ``s3://`` location) and campaign (the store
    created with its layout when missing; its catalog and campaign as
    :class:`~dropkit.store.Store` chooses them). Every file goes through the store's objects
    (:mod:`dropkit.store._objects`), so studies work on S3 as on a folder."""

    def __init__(self, root: str | Path) -> None:
        from dropkit.store._store import Store

        self._store = Store(root)
        self._catalog = self._store.catalog
        self.objects = self._store.objects
        self.campaign = self._store.campaign_for_results()
        self.tmp_dir = self._store.tmp_dir

    def close(self) -> None:
        self._store.close()

    def _read(self, key: str, *, schema_only: bool = False) -> Any:
        """The Parquet table (or schema) stored as ``key``, read in place from a folder."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        path = self.objects.local_path(key)
        src = path if path is not None else pa.BufferReader(self.objects.get(key))
        return pq.read_schema(src) if schema_only else pq.read_table(src)

    # -- parts of a running study ----------------------------------------------------------
    def parts_prefix(self, study_id: str) -> str:
        return f"{STUDIES_DIR}/{study_id}.parts"

    def write_part(self, study_id: str, rows: Sequence[Mapping[str, Any]]) -> str:
        """Write one chunk of rows (``sample`` column required) as a part file, atomically;
        returns its key."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        if not rows:
            raise StoreError("a study chunk without rows")
        samples = [int(r["sample"]) for r in rows]
        key = f"{self.parts_prefix(study_id)}/{min(samples):08d}-{max(samples):08d}.parquet"
        # as a writer of the store: its temp file is not an orphan to clean up meanwhile
        with self._store.writing(), temp_file(self.tmp_dir, suffix=".tmp") as tmp:
            pq.write_table(pa.Table.from_pylist([dict(r) for r in rows]), tmp)
            fsync_file(tmp)
            self.objects.put(key, tmp)
        return key

    def read_parts(self, study_id: str) -> Any:
        """Rows stored so far (a ``pyarrow.Table``, possibly empty), sorted by sample; a part
        that cannot be read (cut by a crash before its rename) is ignored."""
        import pyarrow as pa

        tables = []
        for _lo, _hi, key in self._part_ranges(study_id):
            try:
                tables.append(self._read(key))
            except (OSError, pa.ArrowInvalid, StoreError):
                continue
        if not tables:
            return None
        t = pa.concat_tables(tables, promote_options="default")
        return t.sort_by("sample")

    def done_samples(self, study_id: str) -> set[int]:
        """Sample indices already stored in parts."""
        t = self.read_parts(study_id)
        return set() if t is None else {int(x) for x in t.column("sample").to_pylist()}

    # -- finished studies ------------------------------------------------------------------
    def _part_ranges(self, study_id: str) -> list[tuple[int, int, str]]:
        """``(first sample, last sample, key)`` of every part, by first sample (from the
        names :meth:`write_part` gives)."""
        out = []
        for p in self.objects.list(self.parts_prefix(study_id)):
            if not p.endswith(".parquet"):
                continue
            lo, _, hi = p.rsplit("/", 1)[-1].removesuffix(".parquet").partition("-")
            try:
                out.append((int(lo), int(hi), p))
            except ValueError:
                continue
        return sorted(out)

    def finalize(self, study_id: str, *, kind: str, spec: Mapping[str, Any], params_hash: str,
                 seed: int | None, n: int, meta: Mapping[str, Any], runtime_s: float,
                 workers: int) -> StudyInfo:
        """Merge the parts into ``studies/<id>.parquet`` and insert the catalog row.

        The parts are streamed into the file in sample order, :data:`ROW_GROUP_ROWS` samples at
        a time (one row group each, so the bytes depend neither on the chunks nor on the order
        they arrived in), holding one row group and the parts that overlap it in memory.
        Raises :class:`StoreError` when a sample of ``range(n)`` is missing or duplicated —
        samples are never dropped silently.
        """
        import numpy as np
        import pyarrow as pa
        import pyarrow.compute as pc
        import pyarrow.parquet as pq

        from dropkit import __version__

        ranges = []
        schemas = []
        for lo, hi, p in self._part_ranges(study_id):
            try:
                schemas.append(self._read(p, schema_only=True))
            except (OSError, pa.ArrowInvalid):  # cut by a crash before its rename
                continue
            ranges.append((lo, hi, p))
        doc = {"id": study_id, "kind": kind, "spec": dict(spec), "params_hash": params_hash,
               "seed": seed, "n": n, **meta}
        missing: list[int] = []
        n_dup = 0
        rel = f"{STUDIES_DIR}/{study_id}.parquet"
        with self._store.writing(), temp_file(self.tmp_dir, suffix=".tmp") as tmp:
            writer = None
            if schemas:
                schema = pa.unify_schemas(schemas, promote_options="default").with_metadata(
                    {META_KEY: dumps(doc).encode("utf-8")})
                writer = pq.ParquetWriter(tmp, schema)
            try:
                for a in range(0, n, ROW_GROUP_ROWS):
                    b = min(n, a + ROW_GROUP_ROWS)
                    pieces = [self._read(p) for lo, hi, p in ranges if lo < b and hi >= a]
                    got = np.empty(0, dtype=np.int64)
                    if pieces:
                        t = pa.concat_tables(pieces, promote_options="default")
                        s_col = t.column("sample")
                        t = t.filter(pc.and_(pc.greater_equal(s_col, a), pc.less(s_col, b)))
                        t = t.sort_by("sample")
                        got = np.asarray(t.column("sample"), dtype=np.int64)
                    want = np.arange(a, b)
                    if got.size != want.size or not np.array_equal(got, want):
                        missing.extend(int(x) for x in np.setdiff1d(want, got))
                        n_dup += int(got.size - np.unique(got).size)
                    elif writer is not None and not missing:
                        writer.write_table(t.select(schema.names).cast(schema),
                                           row_group_size=ROW_GROUP_ROWS)
            finally:
                if writer is not None:
                    writer.close()
            if not schemas:
                missing = list(range(n))
            if missing or n_dup:
                raise StoreError(f"study {study_id}: {len(missing)} of {n} samples missing "
                                 f"({missing[:5]}…), {n_dup} duplicated")
            fsync_file(tmp)
            sha = sha256_file(tmp)
            with self._catalog.transaction():
                self.objects.put(rel, tmp)
                self._catalog.insert_study({
                    "campaign_id": self.campaign, "id": study_id, "kind": kind,
                    "spec_json": dumps(spec), "params_hash": params_hash, "seed": seed, "n": n,
                    "parquet_path": rel, "parquet_sha256": sha, "dropkit_version": __version__,
                    "runtime_s": float(runtime_s), "workers": int(workers),
                    "created_at": datetime.now(UTC).isoformat(timespec="seconds")})
        parts = self.parts_prefix(study_id)
        self.objects.delete(self.objects.list(parts))
        if (folder := self.objects.local_path(parts)) is not None:  # the folder, and leftovers
            shutil.rmtree(folder, ignore_errors=True)
            fsync_dir(folder.parent)
        info = self.get(study_id)
        assert info is not None
        return info

    def get(self, study_id: str) -> StudyInfo | None:
        """The catalog row of a finished study whose file is present, or None."""
        r = self._catalog.study(self.campaign, study_id)
        if r is None or not self.objects.exists(r["parquet_path"]):
            return None
        return StudyInfo(
            id=r["id"], kind=r["kind"], spec=loads(r["spec_json"]), params_hash=r["params_hash"],
            seed=r["seed"], n=int(r["n"]), parquet_path=r["parquet_path"],
            parquet_sha256=r["parquet_sha256"], dropkit_version=r["dropkit_version"],
            runtime_s=r["runtime_s"], workers=r["workers"], created_at=r["created_at"])

    def studies(self) -> list[StudyInfo]:
        """Every finished study, oldest first."""
        ids = self._catalog.study_ids(self.campaign)
        return [i for i in (self.get(x) for x in ids) if i is not None]

    def load(self, study_id: str) -> tuple[Any, dict[str, Any]]:
        """The study's table (``pyarrow.Table``) and its description (the Parquet metadata)."""
        info = self.get(study_id)
        if info is None:
            raise StoreError(f"no study {study_id!r} in {self._store.url}")
        table = self._read(info.parquet_path)
        meta = json.loads((table.schema.metadata or {}).get(META_KEY, b"{}"))
        return table.replace_schema_metadata(None), meta
