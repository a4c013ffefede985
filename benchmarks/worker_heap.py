"""Benchmark: a calibration in a process started as a Dask nanny starts its workers
(``MALLOC_TRIM_THRESHOLD_=65536``), with and without :func:`dropkit._heap.keep_freed_memory`.

    python benchmarks/worker_heap.py [--repeat 1]

Each case runs the test suite's small two-section calibration (``tests/test_studies_calibrate``,
the default :class:`~dropkit.studies._calibrate.CalibrationSpec`, serial) in a fresh process,
the two cases side by side (started together, so they share the machine's load alike); prints
CPU time (user + system, s), minor page faults and the CPU-time ratio. CPU time, not wall
time, is the measure on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import json, resource, sys
sys.path[:0] = [{src!r}, {tests!r}]
if {keep!r}:
    from dropkit._heap import keep_freed_memory
    assert keep_freed_memory()
from test_studies_calibrate import _campaign_section
from dropkit.studies._calibrate import CalibrationSpec, calibrate_sections
ref = _campaign_section({{}}, mat=False, section="ref", seed=1)
tr = _campaign_section({{}}, mat=True, section="tr", seed=2)
r0 = resource.getrusage(resource.RUSAGE_SELF)
res = calibrate_sections(ref, tr, CalibrationSpec())
r1 = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({{"user_s": r1.ru_utime - r0.ru_utime, "sys_s": r1.ru_stime - r0.ru_stime,
                  "faults": r1.ru_minflt - r0.ru_minflt, "evaluations": res.n_evaluations}}))
"""


def start(keep: bool) -> subprocess.Popen:
    """One calibration in a fresh process with the Dask worker's malloc environment."""
    code = CHILD.format(src=str(ROOT / "src"), tests=str(ROOT / "tests"), keep=keep)
    env = os.environ | {"MALLOC_TRIM_THRESHOLD_": "65536", "OMP_NUM_THREADS": "1",
                        "OPENBLAS_NUM_THREADS": "1"}
    return subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                            text=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    for r in range(args.repeat):
        runs = {"Dask worker default": start(False), "keep_freed_memory": start(True)}
        out = {k: json.loads(p.communicate()[0].strip().splitlines()[-1])
               for k, p in runs.items()}
        for k, v in out.items():
            print(f"round {r + 1} {k:20s}: CPU {v['user_s'] + v['sys_s']:6.1f} s "
                  f"(user {v['user_s']:.1f}, system {v['sys_s']:.1f}), "
                  f"{v['faults']:,} page faults, {v['evaluations']} evaluations")
        base, kept = (v["user_s"] + v["sys_s"] for v in out.values())
        print(f"round {r + 1} CPU time ratio default / kept: {base / kept:.2f}")


if __name__ == "__main__":
    main()
