"""Two writers at once into the same store: nothing corrupted, nothing lost, one duplicate."""

from __future__ import annotations

import numpy as np

from dropkit.store import Store
from test_store_util import make_recording, run_together, spawn_writer


def test_two_concurrent_writers(tmp_path):
    root = tmp_path / "store"
    go = tmp_path / "go"
    a = [*range(0, 40, 2), 999]  # 999 is added by both
    b = [*range(1, 40, 2), 999]
    procs = [spawn_writer(root, seeds, go=go) for seeds in (a, b)]
    outs = run_together(procs, go)
    statuses = [line.split()[0] for out, _ in outs for line in out.splitlines()]
    assert statuses.count("ingested") == 41 and statuses.count("duplicate") == 1

    store = Store(root)
    infos = store.recordings()
    assert sorted(i.drop for i in infos) == sorted({*a, *b})
    for info in infos:
        np.testing.assert_array_equal(store.load(info.id).data, make_recording(info.drop).data)
    report = store.verify()
    assert report.ok and report.orphans == ()
