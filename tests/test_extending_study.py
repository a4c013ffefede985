"""Adding a study kind is one module: the drop-height series of docs/extending.md ("A study
kind"), found through ``DROPKIT_PLUGINS``, run through ``dropkit study run`` on a local cluster
of one worker, stored in the store (catalog row + Parquet) and summarised in ``--json``."""

from __future__ import annotations

import json
import os
import re
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[1]
HEIGHTS_M = (0.005, 0.01, 0.02, 0.04)
#: Hertz impact (Johnson 1985, §11.4): F ∝ h^(3/5) on a rigid track, h^(1/2) on a linear spring;
#: the tolerance covers the track's damping and the rail's mass, which neither limit holds
EXPONENT_TOL = 0.02


def toy_module() -> str:
    """The first ```python block of the docs' "A study kind" section: the docs and the test
    are the same code."""
    text = (ROOT / "docs" / "extending.md").read_text(encoding="utf-8")
    section = text.split("\n## A study kind\n", 1)[1].split("\n## ", 1)[0]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def run(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT / 'src'}",
           "DROPKIT_PLUGINS": "kinds:dropheights", "CI": "1"}
    env.pop("DROPKIT_SCHEDULER", None)
    return subprocess.run([sys.executable, "-m", "dropkit", *args], capture_output=True,
                          text=True, env=env, cwd=tmp_path, timeout=600)


def test_a_toy_study_kind_from_one_module_runs_through_the_cli(tmp_path: Path) -> None:
    (tmp_path / "dropheights.py").write_text(toy_module(), encoding="utf-8")
    kinds = run(tmp_path, "study", "kinds", "--json")
    assert kinds.returncode == 0, kinds.stderr
    assert {"montecarlo", "sweep", "dropheights"} <= set(json.loads(kinds.stdout))

    args = ["study", "run", "dropheights", "--store", "s", "--workers", "1", "--json",
            *(a for h in HEIGHTS_M for a in ("--opt", f"heights_m={h}"))]
    first = run(tmp_path, *args)
    assert first.returncode == 0, first.stderr
    d = json.loads(first.stdout)
    assert d["kind"] == "dropheights" and d["n"] == len(HEIGHTS_M) and d["workers"] == 1
    f = np.array([p["peak_force_n"] for p in d["points"]])
    rigid = np.array([p["rigid_peak_force_n"] for p in d["points"]])
    assert [p["height_m"] for p in d["points"]] == list(HEIGHTS_M)
    assert 0.5 - EXPONENT_TOL <= d["exponent"] <= 0.6 + EXPONENT_TOL, d["exponent"]
    assert np.all(np.diff(f) > 0) and np.all(f < rigid)  # compliance only softens the impact

    # the store: one catalog row of the kind and its Parquet file, whose columns give the same
    # exponent as the summary
    con = sqlite3.connect(tmp_path / "s" / "catalog.sqlite")
    rows = con.execute("SELECT id, kind, n, parquet_path FROM studies").fetchall()
    con.close()
    assert rows == [(d["study_id"], "dropheights", len(HEIGHTS_M),
                     f"studies/{d['study_id']}.parquet")]
    t = pq.read_table(tmp_path / "s" / rows[0][3]).to_pydict()
    assert t["sample"] == list(range(len(HEIGHTS_M)))
    slope = np.polyfit(np.log(t["height_m"]), np.log(t["peak_force_n"]), 1)[0]
    assert abs(slope - d["exponent"]) < 1e-12

    again = run(tmp_path, *args)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["exponent"] == d["exponent"]
    text = run(tmp_path, *[a for a in args if a != "--json"])
    assert "already stored" in text.stdout and "0.005" in text.stdout, text.stdout


def test_a_bad_setting_of_a_toy_kind_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "dropheights.py").write_text(toy_module(), encoding="utf-8")
    for opts, message in ((["--opt", "heights_m=0.01"], "heights_m [0.01]: need two or more"),
                          (["--opt", "heights_m=0.01", "--opt", "heights_m=0.02",
                            "--opt", "height=1"], "height: not a setting of a dropheights"),
                          (["--opt", "heights_m"], "--opt 'heights_m': expected NAME=VALUE")):
        r = run(tmp_path, "study", "run", "dropheights", "--store", "s", *opts)
        assert r.returncode == 1 and message in r.stderr + r.stdout, r.stderr
        assert "Traceback" not in r.stderr and (r.stderr + r.stdout).strip().count("\n") == 0
    r = run(tmp_path, "study", "run", "nosuchkind", "--store", "s")
    assert r.returncode == 1 and "kind 'nosuchkind': not a study kind" in r.stderr + r.stdout
