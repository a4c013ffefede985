"""Studies on a real Dask LocalCluster (2 worker processes, 1 thread each, one per module).

Short records (0.3 s, a 0.2 s event window) and 2–6 samples or grid points per study keep the
module fast; the statistics are checked against closed forms in test_studies_variability.py.
"""

from __future__ import annotations

import json
import os
import signal

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from dropkit.studies.spec import (
    MonteCarloSpec,
    SimSettings,
    SweepSpec,
    parse_cov,
    parse_metric,
    parse_range,
)

distributed = pytest.importorskip("distributed")

SIM = SimSettings(duration_s=0.3, window_length_s=0.2)
SPEC = MonteCarloSpec(
    n=3, seed=11, covs=(parse_cov("pad.stiffness_n_m=0.3"), parse_cov("ballast.stiffness_n_m=0.2")),
    hanging_fraction=0.1, drop_height_sd_m=5e-4, paired=False, sim=SIM)


@pytest.fixture(scope="module")
def reference_run(client, tmp_path_factory):
    """SPEC on both workers: the result every other run must reproduce byte for byte."""
    from dropkit.studies.montecarlo import run_montecarlo

    store = tmp_path_factory.mktemp("ref")
    return run_montecarlo(SPEC, store=store, client=client), store


def _file_bytes(store, result):
    return (store / result.run.info.parquet_path).read_bytes()


def test_montecarlo_stores_one_row_per_sample_and_its_percentiles(reference_run):
    """Percentiles against numpy on the stored samples; the catalog row holds the spec."""
    result, store = reference_run
    t = pq.read_table(store / result.run.info.parquet_path)
    assert t.column("sample").to_pylist() == list(range(SPEC.n))
    d = result.to_dict()
    assert set(d) == {"study_id", "n", "seed", "spec", "bands", "positions", "levels",
                      "coverage", "runtime_s", "workers"}
    assert d["n"] == 3 and d["seed"] == 11 and d["workers"] == 2 and d["coverage"] is None
    assert len(d["bands"][0]) == 2 and {"nominal_hz", "centre_hz"} == set(d["bands"][0])
    for p in ("rail", "sleeper", "ballast"):
        il = np.array(t.column(f"il_{p}_db").to_pylist())
        assert il.shape == (3, len(d["bands"]))
        for q in (5, 50, 95):
            np.testing.assert_array_equal(d["positions"][p][f"p{q}_db"],
                                          np.percentile(il, q, axis=0))
        lv = np.array(t.column(f"treated_{p}_level_db").to_pylist())
        np.testing.assert_array_equal(d["levels"]["treated"][p]["p50_db"],
                                      np.median(lv, axis=0))
        # IL of each sample is the difference of its stored levels
        ref = np.array(t.column(f"reference_{p}_level_db").to_pylist())
        np.testing.assert_array_equal(il, ref - lv)
    # the varied sample really varies: p5 < p95 somewhere
    assert np.any(np.array(d["positions"]["rail"]["p95_db"])
                  > np.array(d["positions"]["rail"]["p5_db"]) + 0.1)
    info = result.run.info
    assert (info.kind, info.n, info.seed) == ("montecarlo", 3, 11)
    assert info.spec["covs"] == {"ballast.stiffness_n_m": 0.2, "pad.stiffness_n_m": 0.3}


def test_montecarlo_summary_prints_the_percentiles(reference_run):
    """What `dropkit montecarlo` prints: the study line, then p5 / p50 / p95 per band."""
    res, _ = reference_run
    line, table = res.summary()
    assert line.startswith(f"study {res.run.study_id}: n = {SPEC.n}")
    assert len(table.rows) == len(res.bands)
    p = next(iter(res.il))
    assert table.rows[3][1] == " / ".join(f"{res.il[p][k][3]:.1f}"
                                          for k in ("p5_db", "p50_db", "p95_db"))


def test_predicted_band_for_the_report(reference_run):
    """The report's band is the study's percentiles, aligned by nominal band frequency; the
    overlay shades exactly [p5, p95]."""
    from matplotlib.figure import Figure

    from dropkit.plot._figures import draw_predicted_band
    from dropkit.studies.band import predicted_band

    result, store = reference_run
    band = predicted_band(store, result.run.study_id[:6])
    d = result.to_dict()
    assert band.study_id == d["study_id"] and band.n == 3
    np.testing.assert_array_equal(band.positions["rail"]["p95_db"],
                                  d["positions"]["rail"]["p95_db"])
    nominal = [d["bands"][3]["nominal_hz"], 7.0, d["bands"][10]["nominal_hz"]]
    on = band.on_bands("rail", np.array(nominal))
    assert on["p5_db"][0] == d["positions"]["rail"]["p5_db"][3] and np.isnan(on["p5_db"][1])
    assert on["p50_db"][2] == d["positions"]["rail"]["p50_db"][10]
    ax = Figure().subplots()
    all_bands = band.on_bands("sleeper", band.nominal_hz)
    draw_predicted_band(ax, band.centre_hz, all_bands, label=band.label)
    y = ax.collections[0].get_paths()[0].vertices[:, 1]
    assert y.min() == pytest.approx(min(all_bands["p5_db"]), abs=1e-12)
    assert y.max() == pytest.approx(max(all_bands["p95_db"]), abs=1e-12)
    # the report's IL figure draws it when given, and only then
    from dropkit.plot._figures import IlPanel, il_figure

    nb = len(band.nominal_hz)
    panel = IlPanel("sleeper", band.centre_hz, band.centre_hz / 1.12, band.centre_hz * 1.12,
                    all_bands["p50_db"], all_bands["p5_db"], all_bands["p95_db"],
                    np.ones(nb, bool), None)
    plain = il_figure([panel], fmax_hz=600.0, interval_label="95 % interval")
    with_band = il_figure([panel], fmax_hz=600.0, interval_label="95 % interval",
                          predicted_bands={"sleeper": all_bands}, band_label=band.label)
    assert with_band != plain
    assert plain == il_figure([panel], fmax_hz=600.0, interval_label="95 % interval",
                              predicted_bands={"rail": all_bands})


def test_one_worker_gives_byte_identical_results(client, reference_run, tmp_path):
    from dropkit.studies.montecarlo import run_montecarlo

    result, store = reference_run
    one = sorted(client.scheduler_info()["workers"])[:1]
    r1 = run_montecarlo(SPEC, store=tmp_path, client=client, restrict_to=one)
    assert r1.run.study_id == result.run.study_id
    assert _file_bytes(tmp_path, r1) == _file_bytes(store, result)


def test_resume_after_an_interruption_and_rerun_is_a_noop(client, reference_run, tmp_path):
    from dropkit.studies.montecarlo import run_montecarlo

    result, store = reference_run

    class Stop(Exception):
        pass

    def stop(rows):
        raise Stop

    with pytest.raises(Stop):
        run_montecarlo(SPEC, store=tmp_path, client=client, on_chunk=stop)
    parts = list((tmp_path / "studies").glob("*.parts/*.parquet"))
    assert len(parts) == 1
    done_before = pq.read_table(parts[0]).num_rows
    r2 = run_montecarlo(SPEC, store=tmp_path, client=client)
    assert (r2.run.resumed, r2.run.computed) == (done_before, SPEC.n - done_before)
    assert _file_bytes(tmp_path, r2) == _file_bytes(store, result)
    r3 = run_montecarlo(SPEC, store=tmp_path, client=client)
    assert r3.run.computed == 0 and r3.to_dict()["positions"] == result.to_dict()["positions"]


@pytest.fixture(scope="module")
def measured(reference_run):
    """The deterministic pair of drops (no variability), stored twice per section as the
    "measured" sections nomat / mat next to the varied study; returns the two recordings."""
    from dropkit.sim import load_params, simulate_drop
    from dropkit.store import Store

    _, store = reference_run
    p = load_params(None)
    recs = {name: simulate_drop(p, mat=mat, duration_s=SIM.duration_s).recording
            for name, mat in (("nomat", False), ("mat", True))}
    st = Store(store)
    for name, rec in recs.items():
        for drop in (1, 2):
            assert st.add(rec, section=name, drop=drop, source_name=f"{name}-{drop}",
                          source_bytes=f"{name}-{drop}".encode()).ok
    st.close()
    return recs


def test_cov_zero_reproduces_the_deterministic_il_and_coverage(client, reference_run, measured,
                                                               tmp_path):
    """CoV 0, no hanging, no height scatter: every sample is the deterministic pair, so
    p5 = p50 = p95 = the IL of simulate_drop + analyze_recordings + insertion_loss (0.05 dB).
    Then those deterministic drops, stored as measured sections next to the varied study, give
    its coverage: per position, the reliable bands where p5 <= IL <= p95 (counted here)."""
    from dropkit.dsp._campaign import analyze_recordings
    from dropkit.dsp._il import insertion_loss
    from dropkit.dsp._window import WindowSpec
    from dropkit.studies.montecarlo import run_montecarlo

    spec = MonteCarloSpec(n=2, covs=(parse_cov("pad.stiffness_n_m=0"),), sim=SIM)
    d = run_montecarlo(spec, store=tmp_path, client=client).to_dict()
    w = WindowSpec(pre_s=SIM.window_pre_s, length_s=SIM.window_length_s)
    sec = {name: analyze_recordings([rec], section=name, window=w)
           for name, rec in measured.items()}
    il = insertion_loss(sec["nomat"], sec["mat"])
    for pos, v in il.positions.items():
        for q in ("p5_db", "p50_db", "p95_db"):
            np.testing.assert_allclose(d["positions"][pos][q], v.il_db, rtol=0, atol=0.05)

    _, store = reference_run
    c = run_montecarlo(SPEC, store=store, client=client, compare_with_store=True,
                       reference="nomat", treated="mat")
    assert c.run.computed == 0  # the stored study, not a new one
    band = c.to_dict()["positions"]
    total = inside = 0
    for pos, v in il.positions.items():
        lo, hi = np.array(band[pos]["p5_db"]), np.array(band[pos]["p95_db"])
        ok = v.reliable & np.isfinite(v.il_db)
        k = int(np.sum((lo <= v.il_db) & (v.il_db <= hi) & ok))
        assert c.coverage["positions"][pos]["n_reliable"] == int(ok.sum())
        assert c.coverage["positions"][pos]["n_inside"] == k
        total, inside = total + int(ok.sum()), inside + k
    assert total > 0 and c.coverage["share"] == inside / total


def test_report_study_adds_the_band_to_the_il_figure(reference_run, measured, tmp_path):
    """`dropkit report --study ID`: the IL figure differs from the one without the study, and
    nothing else in the exported figures does."""
    from dropkit.cli import app

    result, store = reference_run
    figs = {}
    for name, extra in (("plain", []), ("study", ["--study", result.run.study_id[:8]])):
        out = tmp_path / name
        r = CliRunner().invoke(app, [
            "report", "--store", str(store), "--reference", "nomat", "--treated", "mat",
            "--predicted-reference", "nomat", "--predicted-treated", "mat", "--pre", "0.05",
            "--length", "0.2", "--out", str(out / "r.pdf"), "--export-data", str(out), *extra],
            env={"SOURCE_DATE_EPOCH": "1773964800"})
        assert r.exit_code == 0, r.output
        figs[name] = {f.name: f.read_bytes() for f in sorted((out / "figures").glob("*.svg"))}
    assert figs["plain"].keys() == figs["study"].keys()
    assert [k for k in figs["plain"] if figs["plain"][k] != figs["study"][k]] == ["il.svg"]


def test_sweep_trend_flat_parameter_and_heat_map(client, tmp_path):
    """Grid: mat bedding modulus (3, log) × site.seed (2). site.seed does nothing while every
    scatter is 0, so the IL is identical along it; a softer mat lowers the mat resonance, the
    band of minimum IL below 63 Hz (f ∝ √k)."""
    from dropkit.studies.chart import write_chart
    from dropkit.studies.sweep import run_sweep

    spec = SweepSpec(params=(parse_range("mat.bedding_modulus_n_m3=5e6:8e7:3:log"),
                             parse_range("site.seed=0:1:2")),
                     metrics=(parse_metric("f_il_min:8:63"), parse_metric("bounce_mm")),
                     sim=SimSettings(duration_s=0.45, window_length_s=0.3))
    res = run_sweep(spec, store=tmp_path, client=client)
    il = res.column("il_rail_db").reshape(3, 2, -1)
    assert np.array_equal(il[:, 0], il[:, 1])
    f = res.metric("f_il_min:8:63", "rail")[:, 0]
    assert np.all(np.diff(f) >= 0) and f[-1] > f[0]
    paths = write_chart(res, tmp_path / "chart.svg")
    assert paths[0].read_bytes().startswith(b"<?xml") and paths[1].stat().st_size > 0
    d = res.to_dict()
    assert len(d["points"]) == 6 and d["params"][1]["values"] == [0.0, 1.0]
    (table,) = res.summary()  # what `dropkit sweep` prints: one row per grid point
    assert [c.header for c in table.cols[:2]] == ["mat.bedding_modulus_n_m3", "site.seed"]
    assert [float(r[2]) for r in table.rows] == pytest.approx(
        np.ravel(res.metric("f_il_min:8:63", "rail")), rel=1e-2)


def test_cli_montecarlo_and_sweep_on_a_scheduler(client, tmp_path):
    from dropkit.cli import app

    addr = client.scheduler.address
    runner = CliRunner()
    common = ["--store", str(tmp_path), "--scheduler", addr, "--duration", "0.3",
              "--length", "0.2", "--json"]
    r = runner.invoke(app, ["montecarlo", "--n", "2", "--cov", "pad.stiffness_n_m=0.1",
                            "--seed", "3", *common])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["n"] == 2 and d["spec"]["covs"] == {"pad.stiffness_n_m": 0.1}
    assert set(d["positions"]["rail"]) == {"p5_db", "p50_db", "p95_db"}
    r = runner.invoke(app, ["sweep", "--param", "mat.damping_n_s_m=1e4:2e4:2",
                            "--metric", "il_mean:40:125", "--target", "il_mean:40:125>=0",
                            "--out", str(tmp_path / "s.svg"), *common])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert len(d["points"]) == 2 and len(d["target"]["met"]) == 2
    assert (tmp_path / "s.svg").is_file() and (tmp_path / "s.png").is_file()


def test_a_killed_worker_does_not_lose_samples(client, reference_run, tmp_path):
    """SIGKILL one worker process after the first chunk: its tasks are re-run elsewhere and the
    study completes with every sample, identical to the undisturbed run."""
    from dropkit.studies.montecarlo import run_montecarlo

    result, store = reference_run
    pids = client.run(os.getpid)
    killed = []

    def kill(rows):
        if not killed:
            pid = sorted(pids.values())[0]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    r = run_montecarlo(SPEC, store=tmp_path, client=client, on_chunk=kill)
    assert killed and r.run.computed == SPEC.n
    assert _file_bytes(tmp_path, r) == _file_bytes(store, result)


def test_map_chunks_keeps_a_bounded_number_of_tasks_in_flight(client):
    """200 chunks with at most 4 in flight: the cluster never holds more than 4 of them, and
    every chunk arrives once."""
    from dropkit.studies._engine import map_chunks

    seen, held = [], []

    def got(rows, _s):
        seen.extend(r["sample"] for r in rows)
        held.append(sum(1 for k in client.futures if str(k).startswith("bounded-")))

    map_chunks(client, lambda c, **_kw: ([{"sample": i} for i in c], 0.0),
               [[i] for i in range(200)], key_prefix="bounded", on_chunk=got, in_flight=4)
    assert sorted(seen) == list(range(200))
    assert max(held) <= 4, max(held)
