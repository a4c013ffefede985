"""Typed results of the store: :class:`IngestResult`, :class:`RecordingInfo`, :class:`VerifyReport`.

``IngestResult.to_dict()`` is one object of ``dropkit ingest --json``; ``RecordingInfo.to_dict()``
is one object of ``dropkit ls --json`` and has the same keys (status ``"ingested"``), so a
pipeline can treat both alike. Keep these keys stable.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import PurePath
from typing import Any, Literal

from rich.text import Text

from dropkit.recording import Channel
from dropkit.store._jsonable import jsonable
from dropkit.store._parquet import column_names
from dropkit.tables import Col, Table
from dropkit.units import STANDARD_GRAVITY_M_S2

Status = Literal["ingested", "duplicate", "failed"]


def channel_summary(ch: Channel, column: str | None = None) -> dict[str, Any]:
    """The per-channel object of the JSON outputs: ``unit`` is the SI unit of the stored samples
    and of ``sensor_range`` (m/s^2 for acceleration), ``unit_in`` the source file's unit,
    ``column`` the channel's column in the recording's Parquet file."""
    return {
        "name": ch.name,
        "column": column,
        "position": ch.position,
        "quantity": ch.quantity,
        "unit": ch.unit,
        "unit_in": ch.unit_in,
        "sensor_range": ch.sensor_range,
        "clipped": ch.clipped,
        "n_clipped": ch.n_clipped,
    }


def _notes(flags: tuple[str, ...], channels: Sequence[Channel]) -> str:
    notes = [f for f in flags if f != "clipped"]
    notes += [f"{c.name} clipped ({c.n_clipped})" for c in channels if c.clipped]
    return "; ".join(notes)


def _text(v: Any) -> str:
    return "" if v is None else format(v, "g") if isinstance(v, float) else str(v)


def ingest_table(results: Sequence[IngestResult]) -> Table:
    """What ``dropkit ingest`` prints: one row per source (positions in channel order)."""
    style = {"ingested": "green", "duplicate": "yellow", "failed": "bold red"}
    return Table("ingest", ["source", "status", "id", "section", Col("drop", True),
                            Col("fs [Hz]", True), "positions", "notes"],
                 [[PurePath(r.source).name, Text(r.status, style=style[r.status]), _text(r.id),
                   _text(r.section), _text(r.drop), _text(r.fs_hz),
                   " ".join(c.position for c in r.channels),
                   r.error if r.status == "failed" else _notes(r.flags, r.channels)]
                  for r in results])


def recordings_table(infos: Sequence[RecordingInfo]) -> Table:
    """What ``dropkit ls`` prints: one row per recording (positions in channel order)."""
    return Table(f"{len(infos)} recordings",
                 ["id", "section", Col("drop", True), "source", Col("fs [Hz]", True),
                  Col("duration [s]", True), "positions", "flags"],
                 [[i.id, i.section, _text(i.drop), i.source, f"{i.fs_hz:g}",
                   f"{i.duration_s:.3f}", " ".join(i.positions), _notes(i.flags, i.channels)]
                  for i in infos])


@dataclass(frozen=True)
class IngestResult:
    """Outcome of ingesting one source (file or generated recording).

    On ``status == "failed"`` only ``source`` and ``error`` (and ``section`` / ``drop`` when
    known) are set. ``to_dict()`` is one object of ``dropkit ingest --json``.

    Attributes
    ----------
    source : str
        The source file (or the name given to a generated recording).
    status : {"ingested", "duplicate", "failed"}
        ``duplicate``: the same bytes are already in the store (``id`` is the stored one).
    error : str or None
        Why the source was refused (``status == "failed"``), one line.
    id, sha256 : str or None
        Recording id and SHA-256 of the source bytes.
    section, drop : str, int or None
        Test section and drop number.
    fs_hz : float or None
        Sampling rate, Hz.
    n_samples : int or None
        Samples per channel.
    t0 : datetime or None
        Start time of the record, UTC.
    salvaged : bool
        The reader recovered a damaged file (see ``warnings``).
    reader : str or None
        The reader that decoded the source.
    flags : tuple of str
        Recording flags (e.g. ``clipped``).
    channels : tuple of Channel
        The channels, samples in SI units (m/s² for acceleration).
    warnings : tuple of str
        What the reader noticed but accepted.

    Examples
    --------
    The same source bytes added twice: the second is a duplicate of the first.

    >>> import tempfile
    >>> from dropkit import Store
    >>> from dropkit.dsp import synthetic_drop
    >>> rec = synthetic_drop(section="nomat")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     store = Store(d)
    ...     res, again = [store.add(rec, section="nomat", drop=1, source_name="drop1.csv",
    ...                             source_bytes=b"drop 1") for _ in range(2)]
    ...     store.close()
    >>> res.status, again.status, again.id == res.id, res.ok
    ('ingested', 'duplicate', True, True)
    >>> d = res.to_dict()
    >>> d["fs_hz"], d["channels"][0]["unit"]
    (10000.0, 'm/s^2')
    """

    source: str
    status: Status
    error: str | None = None
    id: str | None = None
    sha256: str | None = None
    section: str | None = None
    drop: int | None = None
    fs_hz: float | None = None
    n_samples: int | None = None
    t0: datetime | None = None
    salvaged: bool = False
    reader: str | None = None
    flags: tuple[str, ...] = ()
    channels: tuple[Channel, ...] = ()
    warnings: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return self.status != "failed"

    def to_dict(self) -> dict[str, Any]:
        return jsonable(
            {
                "source": self.source,
                "status": self.status,
                "error": self.error,
                "id": self.id,
                "sha256": self.sha256,
                "section": self.section,
                "drop": self.drop,
                "fs_hz": self.fs_hz,
                "n_samples": self.n_samples,
                "t0": self.t0,
                "salvaged": self.salvaged,
                "reader": self.reader,
                "flags": list(self.flags),
                "channels": [channel_summary(c, col) for c, col in
                             zip(self.channels, column_names(self.channels), strict=True)],
                "warnings": list(self.warnings),
            }
        )


@dataclass(frozen=True)
class RecordingInfo:
    """One catalog row: what ``ls`` and ``recordings()`` return (no samples loaded).

    ``to_dict()`` is one object of ``dropkit ls --json``: the keys of
    :meth:`IngestResult.to_dict` (status ``"ingested"``) plus the provenance.

    Attributes
    ----------
    id, section, drop, source, sha256 : str, str, int or None, str, str
        Recording id, test section, drop number, source file name, SHA-256 of its bytes.
    fs_hz : float
        Sampling rate, Hz.
    n_samples : int
        Samples per channel (``duration_s = n_samples / fs_hz``, s).
    t0 : datetime or None
        Start time of the record, UTC.
    channels : tuple of Channel
        The channels (``positions`` lists their positions in order).
    flags : tuple of str
        Recording flags.
    salvaged : bool
        The reader recovered a damaged file.
    reader : str
        The reader that decoded the source.
    parquet_path, raw_path : str
        The canonical Parquet file and the raw copy, relative to the store root.
    parquet_sha256 : str
        SHA-256 of the Parquet file (re-checked by :meth:`Store.verify`).
    campaign_id, ingested_at : str or None
        Campaign of a manifest ingest; ingest time (ISO 8601, UTC).
    meta : dict
        The reader's metadata (header fields, warnings).

    Examples
    --------
    >>> import tempfile
    >>> from dropkit import Store
    >>> from dropkit.dsp import add_synthetic_drops
    >>> with tempfile.TemporaryDirectory() as d:
    ...     store = add_synthetic_drops(Store(d), {"nomat": 1.0}, drops=(1,))
    ...     (info,) = store.recordings()
    ...     store.close()
    >>> info.section, info.drop, info.fs_hz, info.positions
    ('nomat', 1, 10000.0, ('rail',))
    >>> info.parquet_path.startswith("data/campaign=default/section=nomat/")
    True
    >>> info.to_dict()["status"]
    'ingested'
    """

    id: str
    section: str
    drop: int | None
    source: str
    sha256: str
    fs_hz: float
    n_samples: int
    t0: datetime | None
    channels: tuple[Channel, ...]
    flags: tuple[str, ...]
    salvaged: bool
    reader: str
    parquet_path: str
    raw_path: str
    parquet_sha256: str
    campaign_id: str | None = None
    ingested_at: str | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return self.n_samples / self.fs_hz

    @property
    def positions(self) -> tuple[str, ...]:
        return tuple(c.position for c in self.channels)

    def as_result(self, *, source: str | None = None, status: Status = "ingested") -> IngestResult:
        return IngestResult(
            source=self.source if source is None else source,
            status=status,
            id=self.id,
            sha256=self.sha256,
            section=self.section,
            drop=self.drop,
            fs_hz=self.fs_hz,
            n_samples=self.n_samples,
            t0=self.t0,
            salvaged=self.salvaged,
            reader=self.reader,
            flags=self.flags,
            channels=self.channels,
            warnings=tuple(self.meta.get("warnings") or ()),
        )

    def tables(self) -> list[Table]:
        """What ``dropkit show`` prints: provenance and ``meta``, then the channels (sensor
        range in g for acceleration, else in the SI unit)."""
        prov = [
            ("id", self.id), ("section", self.section), ("drop", self.drop),
            ("source", self.source), ("sha256", self.sha256), ("reader", self.reader),
            ("fs", f"{self.fs_hz:g} Hz"),
            ("samples", f"{self.n_samples} ({self.duration_s:.3f} s)"),
            ("t0", self.t0.isoformat() if self.t0 else "—"),
            ("flags", ", ".join(self.flags) or "—"), ("campaign", self.campaign_id or "—"),
            ("raw", self.raw_path), ("parquet", self.parquet_path),
            ("ingested", self.ingested_at),
        ]
        prov += [(k, v) for k, v in self.meta.items()
                 if k not in {"id", "section", "drop", "source", "sha256", "reader", "campaign",
                              "header"}]
        rows = []
        for c in self.channels:
            if c.sensor_range is None:
                rng = "—"
            elif c.quantity == "acceleration":
                rng = f"{c.sensor_range / STANDARD_GRAVITY_M_S2:g} g"
            else:
                rng = f"{c.sensor_range:g} {c.unit}"
            rows.append([c.name, c.position, c.quantity, c.unit_in, rng,
                         Text(str(c.n_clipped), style="red") if c.clipped else "no",
                         ", ".join(c.flags)])
        return [Table(f"recording {self.id}", ["key", "value"],
                      [[k, "—" if v is None else str(v)] for k, v in prov]),
                Table("channels", ["name", "position", "quantity", "unit in", "range", "clipped",
                                   "flags"], rows)]

    def to_dict(self) -> dict[str, Any]:
        """The ``ls --json`` object: the ``ingest --json`` keys plus provenance."""
        return {
            **self.as_result().to_dict(),
            "parquet": self.parquet_path,
            "raw": self.raw_path,
            "campaign": self.campaign_id,
            "ingested_at": self.ingested_at,
        }


@dataclass(frozen=True)
class Problem:
    """One finding of :meth:`Store.verify`.

    Attributes
    ----------
    kind : {"mismatch", "missing", "catalog"}
        A file whose bytes do not match its catalog hash, a file that is gone, or a catalog
        that fails SQLite's integrity check.
    path : str
        The file, relative to the store root.
    detail : str
        What is wrong, one line.

    Examples
    --------
    What :meth:`Store.verify` lists for a file that is gone (the example of
    :class:`VerifyReport` damages one):

    >>> from dropkit.store import Problem
    >>> p = Problem("missing", "data/campaign=default/section=nomat/nomat-01.parquet",
    ...             "nomat-01: file is missing")
    >>> p.to_dict()["kind"], sorted(p.to_dict())
    ('missing', ['detail', 'kind', 'path'])
    """

    kind: str
    path: str
    detail: str

    def to_dict(self) -> dict[str, str]:
        return {"kind": self.kind, "path": self.path, "detail": self.detail}


@dataclass(frozen=True)
class VerifyReport:
    """Result of re-hashing every raw and Parquet file against the catalog.

    ``ok`` is False when a file is missing or its bytes do not match its hash. ``orphans`` are
    leftovers of an interrupted ingest (temp files, files without a catalog row): harmless,
    removed by ``repair=True`` (listed in ``removed``) or by the next ingest. ``repair=True``
    also rebuilds a missing or damaged Parquet file from its intact raw source (``rebuilt``).
    ``orphan_check`` is False when another writer was active so orphans could not be told apart
    from its in-flight files.

    Attributes
    ----------
    n_recordings : int
        Recordings in the catalog.
    n_files_checked : int
        Raw and Parquet files re-hashed.
    problems : tuple of Problem
        Missing or damaged files (left after a repair).
    orphans : tuple of str
        Leftovers of interrupted ingests, relative to the store root.
    removed : tuple of str
        Orphans removed by ``repair=True``.
    orphan_check : bool
        Whether orphans were looked for (no other writer active).
    rebuilt : tuple of str
        Parquet files rebuilt from the raw zone by ``repair=True``.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from dropkit import Store
    >>> from dropkit.dsp import add_synthetic_drops
    >>> with tempfile.TemporaryDirectory() as d:
    ...     store = add_synthetic_drops(Store(d), {"nomat": 1.0}, drops=(1, 2))
    ...     clean = store.verify()
    ...     first, second = (Path(d) / i.parquet_path for i in store.recordings())
    ...     _ = first.write_bytes(b"damaged")
    ...     second.unlink()
    ...     damaged = store.verify()
    ...     store.close()
    >>> clean.ok, clean.n_recordings, clean.n_files_checked, str(clean.lines()[-1])
    (True, 2, 4, 'ok')
    >>> damaged.ok, sorted(p.kind for p in damaged.problems), str(damaged.lines()[-1])
    (False, ['mismatch', 'missing'], 'store damaged')
    """

    n_recordings: int
    n_files_checked: int
    problems: tuple[Problem, ...]
    orphans: tuple[str, ...]
    removed: tuple[str, ...]
    orphan_check: bool = True
    rebuilt: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return not self.problems

    def lines(self) -> list[str | Text]:
        """What ``dropkit verify`` prints, ending with "ok" or "store damaged"."""
        out: list[str | Text] = [f"{self.n_recordings} recordings, {self.n_files_checked} files "
                                 "re-hashed", *(f"{p.kind} {p.path}: {p.detail}"
                                                for p in self.problems)]
        if self.rebuilt:
            out.append(f"rebuilt from the raw zone: {', '.join(self.rebuilt)}")
        if self.removed:
            out.append(f"removed {len(self.removed)} orphan(s): {', '.join(self.removed)}")
        elif self.orphans:
            out.append(f"{len(self.orphans)} orphan(s) of interrupted ingests (remove with "
                       f"--repair): {', '.join(self.orphans)}")
        if not self.orphan_check:
            out.append("another ingest is running: orphans not checked")
        out.append(Text("ok", style="green") if self.ok else Text("store damaged",
                                                                   style="bold red"))
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "n_recordings": self.n_recordings,
            "n_files_checked": self.n_files_checked,
            "problems": [p.to_dict() for p in self.problems],
            "orphans": list(self.orphans),
            "removed": list(self.removed),
            "orphan_check": self.orphan_check,
            "rebuilt": list(self.rebuilt),
        }
