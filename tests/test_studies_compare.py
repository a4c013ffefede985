"""Model classes compared: the evidence and the model probabilities against closed forms.

Truths: on a linear-Gaussian toy (y = A x + e, Gaussian likelihood) the evidence under a uniform
box prior is the integral of the likelihood over the box, computed here by scipy's adaptive
quadrature (``quad``, ``dblquad``), and under a normal prior truncated to the bounds the same
integral with that density; the normalised likelihood is scipy's multivariate normal density;
the prior transform is scipy's truncated normal quantile; the model probabilities of two toys
are the normalised exact evidences. The nested-sampling estimate must agree within its own
stated error (three of them).
"""

from __future__ import annotations

import doctest
import json
import math

import numpy as np
import pytest
from scipy import integrate, stats

from dropkit.dsp.iec61260 import Bands
from dropkit.errors import DropkitError
from dropkit.studies import _compare as compare
from dropkit.studies import _evidence as evidence
from dropkit.studies._calibrate import CalibrationSpec
from dropkit.studies._evidence import (
    log_evidence,
    log_likelihood,
    log_prior,
    model_probabilities,
    prior_transform,
)
from dropkit.studies._fit import FLIGHT_SIGMA_S, FitParameter
from dropkit.studies._posterior import LogPosterior, SectionEmulator
from dropkit.studies._targets import PositionTarget, SectionTargets

pytestmark = pytest.mark.numeric
#: live points of the toys' nested sampling (fewer than a calibration's: a larger stated error,
#: which the checks use)
N_LIVE = 100


def _targets(y: np.ndarray, se: float, flight_s: float | None = None) -> SectionTargets:
    n = 4
    return SectionTargets(
        section="s", bands=Bands.from_index(np.arange(-18, -18 + y.size)),
        positions={"rail": PositionTarget(level_db=np.asarray(y, dtype=float),
                                          se_db=np.full(y.size, se),
                                          per_drop_db=np.tile(y, (n, 1)))},
        flight_s=flight_s, per_drop_flight_s=(flight_s,) * n, log_peak_ratio=None,
        per_drop_log_peak_ratio=(None,) * n, drop_ids=tuple(f"d{i}" for i in range(n)))


def _toy(a: np.ndarray, y: np.ndarray, se: float, params: tuple[FitParameter, ...],
         whitening: np.ndarray | None = None) -> LogPosterior:
    """The emulator of ``y = a x`` (exactly linear), levels of standard deviation ``se``."""
    centre = np.zeros(a.shape[1])
    white = np.diag(np.full(y.size, se)) if whitening is None else whitening
    em = SectionEmulator("reference", _targets(y, se), centre, a @ centre, a, np.zeros_like(a),
                         white)
    return LogPosterior((em,), params)


def _box(n: int, lo: float = -1.0, hi: float = 1.0) -> tuple[FitParameter, ...]:
    return tuple(FitParameter(f"k{i}", 1.0, math.exp(lo), math.exp(hi)) for i in range(n))


def _data(seed: int, m: int, n: int, se: float, x_true: np.ndarray):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((m, n))
    return a, a @ x_true + se * rng.standard_normal(m)


def _log_normal(r: np.ndarray, se: float) -> float:
    """ln N(r; 0, se² I)."""
    return -0.5 * r.size * math.log(2 * math.pi * se ** 2) - 0.5 * float(r @ r) / se ** 2


def _exact_box(a, y, se, lo=-1.0, hi=1.0) -> float:
    """ln ∫ N(y; a x, se² I) dx / (hi − lo)^n over the box, by quadrature (1 or 2 keys)."""
    def like(*x):  # N(y; a x, se² I), x given last-first by dblquad
        return math.exp(_log_normal(y - a @ np.array(x[::-1]), se))

    if a.shape[1] == 1:
        z, _ = integrate.quad(lambda x: like(x), lo, hi, epsabs=0, epsrel=1e-9, limit=200)
        return math.log(z / (hi - lo))
    z, _ = integrate.dblquad(like, lo, hi, lo, hi, epsabs=0, epsrel=1e-9)
    return math.log(z / (hi - lo) ** 2)


@pytest.mark.parametrize(("n", "seed"), [(1, 0), (2, 1)])
def test_uniform_box_evidence_is_the_quadrature(n, seed):
    """ln Z of a uniform prior on the box, in 1 and 2 dimensions, within 3 stated errors."""
    se = 0.3
    a, y = _data(seed, 10, n, se, np.full(n, 0.2))
    logp = _toy(a, y, se, _box(n))
    # the closed-form posterior (well inside the box): N(x̂, se² (AᵀA)⁻¹)
    cov = se ** 2 * np.linalg.inv(a.T @ a)
    x_hat = cov @ a.T @ y / se ** 2
    draws = np.random.default_rng(9).multivariate_normal(x_hat, cov, 20000)
    ev = log_evidence(logp, start=np.zeros(n), seed=seed, n_live=N_LIVE, reference_draws=draws)
    assert ev.shift_sd_max < 0.5
    exact = _exact_box(a, y, se)
    assert 0 < ev.log_z_err < 0.3
    assert ev.log_z == pytest.approx(exact, abs=3 * ev.log_z_err), (ev, exact)
    # the Laplace check: the posterior is Gaussian and well inside the box
    assert ev.laplace_log_z == pytest.approx(exact, abs=1e-3)


def test_truncated_gaussian_prior_evidence_is_the_quadrature():
    """A log-normal prior (normal in ln θ, σ 0.3) truncated to bounds that cut it: ln Z is
    ∫ L(x) φ(x) / (Φ(b) − Φ(a)) dx."""
    se, mu, sd, lo, hi = 0.4, 0.1, 0.3, -0.2, 0.9
    a, y = _data(3, 6, 1, se, np.array([0.5]))
    p = (FitParameter("k", 1.0, math.exp(lo), math.exp(hi), prior=(math.exp(mu), sd)),)
    logp = _toy(a, y, se, p)
    ev = log_evidence(logp, start=np.zeros(1), seed=2, n_live=N_LIVE)
    prior = stats.truncnorm((lo - mu) / sd, (hi - mu) / sd, loc=mu, scale=sd)
    z, _ = integrate.quad(lambda x: math.exp(_log_normal(y - a[:, 0] * x, se))
                          * prior.pdf(x), lo, hi, epsabs=0, epsrel=1e-9)
    assert ev.log_z == pytest.approx(math.log(z), abs=3 * ev.log_z_err), (ev, math.log(z))
    # the prior density and transform are scipy's truncated normal
    for x in (-0.1, 0.3, 0.8):
        assert log_prior(p)(np.array([x])) == pytest.approx(prior.logpdf(x), rel=1e-12)
    u = np.array([0.01, 0.3, 0.5, 0.97])
    got = [prior_transform(p)(np.array([v]))[0] for v in u]
    assert got == pytest.approx(prior.ppf(u), abs=1e-12)


def test_likelihood_is_the_normalised_density():
    """``ln L`` with a full level covariance (a Cholesky whitening) and a flight time is scipy's
    multivariate normal log density (so a larger discrepancy pays in ln |Σ|)."""
    rng = np.random.default_rng(5)
    m = 7
    f = np.arange(m)
    cov = 0.5 ** 2 * np.exp(-np.abs(f[:, None] - f[None, :]) / 2.0) + 0.1 ** 2 * np.eye(m)
    chol = np.linalg.cholesky(cov)
    y = rng.standard_normal(m)
    a = rng.standard_normal((m, 1))
    flight = 0.05
    em = SectionEmulator("reference", _targets(y, 0.1, flight_s=flight), np.zeros(1),
                         np.concatenate([np.zeros(m), [flight + 4e-4]]),
                         np.vstack([a, [[1e-3]]]), np.zeros((m + 1, 1)), chol)
    logp = LogPosterior((em,), _box(1))
    for x in (-0.3, 0.0, 0.4):
        want = (stats.multivariate_normal.logpdf(y, a[:, 0] * x, cov)
                + stats.norm.logpdf(flight, flight + 4e-4 + 1e-3 * x, FLIGHT_SIGMA_S))
        assert log_likelihood(logp)(np.array([[x]]))[0] == pytest.approx(want, rel=1e-10)


def test_model_probabilities_of_two_toys():
    """Two model classes of the same data (the sensitivity of one band set doubled): the
    probabilities are the normalised exact evidences within the samplers' errors; the better
    one is favoured; one candidate against itself is not distinguishable."""
    se = 0.3
    a, y = _data(7, 10, 1, se, np.array([0.3]))
    exact, rows = [], []
    for name, aa in (("right", a), ("wrong", a[::-1] + 1.0)):
        logp = _toy(aa, y, se, _box(1))
        ev = log_evidence(logp, start=np.zeros(1), seed=4, n_live=N_LIVE)
        exact.append(_exact_box(aa, y, se))
        rows.append({"name": name, "log_z": ev.log_z, "log_z_err": ev.log_z_err,
                     "log_likelihood_error": 0.0})
    truth = np.exp(np.array(exact) - np.logaddexp(*exact))
    ranked = compare.rank(rows)
    p = np.array([r["probability"] for r in ranked])
    # dP/dΔlnZ = P(1 − P): three combined errors of the two ln Z
    tol = 3 * math.hypot(rows[0]["log_z_err"], rows[1]["log_z_err"]) * truth[0] * truth[1]
    assert p == pytest.approx(truth, abs=tol + 1e-12)
    assert p.sum() == pytest.approx(1.0)
    assert exact[0] - exact[1] > 1  # far beyond the combined error (≈ 0.3) ...
    assert [r["verdict"] for r in ranked] == ["favoured", "disfavoured"]  # ... and so is rank
    same = compare.rank([rows[0] | {"name": "a"}, rows[0] | {"name": "b"}])
    assert [r["verdict"] for r in same] == ["not distinguishable from b",
                                            "not distinguishable from a"]
    assert [r["probability"] for r in same] == pytest.approx([0.5, 0.5])
    # the emulator's ln L error widens what is distinguishable
    # (2 √(0.1² + 0.1²) = 0.28 < 0.5, and 0.28 + 0.3 > 0.5)
    a_row = {"name": "a", "log_z": -3.0, "log_z_err": 0.1, "log_likelihood_error": 0.0}
    b_row = a_row | {"name": "b", "log_z": -3.5}
    assert compare.rank([a_row, b_row])[1]["verdict"] == "disfavoured"
    near = compare.rank([a_row, b_row | {"log_likelihood_error": 0.3}])
    assert [r["verdict"] for r in near] == ["not distinguishable from b",
                                            "not distinguishable from a"]
    assert model_probabilities([0.0, 0.0], [math.log(3.0), 0.0]) == pytest.approx([0.75, 0.25])
    # a best candidate whose nested and MCMC posteriors disagree ranks nothing
    bad = compare.rank([a_row | {"nested_vs_mcmc_shift_sd": 4.0}, b_row])
    assert bad[0]["verdict"].startswith("unreliable evidence")
    assert bad[1]["verdict"] == "not ranked (a's evidence is unreliable)"


def test_stage_fits_alone_are_refused(tmp_path):
    with pytest.raises(DropkitError, match="compare: model classes are compared by their "
                                           "evidence, which needs the joint posterior"):
        compare.check_candidates(CalibrationSpec(posterior=False), [], tmp_path / "p.toml")


def test_examples_run():
    for mod in (evidence, compare):
        assert doctest.testmod(mod, optionflags=doctest.ELLIPSIS).failed == 0


# -- the command line ---------------------------------------------------------------------------

def _candidate(path, text):
    path.write_text('extends = "default"\n\n' + text, encoding="utf-8")
    return str(path)


@pytest.mark.plumbing
@pytest.mark.parametrize(("case", "match"), [
    ("missing", "--compare {d}/nope.toml: no such parameter file"),
    ("bounds", "--compare {d}/s.toml: shear.damping_n_s_m has bounds 33333.3:300000 against "
     "26666.7:240000 in shipped; the evidence depends on the prior"),
    ("key", "(candidate {d}/kv.toml)"),
    ("twice", "two candidates are named 'iso'"),
])
def test_cli_bad_candidates_are_one_line_and_write_nothing(sample_store, tmp_path, case, match):
    from typer.testing import CliRunner

    from dropkit.cli import app

    d = tmp_path / "c"
    d.mkdir()
    out = tmp_path / "o" / "p.toml"
    out.parent.mkdir()
    args = {
        "missing": ["--compare", f"{d}/nope.toml"],
        # a key fitted ÷/× 3 about the set's value: the candidates' priors differ
        "bounds": ["--fit", "shear.damping_n_s_m", "--compare",
                   _candidate(d / "s.toml", "[shear]\ndamping_n_s_m = 1.0e5\n")],
        # the loss factor of the base's SLS mat is not a key of a Kelvin-Voigt candidate
        "key": ["--params", "src/dropkit/sim/data/mat_sls.toml", "--fit", "mat.loss_factor",
                "--compare", _candidate(d / "kv.toml", "")],
        "twice": ["--compare", _candidate(d / "iso.toml", ""), "--compare",
                  _candidate(tmp_path / "iso.toml", "")],
    }[case]
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    res = CliRunner().invoke(app, ["calibrate", "--store", str(sample_store), "--workers", "0",
                                   "--out", str(out), *[a.replace("src/", f"{root}/src/")
                                                        for a in args]])
    assert res.exit_code != 0
    text = " ".join(res.output.split())
    assert match.format(d=d) in text, res.output
    assert "Traceback" not in res.output and len(res.output.strip().splitlines()) == 1
    assert list(out.parent.iterdir()) == []


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_cli_compares_two_stacks(sample_store, tmp_path, monkeypatch):
    """``calibrate --compare`` on the sample campaign, the shipped stack against the isolated
    pyramid, one key: both sets written under distinct names, each with its evidence; the
    table and the ``"comparison"`` list agree; the probabilities sum to 1. (One simulated drop
    height instead of three and at most 3 solver steps a fit keep this test of the command
    short: the evidence's numbers are checked above.)"""
    from dataclasses import replace
    from functools import partial
    from pathlib import Path

    from typer.testing import CliRunner

    from dropkit.cli import app
    from dropkit.store._paramfiles import check_calibration_set
    from dropkit.studies import _calibrate as cal

    plain = cal.sim_task
    monkeypatch.setattr(cal, "sim_task", lambda *a, **k: replace(plain(*a, **k),
                                                                 heights=cal.SINGLE_DROP))
    monkeypatch.setattr(cal, "CalibrationSpec", partial(cal.CalibrationSpec, max_nfev=3))
    iso = _candidate(tmp_path / "isolated.toml", '[ballast]\npyramid = "isolated"\n')
    out = tmp_path / "p.toml"
    res = CliRunner().invoke(app, ["calibrate", "--store", str(sample_store), "--workers", "0",
                                   "--fit", "pad.stiffness_n_m", "--starts", "1", "--out",
                                   str(out), "--compare", iso, "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    rows = doc["comparison"]
    assert [r["name"] for r in rows] == ["shipped", "isolated"]
    assert sum(r["probability"] for r in rows) == pytest.approx(1.0)
    assert {r["out"] for r in rows} == {str(out), str(tmp_path / "p.isolated.toml")}
    for r in rows:
        check_calibration_set(r["out"])
        summary = json.loads(open(r["out"].replace(".toml", ".calibration.json")).read())
        assert summary["evidence"]["log_z"] == pytest.approx(r["log_z"])
        assert summary["evidence"]["verdict"] == r["verdict"]
        assert r["log_z_err"] > 0 and "plug-in" in r["discrepancy"]
        assert set(r["discrepancy_sigma_db"]) == {"nomat"}
    assert doc["out"] == str(out)
    assert doc["evidence"]["log_z"] == rows[0]["log_z"]  # the base set's own summary
    # what the command prints without --json, from the same rows
    cands = tuple(compare.Candidate(r["name"], r["params"], Path(r["out"])) for r in rows)
    table, *lines = compare.comparison_summary(compare.Comparison(
        cands, (), tuple(rows), tuple((Path(r["out"]),) for r in rows)))
    assert [row[0] for row in table.rows] == ["shipped", "isolated"]
    assert table.rows[1][3] == f"{rows[1]['log_z']:.2f} ± {rows[1]['log_z_err']:.2f}"
    assert table.rows[1][-1] == rows[1]["verdict"]
    assert "not distinguishable" in lines[-1]  # the reading line names the rule


def test_model_prior_weights_the_evidence():
    """P(M | y) = P(M) Z / Σ P(M) Z: prior probabilities 1 : 3 and evidences e⁰ : e¹ give
    1 : 3e, i.e. 0.1092 : 0.8908."""
    from dropkit.studies._compare import log_prior_odds_of, rank

    rows = rank([{"name": "a", "log_z": 0.0, "log_z_err": 0.1, "log_likelihood_error": 0},
                 {"name": "b", "log_z": 1.0, "log_z_err": 0.1, "log_likelihood_error": 0}],
                log_prior_odds_of([1.0, 3.0]))
    e3 = 3 * math.e
    assert [r["probability"] for r in rows] == pytest.approx([1 / (1 + e3), e3 / (1 + e3)])


@pytest.mark.parametrize(("extra", "match"), [
    (["--model-prior", "1"], "--model-prior: 1 values for 2 model classes"),
    (["--model-prior", "1", "--model-prior", "0"], "--model-prior 0: a prior probability"),
    (["--model-prior", "nan", "--model-prior", "1"], "--model-prior nan: a prior probability"),
])
def test_cli_model_prior_bad_input_is_one_line(sample_store, tmp_path, extra, match):
    from typer.testing import CliRunner

    from dropkit.cli import app

    iso = _candidate(tmp_path / "isolated.toml", '[ballast]\npyramid = "isolated"\n')
    out = tmp_path / "p.toml"
    res = CliRunner().invoke(app, ["calibrate", "--store", str(sample_store), "--workers", "0",
                                   "--out", str(out), "--compare", iso, *extra])
    assert res.exit_code == 1 and match in res.output and res.output.count("\n") == 1, \
        res.output
    assert not out.exists()


def test_cli_model_prior_needs_compare(sample_store, tmp_path):
    from typer.testing import CliRunner

    from dropkit.cli import app

    res = CliRunner().invoke(app, ["calibrate", "--store", str(sample_store), "--workers", "0",
                                   "--out", str(tmp_path / "p.toml"), "--model-prior", "1"])
    assert res.exit_code == 1 and "--model-prior: only with --compare" in res.output, res.output
