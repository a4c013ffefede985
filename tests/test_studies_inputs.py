"""Study and calibration inputs: refused in one line with the value and the limit, mapped keys,
the quoted target, the calibrate table at a narrow terminal, the local dashboard's address."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.sim import load_params
from dropkit.studies._variability import HANGING_KEY, draw_sample, resolve
from dropkit.studies.spec import MonteCarloSpec, StudyError, parse_cov, parse_target


def _one_line_error(args, tmp_path, match):
    r = CliRunner().invoke(app, [*args, "--store", str(tmp_path / "s")])
    assert r.exit_code != 0
    assert match in r.output, r.output
    assert r.output.strip().count("\n") == 0, r.output
    assert "Traceback" not in r.output


@pytest.mark.parametrize("value", ["1e300", "1e154", "1e3"])
def test_a_cov_beyond_the_limit_is_refused_with_value_and_limit(value, tmp_path):
    """A CoV so large that σ² = ln(1 + CoV²) overflows gave NaN factors; any CoV above the
    stated limit is refused, naming the value and the limit."""
    with pytest.raises(StudyError, match=re.escape(f"={float(value):g}: ") + ".*at most 10"):
        parse_cov(f"pad.stiffness_n_m={value}")
    _one_line_error(["montecarlo", "--n", "2", "--cov", f"pad.stiffness_n_m={value}"],
                    tmp_path, "at most 10")


def test_the_largest_cov_gives_finite_mean_one_factors():
    """At the limit the factors stay finite and positive, mean one within 5 standard errors of
    the log-mean (the log-normal's log is normal: E ln f = -σ²/2, sd σ)."""
    from dropkit.studies._variability import lognormal_factors
    from dropkit.studies.spec import MAX_COV

    f = lognormal_factors(np.random.default_rng(0), MAX_COV, 200_000)
    assert np.all(np.isfinite(f)) and np.all(f > 0)
    s2 = math.log1p(MAX_COV ** 2)
    assert abs(np.log(f).mean() + s2 / 2) < 5 * math.sqrt(s2 / f.size)


def test_ballast_modulus_scales_the_ballast_stiffness_per_support():
    """The pyramid's stiffness is proportional to E_b (Zhai et al. 2004; both the isolated and
    the overlapping pyramid): a per-support CoV on ballast.modulus_pa is a factor on
    site.ballast_stiffness_factor, and each support's ballast stiffness equals the pyramid
    formula evaluated at that support's modulus."""
    from dropkit.sim._ballast import ballast_stiffness_n_m
    from dropkit.sim._track import support_properties
    from dropkit.sim.params import with_overrides

    params = load_params(None)
    assert params.ballast.stiffness_n_m is None  # the shipped set computes it (pyramid)
    spec = MonteCarloSpec(n=3, seed=5, covs=(parse_cov("ballast.modulus_pa=0.2"),))
    [v] = resolve(spec, params)
    assert v.target == HANGING_KEY and v.per_support_array
    d = draw_sample(spec, params, 1)["reference"]
    f = d.factors["ballast.modulus_pa"]
    assert f.size > 3 and np.std(f) > 0
    k = support_properties(with_overrides(params, dict(d.overrides))).ballast_k_n_m
    ls = params.supports.spacing_m
    for i in range(f.size):
        b_i = dataclasses.replace(params.ballast, modulus_pa=params.ballast.modulus_pa * f[i])
        assert k[i] == pytest.approx(ballast_stiffness_n_m(b_i, spacing_m=ls), rel=1e-12)


def test_ballast_modulus_with_a_stated_stiffness_is_refused():
    """With ballast.stiffness_n_m given, the modulus does not set the stiffness: refused."""
    params = load_params(None, overrides={"ballast.stiffness_n_m": 1e8})
    with pytest.raises(StudyError, match="ballast.stiffness_n_m is given"):
        resolve(MonteCarloSpec(n=2, covs=(parse_cov("ballast.modulus_pa=0.2"),)), params)


def test_a_target_cut_by_the_shell_hints_at_quoting(tmp_path):
    """Typed unquoted, `>=10` is a redirection: the command sees `il_min:63:63`."""
    with pytest.raises(StudyError, match=r"quote the target: --target 'il_min:63:63>=10'"):
        parse_target("il_min:63:63")
    _one_line_error(["sweep", "--param", "mat.bedding_modulus_n_m3=1e7:1e8:3", "--target",
                     "il_min:63:63"], tmp_path, "quote the target")


def test_help_and_docs_quote_the_target():
    from pathlib import Path

    r = CliRunner().invoke(app, ["sweep", "--help"], env={"COLUMNS": "200"})
    assert "'il_min:63:63>=10'" in r.output
    docs = (Path(__file__).parents[1] / "docs" / "studies.md").read_text(encoding="utf-8")
    assert "--target il_min:63:63>=10" not in docs
    assert "--target 'il_min:63:63>=10'" in docs


def test_calibrate_table_keeps_keys_whole_at_110_columns():
    from rich.console import Console

    from dropkit.studies._calresult import CalibrationResult, calibration_summary
    from dropkit.studies._fit import ParameterEstimate, StageResult

    def est(key, unit, v):
        return ParameterEstimate(key, unit, v, v * 1.01, v * 0.9, v * 1.1, v * 0.81, v * 1.23,
                                 0.1, 1.2, False, False, "well determined")

    keys = [("subgrade.stiffness_n_m", "N/m", 7.75e7), ("ballast.stiffness_n_m", "N/m", 1.2e8),
            ("mat.bedding_modulus_n_m3", "N/m³", 2.2e7), ("site.subgrade_factor", "1", 1.0)]
    stage = StageResult("reference", "ref", tuple(est(*k) for k in keys), np.eye(4), 3.0, (),
                        10.0, 5.0, 40, (), {}, 12)
    table = calibration_summary(CalibrationResult((stage,), {}, {"before": {}, "after": {}},
                                                  1.0))[0]
    con = Console(width=110, record=True, color_system=None)
    con.print(table)
    text = con.export_text()
    for k, *_ in keys:
        assert k in text, text


def test_local_cluster_dashboard_listens_on_loopback(monkeypatch):
    """The dashboard dropkit prints as http://127.0.0.1:PORT must listen there only."""
    import distributed

    from dropkit.studies._engine import dask_client

    seen = {}

    class Stop(Exception):
        pass

    def fake_cluster(**kw):
        seen.update(kw)
        raise Stop

    monkeypatch.setattr(distributed, "LocalCluster", fake_cluster)
    with pytest.raises(Stop):
        with dask_client(workers=1):
            pass
    host = str(seen["dashboard_address"]).rpartition(":")[0]
    assert host == "127.0.0.1", seen
