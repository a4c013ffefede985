"""Benchmark: a posterior-predictive study (``montecarlo --posterior``) against a Monte Carlo
study of the same size, on one Dask LocalCluster of 2 worker processes; and the coverage score
on the simulator's own ensemble.

    python benchmarks/predictive.py [--n 64] [--duration 1.3] [--length 1.0]

1. Wall time of an ``--n`` sample posterior-predictive study (12 posterior draws of pad,
   ballast, mat and a site factor, the discrepancy σ_d 1.5 dB, ℓ 1 octave, ρ 0.6) including
   the cluster's start-up, as ``dropkit montecarlo --posterior p.toml --n 64 --workers 2``
   runs it, and of a Monte Carlo study of the same n (pad and ballast CoV 0.2) in the same
   session: their ratio is the posterior's own cost.
2. The coverage on the Monte Carlo study's own ensemble: each sample in turn is the
   "measurement", scored against the others (rail, sleeper, ballast; bands 16–400 Hz). The sd of
   its share inside [p5, p95] against the binomial sd of independent bands and against
   √(0.09 / n_eff) of the effective bands, and the rank test's rate of refusals (5 % when
   calibrated).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).resolve().parents[1] / d) for d in ("tests", "benchmarks")]

from campaigns import bare_store  # noqa: E402
from dropkit.studies._predictive import PosteriorSpec  # noqa: E402
from dropkit.studies._scores import band_score  # noqa: E402
from dropkit.studies.kind import KINDS  # noqa: E402
from dropkit.studies.montecarlo import _matrix, run_band_study  # noqa: E402
from dropkit.studies.spec import MonteCarloSpec, SimSettings, parse_cov  # noqa: E402
from posterior_set import write_posterior_set  # noqa: E402

VALUES = {"pad.stiffness_n_m": 1.5e8, "ballast.modulus_pa": 1.4e8,
          "mat.bedding_modulus_n_m3": 3.0e7, "site_factor.ballast_stiffness": 1.25}
DISC = {"sigma_db": 1.5, "correlation_octaves": 1.0, "position_correlation": 0.6}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--duration", type=float, default=1.3)
    ap.add_argument("--length", type=float, default=1.0)
    args = ap.parse_args()
    sim = SimSettings(duration_s=args.duration, window_length_s=args.length)
    print(f"{args.n} samples (2 drops each, {args.duration:g} s records), 2 workers; load "
          f"average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    rng = np.random.default_rng(0)
    draws = np.array(list(VALUES.values())) * np.exp(0.1 * rng.standard_normal((12, 4)))
    with tempfile.TemporaryDirectory() as tmp:
        post = write_posterior_set(Path(tmp) / "cal" / "p.toml", VALUES, draws,
                                   campaign="bench", discrepancy=DISC)
        store = bare_store(Path(tmp) / "store", "bench")
        t0 = time.perf_counter()
        pp = run_band_study(KINDS["posterior"], PosteriorSpec(n=args.n, seed=1, sim=sim),
                            store=store, params_file=post, workers=2)
        wall_pp = time.perf_counter() - t0
        mc_spec = MonteCarloSpec(n=args.n, seed=1, covs=(parse_cov("pad.stiffness_n_m=0.2"),
                                                         parse_cov("ballast.stiffness_n_m=0.2")),
                                 sim=sim)
        t0 = time.perf_counter()
        mc = run_band_study(KINDS["montecarlo"], mc_spec, store=store, workers=2)
        wall_mc = time.perf_counter() - t0
    print(f"posterior-predictive: {wall_pp:.1f} s wall incl. cluster start ({pp.run.runtime_s:.1f}"
          f" s computing, {pp.run.compute_s:.1f} s of task compute)")
    print(f"Monte Carlo, same n:  {wall_mc:.1f} s wall incl. cluster start "
          f"({mc.run.runtime_s:.1f} s computing); ratio posterior / Monte Carlo "
          f"{wall_pp / wall_mc:.2f}")

    nominal = np.array([b["nominal_hz"] for b in mc.bands])
    sel = (nominal >= 16) & (nominal <= 400)
    ens = np.hstack([_matrix(mc.run.table, f"il_{p}_db")[:, sel]
                     for p in ("rail", "sleeper", "ballast")])
    scores = [band_score(np.delete(ens, i, axis=0), ens[i]) for i in range(len(ens))]
    share = np.array([s["share"] for s in scores])
    n_eff = float(np.mean([s["effective_bands"] for s in scores]))
    k = ens.shape[1]
    print(f"coverage on the ensemble's own members ({len(ens)} x {k} bands): share mean "
          f"{share.mean():.3f}, sd {share.std(ddof=1):.3f}; binomial over {k} bands "
          f"{math.sqrt(0.09 / k):.3f}, over {n_eff:.1f} effective bands "
          f"{math.sqrt(0.09 / n_eff):.3f}; rank test refuses "
          f"{np.mean([not s['consistent'] for s in scores]):.3f} (nominal 0.05)")


if __name__ == "__main__":
    main()
