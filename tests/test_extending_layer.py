"""A layer added as one module (the worked example of docs/extending.md, "A layer"), found by
``DROPKIT_PLUGINS`` and run through the CLI: its parameter section, ``--set`` keys, ranges,
assembly and calibration stage come from the module alone."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
#: the toy in series with the subgrade, without damping in either (springs in series)
K_SUBGRADE, K_TOY = 7.75e7, 1.0e8
K_SERIES = K_SUBGRADE * K_TOY / (K_SUBGRADE + K_TOY)
TOY_STACK = "stack.layers=pad,sleeper,ballast,toy,subgrade"
UNDAMPED = ["--set", "subgrade.damping_n_s_m=0", "--set", f"subgrade.stiffness_n_m={K_SUBGRADE}"]


def toy_source() -> str:
    """The module block (```py) of the docs' "A layer" section (docs and test cannot drift)."""
    text = (ROOT / "docs" / "extending.md").read_text(encoding="utf-8")
    section = text.split("\n## A layer\n", 1)[1].split("\n## ", 1)[0]
    return re.search(r"```py\n(.*?)```", section, re.S).group(1)


@pytest.fixture
def plugin_dir(tmp_path: Path) -> Path:
    (tmp_path / "toy.py").write_text(toy_source(), encoding="utf-8")
    return tmp_path


def run(plugin_dir: Path, *args: str, plugins: str = "toy", code: str | None = None
        ) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": f"{plugin_dir}{os.pathsep}{ROOT / 'src'}",
           "DROPKIT_PLUGINS": plugins}
    cmd = [sys.executable, "-c", code] if code else [sys.executable, "-m", "dropkit", *args]
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600,
                          cwd=plugin_dir)


def run_json(plugin_dir: Path, *args: str) -> dict:
    proc = run(plugin_dir, *args)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_toy_in_series_gives_the_receptance_of_the_series_stiffness(plugin_dir: Path) -> None:
    """1/k = 1/k_toy + 1/k_subgrade: the two undamped springs with a 1 mg node between
    them act as one; the node's inertia, m ω² ≤ 1e-6 kg · (2π · 3 kHz)² ≈ 360 N/m against
    k ≈ 4e7 N/m, bounds the difference to ~1e-5."""
    common = ["receptance", "--json", "--n", "300", *UNDAMPED]
    toy = run_json(plugin_dir, *common, "--set", TOY_STACK, "--set", f"toy.stiffness_n_m={K_TOY}",
                   "--set", "toy.damping_n_s_m=0", "--set", "toy.interface_mass_kg=1e-6")
    series = run_json(plugin_dir, *common[:-1], f"subgrade.stiffness_n_m={K_SERIES}")
    plain = run_json(plugin_dir, *common)
    assert toy["layers"] == ["pad", "sleeper", "ballast", "toy", "subgrade"]
    h_toy, h_series, h_plain = (np.asarray(d["magnitude_m_per_n"]) for d in (toy, series, plain))
    np.testing.assert_allclose(h_toy, h_series, rtol=1e-5)
    assert h_toy[0] > 1.05 * h_plain[0]  # the softer support: more static compliance


def test_toy_in_a_simulated_drop(plugin_dir: Path) -> None:
    """``simulate --set toy.stiffness_n_m=…``: the drop on the toy-in-series track matches the
    drop on the track with the series subgrade stiffness (a 1 kg interface node against a
    ballast mass of ~500 kg: within 0.5 %), and differs from the plain track."""
    common = ["simulate", "--json", "--no-store", *UNDAMPED]
    toy = run_json(plugin_dir, *common, "--set", TOY_STACK, "--set", f"toy.stiffness_n_m={K_TOY}",
                   "--set", "toy.damping_n_s_m=0")
    series = run_json(plugin_dir, *common[:-1], f"subgrade.stiffness_n_m={K_SERIES}")
    plain = run_json(plugin_dir, *common)
    assert toy["section"] == "sim-nomat-toy"
    for key in ("peak_base_force_n", "first_bounce_mm", "peak_ballast_m_s2"):
        assert toy[key] == pytest.approx(series[key], rel=0.005), key
    assert abs(toy["peak_base_force_n"] / plain["peak_base_force_n"] - 1) > 0.05


def test_toy_section_in_a_parameter_file_and_its_ranges(plugin_dir: Path) -> None:
    (plugin_dir / "toy.toml").write_text(textwrap.dedent(f"""\
        extends = "default"
        [stack]
        layers = ["pad", "sleeper", "ballast", "toy", "subgrade"]
        [toy]
        stiffness_n_m = {K_TOY}
        """), encoding="utf-8")
    rec = run_json(plugin_dir, "receptance", "--json", "--n", "20", "--params", "toy.toml")
    assert rec["layers"][3] == "toy"
    bad = run(plugin_dir, "simulate", "--no-store", "--set", "toy.stiffness_n_m=-1")
    assert bad.returncode != 0 and "Traceback" not in bad.stderr
    assert "toy.stiffness_n_m: must be in [0.001, 1e+18] N/m, got -1.0" in bad.stderr


def test_toy_keys_in_the_calibration_stage_they_declare(plugin_dir: Path) -> None:
    code = textwrap.dedent("""\
        import json
        from pathlib import Path
        from dropkit.studies._calibrate import CalibrationSpec, build_parameters
        Path("toy.toml").write_text('extends = "default"\\n[stack]\\n'
                                    'layers = ["pad", "sleeper", "ballast", "toy", "subgrade"]\\n')
        s1, s2 = build_parameters(CalibrationSpec(params_path="toy.toml"))
        print(json.dumps([[[p.key, p.low, p.high, p.prior] for p in s] for s in (s1, s2)]))
        """)
    proc = run(plugin_dir, code=code)
    assert proc.returncode == 0, proc.stderr
    s1, s2 = json.loads(proc.stdout)
    by_key = {k: (lo, hi, prior) for k, lo, hi, prior in s1}
    assert [k for k, *_ in s1] == ["pad.stiffness_n_m", "pad.damping_n_s_m",
                                   "ballast.modulus_pa", "toy.stiffness_n_m",
                                   "toy.damping_n_s_m", "subgrade.stiffness_n_m",
                                   "subgrade.damping_n_s_m"]
    lo, hi, (median, sigma) = by_key["toy.stiffness_n_m"]
    assert (lo, hi, median) == (5e7, 1e9, 2e8)
    assert sigma == pytest.approx(np.sqrt(np.log1p(0.25 ** 2)))  # log-normal, CoV 5e7/2e8
    assert not any(k.startswith("toy.") for k, *_ in s2)


def test_a_calibration_key_without_a_stage_is_refused_at_registration(plugin_dir: Path) -> None:
    source = toy_source().replace("stage=1, ", "")
    assert "stage=" not in source
    (plugin_dir / "toy_nostage.py").write_text(source.replace('kind="toy"', 'kind="toy2"'))
    proc = run(plugin_dir, "simulate", "--no-store", plugins="toy_nostage")
    assert proc.returncode != 0 and "Traceback" not in proc.stderr
    assert "toy_nostage" in proc.stderr and "stage" in proc.stderr
