"""Benchmark: the default reduced drop simulation vs a direct Newmark run of the full FE model.

    python benchmarks/simulate.py [--duration 0.5] [--mat] [--quick]

Baseline (written here, measured in the same run): average-acceleration Newmark (β = 1/4,
γ = 1/2; unconditionally stable, no numerical damping) on the full sparse M, C, K at
dt = 1e-5 s, the effective matrix factorised once (sparse LU), the Hertz contact solved by
the same scalar Newton each step (the rail displacement is affine in the contact force:
u = u_pred + w F with w = K_eff⁻¹ b precomputed). Its outputs go through the same DAQ filter.

Printed: wall times and the speed ratio; differences in peak contact force, first bounce, the
impact count, and the one-third-octave band levels 2–2500 Hz of rail / sleeper / ballast
acceleration over the whole record (dB re 1e-6 m/s², ``dropkit.dsp.band_levels``, IEC 61260-1
bands, FFT band summation). Targets: >= 20×,
peak force and bounce within 1 %, band levels within 0.5 dB.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from threadpoolctl import threadpool_limits

from dropkit.sim.daq import acquire, design_antialias
from dropkit.sim.drop import OUTPUTS, SIM_BLAS_THREADS, contact_episodes, hertz_for, simulate_drop
from dropkit.sim.integrate import _solve_hertz_step  # the same scalar contact solve
from dropkit.sim.params import load_params
from dropkit.sim.track import build_track

A_REF = 1e-6  # m/s², level reference (ISO 1683 / the brief)


def newmark_drop(params, *, mat: bool, duration_s: float, pre_trigger_s: float,
                 dt_s: float = 1e-5, fs_out_hz: float = 10_000.0) -> dict:
    """Direct Newmark (average acceleration) wheel drop on the full track model."""
    t_begin = time.perf_counter()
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
    out = np.zeros((5, n + 1))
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
        out[:, i + 1] = (z, f, float(b @ a), a[i_s], a[i_b])
        gap[i + 1] = float(b @ u) - z
    # prepend the pre-trigger (free fall, track at rest) and record like simulate_drop
    t_fall = math.sqrt(2 * params.drop.height_m / g)
    tl = t_fall - h * np.arange(n_pre, 0, -1)
    zl = -params.drop.height_m + 0.5 * g * np.maximum(tl, 0) ** 2
    lead = np.zeros((5, n_pre))
    lead[0] = zl
    full = np.hstack([lead, out[:, :-1]])
    full[0] *= -1.0
    full[2:] *= -1.0
    rec = acquire(full, filt)[:, : n_rec // factor]
    gap_full = np.concatenate([-zl, gap[:-1]])
    impacts = contact_episodes(full[1, :n_rec], t0_s=0.0, dt_s=h)
    i_a = int(round(impacts[0].t_end_s / h))
    i_b2 = int(round(impacts[1].t_s / h)) if len(impacts) > 1 else n_rec
    bounce = max(float(np.max(gap_full[i_a:i_b2])), 0.0) * 1e3
    return {"runtime_s": time.perf_counter() - t_begin, "data": rec, "impacts": impacts,
            "first_bounce_mm": bounce, "peak_force_n": float(full[1].max()),
            "n_dof": n_dof}


def third_octave_levels(x: np.ndarray, fs_hz: float, *, fmin_hz: float = 2.0,
                        fmax_hz: float = 2500.0) -> tuple[np.ndarray, np.ndarray]:
    """One-third-octave energy levels of the whole record, dB re 1e-6 m/s², 2–2500 Hz
    (dropkit.dsp: IEC 61260-1 bands, FFT band summation)."""
    from dropkit.dsp import band_levels, third_octave_bands

    bands = third_octave_bands(fmin_hz, fmax_hz)
    lv = band_levels(np.asarray(x, dtype=float), fs_hz=fs_hz, bands=bands,
                     reference_m_s2=A_REF)
    return np.asarray(bands.nominal_hz), np.asarray(lv.level_db)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=0.5)
    ap.add_argument("--mat", action="store_true")
    ap.add_argument("--quick", action="store_true", help="0.15 s record (smoke run)")
    ap.add_argument("--f-max", type=float, default=None, help="basis f_max_hz")
    ap.add_argument("--n-shifts", type=int, default=None)
    ap.add_argument("--depth", type=int, default=None)
    ap.add_argument("--basis", default="krylov")
    ap.add_argument("--dt", type=float, default=None, help="reduced model dt_s")
    args = ap.parse_args()
    duration = 0.15 if args.quick else args.duration
    params = load_params()
    pre = 0.05
    kw = {k: v for k, v in (("f_max_hz", args.f_max), ("n_shifts", args.n_shifts),
                            ("krylov_depth", args.depth), ("dt_s", args.dt)) if v is not None}
    kw["basis"] = args.basis
    simulate_drop(params, mat=args.mat, duration_s=0.06, pre_trigger_s=0.01)  # warm-up
    t0 = time.perf_counter()
    sim = simulate_drop(params, mat=args.mat, duration_s=duration, pre_trigger_s=pre, **kw)
    t_sim = time.perf_counter() - t0
    with threadpool_limits(limits=SIM_BLAS_THREADS, user_api="blas"):  # same as simulate_drop
        ref = newmark_drop(params, mat=args.mat, duration_s=duration, pre_trigger_s=pre)
    print(f"# wheel drop, {'mat' if args.mat else 'no mat'}, {duration:g} s record")
    print(f"reduced ({sim.recording.meta['basis']}, {sim.n_modes} complex modes, "
          f"dt {sim.dt_s:g} s): {t_sim:.3f} s  (runtime_s {sim.runtime_s:.3f}: "
          + ", ".join(f"{k} {v:.3f}" for k, v in sim.timings_s.items()) + ")")
    print(f"direct Newmark ({ref['n_dof']} DOF, dt 1e-5 s): {ref['runtime_s']:.3f} s")
    print(f"speed ratio: {ref['runtime_s'] / t_sim:.1f}x   (target >= 20x)")
    pf = max(i.peak_force_n for i in sim.impacts)
    print(f"peak contact force: {pf:.1f} N vs {ref['peak_force_n']:.1f} N  "
          f"({100 * (pf / ref['peak_force_n'] - 1):+.3f} %)")
    print(f"first bounce: {sim.first_bounce_mm:.4f} mm vs {ref['first_bounce_mm']:.4f} mm  "
          f"({100 * (sim.first_bounce_mm / ref['first_bounce_mm'] - 1):+.3f} %)")
    # the same definition on both sides: raw contact episodes (force > 0 runs)
    print(f"contact episodes: {len(sim.contacts)} vs {len(ref['impacts'])}; onsets (s): "
          + ", ".join(f"{a.t_s:.5f}/{b.t_s:.5f}" for a, b in zip(sim.contacts, ref["impacts"],
                                                               strict=False)))
    worst = 0.0
    for j, pos in enumerate(OUTPUTS):
        fm, la = third_octave_levels(sim.recording.signal(pos), sim.recording.fs_hz)
        _, lb = third_octave_levels(ref["data"][2 + j], sim.recording.fs_hz)
        d = la - lb
        worst = max(worst, float(np.max(np.abs(d))))
        i = int(np.argmax(np.abs(d)))
        print(f"band levels {pos:8s}: max |diff| {np.max(np.abs(d)):.3f} dB at "
              f"{fm[i]:.0f} Hz; rms {np.sqrt(np.mean(d * d)):.3f} dB")
    print(f"worst band-level difference: {worst:.3f} dB (target <= 0.5 dB)")


if __name__ == "__main__":
    main()
