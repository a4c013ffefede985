"""MCAP reader speed and memory across source trees (e.g. before and after a change).

    python benchmarks/mcap_read.py [--tree NAME=SRC_DIR]... [--sizes-mb 1 5 20 384]
                                   [--repeat 7] [--repeat-large 3] [--ingest] [--workdir DIR]

Writes protobuf-batched MCAP files (``dropkit.io.mcap_export.write_batched_mcap``, 3 channels
at 10 kHz, 1000 samples per message, zstd chunks) of about the given sizes, then reads each
with :func:`dropkit.io.mcap.read` in a fresh subprocess per run, once per ``--tree`` (the
``src`` directory put first on ``PYTHONPATH``; default: this checkout's ``src``). Each run
reports the wall time and the CPU time (user + system, all threads) of ``read`` and the
subprocess's peak RSS; the runs alternate between trees and the fastest of the repeats is
kept (a shared machine swings; CPU time swings less than wall time). With ``--ingest`` the
whole ``dropkit ingest FILE`` into a fresh store is timed instead (wall and CPU time of the
process, from ``os.wait4``).

Made to decide on the hand-written protobuf wire decoder and anonymous memory mappings the
reader once had: a tree with them against one without.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

FS_HZ = 10_000.0
N_CHANNELS = 3
SRC = Path(__file__).resolve().parents[1] / "src"

INGEST = r"""
import json, os, subprocess, sys, time
t = time.perf_counter()
p = subprocess.Popen([sys.executable, "-m", "dropkit", "ingest", sys.argv[1], "--store",
                      sys.argv[2], "--section", "bench", "--drop", "1"],
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
_, status, ru = os.wait4(p.pid, 0)
assert os.waitstatus_to_exitcode(status) == 0
print(json.dumps({"wall": time.perf_counter() - t, "cpu": ru.ru_utime + ru.ru_stime,
                  "rss": ru.ru_maxrss * 1024}))
"""

RUN = r"""
import json, resource, sys, time
from dropkit.io import mcap as reader
def cpu():
    ru = resource.getrusage(resource.RUSAGE_SELF)
    return ru.ru_utime + ru.ru_stime
t, c = time.perf_counter(), cpu()
rec = reader.read(sys.argv[1])
wall, cpu_s = time.perf_counter() - t, cpu() - c
print(json.dumps({"wall": wall, "cpu": cpu_s, "n": rec.n_samples,
                  "rss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}))
"""


def write_file(path: Path, size_mb: float) -> None:
    from dropkit.io.mcap_export import write_batched_mcap
    from dropkit.recording import Channel, Recording

    n = int(size_mb * 1e6 / 8 / N_CHANNELS)  # zstd barely shrinks noise: ~8 bytes a sample
    data = np.random.default_rng(1).standard_normal((N_CHANNELS, n))
    chans = tuple(Channel(f"ch{i + 1}", p) for i, p in enumerate(("rail", "sleeper", "ballast")))
    write_batched_mcap(Recording(data, FS_HZ, chans), path, encoding="protobuf",
                       block_size=1000)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tree", action="append", default=[],
                    help="NAME=SRC_DIR: a dropkit source tree to time (repeatable)")
    ap.add_argument("--sizes-mb", type=float, nargs="+", default=[1, 5, 20, 384])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--repeat-large", type=int, default=3,
                    help="repeats for files of 100 MB and more")
    ap.add_argument("--ingest", action="store_true",
                    help="time `dropkit ingest` end to end instead of the reader")
    ap.add_argument("--workdir", type=Path, default=None)
    args = ap.parse_args()
    trees = dict(t.split("=", 1) for t in args.tree) or {"this": str(SRC)}
    work = Path(tempfile.mkdtemp(prefix="dropkit-mcapread-", dir=args.workdir))
    try:
        print(f"{'file MB':>8} {'tree':>10} {'wall s':>7} {'CPU s':>7} {'peak RSS MB':>11}"
              "   (best of the runs; all wall times)")
        for size in args.sizes_mb:
            path = work / f"f{size:g}.mcap"
            write_file(path, size)
            runs: dict[str, list[dict]] = {k: [] for k in trees}
            for _ in range(args.repeat if size < 100 else args.repeat_large):
                for name, src in trees.items():
                    env = dict(os.environ, PYTHONPATH=src)
                    store = work / "store"
                    cmd = ([sys.executable, "-c", INGEST, str(path), str(store)] if args.ingest
                           else [sys.executable, "-c", RUN, str(path)])
                    out = subprocess.run(cmd, env=env, capture_output=True, text=True,
                                         check=True)
                    shutil.rmtree(store, ignore_errors=True)
                    runs[name].append(json.loads(out.stdout))
            mb = path.stat().st_size / 1e6
            for name, r in runs.items():
                print(f"{mb:8.1f} {name:>10} {min(x['wall'] for x in r):7.3f} "
                      f"{min(x['cpu'] for x in r):7.3f} {min(x['rss'] for x in r) / 1e6:11.0f}"
                      "   (" + " ".join(f"{x['wall']:.2f}" for x in r) + ")", flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
