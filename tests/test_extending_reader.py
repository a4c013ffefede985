"""Adding a reader is one module: the TOYDAQ module of docs/extending.md ("A reader"), found
through ``DROPKIT_PLUGINS``, read through ``dropkit ingest`` with its own option ``gain`` given
as a CLI flag and as a manifest key, then analysed."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from dropkit.units import STANDARD_GRAVITY_M_S2 as G

ROOT = Path(__file__).resolve().parents[1]
FS_HZ = 10_000.0
PEAK_G = 20.0  # the rail's half-sine impact, in g (the sleeper's is a quarter of it)


def toy_module() -> str:
    """The first ```python block of the docs' "A reader" section: the docs and the test are
    the same code."""
    text = (ROOT / "docs" / "extending.md").read_text(encoding="utf-8")
    section = text.split("\n## A reader\n", 1)[1].split("\n## ", 1)[0]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def write_toy(path: Path, *, gain: float) -> Path:
    """A TOYDAQ file: 1.2 s at 10 kHz, a 2 ms half-sine impact at 0.5 s (a sample on its crest)
    on a seeded noise floor of 0.001 g, in g times ``gain``."""
    t = np.arange(int(1.2 * FS_HZ)) / FS_HZ
    pulse = np.where((t >= 0.5) & (t <= 0.502), np.sin(np.pi * (t - 0.5) / 0.002), 0.0)
    noise = np.random.default_rng(1).normal(0.0, 1e-3, t.size)
    rows = np.c_[PEAK_G * pulse + noise, PEAK_G / 4 * pulse - noise] * gain
    body = "\n".join(f"{a:.9g} {b:.9g}" for a, b in rows)
    path.write_text(f"TOYDAQ\nrate_hz: {FS_HZ:g}\nunit: g\nchannels: rail sleeper\n{body}\n",
                    encoding="utf-8")
    return path


def run(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT / 'src'}",
           "DROPKIT_PLUGINS": "toydaq"}
    return subprocess.run([sys.executable, "-m", "dropkit", *args], capture_output=True,
                          text=True, env=env, cwd=tmp_path, timeout=300)


def test_a_toy_reader_from_one_module_runs_through_the_cli(tmp_path: Path) -> None:
    (tmp_path / "toydaq.py").write_text(toy_module(), encoding="utf-8")
    help_text = run(tmp_path, "ingest", "--help")
    assert help_text.returncode == 0 and "--gain" in help_text.stdout

    write_toy(tmp_path / "drop1.toy", gain=2.0)
    write_toy(tmp_path / "drop2.toy", gain=4.0)
    (tmp_path / "campaign.toml").write_text(
        '[[recordings]]\nfile = "drop2.toy"\nsection = "viaman"\ndrop = 2\ngain = 4\n'
        'gian = "a typo of the reader\'s key"\n', encoding="utf-8")
    cli = run(tmp_path, "ingest", "drop1.toy", "--store", "S", "--section", "viacli",
              "--drop", "1", "--gain", "2", "--json", "--campaign", "toy")
    assert cli.returncode == 0, cli.stderr
    man = run(tmp_path, "ingest", "--manifest", "campaign.toml", "--store", "S", "--json")
    assert man.returncode == 1 and "did you mean 'gain'?" in man.stderr
    (tmp_path / "campaign.toml").write_text(
        '[campaign]\nid = "toy"\n[[recordings]]\nfile = "drop2.toy"\nsection = "viaman"\n'
        'drop = 2\ngain = 4\n', encoding="utf-8")
    man = run(tmp_path, "ingest", "--manifest", "campaign.toml", "--store", "S", "--json")
    assert man.returncode == 0, man.stderr
    ingested = [*json.loads(cli.stdout), *json.loads(man.stdout)]
    assert [r["reader"] for r in ingested] == ["toydaq", "toydaq"]
    assert [(c["position"], c["unit_in"]) for c in ingested[0]["channels"]] == [
        ("rail", "g"), ("sleeper", "g")]

    analysis = run(tmp_path, "analyze", "--store", "S", "--json")
    assert analysis.returncode == 0, analysis.stderr
    for rec in json.loads(analysis.stdout)["recordings"]:
        peaks = rec["impacts"][0]["abs_peaks"]
        # gain divided out, g → m/s² (9.80665): 20 g = 196.133 m/s²; noise ≤ 0.005 g
        np.testing.assert_allclose(peaks["rail"], PEAK_G * G, rtol=1e-3)
        np.testing.assert_allclose(peaks["sleeper"], PEAK_G / 4 * G, rtol=1e-3)

    bad = run(tmp_path, "ingest", "drop1.toy", "--store", "S2", "--gain", "-1")
    assert bad.returncode == 1 and "Traceback" not in bad.stderr
    assert bad.stderr.strip().endswith("--gain: expected a positive number, got -1.0")


def test_a_broken_reader_plugin_fails_ingest_in_one_line(tmp_path: Path) -> None:
    """A plugin module that cannot be imported: ``ingest`` names it (no traceback)."""
    (tmp_path / "toydaq.py").write_text("raise RuntimeError('half written')\n", encoding="utf-8")
    (tmp_path / "a.csv").write_text("time,rail\n0,1\n0.0001,2\n0.0002,3\n", encoding="utf-8")
    res = run(tmp_path, "ingest", "a.csv", "--store", "S")
    assert res.returncode == 1 and "Traceback" not in res.stderr
    assert res.stderr.strip() == ("error: cannot import plugin module 'toydaq' ($DROPKIT_PLUGINS): "
                                  "RuntimeError: half written")
