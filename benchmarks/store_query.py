"""`dropkit query` across many campaigns vs a plain pandas read of the same Parquet files.

    python benchmarks/store_query.py [--campaigns 100] [--drops 5] [--repeat 5] [--workdir DIR]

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

Then times, in the same run:

- ``dropkit query "<63 Hz IL of every campaign>" --json`` as a command (a new process:
  Python start-up, imports, catalog load, views, query, JSON) — target ≤ 2 s — and
  ``dropkit version``, the command line's own start-up;
- the same through :func:`dropkit.store.query.run_query` in this process, and the catalog
  load and views alone (:func:`dropkit.store.query.connect`);
- the baseline: ``pandas.read_parquet`` of the store's ``results/insertion_loss`` folder,
  rows at 63 Hz;
- the mat-property join of the user guide (63 Hz IL of mats softer than 3e7 N/m³ on a deck).

Prints the times (median of REPEAT) and the ratio to the pandas baseline, and checks the
query's rows equal the baseline's.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import statistics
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


def _median(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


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
    from dropkit.store.catalog import raw_relpath
    from dropkit.store.files import write_atomic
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
    args = ap.parse_args()

    import pandas as pd

    from dropkit.store import Store
    from dropkit.store.query import connect, run_query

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

    def command() -> list[dict]:
        out = subprocess.run([sys.executable, "-m", "dropkit", "query", IL_63, "--store",
                              str(root), "--json"], capture_output=True, text=True, env=env,
                             check=True)
        return json.loads(out.stdout)

    def startup() -> None:
        subprocess.run([sys.executable, "-m", "dropkit", "version"], capture_output=True,
                       env=env, check=True)

    def baseline() -> pd.DataFrame:
        df = pd.read_parquet(root / "results" / "insertion_loss",
                             columns=["campaign", "treated", "position", "nominal_hz", "il_db"])
        return df[df["nominal_hz"] == 63.0].sort_values(["campaign", "position"])

    def connect_only() -> None:
        connect(store)[0].close()

    t_cmd, rows = _median(command, args.repeat)
    t_start, _ = _median(startup, args.repeat)
    t_lib, lib = _median(lambda: run_query(store, IL_63), args.repeat)
    t_views, _ = _median(connect_only, args.repeat)
    t_mat, mat = _median(lambda: run_query(store, MAT_63), args.repeat)
    t_pd, base = _median(baseline, args.repeat)
    store.close()

    assert len(rows) == 3 * n_camp, len(rows)
    assert [r["value"] for r in rows] == base["il_db"].tolist()
    assert [(r["campaign"], r["section"]) for r in rows] == list(
        zip(base["campaign"], base["treated"], strict=True))
    assert len(mat.rows) == 3 * sum(1 for c in range(n_camp)
                                    if c % 2 == 0 and 1e7 + 2e5 * c < 3e7)
    print(f"dropkit query (command, 63 Hz IL, {len(rows)} rows): {t_cmd:.3f} s "
          f"(target <= 2 s)")
    print(f"  of which CLI start-up (dropkit version): {t_start:.3f} s")
    print(f"run_query in process:                     {t_lib:.3f} s")
    print(f"  of which catalog load + views:          {t_views:.3f} s")
    print(f"mat-property join ({len(mat.rows)} rows):             {t_mat:.3f} s")
    print(f"pandas.read_parquet baseline:             {t_pd:.3f} s")
    print(f"ratio command / pandas: {t_cmd / t_pd:.1f}; run_query / pandas: "
          f"{t_lib / t_pd:.2f}")


if __name__ == "__main__":
    main()
