"""Benchmark: the default two-stage calibration of the sample campaign, and interval coverage.

    python benchmarks/calibrate.py [--workers 2] [--starts 6] [--coverage 0] [--no-fit]
        [--model-error-db 1] [--coverage-out F] [--summarize F] [--baseline] [--holdout ID ...]

Ingests ``sample_data/`` into a temporary store, runs the default fit (``dropkit calibrate``'s
defaults: the discrepancy-weighted refits and the joint posterior) on a LocalCluster of
``--workers`` processes and prints the wall time, the evaluations, each key against the site's
value (``sample_data/generate.py``), the discrepancy, adequacy and predictive checks and the rms
level difference before and after, with the stage fits alone (no discrepancy, no posterior)
measured in the same run as the baseline (``--baseline``).
``--coverage N`` repeats a synthetic recovery N times (simulator at known parameters, fresh
sensor noise and drop heights each time, and with ``--model-error-db`` σ_m > 0 a fresh model
error of the size the objective assumes, :func:`perturbed`), one Dask task per campaign, and
prints per parameter and pooled how often the 68 % and 95 % intervals hold the truth, with the
binomial standard error; ``--coverage-out F`` appends each campaign's result to F as it ends
and ``--summarize F`` prints the summary of such a file.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "tests"), str(ROOT / "benchmarks")]

from campaigns import interval_coverage, read_rows, run_campaigns  # noqa: E402

#: the sample campaign's site (sample_data/generate.py): the mat's 2.8544e7 N/m on the isolated
#: pyramid area is 3.01e7 N/m³ on the shipped geometry's 0.948 m²
SITE = {"subgrade.stiffness_n_m": 7.75e7, "pad.damping_n_s_m": 9.75e4,
        "mat.damping_n_s_m": 1.36e4, "mat.bedding_modulus_n_m3": 3.01e7}


def _fit(store, workers: int, starts: int, posterior: bool = True, holdout=()):
    from distributed import Client, LocalCluster

    from dropkit.studies._calibrate import CalibrationSpec, calibrate_store, dask_evaluator

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        t0 = time.perf_counter()
        res, _, _ = calibrate_store(store, CalibrationSpec(starts=starts, posterior=posterior,
                                                           holdout=tuple(holdout)),
                                    evaluator=lambda task: dask_evaluator(task, client))
        return res, time.perf_counter() - t0


def _print_fit(res, wall: float, label: str) -> None:
    n = res.n_evaluations
    print(f"{label}: {wall:.1f} s, {n} section evaluations (3 drops each)")
    doc = res.to_dict()
    for key, p in doc["params"].items():
        site = SITE.get(key)
        mark = "" if site is None else (
            f"  site {site:.3g} " + ("inside" if p["low_95"] <= site <= p["high_95"] else
                                     "OUTSIDE"))
        mark += f"; {p['model_form']}" if p.get("model_form") else ""
        print(f"  {p.get('stage', ''):9s} {key:30s} {p['initial']:10.4g} -> {p['value']:10.4g} "
              f"[{p['low_95']:.3g}, {p['high_95']:.3g}] {p['verdict']}{mark}")
    for when in ("before", "after"):
        print(f"  rms dB {when}: " + "; ".join(
            f"{sec}: " + ", ".join(f"{p} {v:.2f}" for p, v in pos.items())
            for sec, pos in res.rms_db[when].items()))
    if res.posterior is not None:
        post = res.posterior
        for sec, d in post.discrepancy["sections"].items():
            print(f"  discrepancy {sec}: sigma {d['sigma_db']} dB [{d['sigma_low_db']:.2f}, "
                  f"{d['sigma_high_db']:.2f}], ell {d['correlation_octaves']}, rho "
                  f"{d['position_correlation']}, refits {d['refits']}")
        print(f"  adequacy: {post.adequacy['verdict']}; " + "; ".join(
            f"{sec} p {a['p_value']:.3f}, not followed: {a['positions_not_followed']}"
            for sec, a in post.adequacy["sections"].items()))
        print(f"  predictive band: fitted {post.holdout['fitted']}, held out "
              f"{post.holdout['held_out']}")
        print(f"  sampler: {post.sampler}")
        print(f"  emulator: {post.emulator}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--starts", type=int, default=6)
    ap.add_argument("--baseline", action="store_true",
                    help="also run the stage fits alone (no discrepancy, no posterior)")
    ap.add_argument("--holdout", nargs="*", default=(), help="recording ids left out")
    ap.add_argument("--coverage", type=int, default=0, help="synthetic repetitions")
    ap.add_argument("--model-error-db", type=float, default=1.0,
                    help="model error carried by the coverage campaigns (0: model-exact)")
    ap.add_argument("--coverage-out", type=Path, help="append each repetition (JSON lines)")
    ap.add_argument("--no-fit", action="store_true", help="skip the sample-campaign fit")
    ap.add_argument("--summarize", type=Path, help="only summarise a --coverage-out file")
    args = ap.parse_args()
    if args.summarize:
        rows = read_rows(args.summarize)
        print(f"{len(rows)} repetitions from {args.summarize}")
        print("\n".join(interval_coverage(rows)))
        return
    cov = dict(workers=args.workers, model_error_db=args.model_error_db, out=args.coverage_out)
    if args.no_fit:
        _coverage(args.coverage, **cov)
        return

    from dropkit.store import Store

    with tempfile.TemporaryDirectory() as tmp:
        store = Store(Path(tmp) / "store")
        store.ingest_manifest(ROOT / "sample_data" / "campaign.toml")
        res, wall = _fit(store, args.workers, args.starts, holdout=args.holdout)
        _print_fit(res, wall, f"calibration with discrepancy and joint posterior, "
                   f"{args.starts} starts, {args.workers} workers")
        if args.baseline:
            res0, wall0 = _fit(store, args.workers, args.starts, posterior=False)
            _print_fit(res0, wall0, "baseline: the stage fits alone (independent bands, 1 dB "
                       "floor, stage 2 conditional on stage 1)")
            print(f"ratio: {wall / wall0:.2f}x the stage fits' time")
    if args.coverage:
        _coverage(args.coverage, **cov)


def perturbed(t, rng: np.random.Generator, model_error_db: float):
    """``t`` with a model error of the size the objective assumes: every band level of every
    position offset by an independent N(0, ``model_error_db``) (the same offset on each drop: a
    site the model class cannot represent), the flight time by N(0, 1 ms) and the ln peak
    ratio by N(0, 0.15) (their stated σ)."""
    from dataclasses import replace

    from dropkit.studies._fit import FLIGHT_SIGMA_S, PEAK_RATIO_SIGMA
    from dropkit.studies._targets import PositionTarget

    if model_error_db == 0:
        return t
    pos = {}
    for p, pt in t.positions.items():
        off = model_error_db * rng.standard_normal(pt.level_db.size)
        pos[p] = PositionTarget(level_db=pt.level_db + off, se_db=pt.se_db,
                                per_drop_db=pt.per_drop_db + off)
    d_flight = FLIGHT_SIGMA_S * rng.standard_normal()
    d_ratio = PEAK_RATIO_SIGMA * rng.standard_normal()

    def shift(v, d):
        return None if v is None else v + d

    return replace(t, positions=pos, flight_s=shift(t.flight_s, d_flight),
                   per_drop_flight_s=tuple(shift(v, d_flight) for v in t.per_drop_flight_s),
                   log_peak_ratio=shift(t.log_peak_ratio, d_ratio),
                   per_drop_log_peak_ratio=tuple(shift(v, d_ratio)
                                                 for v in t.per_drop_log_peak_ratio))


def coverage_repetition(i: int, model_error_db: float) -> dict:
    """One synthetic campaign (seeds from ``i``), calibrated: each fitted key's truth, value,
    intervals and verdict (a Dask task: imports inside)."""
    sys.path[:0] = [str(ROOT / "tests"), str(ROOT / "benchmarks")]
    from campaigns import synthetic_section
    from dropkit.sim import load_params
    from dropkit.studies._calibrate import CalibrationSpec, calibrate_sections
    from test_studies_calibrate import BANDS_HZ, TRUTH

    t0 = time.perf_counter()
    ref_truth = {k: v for k, v in TRUTH.items() if not k.startswith("mat.")}
    ref = synthetic_section(load_params(overrides=ref_truth), mat=False, section="ref",
                            seed=100 + i)
    tr = synthetic_section(load_params(overrides=TRUTH), mat=True, section="tr", seed=200 + i)
    rng = np.random.default_rng(300 + i)
    res = calibrate_sections(ref, tr, CalibrationSpec(fit=tuple(TRUTH), starts=1,
                                                      bands_hz=BANDS_HZ, posterior=False),
                             perturb_targets=lambda t: perturbed(t, rng, model_error_db))
    out = {"repetition": i, "model_error_db": model_error_db, "params": {},
           "chi2": {s.name: [s.chi2_after, s.n_residuals] for s in res.stages},
           "n_evaluations": res.n_evaluations, "runtime_s": time.perf_counter() - t0}
    for s in res.stages:
        for e in s.estimates:
            out["params"][e.key] = {"truth": TRUTH[e.key], "value": e.value,
                                    "low_68": e.low_68, "high_68": e.high_68,
                                    "low_95": e.low_95, "high_95": e.high_95,
                                    "se_log": e.se_log, "verdict": e.verdict, "stage": s.name}
    return out


def _coverage(n: int, *, workers: int, model_error_db: float, out: Path | None) -> None:
    """Coverage of the 68 % and 95 % intervals over ``n`` synthetic campaigns, one Dask task
    each on ``workers`` processes; each result appended to ``out`` (JSON lines) as it ends."""
    t0 = time.perf_counter()
    rows = run_campaigns(coverage_repetition, [(i, model_error_db) for i in range(n)],
                         workers=workers, out=out,
                         label=lambda r: f"repetition {r['repetition']}: {r['runtime_s']:.0f} s")
    print(f"{n} synthetic campaigns, model error {model_error_db:g} dB, {workers} workers: "
          f"{time.perf_counter() - t0:.0f} s")
    for line in interval_coverage(rows):
        print(line)


if __name__ == "__main__":
    main()
