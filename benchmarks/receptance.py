"""Receptance benchmark (work in progress): build time of the default track model."""

from __future__ import annotations

import time

from dropkit.sim.params import load_params
from dropkit.sim.track import build_track


def main() -> None:
    p = load_params()
    for mat in (False, True):
        t0 = time.perf_counter()
        m = build_track(p, mat=mat)
        print(f"mat={mat}: {m.n_dof} DOFs, bandwidth {m.bandwidth}, "
              f"build {time.perf_counter() - t0:.3f} s")


if __name__ == "__main__":
    main()
