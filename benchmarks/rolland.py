"""Rolland's tracks against its stored mobilities (docs/verification.md tables).

Run: ``.venv/bin/python benchmarks/rolland.py PATH/TO/data_fdm_stampka.csv
[PATH/TO/data_analytical_methods.csv]`` (about a minute).
The file is Rolland's ``tests/data/data_fdm_stampka.csv`` (tests/data/rolland/README.md: where
it comes from and why it is not kept in this tree). Its columns are |mobility| [m/(N s)] on
102.5–3000 Hz in 2.5 Hz steps; ``SimplePeriodicBallastedSingleRailTrack`` and
``SimplePeriodicSlabSingleRailTrack`` are the two discretely supported tracks of
``tests/data/rolland/stampka_*.toml`` (the two continuously supported ones have no dropkit
counterpart). Prints, per frequency band, the dB rms of |iωH| against the FDM for

- dropkit's FE (Euler–Bernoulli rail, exact semi-infinite ends), and
- the exact solution of the same rail theory (:func:`dropkit.sim._green.periodic_track_receptance`),

so the FE is "as close as the exact solution is" when the two columns agree, and the dB rms of
the FE against the exact solution.

The second file is Rolland's ``tests/data/data_analytical_methods.csv``: |mobility| of exact
solutions on 20–3000 Hz (1500 points); its columns ``TSDiscr1LSupp`` and ``TSDiscr2LSupp`` are
the Timoshenko tracks on loss-factor supports of ``tests/data/rolland/tsdiscr_*.toml``, against
which the same three columns are printed (the exact solution here: the 241 supports on an
infinite rail, :func:`dropkit.sim._green.supported_rail_receptance`).
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from dropkit.sim import load_params, receptance
from dropkit.sim._green import (
    periodic_track_receptance,
    support_stiffness,
    supported_rail_receptance,
)

DATA = Path(__file__).resolve().parent.parent / "tests" / "data" / "rolland"
TRACKS = {"stampka_ballasted": "SimplePeriodicBallastedSingleRailTrack",
          "stampka_slab": "SimplePeriodicSlabSingleRailTrack"}
TS_TRACKS = {"tsdiscr_slab": "TSDiscr1LSupp", "tsdiscr_ballasted": "TSDiscr2LSupp"}
BANDS_HZ = ((100.0, 500.0), (500.0, 1500.0), (1500.0, 3000.1))
#: the last band without the antiresonance near 2864 Hz (tests/test_sim_rolland.py)
TS_BANDS_HZ = ((20.0, 500.0), (500.0, 1500.0), (1500.0, 3000.1), (1500.0, 2750.0),
               (2950.0, 3000.1))


def _read(path: str) -> tuple[np.ndarray, list[dict[str, str]]]:
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return np.array([float(r["Frequency"]) for r in rows]), rows


def _table(name: str, f: np.ndarray, data: np.ndarray, fe: np.ndarray, exact: np.ndarray,
           bands: tuple[tuple[float, float], ...]) -> None:
    w = 2 * np.pi * f
    d_fe = 20 * np.log10(w * np.abs(fe) / data)
    d_ex = 20 * np.log10(w * np.abs(exact) / data)
    for lo, hi in bands:
        m = (f >= lo) & (f < hi)
        print(f"{name:20s} {f'{lo:g}–{min(hi, 3000):g}':>12s} "
              f"{np.sqrt(np.mean(d_fe[m] ** 2)):8.3f} {np.sqrt(np.mean(d_ex[m] ** 2)):10.3g} "
              f"{np.sqrt(np.mean((d_fe[m] - d_ex[m]) ** 2)):9.4f}")


def main(path: str, analytical: str | None = None) -> None:
    f, rows = _read(path)
    print(f"{len(f)} frequencies {f[0]:g}–{f[-1]:g} Hz; dB rms of |mobility|")
    print(f"{'track':20s} {'band Hz':>12s} {'FE−FDM':>8s} {'exact−FDM':>10s} {'FE−exact':>9s}")
    for name, column in TRACKS.items():
        params = load_params(DATA / f"{name}.toml")
        fdm = np.array([float(r[column]) for r in rows])
        fe = receptance(params, freq_hz=f, at=params.drop.position_m)
        exact = periodic_track_receptance(params.rail, f, params.supports.spacing_m,
                                          support_stiffness(params, f),
                                          params.drop.position_m, n_mu=16384)
        _table(name, f, fdm, fe.h_m_per_n, exact, BANDS_HZ)
        print(f"{name:20s} peaks {', '.join(f'{p:.1f}' for p in fe.peaks_hz)} Hz")
    if analytical is None:
        return
    f, rows = _read(analytical)
    print(f"\n{len(f)} frequencies {f[0]:g}–{f[-1]:g} Hz; dB rms of |mobility|")
    print(f"{'track':20s} {'band Hz':>12s} {'FE−stored':>8s} {'exact−stored':>10s} "
          f"{'FE−exact':>9s}")
    for name, column in TS_TRACKS.items():
        params = load_params(DATA / f"{name}.toml")
        stored = np.array([float(r[column]) for r in rows])
        fe = receptance(params, freq_hz=f, at=params.drop.position_m)
        s = params.supports
        exact = supported_rail_receptance(
            params.rail, f, s.first_m + s.spacing_m * np.arange(s.count),
            support_stiffness(params, f), params.drop.position_m)
        _table(name, f, stored, fe.h_m_per_n, exact, TS_BANDS_HZ)
        rel = np.abs(2 * np.pi * f * np.abs(exact) / stored - 1).max()
        print(f"{name:20s} exact vs stored: max relative {rel:.2g}; FE peaks "
              f"{', '.join(f'{p:.1f}' for p in fe.peaks_hz)} Hz")


if __name__ == "__main__":
    if len(sys.argv) not in (2, 3):
        raise SystemExit("usage: benchmarks/rolland.py PATH/TO/data_fdm_stampka.csv "
                         "[PATH/TO/data_analytical_methods.csv]")
    main(*sys.argv[1:])
