"""The posterior-predictive study (`dropkit montecarlo --posterior`): the discrepancy draws, the
calibration's own mapping of a draw to both sections, `--set` on both, the one-line refusals
that write nothing, and the score of a prediction against a measurement (a test that can fail
and is calibrated where the old coverage share was not)."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.sim import load_params
from dropkit.studies.spec import SimSettings
from posterior_set import write_posterior_set

SIM = SimSettings(duration_s=0.3, window_length_s=0.2)
#: calibration values of the set: a stage-1 key, a mat key and a site factor (scales ballast)
VALUES = {"pad.stiffness_n_m": 1.5e8, "ballast.modulus_pa": 1.4e8,
          "mat.bedding_modulus_n_m3": 3.0e7, "site_factor.ballast_stiffness": 1.25}
DISC = {"sigma_db": 1.5, "correlation_octaves": 1.0, "position_correlation": 0.6}


def _draws(n: int, seed: int = 0) -> np.ndarray:
    """Log-normal scatter of 10 % about the calibrated values."""
    rng = np.random.default_rng(seed)
    base = np.array(list(VALUES.values()))
    return base * np.exp(0.1 * rng.standard_normal((n, base.size)))


def _store(path: Path, campaign: str) -> Path:
    """A store whose manifest names ``campaign``."""
    from dropkit.store import Store

    st = Store(path)
    try:
        st.catalog.upsert_campaign(campaign, data={"id": campaign}, sections={},
                                   manifest_sha256=None, manifest_source=None,
                                   now="2026-01-01T00:00:00+00:00")
    finally:
        st.close()
    return path


@pytest.fixture()
def posterior(tmp_path: Path) -> Path:
    return write_posterior_set(tmp_path / "cal" / "p.toml", VALUES, _draws(12), campaign="site-a",
                               discrepancy=DISC)


def test_discrepancy_draws_have_the_kernel_covariance():
    """Draws L z of discrepancy_factor: their sample covariance is σ² (1−ρ) I + ρ 11ᵀ ⊗
    exp(−|Δlog₂ f| / ℓ) (the kernel of the discrepancy model). 20 000 draws: the sd of a
    sample variance is σ² √(2/n) = 1 % of σ²; tolerance 5 %."""
    from dropkit.studies.discrepancy import discrepancy_factor

    f = 100.0 * 2.0 ** (np.arange(7) / 3.0)
    chol = discrepancy_factor(f, 3, **DISC)
    z = np.random.default_rng(0).standard_normal((chol.shape[0], 20_000))
    cov = np.cov(chol @ z)
    s2 = DISC["sigma_db"] ** 2
    assert np.allclose(np.diag(cov), s2, rtol=0.05)
    assert cov[0, 3] == pytest.approx(s2 * math.exp(-1.0), rel=0.08)      # one octave
    assert cov[0, 7] == pytest.approx(s2 * DISC["position_correlation"], rel=0.08)  # row 2
    assert cov[0, 10] == pytest.approx(s2 * 0.6 * math.exp(-1.0), rel=0.1)


def test_a_draw_at_the_calibrated_values_is_the_calibration_set(posterior):
    """The calibration's writer maps its estimates to p.toml and p.treated.toml (shear tied to
    the ballast, the site factor on the treated section's ballast); section_params maps a draw
    at the same values to the same two parameter sets (hash equal), and a softer pad draw
    changes the pad, and the tied shear stiffness with a ballast draw, in both sections (the
    treated one's shear follows its ballast, site factor included, as the fit simulates it)."""
    from dropkit.store._paramfiles import treated_path_of
    from dropkit.studies._predictive import section_params

    base = load_params(posterior)
    got = section_params(base, VALUES)
    assert got["reference"].params_hash() == base.params_hash()
    assert got["treated"].params_hash() == load_params(treated_path_of(posterior)).params_hash()
    other = section_params(base, {**VALUES, "pad.stiffness_n_m": 9e7,
                                  "ballast.modulus_pa": 2.8e8})
    site = VALUES["site_factor.ballast_stiffness"]
    for s, factor in (("reference", 1.0), ("treated", site)):
        assert other[s].pad.stiffness_n_m == 9e7
        assert other[s].shear.stiffness_n_m == pytest.approx(
            2 * factor * base.shear.stiffness_n_m)


def test_samples_draw_posterior_rows_and_add_the_discrepancy(posterior):
    """A sample's parameters are one posterior row; with the discrepancy its levels at the
    measured positions move (δ of one draw: not zero, within 6 σ_d), the simulated-only
    channels not, and the IL is the difference of the moved levels. --set replaces a drawn
    key in both sections."""
    import pyarrow.parquet as pq

    from dropkit.store._paramfiles import posterior_path_of
    from dropkit.studies._predictive import PosteriorSpec, predictive_chunk, prepare

    table = pq.read_table(posterior_path_of(posterior))
    with_d, without = (PosteriorSpec(n=2, seed=4, discrepancy=d, sim=SIM) for d in (True, False))
    rows_d, _ = predictive_chunk([0, 1], spec=with_d, params=prepare(with_d, posterior))
    rows_0, _ = predictive_chunk([0, 1], spec=without, params=prepare(without, posterior))
    for rd, r0 in zip(rows_d, rows_0, strict=True):
        assert rd["draw"] == r0["draw"]
        for k in VALUES:
            assert rd[f"param_{k}"] == table.column(k)[rd["draw"]].as_py()
        for s in ("reference", "treated"):
            delta = np.array(rd[f"{s}_rail_level_db"]) - np.array(r0[f"{s}_rail_level_db"])
            assert 0 < np.max(np.abs(delta)) < 6 * DISC["sigma_db"]
            assert rd[f"{s}_wheel_force_level_db"] == r0[f"{s}_wheel_force_level_db"]
        np.testing.assert_allclose(rd["il_sleeper_db"], np.array(rd["reference_sleeper_level_db"])
                                   - np.array(rd["treated_sleeper_level_db"]), atol=1e-9)
    mat = PosteriorSpec(n=1, overrides=(("mat.bedding_modulus_n_m3", "6e7"),), sim=SIM)
    base = prepare(mat, posterior)
    assert "mat.bedding_modulus_n_m3" not in base.keys
    assert base.params.mat.bedding_modulus_n_m3 == 6e7


def _invoke(args: list[str]):
    return CliRunner().invoke(app, ["montecarlo", "--n", "2", "--duration", "0.3", "--length",
                                    "0.2", "--workers", "1", *args])


def _one_line_and_nothing_written(result, store: Path, pattern: str) -> None:
    from dropkit.store._studies import StudyStore

    assert result.exit_code != 0
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and pattern in lines[0], result.output
    if (store / "catalog.sqlite").exists():
        ss = StudyStore(store)
        try:
            assert ss.studies() == []
        finally:
            ss.close()
    assert not (store / "studies").exists() or not any((store / "studies").iterdir())


def test_bad_posterior_input_is_one_line_and_nothing_written(posterior, tmp_path):
    store = _store(tmp_path / "store", "site-a")
    other = _store(tmp_path / "other", "site-b")
    cases = [
        (["--posterior", str(tmp_path / "nope.toml")], store, "no such parameter file"),
        (["--posterior", str(posterior)], other,
         "a posterior of campaign 'site-a'; the store holds campaign 'site-b'"),
        (["--posterior", str(posterior), "--set", "drop.heigt_m=0.05"], store,
         "unknown parameter 'drop.heigt_m'"),
        (["--posterior", str(posterior), "--set", "mat.bedding_modulus_n_m3=soft"], store,
         "expected a number"),
        (["--posterior", str(posterior), "--cov", "pad.stiffness_n_m=0.1"], store,
         "for the variability model"),
    ]
    for args, st, pattern in cases:
        _one_line_and_nothing_written(_invoke([*args, "--store", str(st)]), st, pattern)
    # the samples of another calibration set beside this set's files
    second = write_posterior_set(tmp_path / "cal2" / "p.toml", {**VALUES, "pad.stiffness_n_m":
                                                               1.6e8}, _draws(3), discrepancy=DISC)
    shutil.copy(second.with_name("p.posterior.parquet"), posterior.with_name("p.posterior.parquet"))
    _one_line_and_nothing_written(_invoke(["--posterior", str(posterior), "--store",
                                           str(store)]), store, "p.posterior.parquet is of set")
    posterior.with_name("p.posterior.parquet").unlink()
    _one_line_and_nothing_written(_invoke(["--posterior", str(posterior), "--store",
                                           str(store)]), store, "no posterior samples beside")


def _gaussian_model(k: int, phi: float, sd_db: float) -> np.ndarray:
    """Cholesky factor of an AR(1) band correlation φ^|i−j| with sd ``sd_db`` (dB)."""
    i = np.arange(k)
    return np.linalg.cholesky(sd_db ** 2 * phi ** np.abs(i[:, None] - i[None, :]))


def test_the_rank_test_separates_a_correct_prediction_from_a_wrong_one():
    """60 bands with neighbour correlation 0.95 (≈ 3.6 effective bands), an ensemble of 100
    predicted spectra and one measured spectrum per trial, 120 trials per model.

    - drawn from the predicted model: the rank test refuses at the 5 % rate it states
      (≤ 0.05 + 3 binomial sd of 120 trials = 0.11);
    - from a model 3 sd off, or three times as wide (an overconfident prediction): refused in
      ≥ 80 % of the trials (one spectrum holds about 3.6 independent values: a smaller error
      is refused less often, on any test);
    - the old share of bands inside [p5, p95] spreads between trials of the *correct* model
      by about √(0.09 / n_eff) (within 35 %, the reported share_se), four times the binomial
      √(0.09 / 60) = 0.039 that treats the bands as independent: its sd of 0.14 measured on
      the simulator is this, and the share cannot tell the models apart trial by trial."""
    from dropkit.studies._scores import band_score

    k, m, trials = 60, 100, 120
    chol = _gaussian_model(k, 0.95, 2.0)
    rng = np.random.default_rng(12)
    out = {}
    for name, shift_db, scale in (("correct", 0.0, 1.0), ("biased", 6.0, 1.0),
                                  ("overconfident", 0.0, 3.0)):
        scores = [band_score((chol @ rng.standard_normal((k, m))).T,
                             shift_db + scale * chol @ rng.standard_normal(k))
                  for _ in range(trials)]
        out[name] = scores
    refused = {n: np.mean([not s["consistent"] for s in v]) for n, v in out.items()}
    assert refused["correct"] <= 0.05 + 3 * math.sqrt(0.05 * 0.95 / trials)
    assert refused["biased"] >= 0.8 and refused["overconfident"] >= 0.8
    share = np.array([s["share"] for s in out["correct"]])
    se = np.mean([s["share_se"] for s in out["correct"]])
    assert np.std(share) == pytest.approx(se, rel=0.35)
    assert np.std(share) > 2.5 * math.sqrt(0.09 / k)


def test_a_stored_posterior_study_gives_the_report_band(posterior, tmp_path):
    """A posterior-predictive study stored in the store is a band the report draws
    (predicted_band takes the kind, says it is posterior-predictive); its percentiles are
    numpy's of the stored rows."""
    from dropkit.studies._predictive import PosteriorSpec, predictive_chunk, prepare
    from dropkit.studies._run import store_study
    from dropkit.studies._tasks import sim_meta
    from dropkit.studies.band import predicted_band

    spec = PosteriorSpec(n=3, seed=1, sim=SIM)
    base = prepare(spec, posterior)
    rows, _ = predictive_chunk(range(3), spec=spec, params=base)
    store = _store(tmp_path / "s", "site-a")
    sid = store_study(store, spec, base, rows, meta=sim_meta(spec))
    band = predicted_band(store, sid[:8])
    assert band.kind == "posterior" and band.label.startswith("posterior-predictive 5–95 %")
    il = np.array([r["il_rail_db"] for r in rows])
    np.testing.assert_allclose(band.positions["rail"]["p95_db"], np.percentile(il, 95, axis=0))
    r = CliRunner().invoke(app, ["montecarlo", "--n", "3", "--seed", "1", "--posterior",
                                 str(posterior), "--duration", "0.3", "--length", "0.2",
                                 "--store", str(store), "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["study_id"] == sid and d["spec"]["kind"] == "posterior"
    assert d["posterior"]["n_draws"] == 12
    assert d["posterior"]["discrepancy"] == {"reference": DISC, "treated": DISC}
    assert d["positions"]["rail"]["p95_db"] == band.positions["rail"]["p95_db"].tolist()


def test_noise_of_a_measured_mean_is_the_closed_form():
    """√(s²/n + r²) at the fitted bands, interpolated in log f between them, held beyond; a
    position without fitted bands takes the roughness alone."""
    from dropkit.studies._predictive import noise_sd

    noise = {"n_drops": 4, "freq_hz": [100.0, 200.0],
             "drop_sd_db": {"rail": [0.4, 0.8], "sleeper": [None, None]},
             "roughness_db": [0.03, 0.06]}
    sd = noise_sd(noise, np.array([50.0, 100.0, 100.0 * 2 ** 0.5, 200.0, 400.0]),
                  ["rail", "sleeper"])
    rail = np.sqrt(np.array([0.4, 0.4, 0.6, 0.8, 0.8]) ** 2 / 4
                   + np.array([0.03, 0.03, 0.045, 0.06, 0.06]) ** 2)
    assert sd[0] == pytest.approx(rail, rel=1e-12)
    assert sd[1] == pytest.approx([0.03, 0.03, 0.045, 0.06, 0.06], rel=1e-12)
