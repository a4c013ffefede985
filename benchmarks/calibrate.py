"""Benchmark: the default two-stage calibration of the sample campaign, and interval coverage.

    python benchmarks/calibrate.py [--workers 2] [--starts 6] [--coverage 0] [--no-fit]

Ingests ``sample_data/`` into a temporary store, runs the default fit (``dropkit calibrate``'s
defaults) on a LocalCluster of ``--workers`` processes and prints the evaluations, evaluations
per second and the rms level difference per section and position before and after, with the
same fit's time on one worker measured in the same run as the baseline (``--baseline``).
``--coverage N`` repeats a synthetic recovery N times (simulator at known parameters, fresh
noise and drop heights each time) and prints how often the 95 % intervals hold the truth, with
the binomial standard error.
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
    ap.add_argument("--no-fit", action="store_true", help="skip the sample-campaign fit")
    args = ap.parse_args()
    if args.no_fit:
        _coverage(args.coverage)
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
        _coverage(args.coverage)


def _coverage(n: int) -> None:
    """Share of 95 % intervals holding the truth over ``n`` synthetic campaigns."""
    from dropkit.studies.calibrate import CalibrationSpec, calibrate_sections
    from test_studies_calibrate import BANDS_HZ, TRUTH, _campaign_section

    ref_truth = {k: v for k, v in TRUTH.items() if not k.startswith("mat.")}
    hits = []
    for i in range(n):
        ref = _campaign_section(ref_truth, mat=False, section="ref", seed=100 + i)
        tr = _campaign_section(TRUTH, mat=True, section="tr", seed=200 + i)
        res = calibrate_sections(ref, tr, CalibrationSpec(fit=tuple(TRUTH), starts=1,
                                                          bands_hz=BANDS_HZ))
        for s in res.stages:
            hits.extend(e.low_95 <= TRUTH[e.key] <= e.high_95 for e in s.estimates)
    rate = float(np.mean(hits))
    se = math.sqrt(0.95 * 0.05 / len(hits))
    print(f"coverage of the 95 % intervals: {rate:.3f} over {len(hits)} intervals "
          f"({n} campaigns; binomial se at 0.95: {se:.3f})")


if __name__ == "__main__":
    main()
