"""Side by side with Hou et al.: receptance peaks, Table 2, bounce, impacts, insertion loss.

    python benchmarks/paper_comparison.py [--json]

Every number of ours comes from the shipped parameter set (paper Table 1 + dropkit choices) and the
default simulator; the DSP (impacts, Table 2 peaks, one-third-octave levels, insertion loss)
is dropkit.dsp run unchanged on the simulated recordings. The README section "Simulation (time
domain)" explains each difference.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from dropkit.dsp import analyze_recordings, detect_impacts, insertion_loss, peak_table
from dropkit.sim.drop import simulate_drop
from dropkit.sim.params import load_params
from dropkit.sim.receptance import receptance

PAPER = {
    "receptance_peaks_hz": [51.7, 149.3, 1570.8],
    "first_bounce_mm": {"nomat": 9.33, "mat": 3.82},
    "n_impacts": {"nomat": 4, "mat": 2},
    "second_impact_earlier_with_mat_s": 0.03,
    "table2": {  # first peak of 1st / 2nd impact, m/s² (Hou et al. Table 2)
        "nomat": {"rail": (2960.32, 1644.15), "sleeper": (80.62, 40.96),
                  "ballast": (33.22, 24.84)},
        "mat": {"rail": (2919.02, 1281.84), "sleeper": (80.69, 38.70),
                "ballast": (35.45, 19.8125)},
    },
    # IL = L_nomat − L_mat (positive = reduction); "amplified by 5, 10, nearly 15 dB" below 40 Hz
    "il_db": {"<40 Hz": {"rail": -5, "sleeper": -10, "ballast": -15},
              "40-125 Hz": {"rail": 15, "sleeper": 17, "ballast": 13},
              ">125 Hz": {"rail": 3.5, "sleeper": 3.5, "ballast": 3.5}},
}
RANGES = {"<40 Hz": (0.0, 40.0), "40-125 Hz": (40.0, 125.0), ">125 Hz": (125.0, 2600.0)}


def receptance_peaks(theory: str) -> list[float]:
    p = load_params(overrides={"rail.theory": theory})
    r = receptance(p, mat=False, at="midspan", freq_hz=np.geomspace(5.0, 3000.0, 2000))
    return [round(float(f), 1) for f in r.peaks_hz]


def range_il(il, position: str) -> dict[str, float]:
    """Mean of the band ILs (dB) whose nominal centre lies in each range."""
    pos = il.positions[position]
    fc = np.asarray(il.bands.nominal_hz)
    out = {}
    for name, (lo, hi) in RANGES.items():
        sel = (fc >= lo) & (fc < hi) & np.isfinite(pos.il_db)
        out[name] = float(np.mean(pos.il_db[sel])) if np.any(sel) else math.nan
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    params = load_params()
    result: dict = {"paper": PAPER}
    result["receptance_peaks_hz"] = {"timoshenko": receptance_peaks("timoshenko"),
                                     "euler": receptance_peaks("euler")}
    sims = {name: simulate_drop(params, mat=(name == "mat"), duration_s=0.5)
            for name in ("nomat", "mat")}
    for name, sim in sims.items():
        d = sim.to_dict()
        dsp_imp = detect_impacts(sim.recording)
        table = peak_table([dsp_imp]).to_dict()
        result[name] = {
            "n_impacts": d["n_impacts"],
            "n_contacts": d["n_contacts"],
            "n_impacts_dsp": len(dsp_imp.impacts),
            "impact_onsets_s": [round(float(i["t_s"]), 5) for i in d["impacts"]],
            "peak_forces_kn": [round(i["peak_force_n"] / 1e3, 2) for i in d["impacts"]],
            "first_bounce_mm": d["first_bounce_mm"],
            "table2": {p: (table[p]["first_m_s2"], table[p]["second_m_s2"], table[p]["ratio"])
                       for p in ("rail", "sleeper", "ballast") if p in table},
            "runtime_s": d["runtime_s"],
        }
    result["second_impact_earlier_with_mat_s"] = (
        sims["nomat"].impacts[1].t_s - sims["mat"].impacts[1].t_s)
    ref = analyze_recordings([sims["nomat"].recording], section="sim-nomat")
    trt = analyze_recordings([sims["mat"].recording], section="sim-mat")
    il = insertion_loss(ref, trt)
    result["il_db"] = {p: range_il(il, p) for p in ("rail", "sleeper", "ballast")}
    result["il_bands"] = {"nominal_hz": list(map(float, il.bands.nominal_hz)),
                          **{p: [round(float(v), 2) for v in il.positions[p].il_db]
                             for p in ("rail", "sleeper", "ballast")}}
    if args.json:
        print(json.dumps(result, indent=2, default=float))
        return
    print("# Hou et al. vs dropkit (shipped parameters, default simulator)")
    print(f"receptance peaks mid-span [Hz]: paper {PAPER['receptance_peaks_hz']}; "
          f"ours Timoshenko κ=0.4 {result['receptance_peaks_hz']['timoshenko']}; "
          f"Euler {result['receptance_peaks_hz']['euler']}")
    for name in ("nomat", "mat"):
        r = result[name]
        print(f"\n## {name}: {r['n_impacts']} major impacts (paper {PAPER['n_impacts'][name]}; "
              f"{r['n_contacts']} contact episodes, DSP detects {r['n_impacts_dsp']}), "
              f"onsets {r['impact_onsets_s']} s, "
              f"peak forces {r['peak_forces_kn']} kN")
        print(f"first bounce: {r['first_bounce_mm']:.2f} mm (paper "
              f"{PAPER['first_bounce_mm'][name]} mm)")
        print("Table 2     first impact        second impact       ratio")
        for p, (a1, a2, rat) in r["table2"].items():
            pa1, pa2 = PAPER["table2"][name][p]
            a2s = f"{a2:8.1f}" if a2 is not None else "     n/a"
            rs = f"{rat:5.2f}" if rat is not None else "  n/a"
            print(f"  {p:8s} {a1:8.1f} ({pa1:8.2f})  {a2s} ({pa2:8.2f})  {rs} "
                  f"({pa1 / pa2:4.2f})")
    print(f"\nsecond impact with mat earlier by {result['second_impact_earlier_with_mat_s']:.4f} s "
          f"(paper ≈ {PAPER['second_impact_earlier_with_mat_s']} s)")
    print("\nIL [dB] = L_nomat − L_mat, mean of bands per range: ours (paper)")
    for p in ("rail", "sleeper", "ballast"):
        print(f"  {p:8s} " + "   ".join(
            f"{rng} {result['il_db'][p][rng]:+6.1f} ({PAPER['il_db'][rng][p]:+5.1f})"
            for rng in RANGES))


if __name__ == "__main__":
    main()
