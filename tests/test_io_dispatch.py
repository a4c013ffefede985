"""``dropkit.io.read``: sniffing order, and which error a user sees for a file nobody recognises."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import dropkit
from dropkit.errors import ReaderError


def test_unrecognised_content_gets_the_error_of_the_reader_its_suffix_names(tmp_path: Path) -> None:
    """A zero-length ``.mcap`` says it is empty (the MCAP reader's message), not just 'unknown'."""
    empty = tmp_path / "drop1.mcap"
    empty.write_bytes(b"")
    with pytest.raises(ReaderError, match=r"drop1\.mcap.*empty"):
        dropkit.read(empty)


def test_unknown_suffix_and_content_lists_every_format(tmp_path: Path) -> None:
    junk = tmp_path / "junk.bin"
    junk.write_bytes(np.random.default_rng(1).bytes(4096))
    with pytest.raises(ReaderError, match="supported formats: mcap, lvm, csv"):
        dropkit.read(junk)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ReaderError, match="no such file"):
        dropkit.read(tmp_path / "nope.csv")


def test_csv_saved_as_mcap_is_refused(tmp_path: Path) -> None:
    """Bad input: 'an MCAP that is really a CSV' — the name promises a binary log."""
    fake = tmp_path / "drop3.mcap"
    fake.write_text("time,rail\n0.0,1.0\n0.0001,2.0\n0.0002,3.0\n")
    with pytest.raises(ReaderError, match=r"drop3\.mcap: named \.mcap but the content is csv"):
        dropkit.read(fake)
    assert dropkit.read(fake, format="csv").n_samples == 3  # forced on purpose: read as CSV


def test_plain_import_reaches_the_subpackages() -> None:
    """Notebook use: ``import dropkit`` then ``dropkit.dsp…`` / ``dropkit.sim…``."""
    assert callable(dropkit.dsp.insertion_loss) and callable(dropkit.sim.simulate_drop)


@pytest.mark.parametrize("kind", ["fifo", "directory", "device"])
def test_not_a_regular_file_is_named_as_such(tmp_path: Path, kind: str) -> None:
    """A FIFO (which a reader would block on), a folder and a character device are refused
    before anything opens them, saying what they are (not "no such file")."""
    import os

    if kind == "fifo":
        path = tmp_path / "drop1.csv"
        os.mkfifo(path)
        what = "FIFO"
    elif kind == "directory":
        path = tmp_path / "drop1.csv"
        path.mkdir()
        what = "directory"
    else:
        path = Path("/dev/null")
        what = "character device"
    with pytest.raises(ReaderError, match=f"not a regular file \\(a {what}") as info:
        dropkit.read(path)
    assert str(path) in str(info.value)


def test_readers_are_discovered_and_sniffed_most_specific_first() -> None:
    """The table is what the reader modules declare, in priority order: MCAP (magic bytes),
    LVM (a header tag), then delimited text, which would claim the others' text."""
    from dropkit import io

    specs = io.readers()
    assert [s.format for s in specs] == ["mcap", "lvm", "csv"] == list(io.formats())
    assert [s.priority for s in specs] == sorted(s.priority for s in specs)
    assert [s.format for s in specs if s.container] == ["mcap"]
    assert io.reader("lvm").read.__module__ == "dropkit.io.lvm"
    # encoding is declared once (dropkit.io._text) and shared by both text readers
    assert [o.name for o in io.options()].count("encoding") == 1
    assert io.reader("csv").options[0] is io.reader("lvm").options[0]


@pytest.mark.parametrize(("declaration", "message"), [
    ("READER = 3", r"'toy_bad'.*: READER must be a dropkit\.io\.ReaderSpec, not int"),
    ("READER = ReaderSpec('csv', lambda p: False, lambda p, **h: None)",
     r"'toy_bad'.*: READER\.format 'csv' is taken by module 'dropkit\.io\.csv'"),
    ("READER = ReaderSpec('toy', lambda p: False, lambda p, **h: None, "
     "options=(ReaderOption('fs_hz', 'other'),))",
     r"reader 'toy' declares option 'fs_hz', which dropkit\.io declares differently"),
])
def test_a_wrong_reader_declaration_is_an_error_naming_it(tmp_path: Path, monkeypatch,
                                                          declaration: str, message: str) -> None:
    import sys

    from dropkit import io
    from dropkit.plugins import PLUGINS_ENV, PluginError, _discover

    (tmp_path / "toy_bad.py").write_text(
        f"from dropkit.io import ReaderOption, ReaderSpec\n{declaration}\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv(PLUGINS_ENV, "toy_bad")
    _discover.cache_clear()
    try:
        with pytest.raises(PluginError, match=message):
            io.readers()
    finally:
        sys.modules.pop("toy_bad", None)
        _discover.cache_clear()
        io._readers.cache_clear()
