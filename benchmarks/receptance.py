"""Receptance benchmark: speed of a 2000-frequency sweep and the paper's Figure-5 convergence.

Run: ``.venv/bin/python benchmarks/receptance.py`` (about a minute). Prints

1. sweep time, 2000 log-spaced frequencies 1–3000 Hz, default model (0.1 m mesh, 60 m):
   direct (condensed banded LDLᵀ, vectorised) against a baseline measured in the same run
   (one LAPACK ``zgbsv`` of the uncondensed banded system per frequency), and the modal sweep
   (complex modes, evaluation only and including the eigen-decomposition);
2. convergence of the modal receptance with 100/200/400/800 modes against the direct solution
   (Hou et al. Fig. 5), without and with the residual flexibility;
3. the pinned–pinned frequency: analytic Timoshenko / Euler vs the FE receptance peaks;
4. the mat damping check (Table 1 literal vs default) and the series-node choice;
5. the receptance peaks side by side with the paper's 51.7 / 149.3 / 1570.8 Hz.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.linalg import lapack

from dropkit.sim._modes import complex_modes, modal_basis, residual_flexibility
from dropkit.sim._rail import timoshenko_dispersion_omega
from dropkit.sim._track import TrackModel, build_track
from dropkit.sim.params import load_params, with_overrides
from dropkit.sim.receptance import direct_frf, find_receptance_peaks, receptance

FREQ = np.geomspace(1.0, 3000.0, 2000)
PAPER_PEAKS_HZ = (51.7, 149.3, 1570.8)


def naive_banded(model: TrackModel, b: np.ndarray, freq_hz: np.ndarray) -> np.ndarray:
    """Baseline: full banded system, one zgbsv (LU with partial pivoting) per frequency."""
    bw = model.bandwidth

    def band(a):
        coo = a.tocoo()
        ab = np.zeros((3 * bw + 1, a.shape[0]))
        ab[2 * bw + coo.row - coo.col, coo.col] = coo.data
        return ab

    kb, cb, mb = band(model.K), band(model.C), band(model.M)
    gbsv = lapack.get_lapack_funcs("gbsv", dtype=complex)
    rhs = b.astype(complex)[:, None]
    out = np.empty(len(freq_hz), complex)
    for i, w in enumerate(2 * np.pi * freq_hz):
        ab = np.asfortranarray(kb + 1j * w * cb - w * w * mb)
        out[i] = b @ gbsv(bw, bw, ab, rhs, overwrite_ab=1)[2][:, 0]
    return out


def _timed(fn, *args, **kw):
    t0 = time.perf_counter()
    out = fn(*args, **kw)
    return out, time.perf_counter() - t0


def _cpu(fn, *args, **kw) -> float:
    """CPU seconds of one call (less sensitive than wall time to other load on the machine)."""
    t0 = time.process_time()
    fn(*args, **kw)
    return time.process_time() - t0


def speed(p) -> None:
    print("== 1. sweep of 2000 frequencies (1-3000 Hz), default model ==")
    for mat in (False, True):
        m = build_track(p, mat=mat)
        b = m.rail_point(m.midspan_x_m(m.drop_x_m))
        h_naive, t_naive = _timed(naive_banded, m, b, FREQ)
        h_direct, t_direct = _timed(direct_frf, m, b, b, FREQ)
        err = np.max(np.abs(h_direct - h_naive) / np.abs(h_naive))
        cpu_naive, cpu_direct = _cpu(naive_banded, m, b, FREQ), _cpu(direct_frf, m, b, b, FREQ)
        basis, t_basis = _timed(modal_basis, m, f_max_hz=3000.0)
        cm, t_cm = _timed(complex_modes, basis)
        qb = basis.project(b)
        _, t_eval = _timed(cm.frf, qb, qb, FREQ)
        print(f"mat={mat!s:5}  n_dof={m.n_dof}  direct {t_direct:.3f} s  (baseline zgbsv "
              f"{t_naive:.3f} s, ratio {t_naive / t_direct:.1f}x, max rel diff {err:.1e}); "
              f"CPU {cpu_direct:.3f} s vs {cpu_naive:.3f} s")
        print(f"            modal ({basis.n_modes} modes <= 3 kHz): basis {t_basis:.2f} s, "
              f"complex modes {t_cm:.2f} s, sweep {t_eval:.3f} s")
        verdict = "yes" if t_direct < 2.0 else "NO (wall time; see CPU time on a busy machine)"
        print(f"            target: direct 2000-frequency sweep under 2 s: {verdict}")


def convergence(p) -> None:
    print("\n== 2. modal vs direct, mid-span (Hou et al. Fig. 5) ==")
    print("errors: max |dB| of |H| over 1-1000 Hz and 1-3000 Hz (the latter sits at the deep")
    print("anti-resonance near 2.95 kHz), max |phase error| deg (1-3000 Hz), relative L2 of H")
    for mat in (False, True):
        m = build_track(p, mat=mat)
        b = m.rail_point(m.midspan_x_m(m.drop_x_m))
        h_d = direct_frf(m, b, b, FREQ)
        full = modal_basis(m, n_modes=800)
        print(f"-- mat={mat}  (direct peaks {np.round(find_receptance_peaks(FREQ, abs(h_d)), 1)})")
        print(f"{'modes':>5} {'f_max Hz':>9} {'resid':>5} {'dB<=1k':>7} {'dB<=3k':>7} "
              f"{'max deg':>8} {'rel L2':>9}  peaks Hz")
        for n in (100, 200, 400, 800):
            basis = full.truncate(n)
            cm = complex_modes(basis)
            qb = basis.project(b)
            h0 = cm.frf(qb, qb, FREQ)
            r = residual_flexibility(m, basis, b)
            for resid, h in ((False, h0), (True, h0 + r)):
                ddb = np.abs(20 * np.log10(np.abs(h) / np.abs(h_d)))
                db1k, db = np.max(ddb[FREQ <= 1000.0]), np.max(ddb)
                deg = np.max(np.abs(np.degrees(np.angle(h / h_d))))
                l2 = np.linalg.norm(h - h_d) / np.linalg.norm(h_d)
                pk = np.round(find_receptance_peaks(FREQ, np.abs(h)), 1)
                print(f"{n:>5} {basis.freq_hz[-1]:>9.0f} {resid!s:>5} {db1k:>7.2f} {db:>7.2f} "
                      f"{deg:>8.2f} {l2:>9.2e}  {pk}")


def pinned_pinned(p) -> None:
    print("\n== 3. pinned-pinned frequency (bay 0.6 m, k = pi/0.6) ==")
    for theory in ("timoshenko", "euler"):
        for mesh in (0.1, 0.3):
            q = with_overrides(p, {"rail.theory": theory, "rail.element_length_m": mesh})
            f_pp = timoshenko_dispersion_omega(q.rail, np.pi / 0.6) / (2 * np.pi)
            f = np.linspace(0.8 * f_pp, 1.25 * f_pp, 800)
            mid = receptance(q, mat=False, freq_hz=f).peaks_hz
            print(f"{theory:>10} mesh {mesh} m: analytic {f_pp:7.1f} Hz, FE mid-span peak "
                  f"{mid[0] if len(mid) else float('nan'):7.1f} Hz")
    print(f"paper: {PAPER_PEAKS_HZ[2]} Hz")


def mat_damping(p) -> None:
    print("\n== 4. mat damping (Table 1 literal vs default) and series node ==")
    m = build_track(p, mat=True)
    k = m.supports.mat_k_n_m[0]
    f = np.geomspace(5.0, 400.0, 800)
    nomat = receptance(p, mat=False, freq_hz=f)
    print(f"mat stiffness {k:.4e} N/m per half-sleeper; no-mat peaks {nomat.peaks_hz.round(1)}")
    print(f"{'c_mat N s/m':>12} {'c w/k @50Hz':>12} {'corner Hz':>10} {'peaks Hz':>22} "
          f"{'max dB vs no mat 20-200 Hz':>28} {'massless vs 1 kg':>17}")
    band = (f > 20) & (f < 200)
    for c in (1.36e4, 1.36e6):
        q = with_overrides(p, {"mat.damping_n_s_m": c})
        r = receptance(q, mat=True, freq_hz=f)
        r0 = receptance(with_overrides(q, {"mat.node": "massless"}), mat=True,
                        freq_hz=FREQ[::4])
        r1 = receptance(q, mat=True, freq_hz=FREQ[::4])
        dnode = np.max(np.abs(r1.magnitude_m_per_n / r0.magnitude_m_per_n - 1))
        ddb = np.max(np.abs(20 * np.log10(r.magnitude_m_per_n[band]
                                          / nomat.magnitude_m_per_n[band])))
        print(f"{c:>12.3g} {c * 2 * np.pi * 50 / k:>12.2f} {k / (2 * np.pi * c):>10.2f} "
              f"{str(r.peaks_hz.round(1)):>22} {ddb:>28.2f} {dnode:>16.2%}")


def paper(p) -> None:
    print("\n== 5. receptance peaks vs the paper (no mat) ==")
    for at in ("midspan", "sleeper"):
        r = receptance(p, mat=False, at=at, freq_hz=FREQ)
        print(f"{at:>8}: ours {r.peaks_hz.round(1)}   paper {PAPER_PEAKS_HZ}")


def main() -> None:
    p = load_params()
    speed(p)
    convergence(p)
    pinned_pinned(p)
    mat_damping(p)
    paper(p)


if __name__ == "__main__":
    main()
