"""The Stampka tracks against Rolland's stored FDM mobilities (docs/verification.md table).

Run: ``.venv/bin/python benchmarks/rolland.py PATH/TO/data_fdm_stampka.csv`` (a few seconds).
The file is Rolland's ``tests/data/data_fdm_stampka.csv`` (tests/data/rolland/README.md: where
it comes from and why it is not kept in this tree). Its columns are |mobility| [m/(N s)] on
102.5–3000 Hz in 2.5 Hz steps; ``SimplePeriodicBallastedSingleRailTrack`` and
``SimplePeriodicSlabSingleRailTrack`` are the two discretely supported tracks of
``tests/data/rolland/stampka_*.toml`` (the two continuously supported ones have no dropkit
counterpart). Prints, per frequency band, the dB rms of |iωH| against the FDM for

- dropkit's FE (Euler–Bernoulli rail, exact semi-infinite ends), and
- the exact solution of the same rail theory (:func:`dropkit.sim.green.periodic_track_receptance`),

so the FE is "as close as the exact solution is" when the two columns agree, and the dB rms of
the FE against the exact solution.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from dropkit.sim import load_params, receptance
from dropkit.sim.green import periodic_track_receptance, support_stiffness

DATA = Path(__file__).resolve().parent.parent / "tests" / "data" / "rolland"
TRACKS = {"stampka_ballasted": "SimplePeriodicBallastedSingleRailTrack",
          "stampka_slab": "SimplePeriodicSlabSingleRailTrack"}
BANDS_HZ = ((100.0, 500.0), (500.0, 1500.0), (1500.0, 3000.1))


def main(path: str) -> None:
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    f = np.array([float(r["Frequency"]) for r in rows])
    w = 2 * np.pi * f
    print(f"{len(f)} frequencies {f[0]:g}–{f[-1]:g} Hz; dB rms of |mobility|")
    print(f"{'track':20s} {'band Hz':>12s} {'FE−FDM':>8s} {'exact−FDM':>10s} {'FE−exact':>9s}")
    for name, column in TRACKS.items():
        params = load_params(DATA / f"{name}.toml")
        fdm = np.array([float(r[column]) for r in rows])
        fe = receptance(params, freq_hz=f, at=params.drop.position_m)
        exact = periodic_track_receptance(params.rail, f, params.supports.spacing_m,
                                          support_stiffness(params, f),
                                          params.drop.position_m, n_mu=16384)
        d_fe = 20 * np.log10(w * np.abs(fe.h_m_per_n) / fdm)
        d_ex = 20 * np.log10(w * np.abs(exact) / fdm)
        for lo, hi in BANDS_HZ:
            m = (f >= lo) & (f < hi)
            print(f"{name:20s} {f'{lo:g}–{min(hi, 3000):g}':>12s} "
                  f"{np.sqrt(np.mean(d_fe[m] ** 2)):8.3f} {np.sqrt(np.mean(d_ex[m] ** 2)):10.3f} "
                  f"{np.sqrt(np.mean((d_fe[m] - d_ex[m]) ** 2)):9.4f}")
        print(f"{name:20s} peaks {', '.join(f'{p:.1f}' for p in fe.peaks_hz)} Hz")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit("usage: benchmarks/rolland.py PATH/TO/data_fdm_stampka.csv")
    main(sys.argv[1])
