"""Benchmark: the default reduced drop simulation vs a direct Newmark run of the full FE model.

    python benchmarks/simulate.py [--mat] [--duration 0.5] [--repeat 5] [--newmark-repeat 2]
                                  [--params FILE.toml] [--set section.key=value ...] [--quick]

Baseline (written here, measured in the same run): average-acceleration Newmark (β = 1/4,
γ = 1/2; unconditionally stable, no numerical damping) on the full sparse M, C, K at
dt = 1e-5 s, the effective matrix factorised once (sparse LU, SuperLU), the Hertz contact solved by
the same scalar Newton each step (the rail displacement is affine in the contact force:
u = u_pred + w F with w = K_eff⁻¹ b precomputed). Its outputs go through the same DAQ filter.
Both run with one BLAS thread.

Timing: the reduced model is timed cold (reduction cache cleared before each run: build,
reduction, complex modes, contact loop, outputs) best of ``--repeat``, and from the cache
(repeated drops of one section); Newmark best of ``--newmark-repeat``. Cold runs and Newmark
runs alternate in ``--newmark-repeat`` rounds (a shared machine's speed drifts over minutes);
the ratio of each round is printed too. The ratio is best
Newmark / best cold reduced run, both measured in this run (on a busy machine both slow
down; the ratio is what is comparable), in wall time and in CPU time (``time.process_time``:
less sensitive to other processes on a shared machine). Where the time goes: the parts of the
best cold run, and inside the reduction the totals of its steps from one instrumented run.

Accuracy: differences in peak contact force, first bounce (major impacts and first bounce by
:func:`dropkit.sim._impacts.major_impacts` on both sides), contact episodes, and the
one-third-octave band levels 2–2500 Hz of rail / sleeper / ballast acceleration (dB re
1e-6 m/s²) and of the base force at the support nearest to the drop (dB re 1 N) over the
whole record (``dropkit.dsp.band_levels``, IEC 61260-1 bands, FFT band summation). Targets:
>= 100× cold, peak force and bounce within 0.3 %, band levels within 0.2 dB (base force
too).
Results: docs/benchmarks-simulate.md.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import time
from collections import defaultdict
from collections.abc import Callable, Iterator

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import dropkit.sim._reduction as reduction
from dropkit.options import parse_pairs
from dropkit.sim._blas import one_blas_thread
from dropkit.sim._cache import REDUCTION_CACHE
from dropkit.sim._daq import acquire, design_antialias
from dropkit.sim._impacts import major_impacts
from dropkit.sim._integrate import _solve_hertz_step  # the same scalar contact solve
from dropkit.sim._reduction import OUTPUTS
from dropkit.sim._track import build_track
from dropkit.sim.drop import DropSimulation, hertz_for, simulate_drop
from dropkit.sim.params import TrackParams, load_params

A_REF = 1e-6  # m/s², level reference (ISO 1683 / the brief)
KEY = "runtime_s"


def newmark_drop(params: TrackParams, *, mat: bool, duration_s: float, pre_trigger_s: float,
                 dt_s: float = 1e-5, fs_out_hz: float = 10_000.0) -> dict:
    """Direct Newmark (average acceleration) wheel drop on the full track model."""
    t_begin, c_begin = time.perf_counter(), time.process_time()
    model = build_track(params, mat=mat)
    m_, c_, k_ = (sp.csc_array(a) for a in (model.M, model.C, model.K))
    h = dt_s
    k_eff = sp.csc_array(k_ + (2.0 / h) * c_ + (4.0 / h**2) * m_)
    lu = spla.splu(k_eff)
    b = model.contact_vector
    w = lu.solve(b)
    bw = float(b @ w)
    i_s = model.sleeper_dof_near(model.drop_x_m)
    i_b = model.ballast_dof_near(model.drop_x_m)
    kw, cw = model.base_force_rows(model.drop_x_m)  # compression = kw·u + cw·u̇ (u up)
    contact = hertz_for(params)
    k_h = contact.k_n_m15
    m_w, g = params.wheel.mass_kg, params.drop.gravity_m_s2
    v0 = math.sqrt(2 * g * params.drop.height_m)
    factor = int(round(1.0 / (h * fs_out_hz)))
    filt = design_antialias(fs_in_hz=1.0 / h, fs_out_hz=fs_out_hz)
    n_pre = int(round(pre_trigger_s * fs_out_hz)) * factor
    n_rec = int(round(duration_s * fs_out_hz)) * factor
    n = n_rec - n_pre + filt.taps.size
    n_dof = model.n_dof
    u = np.zeros(n_dof)
    v = np.zeros(n_dof)
    a = np.zeros(n_dof)
    z, vz, az = 0.0, v0, g  # wheel, positive down, at the first touch
    s = h * h / (4.0 * m_w) + bw
    out = np.zeros((6, n + 1))
    out[0, 0] = z
    f = 0.0
    gap = np.zeros(n + 1)
    for i in range(n):
        rhs = m_ @ ((4.0 / h**2) * u + (4.0 / h) * v + a) + c_ @ ((2.0 / h) * u + v)
        u_pred = lu.solve(rhs)
        z_pred = z + h * vz + 0.25 * h * h * az
        d, _ = _solve_hertz_step(z_pred + 0.25 * h * h * g - float(b @ u_pred), s, k_h)
        f = k_h * d * math.sqrt(d) if d > 0 else 0.0
        u_new = u_pred + w * f
        a_new = (4.0 / h**2) * (u_new - u) - (4.0 / h) * v - a
        v = v + 0.5 * h * (a + a_new)
        u, a = u_new, a_new
        az_new = g - f / m_w
        z = z + h * vz + 0.25 * h * h * (az + az_new)
        vz = vz + 0.5 * h * (az + az_new)
        az = az_new
        out[:, i + 1] = (z, f, float(b @ a), a[i_s], a[i_b], -float(kw @ u + cw @ v))
        gap[i + 1] = float(b @ u) - z
    # prepend the pre-trigger (free fall, track at rest) and record like simulate_drop
    t_fall = math.sqrt(2 * params.drop.height_m / g)
    tl = t_fall - h * np.arange(n_pre, 0, -1)
    zl = -params.drop.height_m + 0.5 * g * np.maximum(tl, 0) ** 2
    lead = np.zeros((6, n_pre))
    lead[0] = zl
    full = np.hstack([lead, out[:, :-1]])
    full[0] *= -1.0
    full[2:5] *= -1.0  # accelerations up positive; the base force is compression positive
    rec = acquire(full, filt)[:, : n_rec // factor]
    gap_full = np.concatenate([-zl, gap[:-1]])
    summary = major_impacts(full[1, :n_rec], gap_full[:n_rec], t0_s=0.0, dt_s=h)
    return {"runtime_s": time.perf_counter() - t_begin, "cpu_s": time.process_time() - c_begin,
            "data": rec,
            "contacts": summary.contacts, "impacts": summary.impacts,
            "first_bounce_mm": summary.first_bounce_m * 1e3,
            "peak_force_n": float(full[1].max()), "n_dof": n_dof}




def third_octave_levels(x: np.ndarray, fs_hz: float, *, fmin_hz: float = 2.0,
                        fmax_hz: float = 2500.0, reference: float = A_REF
                        ) -> tuple[np.ndarray, np.ndarray]:
    """One-third-octave energy levels of the whole record, dB re ``reference`` (default
    1e-6 m/s²), 2–2500 Hz (dropkit.dsp: IEC 61260-1 bands, FFT band summation)."""
    from dropkit.dsp import band_levels, third_octave_bands

    bands = third_octave_bands(fmin_hz, fmax_hz)
    lv = band_levels(np.asarray(x, dtype=float), fs_hz=fs_hz, bands=bands,
                     reference=reference)
    return np.asarray(bands.nominal_hz), np.asarray(lv.level_db)


@contextlib.contextmanager
def reduction_steps() -> Iterator[dict[str, float]]:
    """Totals (s) of the reduction's steps while inside: factorisation per shift, solves,
    M-orthonormalisation, the refining passes' Ritz step."""
    acc: dict[str, float] = defaultdict(float)

    def timed(name: str, fn: Callable) -> Callable:
        def wrapper(*args: object, **kwargs: object) -> object:
            t = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                acc[name] += time.perf_counter() - t
        return wrapper

    factor = reduction.ShiftPencil.factor

    def timed_factor(self: reduction.ShiftPencil, freq_hz: float) -> Callable:
        t = time.perf_counter()
        solve = factor(self, freq_hz)
        acc["factorisation (per shift)"] += time.perf_counter() - t
        acc["n_shifts"] += 1
        return timed("solves", solve)

    saved = {n: getattr(reduction, n) for n in ("_m_orthonormalise", "_sharp_resonances_hz")}
    reduction.ShiftPencil.factor = timed_factor  # type: ignore[method-assign]
    reduction._m_orthonormalise = timed("M-orthonormalisation", saved["_m_orthonormalise"])
    reduction._sharp_resonances_hz = timed("refine: Ritz step",
                                           saved["_sharp_resonances_hz"])
    try:
        yield acc
    finally:
        reduction.ShiftPencil.factor = factor  # type: ignore[method-assign]
        for n, fn in saved.items():
            setattr(reduction, n, fn)


#: tolerance of the base-force band levels against Newmark, dB (dropkit choice: the same as
#: the acceleration levels)
BASE_FORCE_TOL_DB = 0.2


def band_differences(sim: DropSimulation, ref_data: np.ndarray
                     ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per output (rail, sleeper, ballast acceleration; base force) the band-level difference
    reduced − Newmark (dB, per band) and the band centres (Hz); ``ref_data`` the rows of
    :func:`newmark_drop` (wheel, contact force, rail, sleeper, ballast, base force)."""
    rec = sim.recording
    out = {}
    for j, pos in enumerate(OUTPUTS):
        fm, la = third_octave_levels(rec.signal(pos), rec.fs_hz)
        _, lb = third_octave_levels(ref_data[2 + j], rec.fs_hz)
        out[pos] = (la - lb, fm)
    fm, la = third_octave_levels(rec.signal("base_force", quantity=None), rec.fs_hz,
                                 reference=1.0)
    _, lb = third_octave_levels(ref_data[5], rec.fs_hz, reference=1.0)
    out["base"] = (la - lb, fm)
    return out


def _best(runs: list[tuple[float, DropSimulation]]) -> tuple[float, DropSimulation]:
    return min(runs, key=lambda r: r[0])


def _pct(a: float, b: float) -> str:
    return f"{100 * (a / b - 1):+.3f} %" if b else "n/a"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=0.5)
    ap.add_argument("--mat", action="store_true")
    ap.add_argument("--quick", action="store_true", help="0.15 s record, 2 repeats (smoke)")
    ap.add_argument("--repeat", type=int, default=5, help="cold reduced runs (best of)")
    ap.add_argument("--newmark-repeat", type=int, default=2, help="Newmark runs (best of)")
    ap.add_argument("--params", default=None, metavar="FILE.toml",
                    help="parameter file (default: the shipped set)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="parameter override, as `dropkit simulate --set`")
    ap.add_argument("--f-max", type=float, default=None, help="basis f_max_hz")
    ap.add_argument("--n-shifts", type=int, default=None)
    ap.add_argument("--depth", type=int, default=None)
    ap.add_argument("--basis", default="krylov")
    ap.add_argument("--dt", type=float, default=None, help="reduced model dt_s")
    args = ap.parse_args()
    duration = 0.15 if args.quick else args.duration
    repeat = 2 if args.quick else max(args.repeat, 1)
    params = load_params(args.params, overrides=parse_pairs(args.set, option="--set",
                                                             what="section.key=value"))
    pre = 0.05
    kw = {k: v for k, v in (("f_max_hz", args.f_max), ("n_shifts", args.n_shifts),
                            ("krylov_depth", args.depth), ("dt_s", args.dt)) if v is not None}
    kw["basis"] = args.basis

    cpu: dict[int, float] = {}  # id of a run's result -> its CPU time, s

    def run() -> tuple[float, DropSimulation]:
        t0, c0 = time.perf_counter(), time.process_time()
        sim = simulate_drop(params, mat=args.mat, duration_s=duration, pre_trigger_s=pre, **kw)
        cpu[id(sim)] = time.process_time() - c0
        return time.perf_counter() - t0, sim

    simulate_drop(params, mat=args.mat, duration_s=0.06, pre_trigger_s=0.01)  # warm-up, JIT
    # rounds of cold runs, each followed by one Newmark run: the machine's speed drifts over
    # minutes (shared host), and interleaving exposes both sides to the same drift
    n_rounds = max(args.newmark_repeat, 1)
    per_round = math.ceil(repeat / n_rounds)
    cold, refs, round_ratios = [], [], []
    for _ in range(n_rounds):
        this_round = []
        for _ in range(per_round):
            REDUCTION_CACHE.clear()
            this_round.append(run())
        with one_blas_thread():  # as simulate_drop
            refs.append(newmark_drop(params, mat=args.mat, duration_s=duration,
                                     pre_trigger_s=pre))
        round_ratios.append(refs[-1][KEY] / _best(this_round)[0])
        cold += this_round
    repeat = len(cold)
    cached = [run() for _ in range(repeat)]
    REDUCTION_CACHE.clear()
    with reduction_steps() as steps:
        run()
    ref = min(refs, key=lambda r: r[KEY])
    t_sim, sim = _best(cold)
    t_cached, _ = _best(cached)
    t_ref = ref["runtime_s"]

    print(f"# wheel drop, {'mat' if args.mat else 'no mat'}, {duration:g} s record"
          + (f", --params {args.params}" if args.params else "")
          + (f", --set {' '.join(args.set)}" if args.set else ""))
    print(f"reduced ({sim.recording.meta['basis']}, {sim.n_modes} complex modes, dt "
          f"{sim.dt_s:g} s): best of {repeat} cold {t_sim:.3f} s, cached {t_cached:.3f} s "
          f"(all cold: {', '.join(f'{t:.3f}' for t, _ in cold)})")
    print(f"direct Newmark ({ref['n_dof']} DOF, dt 1e-5 s): best of {len(refs)} "
          f"{t_ref:.3f} s (all: {', '.join(f'{r[KEY]:.3f}' for r in refs)})")
    c_sim = min(cpu[id(r[1])] for r in cold)
    c_cached = min(cpu[id(r[1])] for r in cached)
    c_ref = min(r["cpu_s"] for r in refs)
    print(f"speed ratio: {t_ref / t_sim:.1f}x cold, {t_ref / t_cached:.1f}x cached "
          "(target >= 100x cold)")
    print(f"CPU time: cold {c_sim:.3f} s, cached {c_cached:.3f} s, Newmark {c_ref:.3f} s: "
          f"{c_ref / c_sim:.1f}x cold, {c_ref / c_cached:.1f}x cached")
    print("cold ratio per round (its best cold run against the Newmark run after it): "
          + ", ".join(f"{r:.1f}x" for r in round_ratios))
    parts = sim.timings_s
    print("where the time goes (best cold run): " + ", ".join(
        f"{k} {v:.4f} ({100 * v / t_sim:.0f} %)" for k, v in parts.items())
        + f", other {t_sim - sum(parts.values()):.4f}")
    n_sh = int(steps.pop("n_shifts", 0))
    print(f"  reduction steps (instrumented run, {n_sh} shifts): " + ", ".join(
        f"{k} {v:.4f}" for k, v in steps.items()))
    pf = max(i.peak_force_n for i in sim.impacts)
    print(f"peak contact force: {pf:.1f} N vs {ref['peak_force_n']:.1f} N  "
          f"({_pct(pf, ref['peak_force_n'])})")
    print(f"first bounce: {sim.first_bounce_mm:.4f} mm vs {ref['first_bounce_mm']:.4f} mm  "
          f"({_pct(sim.first_bounce_mm, ref['first_bounce_mm'])})")
    print(f"major impacts: {sim.n_impacts} vs {len(ref['impacts'])}; contact episodes "
          f"{len(sim.contacts)} vs {len(ref['contacts'])}; onsets (s): "
          + ", ".join(f"{a.t_s:.5f}/{b.t_s:.5f}" for a, b in zip(sim.contacts, ref["contacts"],
                                                               strict=False)))
    diffs = band_differences(sim, ref["data"])
    for name, (d, fm) in diffs.items():
        i = int(np.argmax(np.abs(d)))
        print(f"band levels {name:8s}: max |diff| {np.max(np.abs(d)):.3f} dB at "
              f"{fm[i]:g} Hz; rms {np.sqrt(np.mean(d * d)):.3f} dB")
    worst = max(float(np.max(np.abs(d))) for n, (d, _) in diffs.items() if n in OUTPUTS)
    d_base = float(np.max(np.abs(diffs["base"][0])))
    print(f"worst band-level difference: {worst:.3f} dB rail/sleeper/ballast (target <= 0.2 "
          f"dB), {d_base:.3f} dB base force (tolerance <= {BASE_FORCE_TOL_DB:g} dB)")

if __name__ == "__main__":
    main()
