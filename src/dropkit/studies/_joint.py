"""The two calibration stages joined: discrepancy-weighted refits and the joint posterior.

After each stage's first fit (independent bands with the 1 dB floor, from several starts:
robust far from the optimum), :func:`refit_with_discrepancy` alternates, up to
:data:`DISCREPANCY_REFITS` times, between estimating the section's model discrepancy from the
residuals at the optimum (:func:`dropkit.studies._adequacy.section_discrepancy`, maximum
marginal likelihood) and refitting the stage with the levels whitened by that discrepancy's
covariance (generalised least squares), stopping when σ_d and ℓ settle within 10 %. On a
campaign of the model's own class σ_d is reported 0 and the weighting is the drop noise alone.

:func:`joint_posterior` then samples both stages' keys together
(:mod:`dropkit.studies._posterior`: the treated section's sensitivity to the stage-1 keys is
simulated at the optimum, n₁ more simulations) on emulators refined along the posterior's
principal axes (:mod:`dropkit.studies._refine`, which also re-estimates each section's
discrepancy with the simulator's roughness as noise), checks the emulator against the simulator
at posterior draws, and adds the adequacy and predictive checks of
:mod:`dropkit.studies._adequacy`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from dropkit.studies._adequacy import (
    BAND_LEVEL,
    CHECK_DRAWS,
    BandLayout,
    adequacy_verdict,
    band_coverage,
    discrepancy_bands,
    predictive_band,
    predictive_check,
    section_discrepancy,
    whitening_of,
)
from dropkit.studies._fit import (
    FD_STEP_LOG,
    BatchEvaluator,
    Stage,
    StageResult,
    fit_stage,
)
from dropkit.studies._posterior import (
    LogPosterior,
    Posterior,
    build_emulator,
    emulator_check,
    model_form_z,
    sample,
    summarise,
)
from dropkit.studies._refine import refine
from dropkit.studies._targets import SectionTargets, SimulatedTargets
from dropkit.studies.discrepancy import Discrepancy

#: most refits of a stage with a re-estimated discrepancy
DISCREPANCY_REFITS = 2
#: relative change of σ_d and ℓ below which the alternation stops
SETTLED = 0.10
#: posterior draws (besides the median) simulated to check the emulator
EMULATOR_CHECKS = 4


def _settled(a: Discrepancy, b: Discrepancy) -> bool:
    if a.significant != b.significant:
        return False
    if not a.significant:
        return True
    return all(abs(x - y) <= SETTLED * max(abs(x), 1e-9)
               for x, y in ((a.sigma_db, b.sigma_db),
                            (a.correlation_octaves or 0.0, b.correlation_octaves or 0.0)))


def refit_with_discrepancy(stage: Stage, evaluate: BatchEvaluator, first: StageResult,
                           layout: BandLayout, *, max_nfev: int = 30,
                           on_evaluations: Callable[[int, float], None] | None = None,
                           ) -> tuple[StageResult, Discrepancy, int]:
    """Alternate discrepancy estimates and whitened refits from ``first`` (module docstring)
    → (the last fit, the discrepancy at its optimum, refits made)."""
    result = first
    d = section_discrepancy(layout, stage.targets, result.near[0][1].level_db)
    refits, n_evaluations = 0, first.n_evaluations
    for _ in range(DISCREPANCY_REFITS):
        result = fit_stage(stage, evaluate, starts=1, start_log=result.x_log,
                           whitening=whitening_of(d, layout, stage.targets), max_nfev=max_nfev,
                           on_evaluations=on_evaluations)
        refits += 1
        n_evaluations += result.n_evaluations
        new = section_discrepancy(layout, stage.targets, result.near[0][1].level_db)
        done = _settled(d, new)
        d = new
        if done:
            break
    return replace(result, n_evaluations=n_evaluations), d, refits


@dataclass(frozen=True)
class SectionPart:
    """One fitted section in the joint posterior.

    ``to_overrides`` maps the values of all keys to the section's simulation overrides;
    ``depends_on`` the keys (of any stage) that change its simulation; ``held`` the held-out
    drops' levels per position (``--holdout``).
    """

    stage: Stage
    result: StageResult
    layout: BandLayout
    discrepancy: Discrepancy
    refits: int
    evaluate: BatchEvaluator
    to_overrides: Callable[[Mapping[str, float]], dict[str, float]]
    depends_on: tuple[str, ...]
    held: Mapping[str, np.ndarray] = field(default_factory=dict)


def _embed(x_stage: np.ndarray, idx: Sequence[int], centre: np.ndarray) -> np.ndarray:
    x = centre.copy()
    x[list(idx)] = x_stage
    return x


def _values(keys: Sequence[str], x: np.ndarray) -> dict[str, float]:
    return {k: float(math.exp(v)) for k, v in zip(keys, x, strict=True)}


def joint_posterior(parts: Sequence[SectionPart], *, seed: int = 0,
                    on_evaluations: Callable[[int, float], None] | None = None,
                    ) -> tuple[Posterior, dict[str, SimulatedTargets]]:
    """Sample both stages jointly and check the result (module docstring).

    Returns the posterior (with discrepancy, emulator, adequacy and predictive checks) and the
    simulation of each section at the posterior median, by section.
    """
    params = tuple(p for part in parts for p in part.stage.parameters)
    keys = tuple(p.key for p in params)
    centre = np.concatenate([part.result.x_log for part in parts])
    first, sections, n_sims = [], [], 0
    for part in parts:
        own = [keys.index(k) for k in part.stage.keys]
        points = [(_embed(x, own, centre), s) for x, s in part.result.near]
        dep = [i for i, k in enumerate(keys) if k in part.depends_on]
        extra = [i for i in dep if i not in own]
        if extra:
            xs = []
            for i in extra:
                x = centre.copy()
                x[i] += FD_STEP_LOG if centre[i] + FD_STEP_LOG <= params[i].log_bounds[1] \
                    else -FD_STEP_LOG
                xs.append(x)
            sims = part.evaluate([part.to_overrides(_values(keys, x)) for x in xs])
            n_sims += len(sims)
            if on_evaluations is not None:
                on_evaluations(len(xs), math.inf)
            points += list(zip(xs, sims, strict=True))
        white = whitening_of(part.discrepancy, part.layout, part.stage.targets)
        first.append(build_emulator(part.stage.name, part.stage.targets, points,
                                    whitening=white))

        def simulate(xs: list[np.ndarray], part: SectionPart = part) -> list[SimulatedTargets]:
            sims = part.evaluate([part.to_overrides(_values(keys, x)) for x in xs])
            if on_evaluations is not None:
                on_evaluations(len(xs), math.inf)
            return sims

        sections.append((part.stage.name, part.stage.targets, part.layout, points, dep,
                         simulate))
    cov0 = LogPosterior(tuple(first), params).laplace_covariance(centre)
    refined, n_probes, growth = refine(sections, params, centre, cov0, seed=seed)
    n_sims += n_probes
    emulators = [s.emulator for s in refined]
    noise_only = [s.noise_only for s in refined]
    first_targets = {part.stage.targets.section: part.stage.targets for part in parts}
    rough = {part.stage.targets.section: s.roughness_band_db
             for part, s in zip(parts, refined, strict=True)}
    parts = [replace(part, stage=replace(part.stage, targets=s.targets),
                     discrepancy=s.discrepancy) for part, s in zip(parts, refined, strict=True)]
    logp = LogPosterior(tuple(emulators), params)
    draws, lp, diag = sample(logp, centre, seed=seed)
    flat = {e.key: e.profile_flat for part in parts for e in part.result.estimates}
    stage_of = {k: part.stage.name for part in parts for k in part.stage.keys}
    post = summarise(logp, draws, lp, diag, stage_of=stage_of, flat=flat,
                     model_form=model_form_z(logp, noise_only),
                     dominated=dominated_keys(parts, keys))
    rng = np.random.default_rng(seed + 17)
    median = post.median_log
    check_x = [median] + [draws[i] for i in rng.choice(draws.shape[0], EMULATOR_CHECKS,
                                                       replace=False)]
    checks, at_median = [], {}
    for part in parts:
        sims = part.evaluate([part.to_overrides(_values(keys, x)) for x in check_x])
        n_sims += len(sims)
        if on_evaluations is not None:
            on_evaluations(len(sims), math.inf)
        checks.append(list(zip(check_x, sims, strict=True)))
        at_median[part.stage.targets.section] = sims[0]
    sub = draws[rng.choice(draws.shape[0], min(CHECK_DRAWS, draws.shape[0]), replace=False)]
    adequacy, holdout, disc = {}, {}, {}
    for part, e in zip(parts, emulators, strict=True):
        t, sec = part.stage.targets, part.stage.targets.section
        d = part.discrepancy
        sim_med = at_median[sec].level_db
        ppc = predictive_check(e.residuals(sub))
        bands = discrepancy_bands(part.layout, t, d, sim_med)
        adequacy[sec] = {**ppc, "verdict": adequacy_verdict(ppc["p_value"], d),
                         "discrepancy_bands": bands,
                         "positions_not_followed": [p for p, b in bands.items() if b]}
        band = predictive_band(e.predict(sub)[:, :e.n_levels], t, part.layout, d, seed=seed)
        holdout[sec] = {
            "level": BAND_LEVEL,
            "fitted": band_coverage(band, {p: v.per_drop_db for p, v in t.positions.items()}),
            "held_out": band_coverage(band, part.held) if part.held else None,
            "median_width_db": float(np.median(np.concatenate([b[1] - b[0]
                                                               for b in band.values()]))),
            "n_fitted_drops": t.n_drops,
            "n_held_out_drops": int(next(iter(part.held.values())).shape[0]) if part.held
            else 0}
        disc[sec] = d.to_dict() | {"stage": part.stage.name, "refits": part.refits,
                                   "noise": drop_noise(first_targets[sec], part.layout,
                                                       rough[sec])}
    verdicts = [a["verdict"] for a in adequacy.values()]
    overall = next((v for v in verdicts if v.startswith("inadequate")),
                   next((v for v in verdicts if "model-form" in v), "adequate"))
    discrepancy: dict[str, Any] = {
        "estimated": "per section (rows: its positions)",
        "model": "GP, Matern-1/2 in log2 f x equicorrelation across positions; ML, no offsets",
        "sigma_db_max": max((v["sigma_db"] or 0.0) for v in disc.values()),
        "sections": disc}
    post = post.with_checks(discrepancy=discrepancy,
                            emulator=emulator_check(emulators, checks) | {
                                "refinement_rounds": len(growth),
                                "sd_growth": growth,
                                "roughness_db": {sec: float(np.median(r))
                                                 for sec, r in rough.items()}},
                            adequacy={"verdict": overall, "sections": adequacy},
                            holdout=_holdout_summary(holdout), n_evaluations=n_sims,
                            model=logp)
    return post, at_median


def dominated_keys(parts: Sequence[SectionPart], keys: Sequence[str]) -> dict[str, str]:
    """Keys a section changes whose discrepancy lies above its noise: the lower end of σ_d's
    95 % profile interval above the median noise sd of the section's fitted levels (the drop
    noise of the mean, its height scatter and the simulator's roughness) → the reason (dropkit
    choice of the comparison; :func:`dropkit.studies._posterior.summarise`)."""
    out: dict[str, str] = {}
    for part in parts:
        d = part.discrepancy
        t = part.stage.targets
        var = np.concatenate([np.nan_to_num(p.se_db) ** 2 for p in t.positions.values()])
        if t.height_noise_db2 is not None:
            var = var + np.diag(t.height_noise_db2)
        noise = float(np.median(np.sqrt(var)))
        if d.significant and d.sigma_low_db > noise:
            for k in keys:
                if k in part.depends_on:
                    out.setdefault(k, f"discrepancy of {part.stage.targets.section} "
                                      f"{d.sigma_low_db:.2g}–{d.sigma_high_db:.2g} dB above its "
                                      f"noise {noise:.2g} dB")
    return out


def drop_noise(targets: SectionTargets, layout: BandLayout, roughness_band_db: np.ndarray
               ) -> dict[str, Any]:
    """What a prediction of a mean of drops adds to a simulation: the drop-to-drop sd of one
    drop (``se·√n``) per position and band, the simulator's roughness per band, both dB, and
    the number of drops the fitted mean had."""
    sd = {p: [float(v) * math.sqrt(targets.n_drops) for v in np.nan_to_num(t.se_db)]
          for p, t in targets.positions.items()}
    table = layout.table({p: np.asarray(v) for p, v in sd.items()}, list(sd))
    return {"n_drops": targets.n_drops, "freq_hz": layout.freq_hz.tolist(),
            "drop_sd_db": {p: [None if not np.isfinite(v) else float(v) for v in row]
                           for p, row in zip(sd, table, strict=True)},
            "roughness_db": [float(v) for v in roughness_band_db]}


def _holdout_summary(per_section: Mapping[str, Any]) -> dict[str, Any]:
    """Pool the sections' predictive-band counts (fitted and held-out drops apart)."""
    def pool(which: str) -> dict[str, Any] | None:
        rows = [v[which] for v in per_section.values() if v[which] is not None]
        if not rows:
            return None
        k, n = sum(r["inside"] for r in rows), sum(r["n"] for r in rows)
        share = k / n if n else None
        return {"inside": k, "n": n, "share": share,
                "binomial_se": math.sqrt(share * (1 - share) / n) if n else None}

    return {"level": BAND_LEVEL, "fitted": pool("fitted"), "held_out": pool("held_out"),
            "sections": dict(per_section)}
