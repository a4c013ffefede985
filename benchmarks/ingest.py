"""Ingest benchmark: dropkit ingest vs. the bare decoders, same files, same run.

    python benchmarks/ingest.py [--seconds 600] [--channels 8] [--repeat 3] [--workdir DIR]

Generates SECONDS × CHANNELS × 10 kHz of float64 samples, writes them as a DEWESoft-like CSV
(``dropkit.io._csv_export.write_dewesoft_csv``) and as a protobuf-batched MCAP
(``dropkit.io.mcap_export.write_batched_mcap``) in a temp folder, then runs each step in its own
subprocess, timing its wall clock and reading its peak RSS from ``os.wait4``:

- baseline CSV:  ``pyarrow.csv.read_csv`` of the file (header rows skipped), columns to numpy;
- baseline MCAP: ``mcap.reader`` raw message iteration + numpy decode of the packed doubles
  (a minimal protobuf wire walk, no message classes);
- dropkit: ``dropkit ingest FILE --store <fresh>`` (hash, raw copy, decode, clipping check,
  Parquet, fsync, catalog).

Prints throughput (source MB/s), the ratio dropkit/baseline (target >= 0.5) and peak RSS
against the decoded data size (target <= 2×).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

FS_HZ = 10_000.0

CSV_BASELINE = r"""
import sys, json
import numpy as np
import pyarrow.csv as pcsv
path, skip, delim = sys.argv[1], int(sys.argv[2]), sys.argv[3]
t = pcsv.read_csv(path, read_options=pcsv.ReadOptions(skip_rows=skip,
                  autogenerate_column_names=True, block_size=1 << 24),
                  parse_options=pcsv.ParseOptions(delimiter=delim))
cols = [t.column(i).to_numpy() for i in range(t.num_columns)]
print(json.dumps({"rows": t.num_rows, "columns": t.num_columns}))
"""

MCAP_BASELINE = r"""
import sys, json
import numpy as np
from mcap.reader import make_reader

def varint(buf, i):
    shift = out = 0
    while True:
        b = buf[i]; i += 1
        out |= (b & 0x7F) << shift
        if b < 0x80:
            return out, i
        shift += 7

def samples(buf):
    # walk the protobuf wire format; return the packed doubles of any length-delimited field
    # whose payload is a multiple of 8 bytes and longest (the samples array)
    i, best = 0, None
    while i < len(buf):
        key, i = varint(buf, i)
        wt = key & 7
        if wt == 0:
            _, i = varint(buf, i)
        elif wt == 1:
            i += 8
        elif wt == 5:
            i += 4
        elif wt == 2:
            n, i = varint(buf, i)
            if (key >> 3) == 4:
                best = (i, n)
            i += n
        else:
            raise ValueError("wire type")
    return np.frombuffer(buf, dtype="<f8", count=best[1] // 8, offset=best[0])

per_channel = {}
with open(sys.argv[1], "rb") as f:
    for schema, channel, message in make_reader(f).iter_messages():
        per_channel.setdefault(channel.topic, []).append(samples(message.data))
arrays = {k: np.concatenate(v) for k, v in per_channel.items()}
print(json.dumps({"channels": len(arrays), "rows": int(min(len(a) for a in arrays.values()))}))
"""


def make_recording(seconds: float, n_channels: int, *, seed: int = 1):
    """Noise + a few tones per channel, m/s² (what a long monitoring log looks like)."""
    from dropkit.recording import Channel, Recording

    n = int(round(seconds * FS_HZ))
    rng = np.random.default_rng(seed)
    data = np.empty((n_channels, n))
    t = np.arange(n) / FS_HZ
    positions = ("rail", "sleeper", "ballast")
    for i in range(n_channels):
        data[i] = rng.normal(scale=1.0 + i, size=n)
        data[i] += (5.0 + i) * np.sin(2 * np.pi * (50.0 + 13 * i) * t)
    chans = tuple(Channel(f"ch{i + 1}", positions[i % 3]) for i in range(n_channels))
    return Recording(data=data, fs_hz=FS_HZ, channels=chans)


def csv_layout(path: Path) -> tuple[int, str]:
    """(rows before the first all-numeric row, delimiter) of a CSV export."""
    with open(path, "rb") as f:
        head = f.read(1 << 16).decode("utf-8-sig", errors="replace").splitlines()
    for i, line in enumerate(head):
        for delim in (";", ",", "\t"):
            toks = line.split(delim)
            if len(toks) > 1:
                try:
                    [float(x) for x in toks]
                except ValueError:
                    continue
                return i, delim
    raise SystemExit(f"{path}: no numeric row in the first 64 KiB")


def measured(cmd: list[str]) -> tuple[float, int, str]:
    """Run ``cmd`` under a small wrapper that reports the child's own peak RSS (wait4).

    The page cache is flushed first (``os.sync``), so that a step does not pay for the
    writeback of the one before it (dropkit fsyncs what it writes; the baselines write
    nothing)."""
    os.sync()
    wrapper = (
        "import os, sys, time, json, subprocess\n"
        "t = time.perf_counter()\n"
        "p = subprocess.Popen(sys.argv[1:], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)\n"
        "out = p.stdout.read()\n"
        "_, status, ru = os.wait4(p.pid, 0)\n"
        "wall = time.perf_counter() - t\n"
        "code = os.waitstatus_to_exitcode(status)\n"
        "print(json.dumps({'wall': wall, 'maxrss_kb': ru.ru_maxrss, 'code': code,\n"
        "                  'out': out.decode()[-4000:]}))\n"
    )
    res = subprocess.run([sys.executable, "-c", wrapper, *cmd], capture_output=True, text=True)
    info = json.loads(res.stdout)
    if info["code"] != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{info['out']}")
    return info["wall"], info["maxrss_kb"] * 1024, info["out"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=600.0)
    ap.add_argument("--channels", type=int, default=8)
    ap.add_argument("--workdir", type=Path, default=None)
    ap.add_argument("--repeat", type=int, default=3,
                    help="run each step N times (alternating) and keep the fastest "
                         "(one run swings by ±30 %% on a shared 2-core machine)")
    args = ap.parse_args()

    from dropkit.io._csv_export import write_dewesoft_csv
    from dropkit.io.mcap_export import write_batched_mcap

    work = Path(tempfile.mkdtemp(prefix="dropkit-bench-", dir=args.workdir))
    dropkit_exe = str(Path(sys.executable).with_name("dropkit"))
    try:
        t = time.perf_counter()
        rec = make_recording(args.seconds, args.channels)
        decoded = rec.data.nbytes
        csv_path = work / "bench.csv"
        mcap_path = work / "bench.mcap"
        # "." decimals: pyarrow.csv (the baseline) cannot parse decimal commas
        write_dewesoft_csv(rec, csv_path, units="m/s^2", delimiter=",", decimal=".")
        write_batched_mcap(rec, mcap_path, encoding="protobuf", block_size=1000)
        del rec
        print(f"generated {args.seconds:g} s × {args.channels} ch × {FS_HZ:g} Hz "
              f"({decoded / 1e6:.0f} MB decoded) in {time.perf_counter() - t:.1f} s")

        skip, delim = csv_layout(csv_path)
        rows = []
        for fmt, path, base_cmd in (
            ("csv", csv_path, [sys.executable, "-c", CSV_BASELINE, str(csv_path), str(skip),
                               delim]),
            ("mcap", mcap_path, [sys.executable, "-c", MCAP_BASELINE, str(mcap_path)]),
        ):
            base_runs, dk_runs = [], []
            for _ in range(max(1, args.repeat)):
                base_runs.append(measured(base_cmd)[:2])
                store = work / f"store-{fmt}"  # a fresh store each time
                dk_runs.append(measured([dropkit_exe, "ingest", str(path), "--store", str(store),
                                         "--section", "bench", "--drop", "1", "--json"])[:2])
                shutil.rmtree(store, ignore_errors=True)
            print(f"{fmt}: baseline runs {', '.join(f'{w:.2f}' for w, _ in base_runs)} s; "
                  f"dropkit runs {', '.join(f'{w:.2f}' for w, _ in dk_runs)} s", flush=True)
            (b_wall, b_rss), (d_wall, d_rss) = min(base_runs), min(dk_runs)
            rows.append((fmt, path.stat().st_size, b_wall, b_rss, d_wall, d_rss))

        print(f"\n{'format':6} {'file MB':>8} {'base s':>7} {'base MB/s':>9} {'dropkit s':>9} "
              f"{'dk MB/s':>8} {'ratio':>6} {'base RSS':>9} {'dk RSS':>8} {'RSS/decoded':>11}")
        for fmt, size, b_wall, b_rss, d_wall, d_rss in rows:
            print(f"{fmt:6} {size / 1e6:8.0f} {b_wall:7.2f} {size / 1e6 / b_wall:9.0f} "
                  f"{d_wall:9.2f} {size / 1e6 / d_wall:8.0f} {b_wall / d_wall:6.2f} "
                  f"{b_rss / 1e6:8.0f}M {d_rss / 1e6:7.0f}M {d_rss / decoded:11.2f}")
        print("\ntargets: ratio (dropkit throughput / baseline throughput) >= 0.5; "
              "dropkit peak RSS <= 2.0 × decoded size")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
