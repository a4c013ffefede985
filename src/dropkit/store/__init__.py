"""The dropkit store: raw zone, canonical Parquet zone and SQLite catalog (see store.py)."""

from __future__ import annotations

from dropkit.store._results import IngestResult, Problem, RecordingInfo, VerifyReport
from dropkit.store._store import Store

__all__ = ["IngestResult", "Problem", "RecordingInfo", "Store", "VerifyReport"]
