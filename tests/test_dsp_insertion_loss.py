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
from dropkit.dsp.synthetic import synthetic_drop
from dropkit.dsp.window import WindowSpec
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


@pytest.mark.parametrize("mode", ["arithmetic", "energy"])
@pytest.mark.parametrize(("n_ref", "n_tr", "s_ref", "s_tr"), [(5, 5, 1.5, 1.5), (3, 6, 1.0, 2.5)])
def test_interval_coverage_on_synthetic_drops(mode: str, n_ref: int, n_tr: int, s_ref: float,
                                              s_tr: float) -> None:
    """Coverage of the 95 % IL interval (Welch–Satterthwaite t; energy mean via the delta method)
    over 4000 synthetic experiments with normally scattered drop levels (σ in dB, as measured drop
    scatter is). True IL: μ_ref − μ_tr for the arithmetic mean; for the energy mean the level of the
    expected energy, μ + σ²·ln10/20 per section (log-normal mean). Accept 0.95 ± 0.02: the binomial
    standard error of the estimate is 0.0034 (so ±6 SE) and leaves room for the Welch and delta
    approximations, which a broken interval (e.g. se of one section only, or z instead of t with
    n = 3) misses by ≥ 0.04."""
    rng = np.random.default_rng(12)
    k = 4000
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
    assert coverage == pytest.approx(0.95, abs=0.02)


def _section(name: str, *, scale: float = 1.0, seeds: range = range(4),
             clipped: tuple[str, ...] = ()) -> list[Recording]:
    out = []
    for s in seeds:
        rec = synthetic_drop(section=name, drop=s + 1, seed=s, clipped=clipped,
                             amplitudes_m_s2=(2960.0, 1644.0, 800.0, 400.0))
        out.append(rec.replace(data=rec.data * scale, step=f"scale {scale}"))
    return out


def test_il_of_a_section_against_itself_is_zero() -> None:
    """Same recordings in both sections: IL = 0 in every band (rounding 1e-9 dB); interval
    contains 0 (symmetric around it)."""
    a = analyze_recordings(_section("a"), section="a")
    b = analyze_recordings(_section("a"), section="b")
    il = insertion_loss(a, b)
    for p in ("rail", "sleeper", "ballast"):
        np.testing.assert_allclose(il.positions[p].il_db, 0.0, atol=1e-9)
        assert np.all(il.positions[p].low_db <= 0) and np.all(il.positions[p].high_db >= 0)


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
    from dropkit.dsp.quality import REASON_NOISE_SHORT, REASON_SNR_LOW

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
