"""Averaging, insertion loss and its interval (with a coverage check), SNR and repeatability."""

from __future__ import annotations

import numpy as np
import pytest

from dropkit.dsp import (
    analyze_recordings,
    average_levels,
    insertion_loss,
    insertion_loss_from_levels,
    repeatability,
    third_octave_bands,
)
from dropkit.dsp._window import WindowSpec
from dropkit.dsp.synthetic import synthetic_drop
from dropkit.errors import AnalysisError
from dropkit.recording import Recording

BANDS = third_octave_bands(10.0, 1000.0)  # 21 bands


def test_energy_and_arithmetic_means_closed_form() -> None:
    """Two drops at 100 and 110 dB: energy mean 10·lg((10^10 + 10^11)/2) = 107.4036 dB,
    arithmetic mean 105 dB; spread = sample std = 7.0711 dB; 95 % t interval of the arithmetic
    mean = 105 ± t(0.975, 1)·5 = 105 ± 63.53 dB (t = 12.706, the tabulated value)."""
    L = np.array([[100.0] * len(BANDS), [110.0] * len(BANDS)])
    e = average_levels(L, bands=BANDS, mode="energy")
    a = average_levels(L, bands=BANDS, mode="arithmetic")
    np.testing.assert_allclose(e.level_db, 10 * np.log10((1e10 + 1e11) / 2))
    np.testing.assert_allclose(e.level_db, 107.40362689, atol=1e-8)
    np.testing.assert_allclose(a.level_db, 105.0)
    np.testing.assert_allclose(a.spread_db, np.sqrt(50.0))
    np.testing.assert_allclose(a.high_db - a.level_db, 12.7062047 * 5.0, rtol=1e-6)
    assert e.n_drops == 2 and e.to_dict()["mode"] == "energy"
    with pytest.raises(AnalysisError):
        average_levels(L, bands=BANDS, mode="median")


def test_single_drop_has_no_interval_and_json_has_no_nan() -> None:
    import json

    a = average_levels(np.full((1, len(BANDS)), 90.0), bands=BANDS)
    assert np.all(np.isnan(a.low_db))
    d = a.to_dict()
    assert d["low_db"][0] is None
    json.dumps(d, allow_nan=False)


def _welch_coverage_exact(n_ref: int, n_tr: int, s_ref: float, s_tr: float, *,
                          confidence: float = 0.95, m: int = 400) -> float:
    """Exact coverage of the Welch–Satterthwaite t interval for normal data (Welch 1947):
    the mean difference is N(δ, τ²), τ² = σ_r²/n_r + σ_t²/n_t, independent of the sample
    variances V_r, V_t ((n − 1) V/σ² ~ χ²_{n−1}), so coverage = E[2Φ(t_ν·se/τ) − 1] over V_r, V_t
    with se² = V_r/n_r + V_t/n_t and ν = se⁴ / ((V_r/n_r)²/(n_r − 1) + (V_t/n_t)²/(n_t − 1)).
    The expectation is a midpoint rule on an m × m grid of χ² quantiles (m = 400: 2e-6 from
    m = 1500)."""
    from scipy import stats

    p = (np.arange(m) + 0.5) / m
    a = s_ref**2 * stats.chi2.ppf(p, n_ref - 1)[:, None] / (n_ref - 1) / n_ref
    b = s_tr**2 * stats.chi2.ppf(p, n_tr - 1)[None, :] / (n_tr - 1) / n_tr
    se = np.sqrt(a + b)
    nu = (a + b) ** 2 / (a**2 / (n_ref - 1) + b**2 / (n_tr - 1))
    half = stats.t.ppf(0.5 + confidence / 2, nu) * se
    tau = np.sqrt(s_ref**2 / n_ref + s_tr**2 / n_tr)
    return float(np.mean(2 * stats.norm.cdf(half / tau) - 1))


@pytest.mark.parametrize(("mode", "n_ref", "n_tr", "s_ref", "s_tr"), [
    ("arithmetic", 3, 6, 1.0, 2.5),
    ("arithmetic", 2, 4, 1.0, 3.0),
    ("energy", 3, 6, 0.3, 0.75),
    ("energy", 2, 4, 0.3, 0.9),
])
def test_interval_coverage_on_synthetic_drops(mode: str, n_ref: int, n_tr: int, s_ref: float,
                                              s_tr: float) -> None:
    """Coverage of the 95 % IL interval over 40 000 synthetic experiments (one vectorised call:
    the experiments are the columns) with normally scattered drop levels (σ in dB, as measured
    drop scatter is), unequal drop counts and scatter.

    Truth: the exact coverage of the Welch–Satterthwaite interval for this design
    (:func:`_welch_coverage_exact`; 0.956 and 0.962 here — Welch is slightly conservative for
    2–6 drops), within ± 0.006: the binomial standard error of the estimate is 0.0011 (±5.5 SE).
    A degrees-of-freedom error resolves: ν from n instead of n − 1 moves the coverage by
    0.009–0.023, the standard error of one section only by ≥ 0.05. True IL: μ_ref − μ_tr for the
    arithmetic mean; for the energy mean the level of the expected energy, μ + σ²·ln10/20 per
    section (log-normal mean); its σ is kept ≤ 0.9 dB, where the delta method's bias (≤ 0.002)
    stays inside the tolerance, so both means are held to the same exact coverage."""
    rng = np.random.default_rng(12)
    k = 40_000
    mu_r, mu_t = 100.0, 92.0
    ref = rng.normal(mu_r, s_ref, (n_ref, k))
    tr = rng.normal(mu_t, s_tr, (n_tr, k))
    est = insertion_loss_from_levels(ref, tr, mode=mode, confidence=0.95)
    low, high = est.low_db, est.high_db
    if mode == "arithmetic":
        true = mu_r - mu_t
    else:
        true = (mu_r + s_ref**2 * np.log(10) / 20) - (mu_t + s_tr**2 * np.log(10) / 20)
    coverage = np.mean((low <= true) & (true <= high))
    exact = _welch_coverage_exact(n_ref, n_tr, s_ref, s_tr)
    assert exact == pytest.approx(0.95, abs=0.015)  # the procedure itself is near nominal
    assert coverage == pytest.approx(exact, abs=0.006)


def _section(name: str, *, scale: float = 1.0, seeds: range = range(4),
             clipped: tuple[str, ...] = ()) -> list[Recording]:
    out = []
    for s in seeds:
        rec = synthetic_drop(section=name, drop=s + 1, seed=s, clipped=clipped,
                             amplitudes_m_s2=(2960.0, 1644.0, 800.0, 400.0))
        out.append(rec.replace(data=rec.data * scale, step=f"scale {scale}"))
    return out


def test_il_of_a_section_against_itself_is_zero() -> None:
    """Same recordings in both sections: IL = 0 in every band (rounding 1e-9 dB), and the
    interval is ±t_{ν, 0.975}·√2·se exactly: equal standard errors give Welch's
    ν = (2 se²)² / (2 se⁴/(n − 1)) = 2 (n − 1) = 6 for 4 drops (t from scipy.stats)."""
    from scipy import stats

    a = analyze_recordings(_section("a"), section="a")
    b = analyze_recordings(_section("a"), section="b")
    il = insertion_loss(a, b)
    t6 = stats.t.ppf(0.975, 6)
    for p in ("rail", "sleeper", "ballast"):
        v = il.positions[p]
        np.testing.assert_allclose(v.il_db, 0.0, atol=1e-9)
        se = a.positions[p].levels.se_db
        assert np.all(se > 0)
        np.testing.assert_allclose(v.dof, 6.0, rtol=1e-12)
        np.testing.assert_allclose(v.high_db, t6 * np.sqrt(2) * se, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(v.low_db, -t6 * np.sqrt(2) * se, rtol=1e-9, atol=1e-12)


def _scattered_section(name: str, n_drops: int, scatter_db: float, gain_db: float,
                       seed: int) -> list[Recording]:
    """Synthetic drops, each scaled by a random gain (normal in dB): drop-to-drop scatter."""
    rng = np.random.default_rng(seed)
    out = []
    for i, g in enumerate(rng.normal(gain_db, scatter_db, n_drops)):
        rec = synthetic_drop(section=name, drop=i + 1, seed=seed + i,
                             amplitudes_m_s2=(2960.0, 1644.0, 800.0, 400.0))
        out.append(rec.replace(data=rec.data * 10 ** (g / 20), step=f"gain {g:.3f} dB"))
    return out


@pytest.mark.parametrize("averaging", ["arithmetic", "energy"])
def test_il_interval_against_a_hand_welch_computation(averaging: str) -> None:
    """3 reference drops (1 dB scatter) against 6 treated drops (3 dB scatter, 6 dB quieter):
    the IL, its interval and its degrees of freedom equal a computation by hand from the
    per-drop levels — scipy.stats' Welch test for the arithmetic mean
    (``ttest_ind(equal_var=False).confidence_interval``), and numpy + ``scipy.stats.t`` for the
    energy mean (delta method: se = (10/ln 10)·s_E/(√n·Ē), ν_i = n_i − 1, Welch–Satterthwaite).
    Unequal counts and scatter make the two sections' standard errors and degrees of freedom
    differ, so mixing them up cannot go unseen."""
    from scipy import stats

    a = analyze_recordings(_scattered_section("ref", 3, 1.0, 0.0, 40), section="ref",
                           averaging=averaging)
    b = analyze_recordings(_scattered_section("trt", 6, 3.0, -6.0, 50), section="trt",
                           averaging=averaging)
    il = insertion_loss(a, b)
    assert il.n_drops == {"ref": 3, "trt": 6}
    for p in ("rail", "sleeper", "ballast"):
        lr = a.positions[p].levels.per_drop_db
        lt = b.positions[p].levels.per_drop_db
        v = il.positions[p]
        if averaging == "arithmetic":
            res = stats.ttest_ind(lr, lt, equal_var=False)
            ci = res.confidence_interval(0.95)
            diff, low, high, dof = lr.mean(0) - lt.mean(0), ci.low, ci.high, res.df
        else:
            er, et = 10 ** (lr / 10), 10 ** (lt / 10)
            diff = 10 * np.log10(er.mean(0)) - 10 * np.log10(et.mean(0))
            se_r = 10 / np.log(10) * er.std(0, ddof=1) / (np.sqrt(3) * er.mean(0))
            se_t = 10 / np.log(10) * et.std(0, ddof=1) / (np.sqrt(6) * et.mean(0))
            se = np.sqrt(se_r**2 + se_t**2)
            dof = se**4 / (se_r**4 / 2 + se_t**4 / 5)
            half = stats.t.ppf(0.975, dof) * se
            low, high = diff - half, diff + half
        np.testing.assert_allclose(v.il_db, diff, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(v.dof, dof, rtol=1e-9)
        np.testing.assert_allclose(v.low_db, low, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(v.high_db, high, rtol=1e-9, atol=1e-9)
        # the same numbers through the array form of the estimator
        est = insertion_loss_from_levels(lr, lt, mode=averaging, confidence=0.95)
        np.testing.assert_allclose(est.low_db, low, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(est.high_db, high, rtol=1e-9, atol=1e-9)
    assert il.to_dict()["positions"]["rail"]["dof"] == pytest.approx(list(il.positions["rail"].dof))


def test_scaling_treated_section_by_k() -> None:
    """Treated = k × reference (same noise scaled too): every band level rises by 20·lg k, so
    IL = −20·lg k exactly (tolerance 1e-9 dB); k = 0.5 → +6.0206 dB."""
    k = 0.5
    a = analyze_recordings(_section("ref"), section="ref")
    b = analyze_recordings(_section("trt", scale=k), section="trt")
    il = insertion_loss(a, b)
    for p in ("rail", "sleeper", "ballast"):
        np.testing.assert_allclose(il.positions[p].il_db, -20 * np.log10(k), atol=1e-9)
    d = il.to_dict()
    assert d["n_drops"] == {"ref": 4, "trt": 4}
    assert set(d["positions"]["rail"]) >= {"il_db", "low_db", "high_db", "reliable"}
    assert len(d["bands"]) == len(d["positions"]["rail"]["il_db"])
    assert d["reference"] == "ref" and d["treated"] == "trt"


def test_clipped_position_flagged_in_il() -> None:
    a = analyze_recordings(_section("ref", clipped=("sleeper",)), section="ref")
    b = analyze_recordings(_section("trt"), section="trt")
    il = insertion_loss(a, b)
    assert il.positions["sleeper"].clipped and not il.positions["rail"].clipped
    assert not np.any(il.positions["sleeper"].reliable)
    assert a.positions["sleeper"].clipped_drops == ("ref-01", "ref-02", "ref-03", "ref-04")
    assert il.to_dict()["positions"]["sleeper"]["clipped"] is True


def test_unequal_windows_are_refused() -> None:
    """Windows of different length would bias the IL by 10·lg(length ratio): refused."""
    a = analyze_recordings(_section("ref"), section="ref", window=WindowSpec(0.05, 1.0))
    b = analyze_recordings(_section("trt"), section="trt", window=WindowSpec(0.05, 0.8))
    with pytest.raises(AnalysisError, match="windows differ"):
        insertion_loss(a, b)


def test_low_snr_bands_unreliable_in_section() -> None:
    """Strong noise (σ = 30 m/s² on the rail): the weak high bands of the synthetic drop (above its
    last mode at 1571 Hz) fall below 10 dB SNR and are unreliable (the SNR itself is too low);
    the resonant 50 Hz band stays reliable, and so do 8 and 40 Hz, whose noise the 0.19 s
    pre-trigger plus the 0.34 s quiet tail of three drops bound (the former rule
    B·T_noise >= 2 rejected them). The 1 Hz band, whose pooled noise estimate holds one degree
    of freedom, is unreliable because the noise estimate is too short, with the pre-trigger
    that would resolve it."""
    from dropkit.dsp._quality import REASON_NOISE_SHORT, REASON_SNR_LOW

    recs = [synthetic_drop(section="n", drop=d, seed=d, noise_m_s2=30.0) for d in range(1, 4)]
    sa = analyze_recordings(recs, section="n")
    pa = sa.positions["rail"]
    assert pa.noise_scaled  # 0.2 s of pre-trigger for a 1 s window
    nominal = list(sa.bands.nominal_hz)
    assert pa.reliable[nominal.index(50.0)] and pa.snr_db[nominal.index(50.0)] > 20
    i = nominal.index(3150.0)
    assert pa.snr_db[i] < 10 and not pa.reliable[i] and pa.reasons[i] == REASON_SNR_LOW
    assert pa.reliable[nominal.index(8.0)] and pa.reliable[nominal.index(40.0)]
    assert not pa.reliable[0] and pa.reasons[0] == REASON_NOISE_SHORT
    assert pa.snr.required_pre_trigger_s[0] > 0.2
    d = sa.to_dict()["positions"]["rail"]
    assert d["reliability_reason"][0] == REASON_NOISE_SHORT and d["reliable"][0] is False


def test_noiseless_record_has_infinite_snr() -> None:
    """A noiseless (simulated) record: the noise stretch is exactly zero, so every band is
    reliable (SNR +inf, printed as null in JSON)."""
    import json

    recs = [synthetic_drop(section="s", drop=1, noise_m_s2=0.0)]
    sa = analyze_recordings(recs, section="s")
    assert np.all(np.isinf(sa.positions["rail"].snr_db))
    assert np.all(sa.positions["rail"].reliable)
    # one drop: no interval; everything JSON-safe (the CLI prints with allow_nan=False)
    il = insertion_loss(sa, analyze_recordings(recs, section="t"))
    d = json.loads(json.dumps(il.to_dict(), allow_nan=False))
    assert d["positions"]["rail"]["low_db"][0] is None
    json.dumps(sa.to_dict(), allow_nan=False)
    json.dumps(sa.recordings[0].to_dict(), allow_nan=False)


def test_repeatability_flags_the_odd_drop_and_exclude_removes_it() -> None:
    """A drop 6 dB louder everywhere deviates from the median by 6 dB > 3 dB: flagged; the others
    (same levels up to 0.1 dB) are not. Excluding it by id removes it from the average."""
    rng = np.random.default_rng(13)
    L = 100 + rng.normal(0, 0.1, (5, len(BANDS)))
    L[2] += 6.0
    ids = [f"d{i}" for i in range(5)]
    rep = repeatability(L, bands=BANDS, drop_ids=ids)
    assert rep.flagged == ("d2",)
    assert rep.deviation_db[2] == pytest.approx(6.0, abs=0.3)
    recs = _section("ref")
    loud = recs[1].replace(data=recs[1].data * 2.0, step="louder")
    recs[1] = loud
    sa = analyze_recordings(recs, section="ref")
    assert sa.positions["rail"].repeatability.flagged == ("ref-02",)
    sb = analyze_recordings(recs, section="ref", exclude=("ref-02",))
    assert sb.excluded == ("ref-02",) and "ref-02" not in sb.drop_ids
    assert sb.positions["rail"].repeatability.flagged == ()
