"""The text readers' shared hints (:class:`dropkit.io._text.TextHints`), declared once by
:func:`dropkit.io._text.text_reader`: each reader is called with them as keywords, shows them in
its signature beside its own options, and refuses an empty or unreadable file in one line."""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest

from dropkit.errors import ReaderError
from dropkit.io import csv, lvm
from dropkit.io._text import TextHints

HINTS = [f.name for f in dataclasses.fields(TextHints)]


@pytest.mark.parametrize(("reader", "own"), [(csv.read, ["delimiter", "decimal", "time_column"]),
                                             (lvm.read, ["segment"])])
def test_signature_lists_the_shared_hints_then_the_readers_own(reader, own) -> None:
    params = inspect.signature(reader).parameters
    assert list(params) == ["path", *HINTS, *own, "_ignored"]
    assert all(params[n].kind is inspect.Parameter.KEYWORD_ONLY for n in [*HINTS, *own])
    assert params["strict"].default is False and params["fs_hz"].default is None


def test_hints_reach_the_reader(tmp_path) -> None:
    """fs_hz, units, channel_map, sensor_range_g and channels given as keywords act: 2 g at
    1 kHz is 2·9.80665 m/s²; a hint another reader takes (``segment``) is ignored."""
    path = tmp_path / "d.csv"
    path.write_text("a;b\n1;2\n2;2\n3;2\n", encoding="utf-8")
    rec = csv.read(path, fs_hz=1000.0, units="g", channel_map={"b": "rail"},
                   sensor_range_g={"b": 50.0}, channels="b", delimiter=";",
                   time_column=False, segment=3)
    assert rec.fs_hz == 1000.0 and [c.position for c in rec.channels] == ["rail"]
    np.testing.assert_allclose(rec.data[0], 2 * 9.80665, rtol=1e-12)
    assert rec.channels[0].sensor_range == pytest.approx(50 * 9.80665, rel=1e-12)


@pytest.mark.parametrize("reader", [csv.read, lvm.read])
def test_empty_and_missing_files_are_one_line_errors(reader, tmp_path) -> None:
    empty = tmp_path / "empty.lvm"
    empty.write_bytes(b"")
    with pytest.raises(ReaderError, match="empty file"):
        reader(empty)
    with pytest.raises(ReaderError, match="cannot read"):
        reader(tmp_path / "missing.lvm")
