"""Sobol sensitivity (`dropkit sensitivity`): the index code path against the Ishigami closed
form, and on the model (2 Dask worker processes, short records) a parameter with no effect on
an output has zero indices while one that acts has not; the chart, the report section and the
one-line refusals."""

from __future__ import annotations

import json
import math
import re
from datetime import UTC, datetime
from types import SimpleNamespace

import numpy as np
import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.report.render import render_pdf
from dropkit.studies._sensitivity import SensitivitySpec, parse_factor, sobol_indices
from dropkit.studies.spec import SimSettings
from test_report_support import figures, pdf_pages, template_data

distributed = pytest.importorskip("distributed")

SIM = SimSettings(duration_s=0.3, window_length_s=0.2)
#: pad stiffness acts on both sections; the mat only on the treated one (the reference
#: section has no mat): its indices on the reference levels are exactly 0
SPEC = SensitivitySpec(factors=(parse_factor("pad.stiffness_n_m=6e7:2e8"),
                                parse_factor("mat.bedding_modulus_n_m3=1e7:1.5e8")),
                       base_n=2, seed=2, sim=SIM)


def test_sobol_indices_of_the_ishigami_function():
    """Ishigami (a = 7, b = 0.1) on [−π, π]³: S1 = (0.3139, 0.4424, 0), ST = (0.5576, 0.4424,
    0.2437) in closed form (Ishigami & Homma 1990; Saltelli et al. 2008, §4.6). N = 4096 base
    samples (20 480 evaluations): the bootstrap 95 % half-widths are ≈ 0.02; tolerance 0.03,
    and each interval must hold its closed-form value within 1.5 half-widths. The vectorised
    path equals SALib's own analyze (same estimators, same resampled rows)."""
    from SALib.analyze import sobol as salib
    from SALib.sample import sobol
    from SALib.test_functions import Ishigami

    problem = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-math.pi, math.pi]] * 3}
    x = sobol.sample(problem, 4096, calc_second_order=False, seed=3)
    y = Ishigami.evaluate(x)
    [s] = sobol_indices(problem, y, seed=3)
    a, b = 7.0, 0.1
    v = a ** 2 / 8 + b * math.pi ** 4 / 5 + b ** 2 * math.pi ** 8 / 18 + 0.5
    v1 = 0.5 * (1 + b * math.pi ** 4 / 5) ** 2
    v2 = a ** 2 / 8
    v13 = b ** 2 * math.pi ** 8 * (1 / 18 - 1 / 50)
    s1 = np.array([v1 / v, v2 / v, 0.0])
    st = np.array([(v1 + v13) / v, v2 / v, v13 / v])
    np.testing.assert_allclose(s1, [0.3139, 0.4424, 0.0], atol=1e-4)
    np.testing.assert_allclose(s["S1"], s1, atol=0.03)
    np.testing.assert_allclose(s["ST"], st, atol=0.03)
    assert np.all(np.abs(s["S1"] - s1) <= 1.5 * s["S1_conf"] + 1e-3)
    # SALib's own analyze gives the same indices and intervals (same estimators, resamples)
    ref = salib.analyze(problem, y, calc_second_order=False, seed=3)
    for k in ("S1", "ST", "S1_conf", "ST_conf"):
        np.testing.assert_allclose(s[k], ref[k], rtol=1e-9, atol=1e-12)
    two = sobol_indices(problem, np.column_stack([np.ones(len(x)), y]), seed=3)
    assert two[0] is None and np.array_equal(two[1]["ST"], s["ST"])  # a constant output


def test_bad_ranges_are_refused_in_one_line(tmp_path):
    """A reversed range, one parameter, an unknown key and a key without a default range are
    one line each; nothing is stored."""
    store = tmp_path / "s"
    for args, pattern in [
        (["--param", "pad.stiffness_n_m=2e8:6e7", "--param", "mat.bedding_modulus_n_m3"],
         "--param 'pad.stiffness_n_m=2e8:6e7': need LOW < HIGH"),
        (["--param", "pad.stiffness_n_m"], "need at least two parameters"),
        (["--param", "pad.stiffness_n_m", "--param", "pad.nope=1:2"], "unknown parameter"),
        (["--param", "pad.stiffness_n_m", "--param", "drop.height_m"], "no default range"),
    ]:
        r = CliRunner().invoke(app, ["sensitivity", *args, "--store", str(store), "--out",
                                     str(tmp_path / "c.svg")])
        lines = [ln for ln in r.output.splitlines() if ln.strip()]
        assert r.exit_code != 0 and len(lines) == 1 and pattern in lines[0], r.output
    assert not (store / "studies").exists() and not (tmp_path / "c.svg").exists()


@pytest.fixture(scope="module")
def study(client, tmp_path_factory):
    from dropkit.studies.kind import KINDS, run_kind

    store = tmp_path_factory.mktemp("sens")
    return run_kind(KINDS["sensitivity"], SPEC, store=store, client=client), store


def test_a_parameter_without_effect_has_zero_indices(study):
    """The mat does not exist on the reference section: its S1 and ST on every reference band
    level are 0 (the Saltelli estimators of a parameter whose rows give identical outputs;
    tolerance 1e-9). The pad acts on both sections: its total index on the reference rail
    levels is above 0.01 in every band that varies (it is the only parameter acting there, so
    its rows differ wherever the output does), and the mat acts on the treated section and the
    IL (total index above 0.1 in some band). N = 2 (8 samples): the indices are coarse, the
    zeros exact."""
    res, _ = study
    assert res.run.computed == SPEC.n == 8 and res.run.workers == 2
    ref = res.indices["reference"]
    for p, d in ref.items():
        st = [x for x in d["mat.bedding_modulus_n_m3"]["ST"] if x is not None]
        s1 = [x for x in d["mat.bedding_modulus_n_m3"]["S1"] if x is not None]
        assert st and np.max(np.abs(st)) < 1e-9 and np.max(np.abs(s1)) < 1e-9, p
    pad_rail = [x for x in ref["rail"]["pad.stiffness_n_m"]["ST"] if x is not None]
    assert pad_rail and min(pad_rail) > 0.01
    mat_il = [x for x in res.indices["il"]["rail"]["mat.bedding_modulus_n_m3"]["ST"]
              if x is not None]
    assert max(mat_il) > 0.1
    assert res.dominant("rail", "reference") == [
        None if x is None else "pad.stiffness_n_m"
        for x in ref["rail"]["pad.stiffness_n_m"]["ST"]]


def test_cli_json_chart_and_report_section(study, client, tmp_path):
    """`dropkit sensitivity --json` finds the stored study (same id, nothing computed) and
    writes the chart; the report section of `report --study ID` carries the chart and, per
    position, the parameter of the largest total index of the IL per band."""
    from dropkit.report.sections.sensitivity import build

    res, store = study
    out = tmp_path / "chart.svg"
    r = CliRunner().invoke(app, [
        "sensitivity", "--param", "pad.stiffness_n_m=6e7:2e8", "--param",
        "mat.bedding_modulus_n_m3=1e7:1.5e8", "--n", "2", "--seed", "2", "--duration", "0.3",
        "--length", "0.2", "--store", str(store), "--out", str(out),
        "--scheduler", client.scheduler.address, "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["study_id"] == res.run.study_id and d["n"] == 8 and d["base_n"] == 2
    assert d["indices"] == json.loads(json.dumps(res.indices))
    assert out.read_bytes().startswith(b"<?xml") and out.with_suffix(".png").is_file()
    ctx = SimpleNamespace(request=SimpleNamespace(study=res.run.study_id[:8], store=store),
                          figures={}, timings_s={})
    data = build(ctx)
    assert data["study_id"] == res.run.study_id and "sensitivity.svg" in ctx.figures
    rail = next(x for x in data["dominant"] if x["position"] == "rail")
    assert [b["key"] for b in rail["bands"]] == res.dominant("rail")
    assert build(SimpleNamespace(request=SimpleNamespace(study=None, store=store))) is None
    # the section's Typst file draws that data in the shipped template
    full = template_data()
    full["sensitivity"] = data
    pdf = tmp_path / "r.pdf"
    render_pdf(json.loads(json.dumps(data and full)), figures={**figures(), **ctx.figures},
               out=pdf, timestamp=datetime(2026, 3, 20, tzinfo=UTC))
    text = re.sub(r"\s+", " ", " ".join(pdf_pages(pdf)))
    assert "Which parameter controls which band" in text
    assert f"Sobol sensitivity study {res.run.study_id}" in text
