"""Side by side with Hou et al.: receptance peaks, Table 2, bounce, impacts, insertion loss —
like for like, for the shipped parameter set and for the shipped reading of the paper.

    python benchmarks/paper_comparison.py [--json] [--duration 1.3]

Two parameter sets: ``shipped`` (``sim/data/paper_table1.toml``: Table 1 completed by dropkit,
geometry defaults) and ``reading`` (``sim/data/hou_reading.toml``: the shipped set with the
departures that bring the model closest to the paper, each argued in the file). The DSP
(impacts, Table 2 peaks, one-third-octave levels, insertion loss) is dropkit.dsp unchanged on the
simulated recordings. Like for like with the paper's text (Sec. 3.1, 3.3):

- the bounce as the paper plots it: the wheel's rise from its lowest point in the 1st impact to
  the apex of the first flight (``first_rise_mm``), beside the gap above the rail
  (``first_bounce_mm``);
- IL below 40 Hz "amplified by 5, 10 and nearly 15 dB": the most negative band IL; 40–125 Hz
  "reduced by 15, 17 and nearly 13 dB": the band maximum; above 125 Hz "on average by 3 to
  4 dB": the band mean (bands by nominal centre);
- records of 1.3 s (the DSP's 1.05 s event window fits; a 0.5 s record moves the 1–6 Hz bands
  by 5–13 dB, 2.5 s gives the same as 1.3 s), with a 1e-6 m/s² noise floor
  (:data:`NOISE_FLOOR_M_S2`).

docs/decisions.md discusses the differences.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import numpy as np

from dropkit.dsp import analyze_recordings, detect_impacts, insertion_loss, peak_table
from dropkit.recording import Recording
from dropkit.sim.drop import simulate_drop
from dropkit.sim.params import HOU_READING, TrackParams, load_params, shipped_path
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
    # IL = L_nomat − L_mat (positive = reduction), Hou et al. Sec. 3.3, as the text states it
    "il_db": {"<40 Hz": {"rail": -5, "sleeper": -10, "ballast": -15},
              "40-125 Hz": {"rail": 15, "sleeper": 17, "ballast": 13},
              ">125 Hz": {"rail": 3.5, "sleeper": 3.5, "ballast": 3.5}},
}
RANGES = {"<40 Hz": (0.0, 40.0), "40-125 Hz": (40.0, 125.0), ">125 Hz": (125.0, 2600.0)}
#: the statistic of the band ILs that the paper's sentence for each range states
RANGE_STAT = {"<40 Hz": "min", "40-125 Hz": "max", ">125 Hz": "mean"}
POSITIONS = ("rail", "sleeper", "ballast")
#: our extra: the force into the base below the lowest resilient layer (nearest support)
EXTRA_POSITIONS = ("base_force",)
DEFAULT_DURATION_S = 1.3
#: white noise added to the simulated accelerations before the DSP, m/s² rms: a floor far below
#: any band level of interest (0 dB re 1e-6 m/s²) that keeps the impact detector's noise
#: estimate well defined (a noise-free record can hold a slow creep of ~1e-11 m/s² whose
#: robust σ is ~1e-14, which makes sample 0 look like an onset)
NOISE_FLOOR_M_S2 = 1e-6


def with_noise_floor(rec: Recording, *, seed: int = 0) -> Recording:
    """``rec`` with :data:`NOISE_FLOOR_M_S2` white noise on its acceleration channels."""
    rng = np.random.default_rng(seed)
    data = rec.data.copy()
    for i, ch in enumerate(rec.channels):
        if ch.quantity == "acceleration":
            data[i] += rng.normal(0.0, NOISE_FLOOR_M_S2, data.shape[1])
    return rec.replace(data=data, step=f"noise floor {NOISE_FLOOR_M_S2:g} m/s² rms")


def parameter_sets() -> dict[str, TrackParams]:
    return {"shipped": load_params(), "reading": load_params(shipped_path(HOU_READING))}


def receptance_peaks(params: TrackParams, theory: str | None = None) -> list[float]:
    p = params if theory is None else load_params(overrides={"rail.theory": theory})
    r = receptance(p, mat=False, at="midspan", freq_hz=np.geomspace(5.0, 3000.0, 2000))
    return [round(float(f), 1) for f in r.peaks_hz]


def range_stats(il: Any, position: str) -> dict[str, dict[str, float]]:
    """Min, max and mean of the band ILs (dB) whose nominal centre lies in each range."""
    pos = il.positions[position]
    fc = np.asarray(il.bands.nominal_hz)
    out: dict[str, dict[str, float]] = {}
    for name, (lo, hi) in RANGES.items():
        sel = (fc >= lo) & (fc < hi) & np.isfinite(pos.il_db)
        v = pos.il_db[sel]
        out[name] = ({"min": float(np.min(v)), "max": float(np.max(v)),
                      "mean": float(np.mean(v))} if v.size else
                     {"min": math.nan, "max": math.nan, "mean": math.nan})
    return out


def range_il(il: Any, position: str) -> dict[str, float]:
    """Per range the statistic the paper states (:data:`RANGE_STAT`), dB."""
    return {rng: s[RANGE_STAT[rng]] for rng, s in range_stats(il, position).items()}


def compare(params: TrackParams, *, duration_s: float) -> dict[str, Any]:
    """All numbers of one parameter set."""
    out: dict[str, Any] = {"receptance_peaks_hz": receptance_peaks(params)}
    sims = {name: simulate_drop(params, mat=(name == "mat"), duration_s=duration_s)
            for name in ("nomat", "mat")}
    recs = {name: with_noise_floor(sim.recording) for name, sim in sims.items()}
    for name, sim in sims.items():
        d = sim.to_dict()
        dsp_imp = detect_impacts(recs[name])
        table = peak_table([dsp_imp]).to_dict()
        out[name] = {
            "n_impacts": d["n_impacts"],
            "n_contacts": d["n_contacts"],
            "n_impacts_dsp": len(dsp_imp.impacts),
            "impact_onsets_s": [round(float(i["t_s"]), 4) for i in d["impacts"]],
            "peak_forces_kn": [round(i["peak_force_n"] / 1e3, 1) for i in d["impacts"]],
            "first_bounce_mm": d["first_bounce_mm"],
            "first_rise_mm": d["first_rise_mm"],
            "peak_base_force_kn": d["peak_base_force_n"] / 1e3,
            "table2": {p: (table[p]["first_m_s2"], table[p]["second_m_s2"], table[p]["ratio"])
                       for p in POSITIONS if p in table},
        }
    out["second_impact_earlier_with_mat_s"] = (
        sims["nomat"].impacts[1].t_s - sims["mat"].impacts[1].t_s)
    ref = analyze_recordings([recs["nomat"]], section="sim-nomat")
    trt = analyze_recordings([recs["mat"]], section="sim-mat")
    il = insertion_loss(ref, trt)
    out["il_db"] = {p: range_stats(il, p) for p in (*POSITIONS, *EXTRA_POSITIONS)}
    out["il_bands"] = {"nominal_hz": list(map(float, il.bands.nominal_hz)),
                       **{p: [round(float(v), 2) for v in il.positions[p].il_db]
                          for p in (*POSITIONS, *EXTRA_POSITIONS)}}
    return out


def _fmt_set(name: str, params: TrackParams, r: dict[str, Any]) -> None:
    print(f"\n# {name}: wheel {params.wheel.mass_kg:g} kg, pyramid {params.ballast.pyramid}, "
          f"subgrade c {params.subgrade.damping_n_s_m:g} N s/m")
    print(f"receptance peaks mid-span [Hz]: {r['receptance_peaks_hz']} "
          f"(paper {PAPER['receptance_peaks_hz']})")
    for sec in ("nomat", "mat"):
        s = r[sec]
        print(f"## {sec}: {s['n_impacts']} major impacts (paper {PAPER['n_impacts'][sec]}; "
              f"{s['n_contacts']} contact episodes, DSP detects {s['n_impacts_dsp']}), "
              f"onsets {s['impact_onsets_s']} s, peak forces {s['peak_forces_kn']} kN, "
              f"base force peak {s['peak_base_force_kn']:.1f} kN")
        print(f"first bounce: lowest point → apex {s['first_rise_mm']:.2f} mm, gap above the "
              f"rail {s['first_bounce_mm']:.2f} mm (paper {PAPER['first_bounce_mm'][sec]} mm)")
        print("  Table 2    first impact (paper)   second impact (paper)  ratio (paper)")
        for p, (a1, a2, rat) in s["table2"].items():
            pa1, pa2 = PAPER["table2"][sec][p]
            a2s = f"{a2:8.1f}" if a2 is not None else "     n/a"
            rs = f"{rat:5.2f}" if rat is not None else "  n/a"
            print(f"  {p:8s} {a1:8.1f} ({pa1:8.2f})    {a2s} ({pa2:8.2f})     {rs} "
                  f"({pa1 / pa2:4.2f})")
    print(f"second impact with mat earlier by {r['second_impact_earlier_with_mat_s']:.4f} s "
          f"(paper ≈ {PAPER['second_impact_earlier_with_mat_s']} s)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--duration", type=float, default=DEFAULT_DURATION_S,
                    help="record length incl. 0.1 s pre-trigger, s (>= 1.3 for the DSP)")
    args = ap.parse_args()
    sets = parameter_sets()
    result: dict[str, Any] = {"paper": PAPER, "range_stat": RANGE_STAT,
                              "duration_s": args.duration}
    result["euler_receptance_peaks_hz"] = receptance_peaks(sets["shipped"], "euler")
    for name, params in sets.items():
        result[name] = compare(params, duration_s=args.duration)
    if args.json:
        print(json.dumps(result, indent=2, default=float))
        return
    print(f"# Hou et al. vs dropkit ({args.duration:g} s records; Euler rail, shipped: "
          f"{result['euler_receptance_peaks_hz']} Hz)")
    for name, params in sets.items():
        _fmt_set(name, params, result[name])
    print("\n# IL [dB] = L_nomat − L_mat per range, the statistic the paper states "
          "(<40 Hz: most negative band, 40–125 Hz: largest band, >125 Hz: band mean)")
    print(f"  {'position':10s} {'range':10s} {'stat':5s} {'paper':>6s} {'shipped':>8s} "
          f"{'reading':>8s}")
    for p in (*POSITIONS, *EXTRA_POSITIONS):
        for rng in RANGES:
            paper = PAPER["il_db"][rng].get(p)
            rows = [(RANGE_STAT[rng], paper)] + ([("mean", None)] if rng == "40-125 Hz" else [])
            for stat, ref in rows:
                ours = "".join(f" {result[s]['il_db'][p][rng][stat]:+8.1f}" for s in sets)
                ref_s = "     —" if ref is None else f"{ref:+6.1f}"
                print(f"  {p:10s} {rng:10s} {stat:5s} {ref_s}{ours}")

if __name__ == "__main__":
    main()
