"""Benchmark: the default two-stage calibration of the sample campaign, and interval coverage.

    python benchmarks/calibrate.py [--workers 2] [--starts 6] [--coverage 0] [--no-fit]
        [--model-error-db 1] [--coverage-out F] [--summarize F]

Ingests ``sample_data/`` into a temporary store, runs the default fit (``dropkit calibrate``'s
defaults) on a LocalCluster of ``--workers`` processes and prints the evaluations, evaluations
per second and the rms level difference per section and position before and after, with the
same fit's time on one worker measured in the same run as the baseline (``--baseline``).
``--coverage N`` repeats a synthetic recovery N times (simulator at known parameters, fresh
sensor noise and drop heights each time, and with ``--model-error-db`` σ_m > 0 a fresh model
error of the size the objective assumes, :func:`perturbed`), one Dask task per campaign, and
prints per parameter and pooled how often the 68 % and 95 % intervals hold the truth, with the
binomial standard error; ``--coverage-out F`` appends each campaign's result to F as it ends
and ``--summarize F`` prints the summary of such a file.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def _fit(store, workers: int, starts: int):
    from distributed import Client, LocalCluster

    from dropkit.studies.calibrate import CalibrationSpec, calibrate_store, dask_evaluator

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        t0 = time.perf_counter()
        res, _, _ = calibrate_store(store, CalibrationSpec(starts=starts),
                                    evaluator=lambda task: dask_evaluator(task, client))
        return res, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--starts", type=int, default=6)
    ap.add_argument("--baseline", action="store_true", help="also time the fit on 1 worker")
    ap.add_argument("--coverage", type=int, default=0, help="synthetic repetitions")
    ap.add_argument("--model-error-db", type=float, default=1.0,
                    help="model error carried by the coverage campaigns (0: model-exact)")
    ap.add_argument("--coverage-out", type=Path, help="append each repetition (JSON lines)")
    ap.add_argument("--no-fit", action="store_true", help="skip the sample-campaign fit")
    ap.add_argument("--summarize", type=Path, help="only summarise a --coverage-out file")
    args = ap.parse_args()
    if args.summarize:
        import json

        rows = [json.loads(line) for line in args.summarize.read_text().splitlines() if line]
        print(f"{len(rows)} repetitions from {args.summarize}")
        print("\n".join(coverage_summary(rows)))
        return
    cov = dict(workers=args.workers, model_error_db=args.model_error_db, out=args.coverage_out)
    if args.no_fit:
        _coverage(args.coverage, **cov)
        return

    from dropkit.store import Store

    with tempfile.TemporaryDirectory() as tmp:
        store = Store(Path(tmp) / "store")
        store.ingest_manifest(ROOT / "sample_data" / "campaign.toml")
        res, wall = _fit(store, args.workers, args.starts)
        n = res.n_evaluations
        print(f"default two-stage fit, {args.starts} starts, {args.workers} workers: "
              f"{wall:.1f} s, {n} section evaluations (3 drops each), {n / wall:.2f} per s")
        for s in res.stages:
            for e in s.estimates:
                print(f"  {s.name:9s} {e.key:28s} {e.initial:10.4g} -> {e.value:10.4g} "
                      f"[{e.low_95:.3g}, {e.high_95:.3g}] {e.verdict}")
        for when in ("before", "after"):
            print(f"  rms dB {when}: " + "; ".join(
                f"{sec}: " + ", ".join(f"{p} {v:.2f}" for p, v in pos.items())
                for sec, pos in res.rms_db[when].items()))
        if args.baseline:
            _, wall1 = _fit(store, 1, args.starts)
            print(f"1 worker: {wall1:.1f} s; ratio {wall1 / wall:.2f}x with {args.workers}")
    if args.coverage:
        _coverage(args.coverage, **cov)


def perturbed(t, rng: np.random.Generator, model_error_db: float):
    """``t`` with a model error of the size the objective assumes: every band level of every
    position offset by an independent N(0, ``model_error_db``) (the same offset on each drop: a
    site the model class cannot represent), the flight time by N(0, 1 ms) and the ln peak
    ratio by N(0, 0.15) (their stated σ)."""
    from dataclasses import replace

    from dropkit.studies.fit import FLIGHT_SIGMA_S, PEAK_RATIO_SIGMA
    from dropkit.studies.targets import PositionTarget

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
    sys.path.insert(0, str(ROOT / "tests"))
    from dropkit.studies.calibrate import CalibrationSpec, calibrate_sections
    from test_studies_calibrate import BANDS_HZ, TRUTH, _campaign_section

    t0 = time.perf_counter()
    ref_truth = {k: v for k, v in TRUTH.items() if not k.startswith("mat.")}
    ref = _campaign_section(ref_truth, mat=False, section="ref", seed=100 + i)
    tr = _campaign_section(TRUTH, mat=True, section="tr", seed=200 + i)
    rng = np.random.default_rng(300 + i)
    res = calibrate_sections(ref, tr, CalibrationSpec(fit=tuple(TRUTH), starts=1,
                                                      bands_hz=BANDS_HZ),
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


def coverage_summary(rows: list[dict]) -> list[str]:
    """Per parameter and pooled: k/n inside the 95 % and 68 % intervals, the rate with its
    binomial standard error √(p(1 − p)/n) at the observed p, and its distance from the nominal p
    in the binomial standard errors at the nominal p; per parameter the mean and rms of
    z = ln(θ̂/θ)/se. The pooled rate counts each interval once (the parameters of a campaign are
    not independent)."""
    keys = sorted({k for r in rows for k in r["params"]})
    lines = []
    for level, nominal in (("95", 0.95), ("68", 0.6827)):
        pooled = []
        for k in [*keys, "pooled"]:
            if k == "pooled":
                hits = pooled
            else:
                hits = [e[f"low_{level}"] <= e["truth"] <= e[f"high_{level}"]
                        for r in rows if (e := r["params"].get(k))]
                pooled = pooled + hits
            n = len(hits)
            if not n:
                continue
            rate = sum(hits) / n
            se_rate = math.sqrt(rate * (1 - rate) / n)
            se = math.sqrt(nominal * (1 - nominal) / n)
            lines.append(f"{level} % {k:28s} {sum(hits):4d}/{n:<4d} = {rate:.3f} ± {se_rate:.3f}; "
                         f"nominal {nominal:.3f} ± {se:.3f}: {(rate - nominal) / se:+.1f} se")
    # z = ln(θ̂/θ)/se: standard normal if the covariance is right; its rms is the factor by
    # which the intervals are too narrow (> 1) or too wide (< 1)
    for k in keys:
        z = np.array([math.log(e["value"] / e["truth"]) / e["se_log"]
                      for r in rows if (e := r["params"].get(k))])
        lines.append(f"z {k:28s} mean {z.mean():+.2f} rms {math.sqrt(np.mean(z ** 2)):.2f} "
                     f"(n {z.size}; rms of N(0, 1): 1 ± {1 / math.sqrt(2 * z.size):.2f})")
    return lines


def _coverage(n: int, *, workers: int, model_error_db: float, out: Path | None) -> None:
    """Coverage of the 68 % and 95 % intervals over ``n`` synthetic campaigns, one Dask task
    each on ``workers`` processes; each result appended to ``out`` (JSON lines) as it ends."""
    import json

    from distributed import Client, LocalCluster, as_completed

    rows = []
    t0 = time.perf_counter()
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        futures = [client.submit(coverage_repetition, i, model_error_db, pure=False)
                   for i in range(n)]
        for fut in as_completed(futures):
            row = fut.result()
            rows.append(row)
            if out is not None:
                with open(out, "a", encoding="utf-8") as fh:
                    fh.write(json.dumps(row) + "\n")
            print(f"[{len(rows)}/{n}] repetition {row['repetition']}: "
                  f"{row['runtime_s']:.0f} s", flush=True)
    wall = time.perf_counter() - t0
    print(f"{n} synthetic campaigns, model error {model_error_db:g} dB, {workers} workers: "
          f"{wall:.0f} s")
    for line in coverage_summary(rows):
        print(line)


if __name__ == "__main__":
    main()
