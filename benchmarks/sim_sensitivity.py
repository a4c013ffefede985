"""Which reading of Hou et al.'s parameters moves the simulator towards the paper's numbers?

    OMP_NUM_THREADS=1 python benchmarks/sim_sensitivity.py [--json] [--duration 1.3]

One row per parameter variant (each applied to both sections, with and without the mat): the
mid-span receptance peaks (no mat; the first three found), the first bounce (mm), the number
of impacts, the first sleeper / ballast acceleration peak (first impact, m/s²) and the
insertion loss IL = L_nomat − L_mat (dB) of the one-third-octave bands whose nominal centre lies
in < 40, 40–125 and > 125 Hz, as the paper states it (most negative band, band maximum, band
mean: ``paper_comparison.RANGE_STAT``), plus the 40–125 Hz band mean, for rail / sleeper /
ballast. The DSP is ``dropkit.dsp`` unchanged (same functions as
``benchmarks/paper_comparison.py``). Each variant is two 1.3 s drops with the default simulator
plus one receptance sweep.

The variants are readings of the paper's Table 1 / Sec. 2 that the text leaves open:

- ``wheel 1200 kg``: the whole wheelset mass on the one modelled rail (paper Sec. 2.2.1 says
  "the mass of the wheel is 1200 kg"; dropkit splits it over two rails).
- ``sleeper 251 kg``: Table 1's "sleeper mass 125.5 kg" read as a whole sleeper, i.e. the
  half-sleeper 125.5 kg doubled — the opposite reading; 125.5 kg is Zhai's half-sleeper value.
- ``pyramid isolated``: Zhai et al. (2004) pyramid without the overlap of neighbouring
  pyramids (the earlier default): M_b ≈ 629 kg, K_b ≈ 1.52e8. The shipped default ``auto``
  takes the overlap (sleeper spacing 0.6 m < pyramid base 0.903 m, overlap from
  h₀ = (l_s − l_b)/(2 tan α) = 0.234 m): M_b ≈ 542 kg, K_b ≈ 1.42e8.
- ``M_b 530 kg``: the ballast mass that puts the first receptance peak on the paper's 51.7 Hz.
- ``mat c 1.36e6``: Table 1's literal mat damping (dropkit default 1.36e4).
- ``mat k on full base``: mat stiffness = 0.02 N/mm³ × the full isolated pyramid base
  1.427 m² (2.85e7 N/m, the earlier default) instead of the bounded area l_s (l_e +
  2 h_b tan α) = 0.948 m² (1.90e7 N/m, the shipped default).
- ``mat k on sleeper``: 0.02 N/mm³ × the half-sleeper base l_e l_b = 0.259 m² (5.19e6 N/m).
- ``subgrade 0.9e8×A``: subgrade stiffness from Table 1's "subgrade elastic modulus 0.9e8"
  read as a modulus of subgrade reaction × pyramid base area (1.28e8 N/m; Table 1 lists
  7.75e7 N/m, which dropkit uses).
- ``mesh 0.3 m``: the paper's rail mesh; ``Euler rail``: ``rail.theory = "euler"``.
- ``reading (1200 kg, sub c/10)``: the shipped reading ``sim/data/hou_reading.toml``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from dropkit.dsp import analyze_recordings, insertion_loss
from dropkit.sim import load_params, receptance, simulate_drop
from dropkit.sim.params import PAPER_MAT_DAMPING_N_S_M

sys.path.insert(0, str(Path(__file__).resolve().parent))
from paper_comparison import (  # noqa: E402  (sibling benchmark script)
    PAPER,
    RANGES,
    range_il,
    range_stats,
    with_noise_floor,
)

#: Table 1's ballast-mat "stiffness" 0.02 N/mm³ as a bedding modulus, N/m³
MAT_BEDDING_N_M3 = 2.0e7
#: Table 1's "subgrade elastic modulus" 0.9e8 (read here as N/m³, a modulus of subgrade reaction)
SUBGRADE_MODULUS_N_M3 = 0.9e8
POSITIONS = ("rail", "sleeper", "ballast")


def variants() -> dict[str, dict[str, object]]:
    """Variant name → parameter overrides (applied to both sections)."""
    p = load_params()
    b = p.ballast
    t = math.tan(math.radians(b.angle_deg))
    transverse_m = b.effective_length_m + 2.0 * b.height_m * t
    longitudinal_m = b.base_width_m + 2.0 * b.height_m * t
    return {
        "default (shipped)": {},
        "wheel 1200 kg": {"wheel.mass_kg": 1200.0},
        "sleeper 251 kg": {"sleeper.mass_kg": 2.0 * p.sleeper.mass_kg},
        "pyramid isolated": {"ballast.pyramid": "isolated"},
        "M_b 530 kg": {"ballast.mass_kg": 530.0},
        "mat c 1.36e6": {"mat.damping_n_s_m": PAPER_MAT_DAMPING_N_S_M},
        "mat k on full base": {"mat.stiffness_n_m":
                               MAT_BEDDING_N_M3 * longitudinal_m * transverse_m},
        "mat k on sleeper": {"mat.stiffness_n_m":
                             MAT_BEDDING_N_M3 * b.effective_length_m * b.base_width_m},
        "subgrade 0.9e8×A": {"subgrade.stiffness_n_m":
                             SUBGRADE_MODULUS_N_M3 * transverse_m * longitudinal_m},
        "mesh 0.3 m": {"rail.element_length_m": 0.3},
        "Euler rail": {"rail.theory": "euler"},
        "reading (1200 kg, sub c/10)": {"wheel.mass_kg": 1200.0,
                                        "subgrade.damping_n_s_m": 3.115e3},
        # diagnostics (not readings of the paper): what it takes to move bounce / mid-band IL
        "diag: pad c 7.5e3": {"pad.damping_n_s_m": 7.5e3},
        "diag: subgrade c/10": {"subgrade.damping_n_s_m": 3.115e3},
        "diag: shear 1 %": {"shear.stiffness_n_m": 7.84e5, "shear.damping_n_s_m": 8.0e2},
        "diag: shear 1 %, sub c/10": {"shear.stiffness_n_m": 7.84e5,
                                      "shear.damping_n_s_m": 8.0e2,
                                      "subgrade.damping_n_s_m": 3.115e3},
    }


def run_variant(overrides: dict[str, object], *, duration_s: float) -> dict[str, object]:
    """Receptance peaks, drop summaries and the range ILs of one parameter variant."""
    p = load_params(overrides=overrides)
    rec = receptance(p, mat=False, at="midspan", freq_hz=np.geomspace(5.0, 3000.0, 2000))
    sims = {mat: simulate_drop(p, mat=mat, duration_s=duration_s) for mat in (False, True)}
    ref = analyze_recordings([with_noise_floor(sims[False].recording)], section="sim-nomat")
    trt = analyze_recordings([with_noise_floor(sims[True].recording)], section="sim-mat")
    il = insertion_loss(ref, trt)
    out: dict[str, object] = {"receptance_peaks_hz": [round(float(f), 1) for f in rec.peaks_hz]}
    for mat, key in ((False, "nomat"), (True, "mat")):
        s = sims[mat]
        out[key] = {
            "first_bounce_mm": s.first_bounce_mm,
            "n_impacts": s.n_impacts,
            "first_peak_m_s2": {pos: s.impact_peaks_m_s2[pos][0] for pos in POSITIONS},
        }
    out["il_db"] = {pos: range_il(il, pos) for pos in POSITIONS}
    out["il_mean_40_125_db"] = {pos: range_stats(il, pos)["40-125 Hz"]["mean"]
                                for pos in POSITIONS}
    return out


def _row(name: str, r: dict) -> str:
    pk = "/".join(f"{f:.1f}" for f in r["receptance_peaks_hz"][:3])
    nm, mt = r["nomat"], r["mat"]
    ils = "  ".join(
        "/".join(f"{r['il_db'][pos][rng]:+5.1f}" for pos in POSITIONS) for rng in RANGES)
    mx = "/".join(f"{r['il_mean_40_125_db'][pos]:+5.1f}" for pos in POSITIONS)
    return (f"{name:28s} {pk:20s} {nm['first_bounce_mm']:5.2f}/{mt['first_bounce_mm']:5.2f}  "
            f"{nm['n_impacts']}/{mt['n_impacts']}  "
            f"{nm['first_peak_m_s2']['sleeper']:5.0f}/{nm['first_peak_m_s2']['ballast']:4.0f}  "
            f"{ils}  {mx}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--duration", type=float, default=1.3, help="record length per drop, s")
    args = ap.parse_args()
    results = {}
    t0 = time.perf_counter()
    for name, ov in variants().items():
        results[name] = run_variant(ov, duration_s=args.duration)
        if not args.json:
            if len(results) == 1:
                print("# sensitivity of the simulator to readings of Hou et al. Table 1")
                print(f"{'variant':28s} {'receptance pk [Hz]':20s} bounce mm   imp  "
                      "sl/ba[m/s²]  IL <40 Hz r/s/b    IL 40-125 r/s/b    IL >125 r/s/b"
                      "      mean 40-125")
                il_p = PAPER["il_db"]
                print(f"{'paper':28s} {'51.7/149.3/1570.8':20s} "
                      f"{PAPER['first_bounce_mm']['nomat']:5.2f}/"
                      f"{PAPER['first_bounce_mm']['mat']:5.2f}  "
                      f"{PAPER['n_impacts']['nomat']}/{PAPER['n_impacts']['mat']}  "
                      f"{PAPER['table2']['nomat']['sleeper'][0]:5.0f}/"
                      f"{PAPER['table2']['nomat']['ballast'][0]:4.0f}  " + "  ".join(
                          "/".join(f"{il_p[rng][pos]:+5.1f}" for pos in POSITIONS)
                          for rng in RANGES))
            print(_row(name, results[name]), flush=True)
    if args.json:
        print(json.dumps(results, indent=2, default=float))
    else:
        print(f"\n(bounce and impacts: no mat / mat; sleeper/ballast: first-impact peak, no mat; "
              "IL r/s/b = rail/sleeper/ballast: per range the most negative / largest / mean "
              "band IL (as the paper states it), last column the 40-125 Hz band mean; "
              f"{time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
