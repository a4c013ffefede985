"""Benchmark: coverage of the calibrated model's predictions on synthetic campaigns whose site
departs from the model class in ways the fit does not know.

    python benchmarks/predictive_coverage.py --campaigns 52 --out /tmp/coverage.jsonl [--workers 2]
        [--kinds exact,fields,voids,sls] [--n 64] [--held-out-height 0.05] [--first 0]
    python benchmarks/predictive_coverage.py --summarize /tmp/coverage.jsonl [--markdown]

Campaign ``i`` is of kind ``kinds[i % len(kinds)]`` with seeds from ``i`` (:func:`site_of`):

- ``exact``: the calibrated model class itself (sensor noise and drop-height scatter only);
- ``fields``: per-sleeper random fields of pad, ballast and subgrade stiffness in each section
  (mean-one log-normal, CoV 0.15–0.3, exponentially correlated over 1–3 sleepers);
- ``voids``: one to three of the four sleepers next to the drop point, in each section, with
  ballast and subgrade stiffness at 2–6 % (voided sleepers);
- ``sls``: the treated section's mat a standard linear solid (stiffening ratio 1.2–2 and loss
  factor 0.06–0.2 at 20 Hz, no parallel damper), while the fit has the default Kelvin–Voigt mat.

The site's values of the default calibration's keys are drawn per campaign log-uniformly over
the inner 60 % of each key's default range in ln θ (the site factors from their prior,
log-normal σ 0.15). Each campaign (one Dask task on a LocalCluster of ``--workers`` processes;
its calibration runs serially inside it): 3 fitted drops per section at 25 ± 1 mm and 3
held-out drops at ``--held-out-height`` ± 1 mm, sensor noise, the event window 0.05 + 0.5 s;
the default calibration (:func:`dropkit.studies._calibrate.calibrate_sections` with
``CalibrationSpec()``: six starts, the discrepancy-weighted refits and the joint posterior); then
the posterior-predictive study of ``montecarlo --posterior`` (its kind's ``prepare`` and chunk,
``--set drop.height_m=<held-out height>``, ``--n`` samples, in the task) and the share of the
held-out drops' reliable measured IL bands 16–400 Hz (rail, sleeper, ballast) inside its
[p5, p95], and the median width p95 − p5 over those bands. Model-exact campaigns also give the
discrepancy σ_d and each key's truth against its 68 % and 95 % intervals. One JSON line per
campaign is appended to ``--out`` as it ends; a rerun skips the campaigns already in it.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from campaigns import (  # noqa: E402
    FIT_HEIGHT_M,
    RECORD_S,
    WINDOW_LENGTH_S,
    WINDOW_PRE_S,
    binomial,
    done_in,
    interval_coverage,
    read_rows,
    run_campaigns,
    synthetic_section,
)

KINDS = ("exact", "fields", "voids", "sls")
#: scored IL bands (nominal centres, Hz) and positions
SCORE_HZ = (16.0, 400.0)
SCORE_POSITIONS = ("rail", "sleeper", "ballast")
#: the site's values: log-uniform over this inner share of each key's range in ln θ
INNER_SHARE = 0.6
SEED = 20261224


def _draw_values(rng: np.random.Generator) -> dict[str, float]:
    """The site's values of the default calibration keys (module docstring)."""
    from dropkit.studies._calibrate import CalibrationSpec, build_parameters

    values = {}
    for p in (q for stage in build_parameters(CalibrationSpec()) for q in stage):
        lo, hi = math.log(p.low), math.log(p.high)
        if p.prior is not None:
            centre, sigma = math.log(p.prior[0]), p.prior[1]
            while not lo < (x := centre + sigma * rng.standard_normal()) < hi:
                pass
        else:
            margin = 0.5 * (1 - INNER_SHARE) * (hi - lo)
            x = rng.uniform(lo + margin, hi - margin)
        values[p.key] = math.exp(x)
    return values


def _field(rng: np.random.Generator, n: int, cov: float, length: float) -> np.ndarray:
    """Mean-one log-normal factors with coefficient of variation ``cov``, their logarithm an
    AR(1) sequence of correlation exp(−1/``length``) between neighbouring sleepers."""
    sigma = math.sqrt(math.log1p(cov * cov))
    rho = math.exp(-1.0 / length)
    z = np.empty(n)
    z[0] = rng.standard_normal()
    for j in range(1, n):
        z[j] = rho * z[j - 1] + math.sqrt(1 - rho * rho) * rng.standard_normal()
    return np.exp(sigma * z - 0.5 * sigma * sigma)


def site_of(i: int, kind: str) -> tuple[dict[str, float], dict[str, dict[str, Any]],
                                         dict[str, Any]]:
    """Campaign ``i`` of ``kind``: the calibration keys' site values, the model-form changes
    per section (``nomat``, ``mat``: parameter overrides) and their description."""
    from dropkit.sim import load_params
    from dropkit.sim._track import support_positions

    rng = np.random.default_rng(np.random.SeedSequence([SEED, i]))
    values = _draw_values(rng)
    shipped = load_params()
    x = support_positions(shipped)
    n = len(x)
    changes: dict[str, dict[str, Any]] = {"nomat": {}, "mat": {}}
    info: dict[str, Any] = {}
    if kind == "fields":
        for sec in changes:
            for layer in ("pad", "ballast", "subgrade"):
                cov, length = rng.uniform(0.15, 0.3), rng.uniform(1.0, 3.0)
                changes[sec][f"site.{layer}_stiffness_factor"] = tuple(
                    float(v) for v in _field(rng, n, cov, length))
                info[f"{sec}.{layer}"] = {"cov": cov, "length_sleepers": length}
    elif kind == "voids":
        near = np.argsort(np.abs(x - shipped.drop.position_m))[:4]
        for sec in changes:
            k = int(rng.integers(1, 4))
            voided = sorted(int(j) for j in rng.choice(near, size=k, replace=False))
            factor = np.ones(n)
            factor[voided] = rng.uniform(0.02, 0.06, size=k)
            for layer in ("ballast", "subgrade"):
                changes[sec][f"site.{layer}_stiffness_factor"] = tuple(float(v) for v in factor)
            info[sec] = {"voided": voided, "factor": factor[voided].tolist()}
    elif kind == "sls":
        ratio, eta = rng.uniform(1.2, 2.0), rng.uniform(0.06, 0.2)
        changes["mat"] = {"mat.model": "sls", "mat.stiffening_ratio": ratio, "mat.at_hz": 20.0,
                          "mat.loss_factor": eta, "mat.damping_n_s_m": 0.0}
        info = {"stiffening_ratio": ratio, "loss_factor": eta, "at_hz": 20.0}
    elif kind != "exact":
        raise ValueError(f"unknown campaign kind {kind!r} (one of {', '.join(KINDS)})")
    return values, changes, info


def _sections(values: Mapping[str, float], changes: Mapping[str, Mapping[str, Any]]
              ) -> dict[str, Any]:
    """Both sections' track at the site values (the calibration's own mapping of its keys,
    :func:`dropkit.studies._predictive.section_params`) with the model-form changes."""
    from dropkit.sim import load_params
    from dropkit.sim.params import with_overrides
    from dropkit.studies._predictive import section_params
    from dropkit.studies.spec import SECTIONS

    pair = section_params(load_params(), values)
    return {s: with_overrides(pair[s], dict(changes[name])) if changes[name] else pair[s]
            for s, name in zip(SECTIONS, ("nomat", "mat"), strict=True)}


def _scores(measured: Any, rows: list[dict], nominal_hz: np.ndarray) -> dict[str, Any]:
    """Share of the measured IL's reliable bands in :data:`SCORE_HZ` inside the predictive
    [p5, p95] (:func:`dropkit.studies.montecarlo.coverage`) and the band widths there."""
    import pyarrow as pa

    from dropkit.studies.montecarlo import _matrix, coverage

    table = pa.Table.from_pylist(rows)
    sel = (nominal_hz >= SCORE_HZ[0] * 0.999) & (nominal_hz <= SCORE_HZ[1] * 1.001)
    ens = {p: _matrix(table, f"il_{p}_db")[:, sel] for p in SCORE_POSITIONS}
    cov = coverage(measured, ens, nominal_hz[sel])
    out: dict[str, Any] = {"positions": {}, "widths_db": []}
    for p in SCORE_POSITIONS:
        c = cov["positions"].get(p) or {}
        if not c.get("n_reliable"):
            continue
        lo, hi = np.percentile(ens[p], [5.0, 95.0], axis=0)
        idx = {float(f): i for i, f in enumerate(nominal_hz[sel])}
        # widths on the scored (reliable) bands, and the signed miss of each band outside
        width = [float(hi[idx[f]] - lo[idx[f]]) for f in c["inside"]]
        mnom = np.asarray(measured.bands.nominal_hz, dtype=float)
        miss = {}
        for f, inside in c["inside"].items():
            if not inside:
                y = float(measured.positions[p].il_db[int(np.argmin(np.abs(mnom - f)))])
                b = idx[f]
                miss[f] = y - float(hi[b]) if y > hi[b] else y - float(lo[b])
        out["positions"][p] = {"n": c["n_reliable"], "inside": c["n_inside"],
                               "effective_bands": c.get("effective_bands"),
                               "p_value": c.get("p_value"), "miss_db": miss}
        out["widths_db"] += width
    out["all_positions"] = {k: cov.get(k) for k in ("share", "effective_bands", "p_value",
                                                    "energy_score_db")}
    out["n"] = sum(v["n"] for v in out["positions"].values())
    out["inside"] = sum(v["inside"] for v in out["positions"].values())
    out["median_width_db"] = float(np.median(out["widths_db"])) if out["widths_db"] else None
    return out


def campaign(i: int, kind: str, n_samples: int, held_height_m: float) -> dict:
    """One campaign (module docstring): its row (a Dask task)."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from dropkit.dsp._il import insertion_loss
    from dropkit.studies._calibrate import CalibrationSpec, calibrate_sections
    from dropkit.studies._calset import write_calibrated_params
    from dropkit.studies._predictive import PosteriorSpec, predictive_meta
    from dropkit.studies.kind import KINDS as STUDY_KINDS
    from dropkit.studies.spec import SECTIONS, SimSettings

    t0 = time.perf_counter()
    values, changes, info = site_of(i, kind)
    track = _sections(values, changes)
    seeds = np.random.SeedSequence([SEED, i, 1]).generate_state(4)
    ref, tr = (synthetic_section(track[s], mat=m, section=name, seed=int(sd))
               for s, m, name, sd in zip(SECTIONS, (False, True), ("nomat", "mat"), seeds[:2],
                                         strict=True))
    held = [synthetic_section(track[s], mat=m, section=name, seed=int(sd), height_m=held_height_m,
                              first_drop=4)
            for s, m, name, sd in zip(SECTIONS, (False, True), ("nomat", "mat"), seeds[2:],
                                      strict=True)]
    t1 = time.perf_counter()
    res = calibrate_sections(ref, tr, CalibrationSpec(),
                             rig={"wheel.mass_kg": track[SECTIONS[0]].wheel.mass_kg,
                                  "drop.height_m": FIT_HEIGHT_M})
    t2 = time.perf_counter()
    doc = res.to_dict()
    kind_ = STUDY_KINDS["posterior"]
    spec = PosteriorSpec(n=n_samples, seed=i, overrides=(("drop.height_m", repr(held_height_m)),),
                         sim=SimSettings(duration_s=RECORD_S, window_pre_s=WINDOW_PRE_S,
                                         window_length_s=WINDOW_LENGTH_S))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "p.toml"
        write_calibrated_params(res, out, params_path=None, header={"campaign": f"cov-{i}"})
        base = kind_.prepare(spec, out)
        rows, _ = kind_.chunk(list(range(n_samples)), spec=spec, params=base)
    nominal = np.array([b["nominal_hz"] for b in predictive_meta(spec)["bands"]])
    scores = _scores(insertion_loss(*held), rows, nominal)
    t3 = time.perf_counter()
    row: dict[str, Any] = {
        "campaign": i, "kind": kind, "info": info, "held_out_height_m": held_height_m,
        "n_samples": n_samples, "score": scores,
        "discrepancy": {s: {k: d.get(k) for k in ("sigma_db", "sigma_low_db", "sigma_high_db",
                                                   "correlation_octaves",
                                                   "position_correlation")}
                        for s, d in doc["discrepancy"]["sections"].items()},
        "adequacy": doc["adequacy"]["verdict"], "n_evaluations": res.n_evaluations,
        "params": {k: {"truth": values[k], **{f: p.get(f) for f in (
            "value", "low_68", "high_68", "low_95", "high_95", "se_log", "verdict",
            "model_form")}} for k, p in doc["params"].items()},
        "runtime_s": {"campaign": t1 - t0, "calibration": t2 - t1, "predictive": t3 - t2,
                      "total": t3 - t0},
    }
    return row


def _z(row: Mapping[str, Any], key: str) -> float:
    """ln(median / truth) over the posterior log standard deviation of ``key``."""
    e = row["params"][key]
    return math.log(e["value"] / e["truth"]) / e["se_log"]


def _series_ratio(row: Mapping[str, Any]) -> float:
    """Fitted over true stiffness of the treated section's mat and subgrade in series, per
    support (k_mat = bedding modulus × the shipped mat area; the subgrade times its site
    factor): what drops at one height determine when the two springs trade off."""
    from dropkit.sim import load_params
    from dropkit.sim._ballast import mat_stiffness_n_m

    base = load_params()
    area = mat_stiffness_n_m(base.mat, base.ballast, spacing_m=base.supports.spacing_m) / (
        base.mat.bedding_modulus_n_m3)
    p = row["params"]

    def series(f: str) -> float:
        k_mat = p["mat.bedding_modulus_n_m3"][f] * area
        k_sub = p["subgrade.stiffness_n_m"][f] * p["site_factor.subgrade_stiffness"][f]
        return 1.0 / (1.0 / k_mat + 1.0 / k_sub)

    return series("value") / series("truth")


def summary(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The tables: per kind the IL coverage (bands inside / scored, binomial error over bands
    and the spread between campaigns), the median band width; for model-exact campaigns σ_d
    and the parameter coverage."""
    lines = [f"{len(rows)} campaigns: " + ", ".join(
        f"{k} {sum(r['kind'] == k for r in rows)}" for k in KINDS)]
    lines.append("kind    campaigns  IL bands inside [p5, p95]                 "
                 "campaign shares (median, min)  median width dB (campaign median, max)")
    for k in (*KINDS, "all"):
        sel = [r for r in rows if k in ("all", r["kind"])]
        if not sel:
            continue
        inside = sum(r["score"]["inside"] for r in sel)
        n = sum(r["score"]["n"] for r in sel)
        shares = [r["score"]["inside"] / r["score"]["n"] for r in sel if r["score"]["n"]]
        widths = [r["score"]["median_width_db"] for r in sel
                  if r["score"]["median_width_db"] is not None]
        if not shares:
            continue
        pooled_w = float(np.median([w for r in sel for w in r["score"]["widths_db"]]))
        lines.append(f"{k:7s} {len(sel):4d}       {binomial(inside, n, 0.9):45s} "
                     f"{np.median(shares):.3f}, {min(shares):.3f}     pooled {pooled_w:.2f} "
                     f"({np.median(widths):.2f}, {max(widths):.2f})")
    for k in KINDS:  # where the misses are: positions and bands outside, signed
        miss = [(p, float(f), d) for r in rows if r["kind"] == k
                for p, v in r["score"]["positions"].items() for f, d in v["miss_db"].items()]
        if miss:
            by_pos = {p: sum(m[0] == p for m in miss) for p in SCORE_POSITIONS}
            low = sum(m[1] < 63 for m in miss)
            lines.append(f"{k}: {len(miss)} bands outside ({by_pos}; {low} below 63 Hz); "
                         f"median |miss| {np.median([abs(m[2]) for m in miss]):.2f} dB, "
                         f"{sum(m[2] > 0 for m in miss)} above p95")
    exact = [r for r in rows if r["kind"] == "exact"]
    if exact:
        sig = np.array([[d["sigma_db"] or 0.0 for d in r["discrepancy"].values()]
                        for r in exact])
        lines.append(f"model-exact discrepancy sigma_d: median {np.median(sig):.3f} dB, max "
                     f"{sig.max():.3f} dB, {int((sig <= 0.3).sum())}/{sig.size} sections "
                     "<= 0.3 dB")
        lines += interval_coverage(exact)
        out = [(k, bool(e.get("model_form"))) for r in exact for k, e in r["params"].items()
               if not e["low_95"] <= e["truth"] <= e["high_95"]]
        flagged = sum(f for _, f in out)
        inside_or_flagged = sum(len(r["params"]) for r in exact) - len(out) + flagged
        ridge = [_series_ratio(r) for r in exact]
        lines.append("model-exact: treated section's mat and subgrade in series, fitted / true "
                     "stiffness " + ", ".join(f"{x:.4f}" for x in ridge) + "; z of the mat "
                     "modulus and the subgrade site factor " + ", ".join(
                         f"({_z(r, 'mat.bedding_modulus_n_m3'):+.1f}, "
                         f"{_z(r, 'site_factor.subgrade_stiffness'):+.1f})" for r in exact))
        lines.append(f"model-exact: {len(out)} truths outside their 95 % interval, {flagged} of "
                     f"them flagged compensating for model-form error; inside or flagged "
                     f"{inside_or_flagged}/{sum(len(r['params']) for r in exact)}")
    for k in KINDS:
        sel = [r for r in rows if r["kind"] == k]
        if sel:
            sig = [d["sigma_db"] or 0.0 for r in sel for d in r["discrepancy"].values()]
            rt = [r["runtime_s"]["total"] for r in sel]
            lines.append(f"{k}: sigma_d median {np.median(sig):.2f} dB, max {max(sig):.2f}; "
                         f"adequacy {sorted({r['adequacy'] for r in sel})}; runtime median "
                         f"{np.median(rt):.0f} s per campaign (one worker)")
    return lines


def markdown(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The tables of :func:`summary` as Markdown (docs/calibrate.md)."""
    out = ["| kind | campaigns | IL bands inside [p5, p95] | rate ± binomial se | campaign "
           "shares: median (min) | median width, dB (largest campaign median) | σ_d, dB: "
           "median (max) |", "|---|---|---|---|---|---|---|"]
    for k in (*KINDS, "all"):
        sel = [r for r in rows if k in ("all", r["kind"]) and r["score"]["n"]]
        if not sel:
            continue
        inside, n = (sum(r["score"][f] for r in sel) for f in ("inside", "n"))
        shares = [r["score"]["inside"] / r["score"]["n"] for r in sel]
        widths = [w for r in sel for w in r["score"]["widths_db"]]
        sig = [d["sigma_db"] or 0.0 for r in sel for d in r["discrepancy"].values()]
        rate = inside / n
        out.append(f"| {k} | {len(sel)} | {inside}/{n} | {rate:.3f} ± "
                   f"{math.sqrt(rate * (1 - rate) / n):.3f} | {np.median(shares):.2f} "
                   f"({min(shares):.2f}) | {np.median(widths):.2f} "
                   f"({max(r['score']['median_width_db'] for r in sel):.2f}) | "
                   f"{np.median(sig):.2f} ({max(sig):.2f}) |")
    exact = [r for r in rows if r["kind"] == "exact"]
    if exact:
        out += ["", "| key (model-exact) | inside 95 % | rate ± se | inside 68 % | rate ± se |",
                "|---|---|---|---|---|"]
        keys = sorted({k for r in exact for k in r["params"]})
        tot = {"95": [0, 0], "68": [0, 0]}
        for key in [*keys, "pooled"]:
            cells = []
            for level in ("95", "68"):
                if key == "pooled":
                    k_, n_ = tot[level]
                else:
                    hits = [e[f"low_{level}"] <= e["truth"] <= e[f"high_{level}"]
                            for r in exact if (e := r["params"].get(key))]
                    k_, n_ = sum(hits), len(hits)
                    tot[level][0] += k_
                    tot[level][1] += n_
                rate = k_ / n_
                cells += [f"{k_}/{n_}", f"{rate:.2f} ± {math.sqrt(rate * (1 - rate) / n_):.2f}"]
            out.append(f"| `{key}` | " + " | ".join(cells) + " |")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--campaigns", type=int, default=52)
    ap.add_argument("--first", type=int, default=0, help="index of the first campaign")
    ap.add_argument("--kinds", default=",".join(KINDS))
    ap.add_argument("--n", type=int, default=64, help="posterior-predictive samples")
    ap.add_argument("--held-out-height", type=float, default=0.05, help="m")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, help="append each campaign (JSON lines)")
    ap.add_argument("--summarize", type=Path, help="only summarise an --out file")
    ap.add_argument("--markdown", action="store_true", help="with --summarize: as Markdown")
    args = ap.parse_args()
    if args.summarize:
        rows = read_rows(args.summarize)
        print("\n".join(markdown(rows) if args.markdown else summary(rows)))
        return
    kinds = args.kinds.split(",")
    done = done_in(args.out, "campaign")
    todo = [(i, kinds[i % len(kinds)], args.n, args.held_out_height)
            for i in range(args.first, args.first + args.campaigns) if i not in done]
    print(f"{len(todo)} campaigns to run ({len(done)} already in {args.out}), "
          f"{args.workers} workers", flush=True)
    rows = run_campaigns(campaign, todo, workers=args.workers, out=args.out, label=lambda r: (
        f"campaign {r['campaign']} {r['kind']}: {r['score']['inside']}/{r['score']['n']} "
        f"inside, width {r['score']['median_width_db']:.2f} dB, "
        f"{r['runtime_s']['total']:.0f} s"))
    print("\n".join(summary(read_rows(args.out) if args.out else rows)))


if __name__ == "__main__":
    main()
