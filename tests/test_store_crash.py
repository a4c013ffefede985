"""Crash safety: a writer SIGKILLed at any point leaves a consistent store; orphans are cleaned.

Two kinds of kill: at named failpoints inside the publish sequence (deterministic, every step
between "temp files written" and "committed"), and at arbitrary instants of a writer that adds
recordings in a loop (SIGKILL from outside after a random delay).
"""

from __future__ import annotations

import random
import signal
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

from dropkit.store import Store
from dropkit.store._store import FAILPOINT_ENV
from test_store_util import make_recording, spawn_writer

#: failpoint → (recordings committed, orphan kinds left behind)
CASES = {
    "parquet-written": (0, {"tmp"}),
    "raw-published": (0, {"tmp", "raw"}),
    "parquet-published": (0, {"raw", "data"}),
    "before-commit": (0, {"raw", "data"}),
    "after-commit": (1, set()),
}


def _kinds(paths):
    return {p.split("/")[0] for p in paths}


@pytest.mark.parametrize("failpoint", list(CASES))
def test_kill_at_failpoint_then_verify(tmp_path, failpoint):
    root = tmp_path / "store"
    store = Store(root)
    store.add(make_recording(100), section="sec0", drop=100, source_name="pre",
              source_bytes=b"pre")
    proc = spawn_writer(root, [7], env={FAILPOINT_ENV: failpoint})
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL, err

    n_expected, orphan_kinds = CASES[failpoint]
    report = Store(root).verify()
    assert report.ok, report.problems
    assert report.n_recordings == 1 + n_expected
    assert _kinds(report.orphans) == orphan_kinds
    # every catalog row has its complete files
    for info in store.recordings():
        np.testing.assert_array_equal(store.load(info.id).data, make_recording(info.drop).data)

    if failpoint == "before-commit":  # verify --repair removes the orphans …
        repaired = Store(root).verify(repair=True)
        assert repaired.ok and set(repaired.removed) == set(report.orphans)
        assert Store(root).verify().orphans == ()
    # … and so does the next run, which also ingests the interrupted recording
    again = Store(root).add(make_recording(7), section="sec1", drop=7, source_name="seed7",
                            source_bytes=b"seed=7")
    assert again.status == ("duplicate" if n_expected else "ingested")
    final = Store(root).verify()
    assert final.ok and final.orphans == () and final.n_recordings == 2


def test_kill_at_random_instants(tmp_path):
    """SIGKILL a looping writer twice at random instants *after* it has committed a random
    number of recordings (read from its output), so the kill always lands mid-work: every
    recording reported committed survives, and the store stays consistent."""
    root = tmp_path / "store"
    Store(root)
    rnd = random.Random(20261213)
    seeds = list(range(1000, 1400))
    committed: set[str] = set()
    for _ in range(2):
        proc = spawn_writer(root, seeds)
        assert proc.stdout.readline().strip() == "ready"
        # the second writer first meets the first one's recordings as duplicates
        for _ in range(len(committed) + rnd.randint(3, 8)):
            status, rid = proc.stdout.readline().split()
            assert status in ("ingested", "duplicate")
            committed.add(rid)
        time.sleep(rnd.uniform(0.0, 0.05))  # then anywhere inside the next publish sequence
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=60)
        assert proc.returncode == -signal.SIGKILL  # killed, not finished
        store = Store.__new__(Store)  # open without the cleanup an ingest would do
        Store.__init__(store, root)
        report = store.verify()
        assert report.ok, report.problems
        assert committed <= {info.id for info in store.recordings()}
        # no half file is visible: every Parquet file under data/ (orphans too) is complete
        for path in (root / "data").glob("*/*.parquet"):
            assert pq.read_metadata(path).num_rows == 2_000
        for info in store.recordings():
            np.testing.assert_array_equal(
                store.load(info.id).data, make_recording(info.drop).data
            )
    n = Store(root).verify(repair=True).n_recordings
    assert n >= len(committed) >= 6
    final = Store(root).verify()
    assert final.ok and final.orphans == () and final.n_recordings == n
