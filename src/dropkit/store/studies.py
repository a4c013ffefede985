"""Study results in the store: one Parquet table per study and a ``studies`` catalog table.

Layout (next to the recordings, see :mod:`dropkit.store.store`)::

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
from dropkit.store.files import fsync_dir, fsync_file, publish, sha256_file, temp_file
from dropkit.store.jsonable import dumps, loads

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
    """The studies of one store folder and campaign (the store created with its layout when
    missing; its catalog and campaign as :class:`~dropkit.store.Store` chooses them)."""

    def __init__(self, root: str | Path) -> None:
        from dropkit.store.store import Store

        self._store = Store(root)
        self._catalog = self._store.catalog
        self.campaign = self._store.campaign_for_results()
        self.root = Path(root)
        self.dir = self.root / "studies"
        self.dir.mkdir(exist_ok=True)

    def close(self) -> None:
        self._store.close()

    # -- parts of a running study ----------------------------------------------------------
    def parts_dir(self, study_id: str) -> Path:
        return self.dir / f"{study_id}.parts"

    def write_part(self, study_id: str, rows: Sequence[Mapping[str, Any]]) -> Path:
        """Write one chunk of rows (``sample`` column required) as a part file, atomically."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        if not rows:
            raise StoreError("a study chunk without rows")
        samples = [int(r["sample"]) for r in rows]
        d = self.parts_dir(study_id)
        d.mkdir(exist_ok=True)
        final = d / f"{min(samples):08d}-{max(samples):08d}.parquet"
        with temp_file(d, suffix=".tmp") as tmp:
            pq.write_table(pa.Table.from_pylist([dict(r) for r in rows]), tmp)
            fsync_file(tmp)
            publish(tmp, final)
        return final

    def read_parts(self, study_id: str) -> Any:
        """Rows stored so far (a ``pyarrow.Table``, possibly empty), sorted by sample; a part
        that cannot be read (cut by a crash before its rename) is ignored."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        tables = []
        for p in sorted(self.parts_dir(study_id).glob("*.parquet")):
            try:
                tables.append(pq.read_table(p))
            except (OSError, pa.ArrowInvalid):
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
    def _part_ranges(self, study_id: str) -> list[tuple[int, int, Path]]:
        """``(first sample, last sample, path)`` of every part, by first sample (from the
        names :meth:`write_part` gives)."""
        out = []
        for p in self.parts_dir(study_id).glob("*.parquet"):
            lo, _, hi = p.stem.partition("-")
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
                schemas.append(pq.read_schema(p))
            except (OSError, pa.ArrowInvalid):  # cut by a crash before its rename
                continue
            ranges.append((lo, hi, p))
        doc = {"id": study_id, "kind": kind, "spec": dict(spec), "params_hash": params_hash,
               "seed": seed, "n": n, **meta}
        missing: list[int] = []
        n_dup = 0
        rel = f"studies/{study_id}.parquet"
        with temp_file(self.dir, suffix=".tmp") as tmp:
            writer = None
            if schemas:
                schema = pa.unify_schemas(schemas, promote_options="default").with_metadata(
                    {META_KEY: dumps(doc).encode("utf-8")})
                writer = pq.ParquetWriter(tmp, schema)
            try:
                for a in range(0, n, ROW_GROUP_ROWS):
                    b = min(n, a + ROW_GROUP_ROWS)
                    pieces = [pq.read_table(p) for lo, hi, p in ranges if lo < b and hi >= a]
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
                publish(tmp, self.root / rel)
                self._catalog.insert_study({
                    "campaign_id": self.campaign, "id": study_id, "kind": kind,
                    "spec_json": dumps(spec), "params_hash": params_hash, "seed": seed, "n": n,
                    "parquet_path": rel, "parquet_sha256": sha, "dropkit_version": __version__,
                    "runtime_s": float(runtime_s), "workers": int(workers),
                    "created_at": datetime.now(UTC).isoformat(timespec="seconds")})
        shutil.rmtree(self.parts_dir(study_id), ignore_errors=True)
        fsync_dir(self.dir)
        info = self.get(study_id)
        assert info is not None
        return info

    def get(self, study_id: str) -> StudyInfo | None:
        """The catalog row of a finished study whose file is present, or None."""
        r = self._catalog.study(self.campaign, study_id)
        if r is None or not (self.root / r["parquet_path"]).is_file():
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
        import pyarrow.parquet as pq

        info = self.get(study_id)
        if info is None:
            raise StoreError(f"no study {study_id!r} in {self.root}")
        table = pq.read_table(self.root / info.parquet_path)
        meta = json.loads((table.schema.metadata or {}).get(META_KEY, b"{}"))
        return table.replace_schema_metadata(None), meta
