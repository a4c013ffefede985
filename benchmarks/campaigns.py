"""Synthetic campaigns for the calibration benchmarks (``calibrate.py --coverage``,
``coverage.py``): simulated drops with sensor noise, one Dask task per campaign with each
result appended to a JSON-lines file as it ends, and interval coverage with binomial errors.

Not a module of the product: the benchmarks import it from their own folder.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

#: sensor noise, m/s² rms (white), far below the drop in the fitted bands
NOISE_M_S2 = {"rail": 0.5, "sleeper": 0.02, "ballast": 0.01, "deck": 0.01}
#: drop height of the fitted drops and its uniform scatter (a manual rig), m
FIT_HEIGHT_M = 0.025
HEIGHT_SCATTER_M = 0.001
#: record of a synthetic drop: its length and the time before the first contact, s; with the
#: event window below (0.05 s before the onset + 0.5 s) it covers the window and the margin the
#: calibration's own simulations have (studies.calibrate.sim_task: 0.1 − 0.05 + 0.5 + 0.15 s)
RECORD_S = 0.7
PRE_TRIGGER_S = 0.1
WINDOW_PRE_S = 0.05
WINDOW_LENGTH_S = 0.5




def window() -> Any:
    """The event window of every synthetic campaign (0.05 s before the onset, 0.5 s long: 2 Hz
    resolution, eight bins across the 16 Hz band)."""
    from dropkit.dsp._window import WindowSpec

    return WindowSpec(pre_s=WINDOW_PRE_S, length_s=WINDOW_LENGTH_S)


def synthetic_section(params: Any, *, mat: bool, section: str, seed: int, n: int = 3,
                      height_m: float = FIT_HEIGHT_M, first_drop: int = 1) -> Any:
    """``n`` drops of one section of the track ``params`` (a TrackParams), each from
    ``height_m`` ± :data:`HEIGHT_SCATTER_M` (uniform), with white sensor noise
    (:data:`NOISE_M_S2`), analysed with :func:`window` (a SectionAnalysis)."""
    from dropkit.dsp._campaign import analyze_recordings
    from dropkit.sim import simulate_drop
    from dropkit.sim.params import with_overrides

    rng = np.random.default_rng(seed)
    recs = []
    for d in range(first_drop, first_drop + n):
        h = height_m + HEIGHT_SCATTER_M * rng.uniform(-1, 1)
        sim = simulate_drop(with_overrides(params, {"drop.height_m": h}), mat=mat,
                            duration_s=RECORD_S, pre_trigger_s=PRE_TRIGGER_S, section=section)
        rec = sim.recording
        data = rec.data.copy()
        for i, ch in enumerate(rec.channels):
            if ch.quantity == "acceleration":
                data[i] += NOISE_M_S2[ch.position] * rng.standard_normal(data.shape[1])
        recs.append(rec.replace(data=data, meta=rec.meta | {"id": f"{section}-{d}", "drop": d,
                                                             "drop_height_m": h}))
    return analyze_recordings(recs, section=section, window=window())


def bare_store(path: Path, campaign: str) -> Path:
    """A store holding only the campaign's record ``campaign`` (what a predictive study checks
    its posterior against)."""
    from dropkit.store import Store

    st = Store(path)
    st.catalog.upsert_campaign(campaign, data={"id": campaign}, sections={},
                               manifest_sha256=None, manifest_source=None,
                               now="2026-01-01T00:00:00+00:00")
    st.close()
    return path


def done_in(out: Path | None, field: str) -> set[Any]:
    """Values of ``field`` of the rows already in the JSON-lines file ``out`` (a resumed run)."""
    if out is None or not out.exists():
        return set()
    return {json.loads(line)[field] for line in out.read_text().splitlines() if line.strip()}


def run_campaigns(task: Callable[..., dict], args: Sequence[tuple], *, workers: int,
                  out: Path | None, label: Callable[[dict], str]) -> list[dict]:
    """Run ``task(*a)`` for each ``a`` of ``args`` as one Dask task on the study engine's
    LocalCluster of ``workers`` processes (one thread each, freed heap memory kept:
    :mod:`dropkit.studies._engine`); each row is appended to ``out`` (JSON lines) as its task
    ends, so a stopped run keeps what finished. Returns the rows."""
    from distributed import as_completed

    from dropkit.studies._engine import dask_client

    rows: list[dict] = []
    t0 = time.perf_counter()
    with dask_client(workers=workers) as info:
        client = info.client
        futures = [client.submit(task, *a, pure=False) for a in args]
        for fut in as_completed(futures, loop=client.loop):
            row = fut.result()
            rows.append(row)
            if out is not None:
                with open(out, "a", encoding="utf-8") as fh:
                    fh.write(json.dumps(row) + "\n")
            print(f"[{len(rows)}/{len(args)}] {label(row)} ({time.perf_counter() - t0:.0f} s)",
                  flush=True)
    return rows


def read_rows(path: Path) -> list[dict]:
    """The rows of a JSON-lines file."""
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def binomial(k: int, n: int, nominal: float | None = None) -> str:
    """``k/n = rate ± se`` (se = √(p(1 − p)/n) at the observed p) and, with ``nominal``, the
    distance from it in binomial standard errors at the nominal p."""
    if not n:
        return "0/0"
    rate = k / n
    text = f"{k}/{n} = {rate:.3f} ± {math.sqrt(rate * (1 - rate) / n):.3f}"
    if nominal is not None:
        se = math.sqrt(nominal * (1 - nominal) / n)
        text += f" (nominal {nominal:.3f} ± {se:.3f}: {(rate - nominal) / se:+.1f} se)"
    return text


def interval_coverage(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """Per parameter and pooled: k/n inside the 95 % and 68 % intervals, the rate with its
    binomial standard error at the observed p, and its distance from the nominal p in binomial
    standard errors at the nominal p (:func:`binomial`); per parameter the mean and rms of
    z = ln(θ̂/θ)/se. The pooled rate counts each interval once (the parameters of a campaign
    are not independent). Rows: ``params{key: {truth, value, low_68, high_68, low_95,
    high_95, se_log}}``."""
    keys = sorted({k for r in rows for k in r["params"]})
    lines = []
    for level, nominal in (("95", 0.95), ("68", 0.6827)):
        pooled: list[bool] = []
        for k in [*keys, "pooled"]:
            if k == "pooled":
                hits = pooled
            else:
                hits = [e[f"low_{level}"] <= e["truth"] <= e[f"high_{level}"]
                        for r in rows if (e := r["params"].get(k))]
                pooled = pooled + hits
            if hits:
                lines.append(f"{level} % {k:30s} {binomial(sum(hits), len(hits), nominal)}")
    # z = ln(θ̂/θ)/se: standard normal if the covariance is right; its rms is the factor by
    # which the intervals are too narrow (> 1) or too wide (< 1)
    for k in keys:
        z = np.array([math.log(e["value"] / e["truth"]) / e["se_log"]
                      for r in rows if (e := r["params"].get(k)) and e.get("se_log")])
        if z.size:
            lines.append(f"z {k:30s} mean {z.mean():+.2f} rms {math.sqrt(np.mean(z ** 2)):.2f} "
                         f"(n {z.size}; rms of N(0, 1): 1 ± {1 / math.sqrt(2 * z.size):.2f})")
    return lines
