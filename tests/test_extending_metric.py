"""A toy metric added from a single module (the worked example of docs/extending.md, read from
the page) runs through `dropkit analyze`: its per-drop values are numpy's peak-to-peak of the
stored samples in the event window, its section value their mean."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dropkit.dsp.synthetic import synthetic_drop
from dropkit.store import Store

REPO = Path(__file__).resolve().parents[1]


def _toy_source() -> str:
    """The first Python block of the page's "A metric" section."""
    page = (REPO / "docs" / "extending.md").read_text(encoding="utf-8")
    section = page.split("\n## A metric\n", 1)[1].split("\n## ", 1)[0]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory):  # noqa: ANN201
    root = tmp_path_factory.mktemp("toy_metric")
    (root / "window_ptp.py").write_text(_toy_source(), encoding="utf-8")
    store = root / "store"
    st = Store(store)
    for d in (1, 2):
        rec = synthetic_drop(section="nomat", drop=d, seed=d)
        st.add(rec, section="nomat", drop=d, source_name=f"nomat-{d}.json",
               source_bytes=json.dumps({"drop": d}).encode())
    st.close()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), str(REPO / "src")]),
           "DROPKIT_PLUGINS": "window_ptp"}

    def _run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "dropkit", *args, "--store", str(store)],
                              capture_output=True, text=True, env=env, check=False)

    return store, _run


def test_toy_metric_values_match_numpy_on_the_stored_window(run) -> None:  # noqa: ANN001
    store, _run = run
    r = _run("analyze", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    sec = d["sections"]["nomat"]
    pre_s, length_s = sec["window"]["pre_s"], sec["window"]["length_s"]
    st = Store.existing(store)
    per_drop: dict[str, list[float]] = {}
    for rd in d["recordings"]:
        rec = st.load(rd["id"])
        fs = rec.fs_hz
        start = int(round(rd["impacts"][0]["onset_s"] * fs)) - int(round(pre_s * fs))
        stop = start + int(round(length_s * fs))
        assert 0 < start and stop <= rec.n_samples  # the window lies inside the record
        assert set(rd["window_ptp"]) == {"rail", "sleeper", "ballast"}
        for pos, value in rd["window_ptp"].items():
            expected = float(np.ptp(rec.signal(pos)[start:stop]))
            assert value == pytest.approx(expected, rel=1e-12)
            per_drop.setdefault(pos, []).append(value)
    st.close()
    for pos, values in per_drop.items():
        summary = sec["window_ptp"][pos]
        assert summary["n_drops"] == 2
        assert summary["mean"] == pytest.approx(np.mean(values), rel=1e-12)
    # the shipped metric is still there, beside the toy
    assert set(sec["peak_table"]) == {"rail", "sleeper", "ballast"}


def test_toy_metric_table_in_text_output(run) -> None:  # noqa: ANN001
    _store, _run = run
    r = _run("analyze")
    assert r.returncode == 0, r.stderr
    assert "# section nomat: peak-to-peak of the event window, m/s²" in r.stdout
    assert "# section nomat: Table 2" in r.stdout
