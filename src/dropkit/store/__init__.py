"""The dropkit store: raw zone, canonical Parquet zone and SQLite catalog (see store.py)."""

from __future__ import annotations

from dropkit.store.results import IngestResult, Problem, RecordingInfo, VerifyReport
from dropkit.store.store import Store

__all__ = ["IngestResult", "Problem", "RecordingInfo", "Store", "VerifyReport"]
