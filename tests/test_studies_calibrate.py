"""Calibration: recovery on synthetic campaigns made by the simulator, the statistics of the fit
against closed forms and scipy, and bad input.

Truths: a campaign simulated at known parameters (with drop-height scatter and white sensor
noise) must give those parameters back; the Gauss–Newton standard error of a linear model is the
textbook one (scipy.stats.linregress); 95 % intervals of a linear-Gaussian problem cover the
truth at 95 % (binomial check).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from dropkit.dsp._campaign import analyze_recordings
from dropkit.dsp._window import WindowSpec
from dropkit.errors import DropkitError
from dropkit.sim import load_params, simulate_drop
from dropkit.studies._calibrate import (
    CalibrationSpec,
    build_parameters,
    calibrate_sections,
    parse_band_range,
    parse_bounds,
    parse_prior,
    write_calibrated_params,
)
from dropkit.studies._calresult import calibration_summary
from dropkit.studies._calset import section_overrides, treated_overrides
from dropkit.studies._fit import (
    NOT_IDENTIFIABLE_SE_LOG,
    CalibrationError,
    FitParameter,
    Stage,
    fit_stage,
    gauss_newton_covariance,
    latin_hypercube_starts,
    verdict,
)
from dropkit.studies._targets import PositionTarget, SectionTargets, SimulatedTargets

#: a short analysis window keeps each simulated drop cheap (0.7 s records)
WINDOW = WindowSpec(pre_s=0.05, length_s=0.5)
BANDS_HZ = (16.0, 630.0)
#: sensor noise, m/s² rms (white), far below the drop in the fitted bands
NOISE_M_S2 = {"rail": 0.5, "sleeper": 0.02, "ballast": 0.01, "deck": 0.01}
#: the non-default truth of the synthetic campaign
TRUTH = {"pad.stiffness_n_m": 9.0e7, "subgrade.stiffness_n_m": 1.1e8,
         "mat.bedding_modulus_n_m3": 3.2e7}


def _campaign_section(overrides: dict, *, mat: bool, section: str, seed: int, n: int = 3,
                      params_path: str | None = None):
    """``n`` drops at ``overrides`` (of ``params_path``, default the shipped set): drop height
    25 ± 1 mm, white noise; analysed with WINDOW."""
    rng = np.random.default_rng(seed)
    recs = []
    for d in range(n):
        over = dict(overrides) | {"drop.height_m": 0.025 + 0.001 * rng.uniform(-1, 1)}
        sim = simulate_drop(load_params(params_path, overrides=over), mat=mat, duration_s=0.7,
                            pre_trigger_s=0.1, section=section)
        rec = sim.recording
        data = rec.data.copy()
        for i, ch in enumerate(rec.channels):
            if ch.quantity == "acceleration":
                data[i] += NOISE_M_S2[ch.position] * rng.standard_normal(data.shape[1])
        recs.append(rec.replace(data=data, meta=rec.meta | {"id": f"{section}-{d + 1}",
                                                             "drop": d + 1}))
    return analyze_recordings(recs, section=section, window=WINDOW)


@pytest.fixture(scope="module")
def synthetic():
    """Reference and treated sections simulated at :data:`TRUTH`."""
    ref = _campaign_section({k: v for k, v in TRUTH.items() if not k.startswith("mat.")},
                            mat=False, section="ref", seed=1)
    tr = _campaign_section(TRUTH, mat=True, section="tr", seed=2)
    return ref, tr


def test_recovers_known_parameters(synthetic, tmp_path):
    """A campaign of the model's own class: the discrepancy shrinks to the noise floor (≤ 0.3
    dB), the joint posterior's medians are within 5 % of the truth and its 95 % intervals hold
    it or the key is flagged as compensating for model-form error (the drops' scattered heights
    against the model's expected drop are one, of about 0.1 dB), the keys are
    identified (contraction > 0.5) and the model is adequate; the written parameter files
    reload as the calibrated set and the posterior file belongs to it."""
    import pyarrow.parquet as pq

    from dropkit.store._paramfiles import check_calibration_set, posterior_path_of

    ref, tr = synthetic
    spec = CalibrationSpec(fit=tuple(TRUTH), starts=1, bands_hz=BANDS_HZ)
    res = calibrate_sections(ref, tr, spec)
    got = res.values
    for k, v in TRUTH.items():
        assert got[k] == pytest.approx(v, rel=0.05), k
    d = res.to_dict()
    for sec in d["discrepancy"]["sections"].values():
        assert sec["sigma_db"] <= 0.3, sec
    for k, p in d["params"].items():
        assert p["low_95"] <= TRUTH[k] <= p["high_95"] or p["model_form"], (k, p)
        assert p["contraction"] > 0.5 and not p["verdict"].startswith("not identifiable"), p
    assert not d["adequacy"]["verdict"].startswith("inadequate"), d["adequacy"]
    table, *lines = calibration_summary(res)  # what `dropkit calibrate` prints: the posterior's
    row = table.rows[0]
    p = d["params"][row[1]]
    assert row[4:6] == [f"{p['value']:.4g}", f"{p['low_95']:.3g} – {p['high_95']:.3g}"]
    assert any(line.startswith("discrepancy ref: ") for line in lines)
    assert any(line.startswith("fitted drops (agreement): ") for line in lines)
    assert d["correlation"]["joint"] and np.all(np.isfinite(d["correlation"]["matrix"]))
    for s in res.stages:
        assert s.chi2_after <= s.chi2_before
    after = res.rms_db["after"]
    before = res.rms_db["before"]
    assert sum(after["ref"].values()) < sum(before["ref"].values())
    assert set(d["params"]) == set(TRUTH)
    assert d["n_evaluations"] == res.n_evaluations > 0
    from dropkit.studies._calibrate import evaluation_budget

    assert res.n_evaluations + 4 <= evaluation_budget(spec)  # the progress bar's total bounds it
    paths = write_calibrated_params(res, tmp_path / "cal.toml", params_path=None,
                                    header={"campaign": "synthetic"})
    assert paths[2] == posterior_path_of(paths[0])
    check_calibration_set(paths[0])
    draws = pq.read_table(paths[2]).to_pydict()
    assert set(draws) == {*TRUTH, "log_posterior"}
    for k in TRUTH:
        assert np.median(draws[k]) == pytest.approx(got[k], rel=1e-9)
    paths = paths[:2]
    p_ref, p_tr = (load_params(p) for p in paths)
    assert p_ref.pad.stiffness_n_m == pytest.approx(got["pad.stiffness_n_m"])
    assert p_tr.mat.bedding_modulus_n_m3 == pytest.approx(got["mat.bedding_modulus_n_m3"])
    assert (tmp_path / "cal.toml").read_text().startswith("# dropkit calibrated")
    from dropkit.report._calibration import calibration_section

    sec = calibration_section(paths[0])  # what `dropkit report --params` shows
    assert {p["key"] for p in sec["params"]} == set(TRUTH)
    assert sec["treated_file"] == str(paths[1]) and sec["rms_db"]


def test_shipped_campaign_returns_shipped(synthetic):
    """A campaign made at the shipped parameters returns them (within 2 %), from a start 30 %
    off."""
    shipped = load_params()
    ref = _campaign_section({}, mat=False, section="ref0", seed=5)
    k0 = shipped.subgrade.stiffness_n_m
    spec = CalibrationSpec(fit=("subgrade.stiffness_n_m",), starts=1, bands_hz=BANDS_HZ,
                           initial={"subgrade.stiffness_n_m": 1.3 * k0}, posterior=False)
    res = calibrate_sections(ref, synthetic[1], spec)
    assert res.values["subgrade.stiffness_n_m"] == pytest.approx(k0, rel=0.02)


def test_weakly_determined_parameter_is_flagged(synthetic):
    """Shear damping barely changes a drop's band levels: fitted alone it is flagged (weak or
    not identifiable), its 95 % interval wider than ÷/× 1.3."""
    ref, tr = synthetic
    spec = CalibrationSpec(fit=("shear.damping_n_s_m",), fixed={
        k: v for k, v in TRUTH.items() if not k.startswith("mat.")}, starts=1,
        bands_hz=BANDS_HZ, posterior=False)
    res = calibrate_sections(ref, tr, spec)
    [e] = res.stages[0].estimates
    assert e.verdict in ("weak", "not identifiable"), e
    assert e.high_95 / e.low_95 > 1.3 ** 2, e


# -- the statistics against closed forms ------------------------------------------------------
def test_gauss_newton_standard_error_is_the_regression_one():
    """For a straight line the covariance gives scipy.stats.linregress' standard errors (noise
    sd 5 in units of the stated σ = 1, so the residual variance scales the covariance)."""
    rng = np.random.default_rng(0)
    x = np.linspace(0, 1, 40)
    y = 2.0 + 3.0 * x + 5.0 * rng.standard_normal(x.size)
    fit = stats.linregress(x, y)
    jac = np.column_stack([np.ones_like(x), x])
    res = y - (fit.intercept + fit.slope * x)
    cov = gauss_newton_covariance(jac, res)
    assert math.sqrt(cov[1, 1]) == pytest.approx(fit.stderr, rel=1e-10)
    assert math.sqrt(cov[0, 0]) == pytest.approx(fit.intercept_stderr, rel=1e-10)


def _linear_stage(theta_true: np.ndarray, noise: np.ndarray) -> Stage:
    """A stage whose 'simulation' is linear in ln θ: levels = A ln θ (dB), se 0, σ_m = 1 dB."""
    a = np.array([[4.0, 0.0], [1.0, 3.0], [0.5, -2.0], [2.0, 2.0], [-1.0, 1.0], [3.0, 0.5]])
    meas = a @ np.log(theta_true) + noise
    t = SectionTargets(
        section="lin", bands=None,  # type: ignore[arg-type]
        positions={"rail": PositionTarget(level_db=meas, se_db=np.zeros(meas.size),
                                          per_drop_db=np.vstack([meas, meas]))},
        flight_s=None, per_drop_flight_s=(None, None), log_peak_ratio=None,
        per_drop_log_peak_ratio=(None, None), drop_ids=("a", "b"))
    params = tuple(FitParameter(key=k, initial=1.0, low=0.1, high=10.0) for k in ("p.a", "p.b"))
    return Stage(name="lin", targets=t, parameters=params, to_overrides=dict), a


def _linear_evaluator(a: np.ndarray):
    def run(batch):
        return [SimulatedTargets(level_db={"rail": a @ np.log([o["p.a"], o["p.b"]])},
                                 flight_s=None, log_peak_ratio=None) for o in batch]
    return run


def _expected_coverage(m_minus_n: int, z: float) -> float:
    """Coverage of ``θ̂ ± z·se`` with ``se² = max(1, χ²_ν/ν)·σ²`` (independent of θ̂ in the
    linear-Gaussian model): ∫ (2Φ(z·√max(1, q/ν)) − 1) f_χ²ν(q) dq."""
    from scipy import integrate

    nu = m_minus_n
    f = lambda q: (2 * stats.norm.cdf(z * math.sqrt(max(1.0, q / nu))) - 1  # noqa: E731
                   ) * stats.chi2.pdf(q, nu)
    return integrate.quad(f, 0, nu, limit=200)[0] + integrate.quad(f, nu, np.inf, limit=200)[0]


def test_intervals_cover_at_the_nominal_rate():
    """Linear-Gaussian problem (6 residuals, 2 parameters): every fit is the least-squares one
    (numpy.linalg.lstsq), and each parameter's 95 % interval holds the truth at the rate the
    Birge floor implies (0.962 for ν = 4, integrated), within 3 binomial sd over 300 fits."""
    truth = np.array([2.0, 0.5])
    rng = np.random.default_rng(11)
    hits = np.zeros((300, 2), dtype=bool)
    for k in range(300):
        noise = rng.standard_normal(6)
        stage, a = _linear_stage(truth, noise)
        r = fit_stage(stage, _linear_evaluator(a), starts=1)
        lsq = np.linalg.lstsq(a, a @ np.log(truth) + noise, rcond=None)[0]
        assert np.log([e.value for e in r.estimates]) == pytest.approx(lsq, abs=1e-3)
        hits[k] = [e.low_95 <= t <= e.high_95 for e, t in zip(r.estimates, truth, strict=True)]
    p = _expected_coverage(4, stats.norm.ppf(0.975))
    assert p == pytest.approx(0.962, abs=0.001)
    sd = math.sqrt(p * (1 - p) / 300)
    for j in range(2):
        assert abs(hits[:, j].mean() - p) <= 3 * sd, (j, hits[:, j].mean())


def test_one_parameter_from_a_centred_start_moves():
    """A start in the middle of its log bounds must not stop the solver where it began."""
    stage, a = _linear_stage(np.array([2.0, 0.5]), np.zeros(6))
    one = Stage(name="one", targets=stage.targets, parameters=stage.parameters[:1],
                to_overrides=lambda v: {**v, "p.b": 0.5})
    r = fit_stage(one, _linear_evaluator(a), starts=1)
    assert r.estimates[0].value == pytest.approx(2.0, rel=1e-3)
    # se = 1/‖A[:, 0]‖ = 1/√31.25 = 0.179 in ln θ (exact data: the floor s² = 1)
    assert r.estimates[0].se_log == pytest.approx(1 / math.sqrt(31.25), rel=1e-3)


def test_rank_deficient_jacobian_is_not_identifiable():
    """Two parameters that enter only as a product cannot be told apart: infinite se."""
    jac = np.column_stack([np.arange(8.0), np.arange(8.0)])
    cov = gauss_newton_covariance(jac, np.ones(8))
    assert np.all(np.isinf(np.diag(cov)))


def test_linear_stage_recovers_exactly_without_noise():
    truth = np.array([3.0, 0.4])
    stage, a = _linear_stage(truth, np.zeros(6))
    r = fit_stage(stage, _linear_evaluator(a), starts=3, seed=2)
    assert [e.value for e in r.estimates] == pytest.approx(truth, rel=1e-4)


def test_verdicts_and_starts():
    assert verdict(0.05, profile_flat=False) == "well determined"
    assert verdict(0.2, profile_flat=False) == "weak"
    assert verdict(NOT_IDENTIFIABLE_SE_LOG * 1.01, profile_flat=False) == "not identifiable"
    assert verdict(0.01, profile_flat=True) == "not identifiable"
    params = [FitParameter(key="a.b_n_m", initial=5.0, low=1.0, high=100.0),
              FitParameter(key="c.d_n_m", initial=2.0, low=1.0, high=3.0)]
    starts = latin_hypercube_starts(params, 6, seed=0)
    assert np.allclose(starts[0], np.log([5.0, 2.0]))
    lhs = np.array(starts[1:])
    lo, hi = np.log([1.0, 1.0]), np.log([100.0, 3.0])
    assert np.all(lhs > lo) and np.all(lhs < hi)
    # Latin hypercube: one point in each of the 5 strata of every coordinate
    for j in range(2):
        strata = np.floor((lhs[:, j] - lo[j]) / (hi[j] - lo[j]) * 5).astype(int)
        assert sorted(strata) == list(range(5))


def test_site_factors_scale_the_treated_section():
    shipped = {"ballast.modulus_pa": 1.1e8, "ballast.stiffness_n_m": None,
               "subgrade.stiffness_n_m": 7.75e7}
    out = treated_overrides({"pad.stiffness_n_m": 7e7},
                            {"site_factor.ballast_stiffness": 1.2,
                             "site_factor.subgrade_stiffness": 0.5,
                             "mat.bedding_modulus_n_m3": 3e7}, shipped)
    assert out == {"pad.stiffness_n_m": 7e7, "ballast.modulus_pa": pytest.approx(1.32e8),
                   "subgrade.stiffness_n_m": pytest.approx(3.875e7),
                   "mat.bedding_modulus_n_m3": 3e7}


def test_treated_shear_follows_the_treated_ballast_in_the_fit_and_the_files(tmp_path):
    """The shear stiffness is tied to the ballast (Hou et al. §2.2.3, Table 1's shear/normal
    ratio): the treated section's follows its ballast site factor, in the overrides the fit
    simulates and in the treated parameter file written, alike."""
    from dropkit.sim.params import with_overrides
    from dropkit.store._paramfiles import treated_path_of
    from dropkit.studies._calset import flat_values
    from posterior_set import write_posterior_set

    base = load_params()
    values = {"ballast.modulus_pa": 1.4e8, "site_factor.ballast_stiffness": 1.25,
              "mat.bedding_modulus_n_m3": 3e7}
    fitted = section_overrides(values, flat_values(base))[1]
    expected = base.shear.stiffness_n_m * 1.4e8 * 1.25 / base.ballast.modulus_pa
    assert fitted["shear.stiffness_n_m"] == pytest.approx(expected, rel=1e-12)
    assert fitted["ballast.modulus_pa"] == pytest.approx(1.75e8)
    out = write_posterior_set(tmp_path / "p.toml", values, np.array([list(values.values())]))
    written = load_params(treated_path_of(out))
    assert written.shear.stiffness_n_m == pytest.approx(expected, rel=1e-12)
    same = flat_values(with_overrides(base, fitted))
    for k, v in flat_values(written).items():
        assert v == (pytest.approx(same[k], rel=1e-12) if isinstance(v, float) else same[k]), k


# -- the default fit follows the layer stack ----------------------------------------------------
def _params_file(tmp_path, name: str, *, layers=None, **sections) -> str:
    """The shipped parameter file with ``stack.layers`` and section values replaced."""
    import tomllib

    import tomli_w

    from dropkit.sim.params import shipped_path

    raw = tomllib.loads(shipped_path().read_text(encoding="utf-8"))
    if layers is not None:
        raw["stack"]["layers"] = list(layers)
    for sec, values in sections.items():
        raw[sec].update(values)
    path = tmp_path / name
    path.write_text(tomli_w.dumps(raw), encoding="utf-8")
    return str(path)


def _default_spec(params_path=None) -> tuple[dict, dict]:
    p1, p2 = build_parameters(CalibrationSpec(params_path=params_path))
    return ({p.key: (p.low, p.high) for p in p1}, {p.key: (p.low, p.high) for p in p2})


SITE = (0.5, 2.0)


def test_default_fit_of_the_shipped_stack():
    """pad, sleeper, ballast, subgrade (+ mat): the method's keys and ranges."""
    s1, s2 = _default_spec()
    assert s1 == {"pad.stiffness_n_m": (4e7, 2e8), "pad.damping_n_s_m": (1e4, 1e5),
                  "ballast.modulus_pa": (3e7, 4e8), "subgrade.stiffness_n_m": (3e7, 3e8),
                  "subgrade.damping_n_s_m": (3e3, 1e5)}
    assert s2 == {"mat.bedding_modulus_n_m3": (1e7, 1.5e8), "mat.damping_n_s_m": (3e3, 1e5),
                  "site_factor.ballast_stiffness": SITE,
                  "site_factor.subgrade_stiffness": SITE}


def test_default_fit_on_a_deck_base(tmp_path):
    """On a deck the reference section's ballast rests on the deck bed, the deck on bearings:
    both stiffnesses up to 1e9 N/m, no subgrade key; the treated mat rests on the deck mass
    directly (no bed), so its site factor scales the bearings."""
    path = _params_file(tmp_path, "deck.toml", layers=["pad", "sleeper", "ballast", "deck"])
    s1, s2 = _default_spec(path)
    assert s1 == {"pad.stiffness_n_m": (4e7, 2e8), "pad.damping_n_s_m": (1e4, 1e5),
                  "ballast.modulus_pa": (3e7, 4e8),
                  "deck.bed_stiffness_n_m": (3e7, 1e9), "deck.bed_damping_n_s_m": (3e3, 1e5),
                  "deck.bearing_stiffness_n_m": (3e7, 1e9),
                  "deck.bearing_damping_n_s_m": (3e3, 1e5)}
    assert s2 == {"mat.bedding_modulus_n_m3": (1e7, 1.5e8), "mat.damping_n_s_m": (3e3, 1e5),
                  "site_factor.ballast_stiffness": SITE,
                  "site_factor.deck_bearing_stiffness": SITE}
    for key, match in (("subgrade.stiffness_n_m", "no 'subgrade' layer"),
                       ("site_factor.subgrade_stiffness", "has no such layer"),
                       ("site_factor.deck_bed_stiffness", "has no such layer")):
        with pytest.raises(CalibrationError, match=match):
            build_parameters(CalibrationSpec(fit=(key,), params_path=path))


def test_default_fit_of_a_mat_with_a_loss_factor(tmp_path):
    """A mat whose damping is a loss factor: the loss factor is fitted (0.05–0.35), not the
    N s/m damping the simulation then ignores; and the converse is refused too."""
    path = _params_file(tmp_path, "lf.toml", mat={"loss_factor": 0.15,
                                                  "loss_factor_freq_hz": 20.0})
    s1, s2 = _default_spec(path)
    assert set(s1) == {"pad.stiffness_n_m", "pad.damping_n_s_m", "ballast.modulus_pa",
                       "subgrade.stiffness_n_m", "subgrade.damping_n_s_m"}
    assert s2 == {"mat.bedding_modulus_n_m3": (1e7, 1.5e8), "mat.loss_factor": (0.05, 0.35),
                  "site_factor.ballast_stiffness": SITE,
                  "site_factor.subgrade_stiffness": SITE}
    with pytest.raises(CalibrationError, match="fit mat.loss_factor instead"):
        build_parameters(CalibrationSpec(fit=("mat.damping_n_s_m",), params_path=path))
    with pytest.raises(CalibrationError, match="damping in N s/m"):
        build_parameters(CalibrationSpec(fit=("mat.loss_factor",)))


def test_default_fit_of_stated_stiffnesses(tmp_path):
    """A stated ballast (mat) stiffness is fitted instead of the modulus (bedding modulus), over
    the modulus range mapped through the pyramid: K_b = 1.425e8 N/m at E_b = 1.1e8 Pa for
    Table 1 (the value the shipped file states); the bedding range times the bounded mat area
    0.6 m × 1.580 m = 0.948 m² (ditto)."""
    path = _params_file(tmp_path, "stated.toml", ballast={"stiffness_n_m": 1.5e8},
                        mat={"stiffness_n_m": 2.5e7})
    s1, s2 = _default_spec(path)
    assert set(s1) == {"pad.stiffness_n_m", "pad.damping_n_s_m", "ballast.stiffness_n_m",
                       "subgrade.stiffness_n_m", "subgrade.damping_n_s_m"}
    k_per_pa = 1.425e8 / 1.1e8
    assert s1["ballast.stiffness_n_m"] == pytest.approx((3e7 * k_per_pa, 4e8 * k_per_pa),
                                                        rel=1e-3)
    assert set(s2) == {"mat.stiffness_n_m", "mat.damping_n_s_m",
                       "site_factor.ballast_stiffness", "site_factor.subgrade_stiffness"}
    assert s2["mat.stiffness_n_m"] == pytest.approx((1e7 * 0.948, 1.5e8 * 0.948), rel=1e-3)
    for key in ("ballast.modulus_pa", "mat.bedding_modulus_n_m3"):
        with pytest.raises(CalibrationError, match="instead"):
            build_parameters(CalibrationSpec(fit=(key,), params_path=path))


def test_deck_site_factor_scales_the_bearings():
    shipped = {"deck.bearing_stiffness_n_m": 1e8, "ballast.modulus_pa": 1.1e8,
               "ballast.stiffness_n_m": None}
    out = treated_overrides({"deck.bearing_stiffness_n_m": 2e8},
                            {"site_factor.deck_bearing_stiffness": 0.5}, shipped)
    assert out == {"deck.bearing_stiffness_n_m": pytest.approx(1e8)}


def test_recovers_a_deck_bearing_and_a_mat_loss_factor(tmp_path):
    """A campaign on a deck (ballast on the deck bed, the mat on the deck) with a loss-factor
    mat, at bearings 2e8 N/m and η = 0.25 (the file: 1e8, 0.15): the bearing stiffness within
    5 %, the loss factor within 30 % (or flagged), both inside their 95 % intervals, with the
    stack's default ranges (bearing 3e7–1e9 N/m, loss factor 0.05–0.35)."""
    path = _params_file(tmp_path, "deck_lf.toml", layers=["pad", "sleeper", "ballast", "deck"],
                        mat={"loss_factor": 0.15, "loss_factor_freq_hz": 20.0})
    truth = {"deck.bearing_stiffness_n_m": 2.0e8, "mat.loss_factor": 0.25}
    ref = _campaign_section({"deck.bearing_stiffness_n_m": 2.0e8}, mat=False, section="ref",
                            seed=3, params_path=path)
    tr = _campaign_section(truth, mat=True, section="tr", seed=4, params_path=path)
    res = calibrate_sections(ref, tr, CalibrationSpec(fit=tuple(truth), starts=1,
                                                      bands_hz=BANDS_HZ, params_path=path,
                                                      posterior=False))
    [bearing], [eta] = (s.estimates for s in res.stages)
    assert (bearing.key, eta.key) == tuple(truth)
    assert bearing.value == pytest.approx(2.0e8, rel=0.05)
    assert eta.value == pytest.approx(0.25, rel=0.30) or eta.verdict != "well determined"
    for e in (bearing, eta):
        assert e.low_95 <= truth[e.key] <= e.high_95, e


# -- bad input ----------------------------------------------------------------------------------


@pytest.mark.parametrize(("spec", "match"), [
    (CalibrationSpec(fit=("pad.nonsense",)), "unknown parameter key"),
    (CalibrationSpec(fit=("pad.stiffness_n_m",), fixed={"pad.stiffness_n_m": 1e8}),
     "both fixed"),
    (CalibrationSpec(fit=("pad.stiffness_n_m",), bounds={"pad.stiffness_n_m": (2e8, 4e7)}),
     "LOW must be below HIGH"),
    (CalibrationSpec(fit=("pad.stiffness_n_m",), bounds={"pad.stiffness_n_m": (1e8, 2e8)}),
     "outside its bounds"),
    (CalibrationSpec(fit=("pad.stiffness_n_m",), initial={"pad.stiffness_n_m": 1e9}),
     "outside its bounds"),
    (CalibrationSpec(fit=("pad.stiffness_n_m",), priors={"pad.damping_n_s_m": (1.0, 1.0)}),
     "not fitted"),
    (CalibrationSpec(fixed={"site_factor.ballast_stiffness": 1.0}), "not fixed"),
    (CalibrationSpec(fit=("ballast.mass_kg",)), "give bounds"),
])
def test_bad_specs(spec, match):
    with pytest.raises(CalibrationError, match=match):
        build_parameters(spec)


def test_parsers():
    assert parse_prior("pad.stiffness_n_m=6.5e7±1e7") == ("pad.stiffness_n_m", (6.5e7, 1e7))
    assert parse_prior("a.b = 2 +- 0.5") == ("a.b", (2.0, 0.5))
    assert parse_prior("a.b=6.5e+7+/-1e+7") == ("a.b", (6.5e7, 1e7))
    assert parse_bounds("a.b=1:2") == ("a.b", (1.0, 2.0))
    assert parse_band_range("16:630") == (16.0, 630.0)
    for bad, fn in (("a.b=2", parse_prior), ("a.b=1-2", parse_bounds), ("630", parse_band_range),
                    ("630:16", parse_band_range)):
        with pytest.raises(CalibrationError):
            fn(bad)


def test_fewer_than_two_drops_and_no_band(synthetic):
    ref, tr = synthetic
    one = _campaign_section({}, mat=False, section="one", seed=9, n=1)
    with pytest.raises(DropkitError, match="at least 2"):
        calibrate_sections(one, tr, CalibrationSpec(fit=("pad.stiffness_n_m",)))
    with pytest.raises(DropkitError, match="no reliable band"):
        calibrate_sections(ref, tr, CalibrationSpec(fit=("pad.stiffness_n_m",),
                                                    bands_hz=(4000.0, 5000.0)))


def test_fixing_a_default_key_drops_it_from_the_default_fit():
    p1, p2 = build_parameters(CalibrationSpec(fixed={"pad.damping_n_s_m": 5e4}))
    keys = [p.key for p in (*p1, *p2)]
    assert "pad.damping_n_s_m" not in keys and "pad.stiffness_n_m" in keys


# -- the command line ---------------------------------------------------------------------------

@pytest.mark.plumbing
@pytest.mark.parametrize(("args", "match"), [
    (["--fit", "pad.nonsense"], "unknown parameter key"),
    (["--fit", "pad.stiffness_n_m", "--fix", "pad.stiffness_n_m=1e8"], "both fixed"),
    (["--fit", "pad.stiffness_n_m", "--bounds", "pad.stiffness_n_m=2e8:4e7"], "LOW must be"),
    (["--fit", "pad.stiffness_n_m", "--bounds", "pad.stiffness_n_m=1e8:2e8"], "outside its"),
    (["--fit", "pad.stiffness_n_m", "--reference", "nowhere"], "no recordings in section"),
    (["--fit", "pad.stiffness_n_m", "--bands", "4000:5000"], "no reliable band"),
    (["--fit", "pad.stiffness_n_m", "--starts", "0"], "at least 1"),
    (["--fit", "pad.stiffness_n_m", "--scheduler", "tcp://127.0.0.1:9"], "did not answer"),
    (["--fit", "site_factor.deck_bed_stiffness"],
     "--fit site_factor.deck_bed_stiffness: the treated section's stack"),
    (["--fit", "pad.stiffness_n_m", "--holdout", "f15a2da294f7,e87f278693b9,f1a3b479c0af,"
      "cc228ab0e1d9"], "--holdout: leaves 1 drop of section 'nomat' to fit; a calibration needs "
     "at least 2 per section"),
    (["--fit", "pad.stiffness_n_m", "--holdout", "f15a2da294f7,nosuchdrop"],
     "--holdout nosuchdrop: not a drop of section 'nomat' or 'mat'"),
])
def test_cli_bad_input_is_one_line_and_writes_nothing(sample_store, tmp_path, args, match,
                                                     monkeypatch):
    from typer.testing import CliRunner

    from dropkit.cli import app

    monkeypatch.setenv("DROPKIT_CONNECT_TIMEOUT_S", "1")  # a refused scheduler at once

    out = tmp_path / "p.toml"
    res = CliRunner().invoke(app, ["calibrate", "--store", str(sample_store), "--workers", "0",
                                   "--out", str(out), *args])
    assert res.exit_code != 0
    text = " ".join(res.output.split())
    assert match in text, res.output
    assert "Traceback" not in res.output
    assert list(tmp_path.iterdir()) == []


def test_evaluation_budget_bounds_what_a_fit_takes(synthetic):
    """The progress bar's total is an upper bound of the evaluations a fit makes."""
    from dropkit.studies._calibrate import evaluation_budget

    ref, tr = synthetic
    spec = CalibrationSpec(fit=("pad.stiffness_n_m",), starts=2, bands_hz=BANDS_HZ, max_nfev=3,
                           posterior=False)  # with it: test_recovers_known_parameters
    res = calibrate_sections(ref, tr, spec)
    # + 4 before/after evaluations, counted outside the stages
    assert res.n_evaluations + 4 <= evaluation_budget(spec)


@pytest.mark.plumbing
def test_ctrl_c_stops_cleanly_and_writes_nothing(sample_store, tmp_path):
    """SIGINT during the fit: the process ends with a non-zero code, no traceback, and nothing
    is written at --out."""
    import os
    import signal
    import subprocess
    import sys
    import time

    root = Path(__file__).resolve().parents[1]
    env = os.environ | {"PYTHONPATH": str(root / "src")}
    out = tmp_path / "p.toml"
    proc = subprocess.Popen(
        [sys.executable, "-m", "dropkit", "calibrate", "--store", str(sample_store),
         "--workers", "0", "--fit", "pad.stiffness_n_m", "--fit", "pad.damping_n_s_m",
         "--starts", "8", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    # imports, the analysis of both sections, the first simulations; the fit itself (two keys
    # from 8 starts) takes far longer than this on any machine (≈ 40 s here, 8 s with one key
    # from one start, which a fast machine could finish before the signal). A signal that
    # lands in the imports on a loaded machine must end it in one line too (python -m dropkit)
    time.sleep(6.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert "Traceback" not in err, err
    assert list(tmp_path.iterdir()) == []


def test_calibrate_campaign_writes_files_naming_the_recordings(sample_store, tmp_path):
    """The one-call notebook API behind `dropkit calibrate`: a Store object in this process
    (``workers=0``), files whose header names every recording of both sections by SHA-256,
    and an ``out`` that would overwrite ``--params`` refused before any work."""
    from dropkit.store import Store
    from dropkit.studies._calibrate import calibrate_campaign

    st = Store.existing(sample_store)
    spec = CalibrationSpec(fit=("pad.stiffness_n_m",), starts=1, max_nfev=2, bands_hz=BANDS_HZ,
                           posterior=False)  # the posterior: test_recovers_known_parameters
    res, paths = calibrate_campaign(st, spec, tmp_path / "p.toml", workers=0)
    assert [p.name for p in paths] == ["p.toml", "p.treated.toml"]
    header = paths[0].read_text(encoding="utf-8").split("\n\n")[0]
    for info in st.recordings():
        assert f"{info.id} sha256 {info.sha256}" in header
    assert "sections: reference nomat, treated mat" in header
    assert set(res.values) >= {"pad.stiffness_n_m"}
    table, *lines = calibration_summary(res)  # what `dropkit calibrate` prints
    (est,) = res.stages[0].estimates
    assert table.rows == [["reference", est.key, est.unit, f"{est.initial:.4g}",
                           f"{est.value:.4g}", f"{est.low_95:.3g} – {est.high_95:.3g}",
                           est.verdict]]
    assert lines[-3].startswith("rms dB before: nomat ") and "not validation" in lines[-1]
    params = tmp_path / "start.toml"
    from importlib import resources

    from dropkit.sim.params import SHIPPED_PARAMS

    params.write_text(resources.files("dropkit.sim").joinpath("data", SHIPPED_PARAMS)
                      .read_text("utf-8"), encoding="utf-8")
    own = CalibrationSpec(fit=("pad.stiffness_n_m",), params_path=str(params))
    with pytest.raises(CalibrationError, match="would overwrite"):
        calibrate_campaign(sample_store, own, params, workers=0)
    with pytest.raises(DropkitError, match="0 or more"):
        calibrate_campaign(sample_store, spec, tmp_path / "q.toml", workers=-1)


def test_leave_one_out_when_only_the_left_out_drop_bounced():
    """A flight time that only one drop gave is gone when that drop is left out: the check
    compares the remaining rows (the left-out drop's step then uses the levels alone)."""
    a = np.array([[4.0, 0.0], [1.0, 3.0], [0.5, -2.0], [2.0, 2.0], [-1.0, 1.0], [3.0, 0.5]])
    truth = np.log([2.0, 0.5])
    per_drop = a @ truth + np.array([[0.1, -0.2, 0.0, 0.1, 0.05, -0.1],
                                     [-0.1, 0.1, 0.1, 0.0, -0.05, 0.1],
                                     [0.0, 0.1, -0.1, -0.1, 0.0, 0.0]])
    flights = (0.012, None, None)
    t = SectionTargets(
        section="lin", bands=None,  # type: ignore[arg-type]
        positions={"rail": PositionTarget(level_db=per_drop.mean(axis=0),
                                          se_db=per_drop.std(axis=0, ddof=1) / math.sqrt(3),
                                          per_drop_db=per_drop)},
        flight_s=0.012, per_drop_flight_s=flights, log_peak_ratio=None,
        per_drop_log_peak_ratio=(None, None, None), drop_ids=("d1", "d2", "d3"))
    params = tuple(FitParameter(key=k, initial=1.0, low=0.1, high=10.0) for k in ("p.a", "p.b"))
    stage = Stage(name="lin", targets=t, parameters=params, to_overrides=dict)

    def run(batch):
        return [SimulatedTargets(level_db={"rail": a @ np.log([o["p.a"], o["p.b"]])},
                                 flight_s=0.012 * o["p.a"] / 2.0, log_peak_ratio=None)
                for o in batch]

    r = fit_stage(stage, run, starts=1)
    loo = r.leave_one_out
    assert [d["left_out"] for d in loo["drops"]] == ["d1", "d2", "d3"]
    assert all(math.isfinite(v) for d in loo["drops"] for v in d["values"].values())
    assert loo["stable"] in (True, False)
