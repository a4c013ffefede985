"""MCAP reader: the protobuf wire path and the anonymous mappings against the library path.

    python benchmarks/mcap_decoders.py [--sizes-mb 1 5 20 384] [--repeat 5] [--workdir DIR]

Writes protobuf-batched MCAP files (``dropkit.io.mcap_export.write_batched_mcap``, 3 channels
at 10 kHz, 1000 samples per message, zstd chunks) of about the given sizes, then reads each
with :func:`dropkit.io.mcap.read` in a fresh subprocess per run, in four configurations:

- ``wire+maps``: as shipped — protobuf wire reader, chunks/slabs/output in anonymous mappings;
- ``classes+maps``: the message classes of ``protobuf`` decode every message;
- ``wire+heap``: wire reader, plain numpy arrays instead of mappings;
- ``classes+heap``: neither hand-written path.

Each run reports the wall time of ``read`` and the subprocess's peak RSS; the runs alternate
between configurations and the fastest of ``--repeat`` is kept (a shared machine swings).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

FS_HZ = 10_000.0
N_CHANNELS = 3

RUN = r"""
import json, resource, sys, time
import numpy as np
from dropkit.io import mcap as reader, mcap_scan, mcap_timeline
path, wire, maps = sys.argv[1], sys.argv[2] == "1", sys.argv[3] == "1"
if not wire:
    reader.wire_reader = lambda *a, **k: None
if not maps:
    def heap(shape, dtype, min_bytes=0, *, populate=False):
        frame = int(np.prod(shape[1:], dtype=np.int64)) * dtype.itemsize
        frames = max(shape[0], min_bytes // max(frame, 1))
        return np.empty((frames, *shape[1:]), dtype=dtype)
    mcap_scan.mapped_array = mcap_timeline.mapped_array = heap
t = time.perf_counter()
rec = reader.read(path)
wall = time.perf_counter() - t
decoder = {v["decoder"] for v in rec.meta["topics"].values()}
print(json.dumps({"wall": wall, "rss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
                  "n": rec.n_samples, "decoder": sorted(decoder)}))
"""

CONFIGS = {"wire+maps": ("1", "1"), "classes+maps": ("0", "1"), "wire+heap": ("1", "0"),
           "classes+heap": ("0", "0")}


def write_file(path: Path, size_mb: float) -> None:
    from dropkit.io.mcap_export import write_batched_mcap
    from dropkit.recording import Channel, Recording

    # zstd barely shrinks noise: about 8 bytes per sample
    n = int(size_mb * 1e6 / 8 / N_CHANNELS)
    rng = np.random.default_rng(1)
    data = rng.standard_normal((N_CHANNELS, n))
    chans = tuple(Channel(f"ch{i + 1}", p) for i, p in enumerate(("rail", "sleeper", "ballast")))
    write_batched_mcap(Recording(data, FS_HZ, chans), path, encoding="protobuf",
                       block_size=1000)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes-mb", type=float, nargs="+", default=[1, 5, 20, 384])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--workdir", type=Path, default=None)
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="dropkit-mcapdec-", dir=args.workdir))
    try:
        print(f"{'file MB':>8} {'config':>13} {'best s':>7} {'runs s':>30} {'peak RSS MB':>11}")
        for size in args.sizes_mb:
            path = work / f"f{size:g}.mcap"
            write_file(path, size)
            runs: dict[str, list[tuple[float, int]]] = {k: [] for k in CONFIGS}
            for _ in range(args.repeat):
                for name, (wire, maps) in CONFIGS.items():
                    out = subprocess.run([sys.executable, "-c", RUN, str(path), wire, maps],
                                         capture_output=True, text=True, check=True)
                    info = json.loads(out.stdout)
                    runs[name].append((info["wall"], info["rss"]))
            mb = path.stat().st_size / 1e6
            for name, r in runs.items():
                best = min(r)
                print(f"{mb:8.1f} {name:>13} {best[0]:7.3f} "
                      f"{' '.join(f'{w:.3f}' for w, _ in r):>30} {best[1] / 1e6:11.0f}",
                      flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
