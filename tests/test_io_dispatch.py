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
