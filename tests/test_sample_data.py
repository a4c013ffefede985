"""The committed SYNTHETIC sample campaign (sample_data/, made by sample_data/generate.py from the
simulator): it ingests cleanly, its CSV and MCAP drops carry the same signal model, and the
acquisition artefacts are where sample_data/README.md says they are."""

from __future__ import annotations

import importlib.util
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import welch

from dropkit.store import Store

SAMPLE_DIR = Path(__file__).parents[1] / "sample_data"
MANIFEST = SAMPLE_DIR / "campaign.toml"


def _generator():
    spec = importlib.util.spec_from_file_location("sample_generate_t", SAMPLE_DIR / "generate.py")
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


gen = _generator()


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> tuple[Store, list]:
    st = Store(tmp_path_factory.mktemp("sample") / "store")
    return st, st.ingest_manifest(MANIFEST)


def test_campaign_ingests_cleanly(store):
    """Every file of the manifest is ingested, with the manifest's channel positions, 10 kHz,
    0.5 s pre-trigger + 1.2 s (README: 17 000 samples), 5 drops per section, nothing clipped
    (model peaks ≈ 270 g rail, 33 g sleeper, 7 g ballast against the 1000 / 100 / 50 g ranges)."""
    st, results = store
    manifest = tomllib.loads(MANIFEST.read_text(encoding="utf-8"))
    entries = {(e["section"], e["drop"]): e for e in manifest["recordings"]}
    assert [r.status for r in results] == ["ingested"] * len(entries), [r.error for r in results]
    assert len(entries) == 10  # README: 2 sections × 5 drops
    for r in results:
        e = entries[(r.section, r.drop)]
        assert [c.position for c in r.channels] == ["rail", "sleeper", "ballast"]
        assert {c.name: c.position for c in r.channels} == e["channels"]
        assert r.fs_hz == 10_000.0 and r.n_samples == 17_000 and not r.salvaged
        assert not any(c.clipped for c in r.channels)
    for section in ("nomat", "mat"):
        infos = st.recordings(section=section)
        assert [i.drop for i in infos] == [1, 2, 3, 4, 5]
        assert {Path(i.source).suffix for i in infos} == {".csv", ".mcap"}  # both formats
    camp = st.campaign()
    assert (camp["reference_section"], camp["treated_section"]) == ("nomat", "mat")
    assert camp["synthetic"] is True


def _first_rail_peak(rail_m_s2: np.ndarray, fs_hz: float) -> float:
    """|peak| of the rail within 10 ms after the first contact at 0.5 s, DC (pre-trigger mean)
    removed."""
    i0 = int(round(0.5 * fs_hz))
    x = rail_m_s2 - rail_m_s2[: int(0.45 * fs_hz)].mean()
    return float(np.max(np.abs(x[i0 - 20: i0 + int(0.01 * fs_hz)])))


def test_csv_and_mcap_drops_carry_the_same_signal_model(store):
    """The no-mat drops, CSV (1–3, in g) and MCAP (4–5, m/s²), all have the first-impact rail
    peak of the simulator on the no-mat site at a drop height in 24–26 mm (README: 25 ± 1 mm).

    Independent truth: two simulator runs in this test, at 24 and 26 mm (the peak grows with
    the height; Hertz impact F ∝ h^0.6). Tolerance 6 m/s² on each side: 5 σ of the rail noise
    (README: 0.015 (m/s²)/√Hz over 4.5 kHz ≈ 1.0 m/s² rms) plus the 0.3 m/s² hum amplitude;
    the DC offset is removed with the pre-trigger mean. The span 24–26 mm is ≈ 5 % of the peak,
    so a unit error (g vs m/s²: ×9.8) or a different source fails.
    """
    from dropkit.sim import simulate_drop

    bounds = []
    for h in (0.024, 0.026):
        sim = simulate_drop(gen.site_params(mat=False, height_m=h), mat=False, duration_s=0.55,
                            pre_trigger_s=0.5)
        bounds.append(_first_rail_peak(sim.recording.signal("rail"), sim.recording.fs_hz))
    lo, hi = sorted(bounds)
    assert hi / lo > 1.02  # the height scatter is visible in the peak
    st, _ = store
    peaks = {}
    for info in st.recordings(section="nomat"):
        rec = st.load(info.id)
        peaks[(info.drop, Path(info.source).suffix)] = _first_rail_peak(rec.signal("rail"),
                                                                       rec.fs_hz)
    assert {s for _, s in peaks} == {".csv", ".mcap"}
    for key, p in peaks.items():
        assert lo - 6.0 <= p <= hi + 6.0, (key, p, lo, hi)


@pytest.mark.parametrize("position", ["rail", "sleeper", "ballast"])
def test_noise_and_mains_hum_where_the_readme_says(store, position):
    """Pre-trigger (first 0.45 s, before the DSP's event window) of the five treated-section
    drops (3 CSV, 2 MCAP): white noise of the README's density, a 50 Hz line of the README's
    amplitude on top.

    Expected values: README / generate.py constants (noise density and hum amplitude per
    position). Line power = A²/2 (a sine), read as the PSD integral over 40–60 Hz minus the
    noise floor there. Welch, 2048-sample Hann segments (3 per record): the sine × noise cross
    term scatters one record's line power by ≈ 15 % (1 σ, seen over these records), so the
    check is on the mean over the 5 drops (≈ 7 %) with 25 % tolerance; the noise floor (mean
    PSD over 200–2000 Hz, inside the DAQ passband) scatters ≈ 5 % per record, so 10 % on the
    mean. Per record: the strongest line in 20–1000 Hz is at 50 Hz and > 10 dB above the floor
    (expected ≈ 15 dB: A²/2 against density² × the Hann bin's noise bandwidth).
    """
    st, _ = store
    infos = st.recordings(section="mat")
    assert {Path(i.source).suffix for i in infos} == {".csv", ".mcap"}
    a_hum = gen.HUM_AMPLITUDE_M_S2[position]
    density = gen.NOISE_DENSITY_M_S2_RTHZ[position]
    floors, lines = [], []
    for info in infos:
        rec = st.load(info.id)
        pre = rec.signal(position)[: int(0.45 * rec.fs_hz)]
        f, p = welch(pre, fs=rec.fs_hz, nperseg=2048, detrend="constant")
        df = f[1] - f[0]
        floor = p[(f >= 200.0) & (f <= 2000.0)].mean()
        audio = (f >= 20.0) & (f <= 1000.0)
        assert abs(f[audio][np.argmax(p[audio])] - gen.MAINS_HZ) <= df, info.source
        line = (f >= 40.0) & (f <= 60.0)
        assert p[line].max() > 10 * floor, info.source
        floors.append(floor)
        lines.append((p[line].sum() - floor * line.sum()) * df)
    assert np.mean(floors) == pytest.approx(density**2, rel=0.10)
    assert np.mean(lines) == pytest.approx(a_hum**2 / 2, rel=0.25)


#: tolerances of a re-run of the generator against the committed files (the same seeds, so the
#: same noise, drop heights, DC and hum; only the simulator's arithmetic differs between CPUs,
#: BLAS kernels and versions). None is looser than the reduced model's own accuracy target
#: against the full model (docs/benchmarks-simulate.md: band levels within 0.2 dB, peak force
#: and bounce within 1 %): a re-run must agree with the files at least as well as the reduced
#: model agrees with the full one. Measured: ≤ 0.013 dB, ≤ 0.09 %, 0 samples, 0 mm (the files
#: were written before the Krylov deflation became round-off safe, sim/_reduction.py; between
#: OpenBLAS core types a re-run now differs by ≈ 3e-9 of the peak). A ±10 % mat stiffness
#: moves the mat section by 0.85–1.8 dB, 7–14 % and 0.1 mm.
LEVEL_TOL_DB = 0.1  # per 1/3-octave band with a reliable SNR, per position
PEAK_TOL = 0.01  # relative, the first peak of each impact per position
ONSET_TOL_S = 0.15e-3  # impact onsets: one sample at 10 kHz and a margin
#: flight height before each bounce: the DSP's estimate moves ≈ 0.012 mm per sample (0.1 ms)
#: of flight time at the 2.7 mm first bounce (dh/dt = g t/4, t = 47 ms), so ≈ 2 samples
FLIGHT_TOL_M = 0.02e-3


@pytest.fixture(scope="module")
def regenerated() -> dict[tuple[str, int], object]:
    """The generator's recordings, in its order (one random stream over all drops)."""
    rng = np.random.default_rng(gen.SEED)
    return {("mat" if mat else "nomat", d): gen.field_drop(mat=mat, drop=d, rng=rng)
            for mat in (False, True) for d in range(1, gen.N_DROPS + 1)}


@pytest.mark.parametrize("section", ["nomat", "mat"])
def test_generator_reproduces_the_files_within_physical_tolerances(store, regenerated, section):
    """A re-run of sample_data/generate.py gives, drop by drop, what the committed files give
    through dropkit's DSP (dropkit.dsp.analyze_recording: the impacts, their peaks, the flight
    heights of the bounces, the event-window band levels), within the tolerances above; never a
    comparison of simulated samples, which depend on the CPU's BLAS kernels at round-off."""
    from dropkit.dsp._campaign import analyze_recording

    st, _ = store
    for info in st.recordings(section=section):
        key = f"{section} drop {info.drop}"
        got = analyze_recording(st.load(info.id))
        want = analyze_recording(regenerated[(section, info.drop)])
        gi, wi = got.impacts.impacts, want.impacts.impacts
        assert len(gi) == len(wi) >= 2, key
        np.testing.assert_allclose([i.onset_s for i in gi], [i.onset_s for i in wi], rtol=0,
                                   atol=ONSET_TOL_S, err_msg=key)
        np.testing.assert_allclose([i.flight_before_m or 0.0 for i in gi],
                                   [i.flight_before_m or 0.0 for i in wi], rtol=0,
                                   atol=FLIGHT_TOL_M, err_msg=key)
        for pos in ("rail", "sleeper", "ballast"):
            np.testing.assert_allclose([i.peaks[pos].abs_peak_m_s2 for i in gi],
                                       [i.peaks[pos].abs_peak_m_s2 for i in wi], rtol=PEAK_TOL,
                                       err_msg=f"{key} {pos}")
            ok = got.snr[pos].reliable & want.snr[pos].reliable
            assert ok.sum() >= 10, (key, pos)  # most of the 2 Hz – 4 kHz bands
            np.testing.assert_allclose(got.levels[pos].level_db[ok],
                                       want.levels[pos].level_db[ok], rtol=0, atol=LEVEL_TOL_DB,
                                       err_msg=f"{key} {pos}")
