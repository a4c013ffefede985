"""Planning a study before it runs: memory and time from a pilot sample, refused when too big.

The pilot is the study's first missing sample, computed in this process before any cluster
starts (a sample is a pure function of the spec and its index, so it is stored like any other
once the plan passes). Its row gives the bytes per sample (Arrow, as stored) and its compute
time the time per sample. The plan refuses, with the numbers:

- a study whose table would not fit in the available memory: the finished study is loaded
  and summarised in memory, planned as ``n × bytes per sample ×`` :data:`MEMORY_FACTOR`;
- a study that would run longer than ``max_hours`` (default :data:`DEFAULT_MAX_HOURS`) at the
  pilot's rate on the cluster's workers (``max_hours`` raises it; ``--max-hours`` on the
  command line).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from dropkit.errors import StudyOptionError

#: memory of a finished study per byte of the pilot's row (dropkit choice: the parts are
#: streamed into the study's file, then the file is loaded and summarised, one float64 matrix
#: per column on top of the table; 40 000 samples of the default simulation peaked at 3.0 × n ×
#: the pilot's bytes, planned with a margin)
MEMORY_FACTOR = 4.0
#: longest planned run without ``--max-hours``, h
DEFAULT_MAX_HOURS = 24.0


def available_memory_bytes() -> int:
    """Memory available to this process now, bytes (``psutil.virtual_memory().available``)."""
    import psutil

    return int(psutil.virtual_memory().available)


def row_bytes(rows: list[dict[str, Any]]) -> float:
    """Stored bytes per sample of ``rows`` (their Arrow table's buffers)."""
    import pyarrow as pa

    return pa.Table.from_pylist([dict(r) for r in rows]).nbytes / max(1, len(rows))


@dataclass(frozen=True)
class StudyPlan:
    """A study's planned size and run time.

    ``n`` samples of ``bytes_per_sample`` (B) each; ``todo`` still to compute at
    ``sample_s`` (s per sample on one worker); ``available_bytes`` free memory.
    """

    n: int
    todo: int
    bytes_per_sample: float
    sample_s: float
    available_bytes: int

    @property
    def memory_bytes(self) -> float:
        """Memory the finished study needs, bytes."""
        return self.n * self.bytes_per_sample * MEMORY_FACTOR

    def hours(self, workers: int) -> float:
        """Planned run time on ``workers`` workers, h."""
        return self.todo * self.sample_s / max(1, workers) / 3600.0

    def check_memory(self) -> None:
        """Raise :class:`~dropkit.errors.StudyOptionError` (setting ``n``) when the finished
        study cannot fit in memory."""
        if self.memory_bytes <= self.available_bytes:
            return
        n_max = int(self.available_bytes / (self.bytes_per_sample * MEMORY_FACTOR))
        raise StudyOptionError(
            "n", f" {self.n}: the study needs about {self.memory_bytes / 1e9:.3g} GB of memory "
            f"({self.bytes_per_sample / 1e3:.3g} kB per sample x {self.n} samples x "
            f"{MEMORY_FACTOR:g} to load and summarise) and {self.available_bytes / 1e9:.3g} GB "
            f"is available: at most about {n_max} samples fit")

    def check_time(self, workers: int, max_hours: float) -> None:
        """Raise :class:`~dropkit.errors.StudyOptionError` (setting ``max_hours``) when the
        study would run longer than ``max_hours``."""
        h = self.hours(workers)
        if h <= max_hours:
            return
        raise StudyOptionError(
            "max_hours", f" {max_hours:g}: the study of n = {self.n} would run about {h:.3g} h "
            f"({self.todo} samples x {self.sample_s:.3g} s per sample, measured on a pilot "
            f"sample, on {workers} workers), beyond the limit of {max_hours:g} h: raise the "
            "limit, or use fewer samples or more workers")
