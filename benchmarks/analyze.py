"""`dropkit analyze` end to end on a 10-drop, 3-channel campaign (target < 2 s).

    python benchmarks/analyze.py [--drops 10] [--seconds 1.5] [--workdir DIR]

Fills a fresh store with DROPS synthetic drops (``dropkit.dsp.synthetic.synthetic_drop``: rail,
sleeper, ballast at 10 kHz, SECONDS long; half the drops in section ``nomat``, half in ``mat``)
through ``Store.add``, then times in subprocesses (wall clock, same run):

- baseline: ``python -c "import dropkit.cli"`` — interpreter start and the CLI's imports;
- ``dropkit analyze --store S --json`` — the whole command;
- ``dropkit il --store S --reference nomat --treated mat --json``.

Prints wall and CPU times, the analysis time net of the baseline, and whether analyze meets
< 2 s.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _run(cmd: list[str]) -> tuple[float, float]:
    """Wall clock and CPU time (user + sys of the child) of one run, s."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--drops", type=int, default=10)
    ap.add_argument("--seconds", type=float, default=1.5)
    ap.add_argument("--workdir", type=Path, default=None)
    args = ap.parse_args()

    from dropkit.dsp.synthetic import synthetic_drop
    from dropkit.store import Store

    work = args.workdir or Path(tempfile.mkdtemp(prefix="dropkit-bench-analyze-"))
    store_dir = work / "store"
    st = Store(store_dir)
    for k in range(args.drops):
        sec = "nomat" if k % 2 == 0 else "mat"
        drop = k // 2 + 1
        rec = synthetic_drop(section=sec, drop=drop, seed=k, duration_s=args.seconds)
        st.add(rec, section=sec, drop=drop, source_name=f"{sec}-{drop}.json",
               source_bytes=json.dumps({"bench": k}).encode())
    st.close()
    py = sys.executable
    dk = [py, "-m", "dropkit"]
    runs = {
        "baseline: import dropkit.cli": [py, "-c", "import dropkit.cli"],
        "dropkit analyze --json": [*dk, "analyze", "--store", str(store_dir), "--json"],
        "dropkit il --json": [*dk, "il", "--store", str(store_dir), "--reference", "nomat",
                              "--treated", "mat", "--json"],
    }
    times, cpus = {}, {}
    for name, cmd in runs.items():
        _run(cmd)  # warm the file cache
        res = [_run(cmd) for _ in range(3)]
        times[name] = min(r[0] for r in res)
        cpus[name] = min(r[1] for r in res)
    base = times["baseline: import dropkit.cli"]
    print(f"{args.drops} drops × 3 channels × {args.seconds:g} s at 10 kHz; best of 3 "
          f"(wall clock; CPU = user + sys, which a loaded machine does not inflate)")
    for name, sec in times.items():
        extra = "" if name.startswith("baseline") else f"   (net of baseline {sec - base:.3f} s)"
        print(f"{name:32s} {sec:7.3f} s wall {cpus[name]:7.3f} s CPU{extra}")
    a = times["dropkit analyze --json"]
    print(f"target analyze < 2 s end to end: {a:.3f} s wall ({cpus['dropkit analyze --json']:.3f}"
          f" s CPU) → {'met' if a < 2.0 else 'NOT met'}")


if __name__ == "__main__":
    main()
