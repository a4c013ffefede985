"""The per-sample work of a study: pure functions of (spec, base parameters, sample indices).

One sample simulates the reference section (no mat) and the treated section (with mat) with
:func:`dropkit.sim.simulate_drop` and analyses each record exactly as ``dropkit il`` does
(:func:`dropkit.dsp._campaign.analyze_recording`: impacts, the event window, IEC 61260-1 band
energy levels per position); the sample's IL is ``L_reference − L_treated`` per band and
position (:mod:`dropkit.dsp._il`, one drop per section). A task runs a *chunk* of samples and
returns one flat row per sample (column → number or list of numbers), ready for Parquet.

Columns: ``sample``; per section ``s`` and position ``p``: ``{s}_{p}_level_db`` (list, per band),
``{s}_bounce_mm``, ``{s}_n_impacts``, ``{s}_drop_height_m``; ``il_{p}_db`` (list); Monte Carlo
adds ``{s}_n_hanging`` and ``{s}_factor_{key}`` (list: one factor per support, or one); a sweep
adds ``param_{key}`` and ``{metric}@{p}``.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from dropkit.studies.spec import SECTIONS, Metric, MonteCarloSpec, SimSettings, SweepSpec


def _params_with(params: Any, overrides: Mapping[str, Any]) -> Any:
    if not overrides:
        return params
    from dropkit.sim.params import with_overrides

    return with_overrides(params, dict(overrides))


def simulate_section(params: Any, *, mat: bool, sim: SimSettings) -> tuple[dict[str, np.ndarray],
                                                                          Any, Any]:
    """One drop on one section: band levels per position (dB re 1e-6 m/s²), the simulation and
    the bands."""
    from dropkit.dsp._campaign import analyze_recording
    from dropkit.dsp._window import WindowSpec
    from dropkit.sim import simulate_drop

    result = simulate_drop(params, mat=mat, duration_s=sim.duration_s,
                           pre_trigger_s=sim.pre_trigger_s)
    analysis = analyze_recording(result.recording, method=sim.method,
                                 window=WindowSpec(pre_s=sim.window_pre_s,
                                                   length_s=sim.window_length_s))
    levels = {p: np.asarray(lv.level_db, dtype=float) for p, lv in analysis.levels.items()}
    bands = next(iter(analysis.levels.values())).bands
    return levels, result, bands


def simulate_pair(params: Mapping[str, Any], sim: SimSettings) -> dict[str, Any]:
    """Both sections of one sample (``params`` per section name); a flat row without ``sample``.

    Also returns, under the private key ``_bands``, the :class:`~dropkit.dsp.iec61260.Bands`.
    """
    row: dict[str, Any] = {}
    levels: dict[str, dict[str, np.ndarray]] = {}
    bands = None
    for s, mat in zip(SECTIONS, (False, True), strict=True):
        lv, res, bands = simulate_section(params[s], mat=mat, sim=sim)
        levels[s] = lv
        for p, v in lv.items():
            row[f"{s}_{p}_level_db"] = v.tolist()
        row[f"{s}_bounce_mm"] = float(res.first_bounce_mm)
        row[f"{s}_n_impacts"] = int(res.n_impacts)
        row[f"{s}_drop_height_m"] = float(params[s].drop.height_m)
    for p in levels[SECTIONS[0]]:
        if p in levels[SECTIONS[1]]:
            row[f"il_{p}_db"] = (levels[SECTIONS[0]][p] - levels[SECTIONS[1]][p]).tolist()
    row["_bands"] = bands
    return row


def montecarlo_chunk(indices: Sequence[int], *, spec: MonteCarloSpec, params: Any
                     ) -> tuple[list[dict[str, Any]], float]:
    """Monte Carlo samples ``indices``: rows and the compute time of the chunk, s."""
    from dropkit.studies._variability import draw_sample, resolve

    t0 = time.perf_counter()
    varied = resolve(spec, params)
    rows = []
    for i in indices:
        draws = draw_sample(spec, params, int(i), varied=varied)
        row = simulate_pair({s: _params_with(params, d.overrides) for s, d in draws.items()},
                            spec.sim)
        row.pop("_bands")
        for s, d in draws.items():
            row[f"{s}_n_hanging"] = int(d.hanging.sum())
            for k, f in d.factors.items():
                row[f"{s}_factor_{k}"] = [float(x) for x in f]
        rows.append({"sample": int(i), **row})
    return rows, time.perf_counter() - t0


def point_overrides(params: Any, point: Mapping[str, float]) -> dict[str, Any]:
    """A grid point as parameter overrides (an integer-valued key gets an integer)."""
    d = params.to_dict()
    out: dict[str, Any] = {}
    for key, v in point.items():
        sec, _, name = key.partition(".")
        base = d.get(sec, {}).get(name)
        out[key] = int(round(v)) if isinstance(base, int) and not isinstance(base, bool) else v
    return out


def evaluate_metric(metric: Metric, *, il_db: np.ndarray, nominal_hz: np.ndarray,
                    bounce_mm: float) -> float:
    """The value of ``metric`` (see :class:`~dropkit.studies.spec.Metric`); NaN when no band of
    the range exists."""
    if metric.kind == "bounce_mm":
        return float(bounce_mm)
    sel = (nominal_hz >= metric.lo_hz) & (nominal_hz <= metric.hi_hz)
    x = np.asarray(il_db, dtype=float)[sel]
    if x.size == 0:
        return float("nan")
    if metric.kind == "il_max":
        return float(np.max(x))
    if metric.kind == "il_min":
        return float(np.min(x))
    if metric.kind == "il_mean":
        return float(np.mean(x))
    return float(nominal_hz[sel][int(np.argmin(x))])  # f_il_min


def sweep_chunk(indices: Sequence[int], *, spec: SweepSpec, params: Any
                ) -> tuple[list[dict[str, Any]], float]:
    """Sweep points ``indices`` (row-major grid order): rows and the compute time, s."""
    t0 = time.perf_counter()
    grid = spec.grid()
    rows = []
    for i in indices:
        point = point_overrides(params, grid[int(i)])
        p = _params_with(params, point)
        row = simulate_pair(dict.fromkeys(SECTIONS, p), spec.sim)
        bands = row.pop("_bands")
        out: dict[str, Any] = {"sample": int(i)}
        out.update({f"param_{k}": float(v) for k, v in point.items()})
        out.update(row)
        bounce = row[f"{SECTIONS[1]}_bounce_mm"]
        for key in [k for k in row if k.startswith("il_")]:
            pos = key[len("il_"):-len("_db")]
            for m in spec.metrics:
                out[f"{m.name}@{pos}"] = evaluate_metric(
                    m, il_db=np.asarray(row[key]), nominal_hz=bands.nominal_hz,
                    bounce_mm=bounce)
        rows.append(out)
    return rows, time.perf_counter() - t0


#: output rate of the simulated records, Hz (the :func:`dropkit.sim.simulate_drop` default)
SIM_FS_HZ = 10_000.0


def sim_meta(_spec: Any = None) -> dict[str, Any]:
    """The description stored with a simulated study's table: its bands and sections."""
    return {"bands": study_bands().records(), "sections": list(SECTIONS)}


def study_bands() -> Any:
    """The bands of a study's rows: :func:`dropkit.dsp._campaign.default_bands` at the
    simulator's output rate (what :func:`simulate_section` gets from ``analyze_recording``)."""
    from dropkit.dsp._campaign import default_bands

    return default_bands(SIM_FS_HZ)
