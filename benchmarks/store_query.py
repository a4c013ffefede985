"""`dropkit query` across many campaigns vs a plain pandas read of the same Parquet files.

    python benchmarks/store_query.py [--campaigns 100] [--drops 5] [--repeat 5] [--workdir DIR]
                                     [--before PYTHONPATH]

Builds a folder store of CAMPAIGNS synthetic campaigns, each of DROPS ``nomat`` + DROPS
``mat`` recordings (small: three channels of 500 samples of seeded noise, through
``Store.add``), its sections described in the catalog (a mat's bedding modulus and the
substructure, as a manifest's free keys), and saves in each campaign an insertion loss and the
band levels of both sections through dropkit's own save path (``save_insertion_loss`` /
``save_band_levels`` + ``Store.record_result``, what ``il --save`` / ``analyze --save`` do),
so the result files have their real layout. The result objects are computed once, on the
sample campaign (``sample_data/campaign.toml``), and each campaign's IL is shifted by
0.001 dB × its index, so a query that mixed campaigns would show it; the band-level rows keep
the sample's recording ids.

Then times, in the same run (best of REPEAT, the variants interleaved so that the machine's
load hits them alike):

- ``dropkit query "<63 Hz IL of every campaign>" --json`` as a command (a new process:
  Python start-up, imports, catalog load, views, query, JSON) — target <= 2 s — with the
  command line as it is (each command's module imported when it runs) and with every command
  module imported first (the start-up before the lazy command table), and the ratio;
- ``dropkit version``, the command line's own start-up, the same two ways;
- with ``--before PYTHONPATH``: the same command run by another checkout of dropkit (its
  ``src`` and what else it needs first on ``PYTHONPATH``, e.g. its DuckDB), its rows checked
  equal, and the ratio — the query before and after a change, in one run;
- the same query through :func:`dropkit.store._query.run_query` in this process, and the
  catalog load and views alone (:func:`dropkit.store._query.connect`);
- the baseline: ``pandas.read_parquet`` of the store's ``results/insertion_loss`` folder,
  rows at 63 Hz;
- the mat-property join of the user guide (63 Hz IL of mats softer than 3e7 N/m³ on a deck).

Prints the times, the ratios, and checks the query's rows equal the baseline's.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
IL_63 = ("select campaign, section, position, value from insertion_loss "
         "where nominal_hz = 63 order by campaign, position")
MAT_63 = ("select il.campaign, il.position, il.value from insertion_loss il "
          "join sections s using (campaign, section) where il.nominal_hz = 63 "
          "and s.mat_bedding_modulus_n_m3 < 3e7 and s.substructure = 'ballast on deck' "
          "order by il.campaign, il.position")


def _best(fns: dict[str, object], repeat: int) -> tuple[dict[str, float], dict[str, object]]:
    """Best wall time of each of ``fns`` over ``repeat`` rounds (one call of each per round,
    interleaved), and each one's last result."""
    times: dict[str, list[float]] = {name: [] for name in fns}
    out: dict[str, object] = {}
    for _ in range(repeat):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            out[name] = fn()
            times[name].append(time.perf_counter() - t0)
    return {name: min(t) for name, t in times.items()}, out


#: the command line with every command module imported before it runs: what ``dropkit``
#: started with before its command table loaded each command's module on demand
EAGER = ("import sys; from dropkit.cli.app import app, load_commands; load_commands(); "
         "sys.argv[0] = 'dropkit'; app()")


def _results_of_sample(work: Path):
    from dropkit.dsp import analyze_campaign, campaign_insertion_loss
    from dropkit.store import Store

    store = Store(work / "sample")
    store.ingest_manifest(ROOT / "sample_data" / "campaign.toml")
    il = campaign_insertion_loss(store)
    sections = analyze_campaign(store).sections
    store.close()
    return il, sections


def _shifted(il, offset_db: float):
    return dataclasses.replace(il, positions={
        p: dataclasses.replace(v, il_db=v.il_db + offset_db, low_db=v.low_db + offset_db,
                               high_db=v.high_db + offset_db)
        for p, v in il.positions.items()})


def build(root: Path, n_campaigns: int, drops: int) -> None:
    import tomli_w

    from dropkit.recording import Channel, Recording
    from dropkit.store import Store
    from dropkit.store._catalog import raw_relpath
    from dropkit.store._files import write_atomic
    from dropkit.store.tables import (
        BAND_LEVELS,
        INSERTION_LOSS,
        save_band_levels,
        save_insertion_loss,
    )

    il, sections = _results_of_sample(root.parent)
    chans = (Channel("ch1", "rail"), Channel("ch2", "sleeper"), Channel("ch3", "ballast"))
    t0 = time.perf_counter()
    for c in range(n_campaigns):
        cid = f"site-{c:03d}"
        store = Store(root, campaign=cid)
        ids = []
        for k in range(2 * drops):
            section, drop = ("nomat", "mat")[k // drops], k % drops + 1
            data = np.random.default_rng([c, k]).normal(scale=(100.0, 10.0, 1.0),
                                                        size=(500, 3)).T.copy()
            res = store.add(Recording(data=data, fs_hz=10_000.0, channels=chans,
                                      meta={"reader": "benchmark"}),
                            section=section, drop=drop, source_name=f"{cid}-{section}{drop}",
                            source_bytes=f"{cid} {section} {drop}".encode())
            ids.append(res.id)
        secs = {"nomat": {"has_mat": False},
                "mat": {"has_mat": True, "mat_bedding_modulus_n_m3": 1e7 + 2e5 * c,
                        "substructure": ("ballast on deck", "ballast on soil")[c % 2]}}
        # what a manifest's ingest stores: its raw copy and its data (Manifest.to_dict)
        data = {"id": cid, "site": f"site {c}", "sections": secs}
        text = tomli_w.dumps({"campaign": {"id": cid, "site": data["site"]},
                              "sections": secs}).encode()
        sha = hashlib.sha256(text).hexdigest()
        write_atomic(root / raw_relpath(sha), text)
        with store.catalog.transaction():
            store.catalog.upsert_campaign(cid, data=data, sections=secs, manifest_sha256=sha,
                                          manifest_source=f"{cid}.toml",
                                          now="2026-03-01T00:00:00+00:00")
        store.record_result(INSERTION_LOSS, save_insertion_loss(
            root, _shifted(il, 0.001 * c), campaign=cid), recordings=ids)
        for sec in sections.values():
            store.record_result(BAND_LEVELS, save_band_levels(root, sec, campaign=cid),
                                recordings=ids)
        store.close()
        if (c + 1) % 10 == 0:
            print(f"  built {c + 1}/{n_campaigns} campaigns ({time.perf_counter() - t0:.0f} s)",
                  file=sys.stderr, flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--campaigns", type=int, default=100)
    ap.add_argument("--drops", type=int, default=5, help="drops per section")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--workdir", type=Path, default=None)
    ap.add_argument("--before", default=None, metavar="PYTHONPATH",
                    help="time the command of another checkout too (its src first)")
    args = ap.parse_args()

    import pandas as pd

    from dropkit.store import Store
    from dropkit.store._query import connect, run_query

    work = Path(args.workdir or tempfile.mkdtemp(prefix="dropkit-query-bench-"))
    root = work / "store"
    if not (root / "catalog.sqlite").exists():
        t0 = time.perf_counter()
        build(root, args.campaigns, args.drops)
        print(f"built the store in {time.perf_counter() - t0:.1f} s: {root}")
    store = Store.existing(root, read_only=True)
    n_rec, n_camp = store.catalog.count(), len(store.campaigns())
    n_files = len(store.catalog.results())
    print(f"store: {n_camp} campaigns, {n_rec} recordings, {n_files} saved result files")

    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        filter(None, [str(ROOT / "src"), os.environ.get("PYTHONPATH")]))}

    def command(*prefix: str, path: str | None = None) -> object:
        run_env = env if path is None else {**os.environ, "PYTHONPATH": path}

        def run() -> list[dict]:
            out = subprocess.run([sys.executable, *prefix, "query", IL_63, "--store",
                                  str(root), "--json"], capture_output=True, text=True,
                                 env=run_env, check=True)
            return json.loads(out.stdout)
        return run

    def startup(*prefix: str, path: str | None = None) -> object:
        run_env = env if path is None else {**os.environ, "PYTHONPATH": path}

        def run() -> None:
            subprocess.run([sys.executable, *prefix, "version"], capture_output=True,
                           env=run_env, check=True)
        return run

    def baseline() -> pd.DataFrame:
        df = pd.read_parquet(root / "results" / "insertion_loss",
                             columns=["campaign", "treated", "position", "nominal_hz", "il_db"])
        return df[df["nominal_hz"] == 63.0].sort_values(["campaign", "position"])

    def connect_only() -> None:
        connect(store).con.close()

    lazy, eager = ("-m", "dropkit"), ("-c", EAGER)
    variants = {"cmd": command(*lazy), "cmd_eager": command(*eager)}
    if args.before:
        variants["cmd_before"] = command(*lazy, path=args.before)
        variants["start_before"] = startup(*lazy, path=args.before)
    t, out = _best({**variants, "start": startup(*lazy), "start_eager": startup(*eager),
                    "lib": lambda: run_query(store, IL_63), "views": connect_only,
                    "mat": lambda: run_query(store, MAT_63), "pandas": baseline}, args.repeat)
    store.close()
    rows, rows_eager, mat, base = out["cmd"], out["cmd_eager"], out["mat"], out["pandas"]

    assert rows == rows_eager == out.get("cmd_before", rows)
    assert len(rows) == 3 * n_camp, len(rows)
    assert [r["value"] for r in rows] == base["il_db"].tolist()
    assert [(r["campaign"], r["section"]) for r in rows] == list(
        zip(base["campaign"], base["treated"], strict=True))
    assert len(mat.rows) == 3 * sum(1 for c in range(n_camp)
                                    if c % 2 == 0 and 1e7 + 2e5 * c < 3e7)
    print(f"best of {args.repeat}, interleaved:")
    print(f"dropkit query (command, 63 Hz IL, {len(rows)} rows): {t['cmd']:.3f} s "
          f"(target <= 2 s)")
    print(f"  every command module imported first:    {t['cmd_eager']:.3f} s "
          f"(ratio lazy / eager {t['cmd'] / t['cmd_eager']:.2f})")
    if args.before:
        print(f"  the --before checkout's command:        {t['cmd_before']:.3f} s "
              f"(ratio after / before {t['cmd'] / t['cmd_before']:.2f})")
    print(f"CLI start-up (dropkit version):           {t['start']:.3f} s")
    print(f"  every command module imported first:    {t['start_eager']:.3f} s "
          f"(ratio lazy / eager {t['start'] / t['start_eager']:.2f})")
    if args.before:
        print(f"  the --before checkout's start-up:       {t['start_before']:.3f} s "
              f"(ratio after / before {t['start'] / t['start_before']:.2f})")
    print(f"run_query in process:                     {t['lib']:.3f} s")
    print(f"  of which catalog load + views:          {t['views']:.3f} s")
    print(f"mat-property join ({len(mat.rows)} rows):             {t['mat']:.3f} s")
    print(f"pandas.read_parquet baseline:             {t['pandas']:.3f} s")
    print(f"ratio command / pandas: {t['cmd'] / t['pandas']:.1f}; run_query / pandas: "
          f"{t['lib'] / t['pandas']:.2f}")


if __name__ == "__main__":
    main()
