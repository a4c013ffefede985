"""The committed MCAP files in tests/data/mcap (made by tests/data/mcap/make_files.py, whose
functions regenerate the samples that were written — the expected values below)."""

from __future__ import annotations

import importlib.util
import warnings

import numpy as np
import pytest

from dropkit.errors import ReaderError
from dropkit.io import mcap as reader


@pytest.fixture(scope="module")
def mcap_dir(data_dir):
    return data_dir / "mcap"


@pytest.fixture(scope="module")
def maker(mcap_dir):
    spec = importlib.util.spec_from_file_location("make_mcap_files", mcap_dir / "make_files.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_ros2_imu_file(mcap_dir, maker):
    """z in stamp order (log_time deliberately out of order), fs from integer-ns stamps 1 ms
    apart = 1000 Hz, t0 = first stamp, gravity kept (mean = 9.80665 + mean of the tone+noise)."""
    rec = reader.read(mcap_dir / "imu_ros2.mcap")
    z = maker.imu_z()
    np.testing.assert_array_equal(rec.data[0], z)
    assert rec.fs_hz == pytest.approx(maker.IMU_FS, rel=1e-12)
    assert rec.meta["t0_ns"] == maker.T0_NS
    assert rec.channels[0].position == "rail" and rec.channels[0].unit_in == "m/s^2"
    assert rec.meta["unit_source"]["/imu/rail"] == "sensor_msgs/Imu definition"
    assert rec.flags == ()


def test_batched_cut_file_salvaged(mcap_dir, maker):
    with pytest.warns(reader.McapSalvageWarning, match="salvaged"):
        rec = reader.read(mcap_dir / "batched_cut.mcap")
    assert "salvaged" in rec.flags
    full = maker.batched()
    k = rec.n_samples
    # a whole number of blocks survives; 60 % of the file keeps roughly half the samples
    assert k % maker.BATCH_BLOCK == 0 and 0.3 * maker.BATCH_N < k < 0.7 * maker.BATCH_N
    np.testing.assert_array_equal(rec.data, full[:, :k])
    s = rec.meta["salvage"]
    assert s["lost_bytes"] > 0 and "CHUNK" in s["reason"]
    with pytest.raises(ReaderError, match="strict"):
        reader.read(mcap_dir / "batched_cut.mcap", strict=True)


@pytest.mark.parametrize(("name", "match"), [
    ("empty.mcap", "empty file"),
    ("csv_renamed.mcap", "text"),
    ("random.mcap", "not an MCAP"),
])
def test_bad_files(mcap_dir, name, match):
    assert reader.sniff(mcap_dir / name) is False
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ReaderError, match=match):
            reader.read(mcap_dir / name)


def test_through_the_reader_table(mcap_dir):
    """dropkit.io.read sniffs the MCAP magic and names the reader in meta; a ``.mcap`` that no
    reader recognises gets the MCAP reader's own, precise error."""
    from dropkit.io import read, sniff

    rec = read(mcap_dir / "imu_ros2.mcap")
    assert rec.meta["reader"] == "mcap" and sniff(mcap_dir / "imu_ros2.mcap") == "mcap"
    assert sniff(mcap_dir / "random.mcap") is None
    with pytest.raises(ReaderError, match="no MCAP magic"):
        read(mcap_dir / "random.mcap")
    with pytest.raises(ReaderError, match="empty file"):
        read(mcap_dir / "empty.mcap")
