"""Result tables in the store: per-drop band levels and insertion loss as Parquet, for SQL and
pandas users.

Layout (next to the recordings' ``data/``)::

    <store>/results/band_levels/<analysis id>.parquet     one row per drop, position and band
    <store>/results/insertion_loss/<analysis id>.parquet  one row per position and band

The analysis id is the first 16 hex digits of the SHA-256 of what determines the numbers
(campaign, sections, drop ids, method, averaging, window, bands, dropkit version), so saving
the same analysis again replaces its file and a different one adds a file. Every row carries
that id, its campaign and its settings, so ``select * from
'results/insertion_loss/*.parquet'`` in DuckDB or ``pd.read_parquet("results/band_levels")``
gives one table. Files are written under ``tmp/``,
fsynced and renamed into place (the store's publish step), so a reader never sees half a file.
Levels are dB re 1e-6 m/s² (energy level L_E), frequencies Hz, the window s.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

from dropkit.store._files import fsync_file, remove
from dropkit.store._objects import LocalObjects, ObjectStore

RESULTS_DIR = "results"
BAND_LEVELS = "band_levels"
INSERTION_LOSS = "insertion_loss"


def analysis_id(settings: dict[str, Any]) -> str:
    """16 hex digits of the SHA-256 of the canonical JSON of ``settings``."""
    text = json.dumps(settings, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _settings(section: Any) -> dict[str, Any]:
    from dropkit import __version__

    return {"method": section.method, "averaging": section.averaging,
            "pre_s": float(section.window.pre_s), "length_s": float(section.window.length_s),
            "dropkit_version": __version__}


def result_key(kind: str, key: str) -> str:
    """The store key of a saved result table: ``results/<kind>/<analysis id>.parquet``."""
    return f"{RESULTS_DIR}/{kind}/{key}.parquet"


def _write(where: Path | ObjectStore, kind: str, key: str, frame: Any) -> Path | str:
    """Publish ``frame`` as ``results/<kind>/<key>.parquet`` of a store (its folder, or its
    objects); returns the file (a path), or the object's URL."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    objects = where if isinstance(where, ObjectStore) else LocalObjects(Path(where))
    rel = result_key(kind, key)
    tmp = objects.tmp_dir / f"{kind}-{key}-{os.getpid()}.parquet"
    tmp.parent.mkdir(parents=True, exist_ok=True)
    try:
        pq.write_table(pa.Table.from_pandas(frame, preserve_index=False), tmp,
                       compression="zstd")
        fsync_file(tmp)
        objects.put(rel, tmp)
    finally:
        remove(tmp)  # gone already when it was renamed into place
    path = objects.local_path(rel)
    return path if path is not None else objects.url_of(rel)


def _campaign(campaign: str | None) -> dict[str, Any]:
    return {} if campaign is None else {"campaign": campaign}


def save_band_levels(root: Path | ObjectStore, section: Any, *, campaign: str | None = None
                     ) -> Path | str:
    """Write every drop's band levels of a ``SectionAnalysis`` (its ``drops_to_pandas()``) with
    the analysis id, campaign and settings; returns the file."""
    settings = _settings(section)
    key = analysis_id({"kind": BAND_LEVELS, **_campaign(campaign), "section": section.section,
                       "drops": list(section.drop_ids), "bands": section.bands.nominal_hz.tolist(),
                       **settings})
    frame = section.drops_to_pandas().assign(analysis_id=key, **_campaign(campaign), **settings)
    return _write(root, BAND_LEVELS, key, frame)


def save_insertion_loss(root: Path | ObjectStore, il: Any, *, campaign: str | None = None
                        ) -> Path | str:
    """Write an ``InsertionLoss`` (its ``to_pandas()``) with the analysis id, campaign, the drop
    counts and settings; returns the file."""
    from dropkit import __version__

    settings = {"method": il.method, "averaging": il.averaging,
                "pre_s": float(il.window["pre_s"]), "length_s": float(il.window["length_s"]),
                "confidence": float(il.confidence), "dropkit_version": __version__}
    key = analysis_id({"kind": INSERTION_LOSS, **_campaign(campaign), "reference": il.reference,
                       "treated": il.treated,
                       "drops": {k: list(v) for k, v in il.drop_ids.items()},
                       "bands": il.bands.nominal_hz.tolist(), **settings})
    frame = il.to_pandas().assign(
        analysis_id=key, **_campaign(campaign), n_reference=int(il.n_drops[il.reference]),
        n_treated=int(il.n_drops[il.treated]), **settings)
    return _write(root, INSERTION_LOSS, key, frame)
