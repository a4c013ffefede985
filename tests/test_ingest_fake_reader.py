"""A tiny reader plugin used by the ingest tests (no tests here) while exercising the real
``dropkit.io.read`` dispatch: the tests make its ``READER`` the only one of
``dropkit.io.readers()`` with monkeypatch.

Format (made up for the tests)::

    FAKEREC
    fs_hz=10000
    names=rail,sleeper,ballast
    units=g
    0.1,0.2,0.3
    …
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from dropkit.errors import ReaderError
from dropkit.io import ReaderSpec
from dropkit.io.naming import infer_position
from dropkit.recording import Channel, Recording
from dropkit.units import to_si

MAGIC = b"FAKEREC\n"


def sniff(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            return f.read(len(MAGIC)) == MAGIC
    except OSError:
        return False


def read(path: Path, *, fs_hz: float | None = None, units: str | None = None,
         channel_map: dict[str, str] | None = None, **_: Any) -> Recording:
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    head = dict(line.split("=", 1) for line in lines[1:4])
    names = head["names"].split(",")
    unit = head.get("units") or units or "m/s^2"
    factor, _si = to_si(unit)
    rows = []
    for i, line in enumerate(lines[4:], start=5):
        try:
            rows.append([float(t) for t in line.split(",")])
        except ValueError:
            raise ReaderError(path, f"non-numeric value in {line[:30]!r}", line=i) from None
    if not rows:
        raise ReaderError(path, "header only, no samples")
    cmap = channel_map or {}
    chans = tuple(
        Channel(n, position=cmap.get(n, infer_position(n)), unit_in=unit) for n in names
    )
    data = np.asarray(rows, dtype=np.float64).T * factor
    return Recording(np.ascontiguousarray(data), float(head.get("fs_hz") or fs_hz), chans)


READER = ReaderSpec("fake", sniff, read)


def write(path: Path, data: np.ndarray, *, names: list[str], fs_hz: float = 10_000.0,
          units: str = "m/s^2") -> Path:
    body = "\n".join(",".join(repr(float(v)) for v in row) for row in np.asarray(data).T)
    Path(path).write_text(
        f"FAKEREC\nfs_hz={fs_hz:g}\nnames={','.join(names)}\nunits={units}\n{body}\n",
        encoding="utf-8",
    )
    return Path(path)
