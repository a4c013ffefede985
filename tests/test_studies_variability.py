"""Statistics and parsing of studies, without a cluster: log-normal factors, paired and
independent draws, seeds, hanging sleepers, metrics, coverage, option errors."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from dropkit.sim import load_params
from dropkit.studies._engine import chunk_indices
from dropkit.studies._tasks import evaluate_metric
from dropkit.studies._variability import (
    HANGING_KEY,
    draw_sample,
    lognormal_factors,
    n_supports,
    resolve,
    sample_seed,
    site_factor_key,
)
from dropkit.studies.montecarlo import coverage, percentile_band
from dropkit.studies.spec import (
    MonteCarloSpec,
    StudyError,
    SweepSpec,
    parse_cov,
    parse_metric,
    parse_range,
    parse_target,
)


@pytest.fixture(scope="module")
def params():
    return load_params(None)


@pytest.mark.parametrize("cov", [0.05, 0.3, 1.0])
def test_lognormal_factors_have_mean_one_and_the_given_cov(cov):
    """E f = 1 and sd f = cov exactly (log-normal moments: Johnson, Kotz & Balakrishnan 1994,
    ch. 14). Tolerances: 5 standard errors of the sample mean (cov/√n) and of the sample sd
    (σ·√((κ−1)/4n), κ the log-normal kurtosis), n = 400 000."""
    n = 400_000
    f = lognormal_factors(np.random.default_rng(1), cov, n)
    s2 = math.log1p(cov * cov)
    kurt = math.exp(4 * s2) + 2 * math.exp(3 * s2) + 3 * math.exp(2 * s2) - 3
    assert abs(f.mean() - 1.0) < 5 * cov / math.sqrt(n)
    assert abs(f.std(ddof=1) - cov) < 5 * cov * math.sqrt((kurt - 1) / (4 * n))
    assert np.all(f > 0)


def test_zero_cov_gives_ones_exactly():
    assert np.array_equal(lognormal_factors(np.random.default_rng(0), 0.0, 50), np.ones(50))


def test_sample_seed_is_the_spawned_child():
    """Sample i's sequence is SeedSequence(seed).spawn(n)[i] for any n > i."""
    kids = np.random.SeedSequence(7).spawn(12)
    for i in (0, 5, 11):
        assert np.array_equal(sample_seed(7, i).generate_state(8), kids[i].generate_state(8))


def test_site_factor_key_maps_parameters_to_per_support_arrays(params):
    keys = [k for k in params.to_dict()["site"] if k.endswith("_factor")]
    assert site_factor_key("pad.stiffness_n_m", keys) == "site.pad_stiffness_factor"
    assert site_factor_key("subgrade.stiffness_n_m", keys) == "site.subgrade_stiffness_factor"
    assert site_factor_key("mat.stiffness_n_m", keys) == "site.mat_stiffness_factor"
    assert site_factor_key("site.ballast_stiffness_factor", keys) == HANGING_KEY
    assert site_factor_key("pad.damping_n_s_m", keys) is None
    assert site_factor_key("mat.bedding_modulus_n_m3", keys) is None


def _spec(**kw):
    base = dict(n=10, seed=3, covs=(parse_cov("pad.stiffness_n_m=0.2"),
                                    parse_cov("ballast.stiffness_n_m=0.1")))
    base.update(kw)
    return MonteCarloSpec(**base)


def test_paired_draws_give_one_track_for_both_sections(params):
    d = draw_sample(_spec(paired=True, hanging_fraction=0.2, drop_height_sd_m=1e-3), params, 4)
    ref, trt = d["reference"], d["treated"]
    assert ref.overrides.keys() == trt.overrides.keys()
    for k in ref.overrides:
        assert ref.overrides[k] == trt.overrides[k]
    assert np.array_equal(ref.hanging, trt.hanging)
    assert ref.drop_height_m == trt.drop_height_m


def test_independent_draws_differ_between_sections(params):
    d = draw_sample(_spec(paired=False), params, 4)
    a = np.array(d["reference"].overrides["site.pad_stiffness_factor"])
    b = np.array(d["treated"].overrides["site.pad_stiffness_factor"])
    assert a.shape == b.shape == (n_supports(params),)
    assert not np.allclose(a, b)


def test_draws_depend_only_on_seed_and_index(params):
    spec = _spec()
    a = draw_sample(spec, params, 6)["reference"].overrides
    for i in (0, 9, 2):  # other samples in between must not shift sample 6
        draw_sample(spec, params, i)
    b = draw_sample(MonteCarloSpec(**{**_spec().__dict__, "n": 50}), params, 6)
    assert a == draw_sample(spec, params, 6)["reference"].overrides == b["reference"].overrides


def test_per_section_factor_is_one_value_for_every_support(params):
    d = draw_sample(_spec(per_support=False), params, 1)["reference"]
    arr = np.array(d.overrides["site.pad_stiffness_factor"])
    assert d.factors["pad.stiffness_n_m"].shape == (1,)
    assert np.all(arr == d.factors["pad.stiffness_n_m"][0])


def test_per_section_scalar_key_scales_the_value(params):
    spec = MonteCarloSpec(n=2, covs=(parse_cov("pad.damping_n_s_m=0.3"),), per_support=False)
    d = draw_sample(spec, params, 0)["reference"]
    f = d.factors["pad.damping_n_s_m"][0]
    assert d.overrides["pad.damping_n_s_m"] == pytest.approx(params.pad.damping_n_s_m * f,
                                                               rel=1e-15)


def test_hanging_sleepers_reduce_the_ballast_stiffness_by_the_factor(params):
    """Bernoulli(F) per support: over 200 samples × n supports the share is F within 5 SE."""
    spec = MonteCarloSpec(n=200, hanging_fraction=0.1, hanging_factor=0.25)
    n_sup = n_supports(params)
    hung = 0
    for i in range(spec.n):
        d = draw_sample(spec, params, i)["reference"]
        if d.hanging.any():
            arr = np.array(d.overrides[HANGING_KEY])
            assert np.array_equal(arr, np.where(d.hanging, 0.25, 1.0))
        hung += int(d.hanging.sum())
    m = spec.n * n_sup
    assert abs(hung / m - 0.1) < 5 * math.sqrt(0.1 * 0.9 / m)


def test_bad_variability_options_raise_study_errors(params):
    with pytest.raises(StudyError, match="must be >= 0"):
        parse_cov("pad.stiffness_n_m=-0.1")
    with pytest.raises(StudyError, match="unknown parameter"):
        resolve(MonteCarloSpec(n=2, covs=(parse_cov("pad.stifness_n_m=0.1"),)), params)
    with pytest.raises(StudyError, match="per section"):
        resolve(MonteCarloSpec(n=2, covs=(parse_cov("pad.damping_n_s_m=0.1"),)), params)
    with pytest.raises(StudyError, match="at least one sample"):
        MonteCarloSpec(n=0)
    with pytest.raises(StudyError, match="drop_height_sd_m"):
        resolve(MonteCarloSpec(n=2, drop_height_sd_m=0.01), params)


@pytest.mark.parametrize("text, msg", [
    ("mat.bedding_modulus_n_m3=1e8:1e7:4", "inverted"),
    ("mat.bedding_modulus_n_m3=1e7:1e7:4", "inverted"),
    ("mat.bedding_modulus_n_m3=1e7:1e8:0", "empty"),
    ("mat.bedding_modulus_n_m3=0:1e8:3:log", "LOW > 0"),
    ("mat.bedding_modulus_n_m3=1e7:1e8", "LOW:HIGH:N"),
    ("mat.bedding_modulus_n_m3=a:1e8:3", "not a number"),
])
def test_bad_ranges(text, msg):
    with pytest.raises(StudyError, match=msg):
        parse_range(text)


def test_ranges_are_linspace_or_geomspace():
    assert np.array_equal(parse_range("a.b=1:3:3").values(), [1.0, 2.0, 3.0])
    np.testing.assert_allclose(parse_range("a.b=1e6:1e8:3:log").values(), [1e6, 1e7, 1e8],
                               rtol=1e-14)


def test_metrics_and_targets_parse_and_evaluate():
    nominal = np.array([20.0, 25.0, 31.5, 40.0, 50.0, 63.0])
    il = np.array([-3.0, -8.0, -1.0, 4.0, 12.0, 9.0])
    for text, want in [("il_max:40:63", 12.0), ("il_min:20:31.5", -8.0),
                       ("il_mean:40:63", 25.0 / 3), ("f_il_min:20:63", 25.0),
                       ("bounce_mm", 2.5)]:
        m = parse_metric(text)
        assert m.name == text
        assert evaluate_metric(m, il_db=il, nominal_hz=nominal, bounce_mm=2.5) == pytest.approx(
            want, rel=1e-15)
    assert math.isnan(evaluate_metric(parse_metric("il_max:100:200"), il_db=il,
                                      nominal_hz=nominal, bounce_mm=0.0))
    t = parse_target("il_min:63:63>=10")
    assert (t.metric.name, t.op, t.value) == ("il_min:63:63", ">=", 10.0)
    assert list(t.met(np.array([9.9, 10.0, np.nan, 11.0]))) == [False, True, False, True]
    for bad in ("il_min:63>=10", "il_median:40:125", "il_max:125:40", "bounce"):
        with pytest.raises(StudyError):
            parse_metric(bad)
    for bad in ("il_min:63:63=10", "il_min:63:63>=x", ">=10"):
        with pytest.raises(StudyError):
            parse_target(bad)


def test_sweep_grid_is_row_major_and_adds_the_target_metric():
    spec = SweepSpec(params=(parse_range("a.x=1:2:2"), parse_range("b.y=10:30:3")),
                     metrics=(parse_metric("bounce_mm"),), target=parse_target("il_max:40:50>3"))
    assert spec.n == 6
    assert spec.grid()[:4] == [{"a.x": 1.0, "b.y": 10.0}, {"a.x": 1.0, "b.y": 20.0},
                               {"a.x": 1.0, "b.y": 30.0}, {"a.x": 2.0, "b.y": 10.0}]
    assert [m.name for m in spec.metrics] == ["bounce_mm", "il_max:40:50"]


def test_chunks_cover_every_index_once():
    """Chunk size min(8, N // (4 workers)), at least 1."""
    for n, w, n_chunks in [(1, 2, 1), (7, 2, 7), (40, 2, 8), (200, 2, 25), (1000, 16, 125)]:
        chunks = chunk_indices(range(n), w)
        assert [i for c in chunks for i in c] == list(range(n))
        assert len(chunks) == n_chunks


def test_percentile_band_is_numpy_percentile():
    x = np.random.default_rng(0).normal(size=(37, 5))
    band = percentile_band(x)
    for p in (5, 50, 95):
        np.testing.assert_array_equal(band[f"p{p}_db"], np.percentile(x, p, axis=0))


def test_coverage_counts_reliable_bands_inside_the_band():
    """Four measured bands, one unreliable, one outside the prediction's bands: of the two left,
    one is inside [p5, p95] of the ensemble (uniform over [0, 2] dB: p5 = 0.1, p95 = 1.9;
    numpy.percentile, linear) → share 1/2."""
    measured = SimpleNamespace(
        reference="nomat", treated="mat",
        bands=SimpleNamespace(nominal_hz=np.array([31.5, 40.0, 50.0, 5000.0])),
        positions={"rail": SimpleNamespace(il_db=np.array([1.0, 9.0, 3.0, 0.0]),
                                           reliable=np.array([True, True, False, True]))})
    ens = np.repeat(np.linspace(0.0, 2.0, 101)[:, None], 3, axis=1)
    c = coverage(measured, {"rail": ens}, np.array([31.5, 40.0, 50.0]))
    assert c["positions"]["rail"]["n_reliable"] == 2
    assert c["positions"]["rail"]["n_inside"] == 1
    assert c["positions"]["rail"]["inside"] == {31.5: True, 40.0: False}
    assert c["share"] == 0.5
