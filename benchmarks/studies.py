"""Benchmark: a Monte Carlo study on a Dask LocalCluster of 1 vs 2 worker processes.

    python benchmarks/studies.py [--n 64] [--duration 1.3] [--length 1.0]

Each sample is two drops (reference and treated section) with per-support log-normal pad and
ballast stiffness (CoV 0.2) and 5 % hanging sleepers, at the default record length. Printed:
wall time of the study (cluster start-up excluded) on 1 and on 2 workers and their ratio, samples
per second, the per-task overhead (wall time × workers − the tasks' own compute time, per task,
and as a share of the compute time), the overhead of an empty Dask task, whether both runs gave
byte-identical Parquet files, how much slower a sample's own computation ran on 2 workers
(1.0 on idle cores; more means the cores were shared with other processes), and the time
projected for 10 000 samples on 16 cores (the
measured per-worker rate × 16 × the measured 2-worker efficiency).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from dropkit.studies.montecarlo import run_montecarlo
from dropkit.studies.spec import MonteCarloSpec, SimSettings, parse_cov


def _noop(i: int) -> int:
    return i


def empty_task_overhead_s(client, n: int = 400) -> float:
    """Wall time per empty task mapped over the cluster, s."""
    t0 = time.perf_counter()
    client.gather(client.map(_noop, range(n), pure=False))
    return (time.perf_counter() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--duration", type=float, default=1.3)
    ap.add_argument("--length", type=float, default=1.0)
    args = ap.parse_args()
    from distributed import Client, LocalCluster

    spec = MonteCarloSpec(
        n=args.n, seed=1, covs=(parse_cov("pad.stiffness_n_m=0.2"),
                                parse_cov("ballast.stiffness_n_m=0.2")),
        hanging_fraction=0.05, sim=SimSettings(duration_s=args.duration,
                                               window_length_s=args.length))
    print(f"{args.n} samples (2 drops each, {args.duration:g} s records); "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=40)
            client = Client(cluster, set_as_default=False)
            try:
                store = Path(tmp) / f"w{workers}"
                r = run_montecarlo(spec, store=store, client=client).run
                overhead = empty_task_overhead_s(client)
            finally:
                client.close()
                cluster.close()
            runs[workers] = (r, overhead, (store / r.info.parquet_path).read_bytes())
            idle_s = r.runtime_s * workers - r.compute_s
            per_task = idle_s / max(1, _n_chunks(args.n, workers))
            print(f"{workers} worker(s): {r.runtime_s:7.1f} s wall, {args.n / r.runtime_s:5.2f} "
                  f"samples/s, compute {r.compute_s:6.1f} s; overhead per task "
                  f"{per_task * 1e3:6.1f} ms ({100 * idle_s / r.compute_s:4.1f} % of compute); "
                  f"empty task {overhead * 1e3:.2f} ms")
    (r1, _, b1), (r2, _, b2) = runs[1], runs[2]
    ratio = r1.runtime_s / r2.runtime_s
    print(f"speed-up 2 vs 1 workers: {ratio:.2f}x; identical Parquet bytes: {b1 == b2}")
    # a sample's own compute time should not change with the number of workers; when it grows,
    # the cores were not free (other processes), and the speed-up measures the machine's load
    print(f"compute time per sample, 2 vs 1 workers: "
          f"{(r2.compute_s / args.n) / (r1.compute_s / args.n):.2f}x (1.00 on idle cores)")
    rate_per_worker = args.n / r1.runtime_s
    eff = ratio / 2
    t16 = 10_000 / (rate_per_worker * 16 * eff)
    print(f"projected 10 000 samples on 16 cores: {t16 / 60:.1f} min "
          f"({rate_per_worker:.2f} samples/s per worker, efficiency {eff:.2f})")


def _n_chunks(n: int, workers: int) -> int:
    from dropkit.studies._engine import chunk_indices

    return len(chunk_indices(range(n), workers))


if __name__ == "__main__":
    main()
