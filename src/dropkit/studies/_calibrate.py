"""Calibrate the track model to a measured campaign (``dropkit calibrate``).

:func:`calibrate_sections` fits the two stages of :mod:`dropkit.studies._fit` to two analysed
sections; :func:`calibrate_store` does the same from a store (sections and rig values from the
campaign manifest) and :func:`write_calibrated_params` (:mod:`dropkit.studies._calset`) writes
the result as parameter files that ``simulate --params`` and ``report --params`` load.

Fixed from the rig (dropkit choice, after the test set-up of Hou et al. §4): wheel mass per rail
``wheelset_mass_kg / 2`` and drop height from the manifest; rail, sleeper spacing and mass and the
Hertz constant from the parameter set. Shear stiffness and damping stay tied to the parameter
set (not fitted: a drop excites them too weakly to separate them from the ballast stiffness).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from dropkit.dsp._bands import band_n_fft
from dropkit.dsp._campaign import analyze_section, campaign_sections
from dropkit.dsp._event import drop_event
from dropkit.dsp._results import SectionAnalysis
from dropkit.dsp._settings import AnalysisSettings
from dropkit.dsp._window import WindowSpec
from dropkit.dsp.iec61260 import Bands
from dropkit.errors import CalibrationOptionError
from dropkit.options import parse_interval, parse_span, parse_uncertain
from dropkit.studies._adequacy import BandLayout, split_holdout
from dropkit.studies._calibration_stack import (
    SITE_KEYS,
    check_fit_key,
    default_bounds,
    default_fit,
    default_prior,
    resolve_stacks,
    stage_of,
)
from dropkit.studies._calresult import CalibrationResult
from dropkit.studies._calset import (
    flat_values,
    output_paths,
    section_overrides,
    shipped_values,
    tie_shear,
    write_calibrated_params,
)
from dropkit.studies._fit import (
    DEFAULT_MODEL_ERROR_DB,
    LOCAL_FITS,
    BatchEvaluator,
    CalibrationError,
    FitParameter,
    Stage,
    StageResult,
    fit_stage,
    rms_db,
)
from dropkit.studies._joint import (
    DISCREPANCY_REFITS,
    EMULATOR_CHECKS,
    SectionPart,
    joint_posterior,
    refit_with_discrepancy,
)
from dropkit.studies._noise import HEIGHTS, with_height_scatter
from dropkit.studies._refine import most_probes
from dropkit.studies._targets import (
    SectionTargets,
    SimulatedTargets,
    mean_of_drops,
    measured_targets,
    position_masks,
    simulated_targets,
)

#: default fitted band range, Hz (nominal centres): below 16 Hz the pre-trigger rarely resolves
#: the noise, above 630 Hz the ballast's granular behaviour leaves the lumped model (Hou et al.
#: §5 and the 0–600 Hz comparison of its Fig. 21)
DEFAULT_BANDS_HZ = (16.0, 630.0)
#: default number of starts (shipped point + Latin-hypercube points)
DEFAULT_STARTS = 6
#: simulated record: the analysis window after the default pre-trigger, with margin, s
SIM_PRE_TRIGGER_S = 0.1
SIM_MARGIN_S = 0.15
#: default range of a fitted key that has no default bounds: shipped value ÷/× 3 (dropkit choice)
DEFAULT_RANGE_FACTOR = 3.0
#: half range of the drop height of a manual rig, m: drops are released within ±1 mm of the
#: set height (dropkit choice, the rig's stated repeatability)
DROP_HEIGHT_HALF_RANGE_M = 1e-3
#: the simulated ensemble, (height offset m, weight) pairs: the measured mean averages drops
#: whose heights scatter uniformly over ±DROP_HEIGHT_HALF_RANGE_M, and with them the bounces'
#: interference that ripples one drop's band levels as the track changes; one simulated drop
#: gives a rugged objective with false minima. The expectation over the uniform height is taken
#: by 3-point Gauss–Legendre quadrature (Abramowitz & Stegun 25.4.29: exact for a level energy
#: polynomial of degree ≤ 5 in the height), which matches the spread of the drops' heights
#: where three equally weighted heights at −1, 0, +1 mm would double its variance
GAUSS_LEGENDRE_HEIGHTS: tuple[tuple[float, float], ...] = tuple(
    (float(x) * DROP_HEIGHT_HALF_RANGE_M, float(w) / 2.0)
    for x, w in zip(*np.polynomial.legendre.leggauss(3), strict=True))
#: one drop at the set height
SINGLE_DROP: tuple[tuple[float, float], ...] = ((0.0, 1.0),)
#: a simulated drop of a fit is analysed on the span of the fitted bands only, with a transform
#: of at least this many bins across the narrowest of them (dropkit choice: its band sums then
#: lie within 0.02 dB of the measured drops' analysis on all bands (tested), at a fraction of its
#: transform length)
SIM_BINS_PER_BAND = 16

@dataclass(frozen=True)
class SimTask:
    """Everything one simulated section needs except the fitted values (picklable, pure).

    ``heights``: the section is simulated as drops from these (offset m, weight) pairs about the
    drop height, their levels energy-averaged with the weights (see
    :data:`GAUSS_LEGENDRE_HEIGHTS`).
    """

    params_path: str | None
    mat: bool
    section: str
    duration_s: float
    pre_trigger_s: float
    window: WindowSpec
    band_index: np.ndarray
    method: str
    masks: Mapping[str, np.ndarray]
    heights: tuple[tuple[float, float], ...] = GAUSS_LEGENDRE_HEIGHTS

    def fitted_span(self) -> slice:
        """The bands from the lowest to the highest any position fits (indices of
        ``band_index``)."""
        used = np.flatnonzero(np.logical_or.reduce([np.asarray(m, dtype=bool)
                                                    for m in self.masks.values()]))
        return slice(int(used[0]), int(used[-1]) + 1) if used.size else slice(0, 0)


def simulate_targets(task: SimTask, overrides: Mapping[str, float]) -> SimulatedTargets:
    """Simulate a section at ``overrides`` and take its targets (the task of a fit).

    Each drop of the ensemble goes through the measured drops' event analysis
    (:func:`dropkit.dsp._event.drop_event`: the same impacts, window and method) on the span of
    the fitted bands, with :data:`SIM_BINS_PER_BAND` bins across the narrowest; a noise-free
    drop needs no noise levels, SNR or metrics. Levels are energy-averaged over the ensemble
    with its weights, flight times and ln peak ratios arithmetically (as
    :func:`measured_targets` does over measured drops).
    """
    from dropkit.sim import load_params, simulate_drop
    from dropkit.sim.params import with_overrides

    params = load_params(task.params_path, overrides=dict(overrides))
    span = task.fitted_span()
    bands = Bands.from_index(np.asarray(task.band_index)[span])
    masks = {p: np.asarray(m, dtype=bool)[span] for p, m in task.masks.items()}
    settings = AnalysisSettings(window=task.window, method=task.method)
    drops = []
    for dh, _ in task.heights:
        p = params if dh == 0 else with_overrides(
            params, {"drop.height_m": params.drop.height_m + dh})
        sim = simulate_drop(p, mat=task.mat, duration_s=task.duration_s,
                            pre_trigger_s=task.pre_trigger_s, section=task.section)
        rec = sim.recording
        n_fft = band_n_fft(round(task.window.length_s * rec.fs_hz), fs_hz=rec.fs_hz,
                           bands=bands, bins_per_band=SIM_BINS_PER_BAND)
        event = drop_event(rec, settings=settings, bands=bands, n_fft=n_fft)
        drops.append(simulated_targets(event, masks,
                                       info={"first_bounce_mm": sim.first_bounce_mm}))
    return mean_of_drops(drops, weights=[w for _, w in task.heights])


def serial_evaluator(task: SimTask) -> BatchEvaluator:
    """Evaluate a batch in this process, one simulation after the other."""
    return lambda batch: [simulate_targets(task, o) for o in batch]


def dask_evaluator(task: SimTask, client: Any) -> BatchEvaluator:
    """Evaluate a batch as one Dask task per simulation (the task is scattered once)."""
    [task_f] = client.scatter([task], broadcast=True)

    def run(batch: Sequence[Mapping[str, float]]) -> list[SimulatedTargets]:
        futures = client.map(simulate_targets, [task_f] * len(batch), [dict(o) for o in batch],
                             pure=False)
        return client.gather(futures)

    return run


@dataclass(frozen=True)
class CalibrationSpec:
    """What to fit and how (CLI options as values; keys are dotted parameter keys).

    ``fit`` empty means the default stages of the parameter set's layer stack
    (:mod:`dropkit.studies._calibration_stack`);
    ``priors`` are ``key → (value, sd)`` in the key's unit; ``bounds`` ``key → (low, high)``;
    ``initial`` start values of fitted keys (default: the parameter set's values).
    """

    fit: tuple[str, ...] = ()
    fixed: Mapping[str, float] = field(default_factory=dict)
    initial: Mapping[str, float] = field(default_factory=dict)
    priors: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    bands_hz: tuple[float, float] = DEFAULT_BANDS_HZ
    starts: int = DEFAULT_STARTS
    seed: int = 0
    model_error_db: float = DEFAULT_MODEL_ERROR_DB
    params_path: str | None = None
    max_nfev: int = 30
    #: recording ids of drops left out of the fit and predicted (validation)
    holdout: tuple[str, ...] = ()
    #: the discrepancy-weighted refits and the joint posterior (False: the stage fits only)
    posterior: bool = True


def parse_prior(item: str) -> tuple[str, tuple[float, float]]:
    """``KEY=VALUE±SD`` (also ``+-``) → ``(key, (value, sd))`` (setting ``priors``)."""
    key, value, sd = parse_uncertain(item, setting="priors", error=CalibrationOptionError)
    return key, (value, sd)


def parse_bounds(item: str) -> tuple[str, tuple[float, float]]:
    """``KEY=LOW:HIGH`` → ``(key, (low, high))`` (setting ``bounds``)."""
    s = parse_span(item, setting="bounds", points="none", form="KEY=LOW:HIGH",
                   error=CalibrationOptionError)
    return s.key, (s.low, s.high)


def parse_band_range(text: str) -> tuple[float, float]:
    """``16:630`` → ``(16.0, 630.0)`` Hz (setting ``bands_hz``)."""
    out = parse_interval(text, setting="bands_hz", form="LOW:HIGH in Hz",
                         error=CalibrationOptionError)
    if not 0 < out[0] <= out[1]:
        raise CalibrationOptionError("bands_hz", f" {text!r}: need 0 < LOW <= HIGH")
    return out


def _check_keys(keys: Sequence[str], shipped: Mapping[str, Any], what: str) -> None:
    for k in keys:
        if k in SITE_KEYS:
            if what == "fixed":
                raise CalibrationOptionError("fixed", f" {k}: a site factor is fitted or left "
                                             "out, not fixed (leave it out of fit for 1)")
            continue
        if k not in shipped:
            raise CalibrationOptionError(what, f" {k}: unknown parameter key (see the "
                                         "parameter file for the dotted keys)")


def build_parameters(spec: CalibrationSpec, *, reference_mat: bool = False,
                     treated_mat: bool = True
                     ) -> tuple[tuple[FitParameter, ...], tuple[FitParameter, ...]]:
    """The fitted parameters of stage 1 and stage 2 (validated) of ``spec.params_path``'s set,
    the reference section with the mat or not (``reference_mat``), the treated one
    (``treated_mat``): the default keys and ranges follow the sections' layer stacks
    (:mod:`dropkit.studies._calibration_stack`)."""
    from dropkit.sim import load_params

    params = load_params(spec.params_path)
    shipped = flat_values(params)
    stacks = resolve_stacks(params, reference_mat=reference_mat, treated_mat=treated_mat)
    s1, s2 = default_fit(shipped, stacks)
    keys = list(spec.fit) if spec.fit else [k for k in (*s1, *s2) if k not in spec.fixed]
    if len(set(keys)) != len(keys):
        raise CalibrationOptionError("fit", f": a key is given twice ({', '.join(keys)})")
    _check_keys(keys, shipped, "fit")
    for k in keys:
        check_fit_key(k, shipped, stacks)
    _check_keys(list(spec.fixed), shipped, "fixed")
    _check_keys(list(spec.priors), shipped, "priors")
    _check_keys(list(spec.bounds), shipped, "bounds")
    both = sorted(set(keys) & set(spec.fixed))
    if both:
        raise CalibrationOptionError("fixed", f" {', '.join(both)}: both fixed and fitted")
    for k in [*spec.priors, *spec.bounds, *spec.initial]:
        if k not in keys:
            raise CalibrationOptionError("fit", f": {k} has a prior, bounds or a start but is "
                                         "not fitted (add it to fit)")
    stages: dict[int, list[FitParameter]] = {1: [], 2: []}
    for k in keys:
        given = spec.bounds.get(k) or default_bounds(k, params)
        if k in spec.initial:
            initial = float(spec.initial[k])
        elif k in SITE_KEYS:
            initial = 1.0
        elif shipped[k] is None or (shipped[k] == 0 and given is not None):
            # computed by the model (ballast.stiffness_n_m), or off in the set with declared
            # bounds (rail.damping_n_s_m2 = 0): a log-space fit starts mid-range
            if given is None:
                raise CalibrationOptionError("fit", f" {k}: the parameter set computes it; give "
                                             f"bounds {k}=LOW:HIGH (the fit starts mid-range)")
            initial = math.sqrt(given[0] * given[1])
        else:
            v = shipped[k]
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise CalibrationOptionError("fit", f" {k}: not a numeric parameter ({v!r})")
            initial = float(v)
        lo, hi = given or (initial / DEFAULT_RANGE_FACTOR, initial * DEFAULT_RANGE_FACTOR)
        if not initial > 0:
            raise CalibrationOptionError("fit", f" {k}: the parameter set gives {initial:g}; a "
                                         "log-space fit needs a positive start")
        prior = None
        if k in spec.priors:
            value, sd = spec.priors[k]
            if not (value > 0 and sd > 0):
                raise CalibrationOptionError("priors", f" {k}: value and SD must be positive")
            prior = (value, math.sqrt(math.log1p((sd / value) ** 2)))  # log-normal with that CoV
        else:
            prior = default_prior(k)
        if not lo < hi:
            raise CalibrationOptionError("bounds", f" {k}={lo:g}:{hi:g}: LOW must be below "
                                         "HIGH")
        stages[stage_of(k, stacks)].append(FitParameter(key=k, initial=initial, low=lo,
                                                        high=hi, prior=prior))
    return tuple(stages[1]), tuple(stages[2])


def validate_spec(spec: CalibrationSpec, *, reference_mat: bool = False,
                  treated_mat: bool = True) -> None:
    """Check a spec before any simulation or cluster starts (raises :class:`CalibrationError`)."""
    if spec.starts < 1:
        raise CalibrationOptionError("starts", f" {spec.starts}: must be at least 1")
    if not spec.model_error_db >= 0:
        raise CalibrationError("the model-error floor must be >= 0 dB")
    build_parameters(spec, reference_mat=reference_mat, treated_mat=treated_mat)


def evaluation_budget(spec: CalibrationSpec, *, reference_mat: bool = False,
                      treated_mat: bool = True) -> int:
    """Most section evaluations the calibration can take (progress and ETA; fits that converge
    early take fewer): per stage with n parameters the screened starts, ``LOCAL_FITS`` fits of
    at most ``max_nfev`` steps of n + 1 evaluations, the final Jacobian and profile probes; the
    four before/after evaluations; the height scatter and the emulator's refinement."""
    p1, p2 = build_parameters(spec, reference_mat=reference_mat, treated_mat=treated_mat)
    total = 4
    for n in (len(p1), len(p2)):
        if n:
            checks = (n + 1) + 2 * n + 1  # final Jacobian and profile probes of a fit
            total += spec.starts + LOCAL_FITS * spec.max_nfev * (n + 1) + checks
            if spec.posterior:
                total += HEIGHTS + DISCREPANCY_REFITS * (1 + spec.max_nfev * (n + 1) + checks)
    if spec.posterior:
        total += len(p1) + 2 * (1 + EMULATOR_CHECKS) + most_probes(len(p1), len(p1) + len(p2))
    return total


def rig_values(campaign: Mapping[str, Any] | None) -> dict[str, float]:
    """Wheel mass per rail and drop height from the manifest's ``[campaign]`` (when given)."""
    camp: Mapping[str, Any] = campaign or {}
    inner = camp.get("campaign") if isinstance(camp.get("campaign"), Mapping) else camp
    out: dict[str, float] = {}
    if inner.get("wheelset_mass_kg"):
        out["wheel.mass_kg"] = float(inner["wheelset_mass_kg"]) / 2.0
    if inner.get("drop_height_mm"):
        out["drop.height_m"] = float(inner["drop_height_mm"]) / 1000.0
    return out


def section_has_mat(campaign: Mapping[str, Any] | None, section: str, default: bool) -> bool:
    """``sections.<name>.has_mat`` of the manifest, else ``default``."""
    secs = (campaign or {}).get("sections") or {}
    s = secs.get(section) if isinstance(secs, Mapping) else None
    if isinstance(s, Mapping) and isinstance(s.get("has_mat"), bool):
        return bool(s["has_mat"])
    return default


def sim_task(sa: SectionAnalysis, targets: SectionTargets, *, mat: bool, params_path: str | None,
             bands_hz: tuple[float, float]) -> SimTask:
    """The simulation that mirrors a measured section's analysis."""
    w = sa.window
    return SimTask(
        params_path=str(Path(params_path).resolve()) if params_path else None, mat=mat,
        section=f"calibrate-{sa.section}",
        duration_s=SIM_PRE_TRIGGER_S - w.pre_s + w.length_s + SIM_MARGIN_S,
        pre_trigger_s=SIM_PRE_TRIGGER_S, window=w, band_index=np.asarray(sa.bands.index),
        method=sa.method,
        masks=position_masks(sa, targets, fmin_hz=bands_hz[0], fmax_hz=bands_hz[1]),
    )


EvaluatorFactory = Callable[[SimTask], BatchEvaluator]


def calibrate_sections(
    reference: SectionAnalysis,
    treated: SectionAnalysis,
    spec: CalibrationSpec,
    *,
    rig: Mapping[str, float] | None = None,
    reference_mat: bool = False,
    treated_mat: bool = True,
    evaluator: EvaluatorFactory = serial_evaluator,
    on_evaluations: Callable[[int, float], None] | None = None,
    perturb_targets: Callable[[SectionTargets], SectionTargets] | None = None,
) -> CalibrationResult:
    """Fit stage 1 to ``reference`` and stage 2 to ``treated`` (module docstring); with
    ``spec.posterior`` each stage is refitted with its section's estimated model discrepancy and
    both stages are sampled jointly (:mod:`dropkit.studies._joint`), the drops of
    ``spec.holdout`` left out of the fit and predicted.

    Parameters
    ----------
    reference, treated : SectionAnalysis
        Measured sections, analysed (their window, bands and method are used for the model).
    spec : CalibrationSpec
    rig : mapping, optional
        Values fixed from the rig (:func:`rig_values`); ``spec.fixed`` wins over them.
    reference_mat, treated_mat : bool
        Whether each section has the mat.
    evaluator : callable
        ``SimTask → batch evaluator``: :func:`serial_evaluator` or a Dask one.
    on_evaluations : callable, optional
        Called with (new evaluations, best χ² so far) after each batch.
    perturb_targets : callable, optional
        Applied to each section's measured targets before the fit (synthetic studies: a model
        error the simulator cannot represent, see ``benchmarks/calibrate.py --coverage``).
    """
    t_start = time.perf_counter()
    validate_spec(spec, reference_mat=reference_mat, treated_mat=treated_mat)
    shipped = shipped_values(spec.params_path)
    fixed = {**(rig or {}), **spec.fixed}
    p1, p2 = build_parameters(spec, reference_mat=reference_mat, treated_mat=treated_mat)
    lo_hz, hi_hz = spec.bands_hz
    t_ref = measured_targets(reference, fmin_hz=lo_hz, fmax_hz=hi_hz)
    t_tr = measured_targets(treated, fmin_hz=lo_hz, fmax_hz=hi_hz)
    if perturb_targets is not None:
        t_ref, t_tr = perturb_targets(t_ref), perturb_targets(t_tr)
    unknown = sorted(set(spec.holdout) - set(t_ref.drop_ids) - set(t_tr.drop_ids))
    if unknown:
        raise CalibrationOptionError("holdout", f" {', '.join(unknown)}: not a drop of section "
                                     f"{reference.section!r} or {treated.section!r}")
    (t_ref, held_ref), (t_tr, held_tr) = (split_holdout(t, spec.holdout) for t in (t_ref, t_tr))
    task_ref = sim_task(reference, t_ref, mat=reference_mat, params_path=spec.params_path,
                        bands_hz=spec.bands_hz)
    task_tr = sim_task(treated, t_tr, mat=treated_mat, params_path=spec.params_path,
                       bands_hz=spec.bands_hz)
    ev_ref, ev_tr = evaluator(task_ref), evaluator(task_tr)
    # shipped values of the stage-1 keys where stage 1 is empty; the fit replaces them
    stage1_values = {p.key: p.initial for p in p1}
    stage2_initial = {p.key: p.initial for p in p2}
    before_ref, before_tr = ev_ref([fixed])[0], ev_tr(
        [section_overrides({**fixed, **stage2_initial}, shipped)[1]])[0]
    keys1 = tuple(p.key for p in p1)

    def ref_overrides(v: Mapping[str, float]) -> dict[str, float]:
        return tie_shear({**fixed, **{k: v[k] for k in keys1}}, shipped)

    def tr_overrides(v: Mapping[str, float]) -> dict[str, float]:
        return section_overrides({**fixed, **v}, shipped)[1]

    fits = dict(seed=spec.seed, model_error_db=spec.model_error_db, max_nfev=spec.max_nfev,
                on_evaluations=on_evaluations)
    results: list[StageResult] = []
    parts: list[SectionPart] = []
    for params, targets, ev, sa, over, seed, held in (
            (p1, t_ref, ev_ref, reference, ref_overrides, spec.seed, held_ref),
            (p2, t_tr, ev_tr, treated, tr_overrides, spec.seed + 1, held_tr)):
        if not params:
            continue
        base = {**fixed, **stage1_values}
        stage = Stage(name="reference" if params is p1 else "treated", targets=targets,
                      parameters=params, to_overrides=(
                          ref_overrides if params is p1 else
                          lambda v, base=base: section_overrides({**base, **v}, shipped)[1]))
        r = fit_stage(stage, ev, starts=spec.starts, **(fits | {"seed": seed}))
        if spec.posterior:
            task = task_ref if params is p1 else task_tr
            stage = with_height_scatter(
                stage, r, evaluator(replace(task, heights=SINGLE_DROP)),
                height_m=fixed.get("drop.height_m", shipped["drop.height_m"]),
                half_range_m=DROP_HEIGHT_HALF_RANGE_M, on_evaluations=on_evaluations)
            layout = BandLayout.of(sa.bands, task.masks)
            r, d, refits = refit_with_discrepancy(stage, ev, r, layout, max_nfev=spec.max_nfev,
                                                  on_evaluations=on_evaluations)
            parts.append(SectionPart(stage, r, layout, d, refits, ev, over,
                                     keys1 if params is p1 else keys1 + stage.keys, held))
        results.append(r)
        if params is p1:
            stage1_values = r.values
    values = {**stage1_values, **stage2_initial, **{k: v for r in results[len(p1) > 0:]
                                                    for k, v in r.values.items()}}
    posterior, at_median = None, {}
    if parts:
        posterior, at_median = joint_posterior(parts, seed=spec.seed,
                                               on_evaluations=on_evaluations)
        values |= posterior.values
    after_ref = at_median.get(t_ref.section) or ev_ref([ref_overrides(values)])[0]
    after_tr = at_median.get(t_tr.section) or ev_tr([tr_overrides(values)])[0]
    rms = {
        "before": {reference.section: rms_db(before_ref, t_ref),
                   treated.section: rms_db(before_tr, t_tr)},
        "after": {reference.section: rms_db(after_ref, t_ref),
                  treated.section: rms_db(after_tr, t_tr)},
    }
    return CalibrationResult(stages=tuple(results), fixed=fixed, rms_db=rms,
                             runtime_s=time.perf_counter() - t_start, posterior=posterior)


def calibrate_store(store: Any, spec: CalibrationSpec, *, reference: str | None = None,
                    treated: str | None = None, evaluator: EvaluatorFactory = serial_evaluator,
                    on_evaluations: Callable[[int, float], None] | None = None,
                    ) -> tuple[CalibrationResult, SectionAnalysis, SectionAnalysis]:
    """Analyse the campaign's two sections in ``store`` and calibrate (see
    :func:`calibrate_sections`); returns the result and the two analyses."""
    ref, tr = campaign_sections(store, reference=reference, treated=treated)
    camp = store.campaign()
    a_ref = analyze_section(store, ref)
    a_tr = analyze_section(store, tr, bands=a_ref.bands)
    result = calibrate_sections(
        a_ref, a_tr, spec, rig=rig_values(camp),
        reference_mat=section_has_mat(camp, ref, False),
        treated_mat=section_has_mat(camp, tr, True), evaluator=evaluator,
        on_evaluations=on_evaluations)
    return result, a_ref, a_tr


def calibrate_campaign(store: Any, spec: CalibrationSpec, out: str | Path, *,
                       reference: str | None = None, treated: str | None = None,
                       scheduler: str | None = None, workers: int = 0,
                       on_evaluations: Callable[[int, float], None] | None = None,
                       ) -> tuple[CalibrationResult, list[Path]]:
    """Calibrate the campaign of a store (a :class:`~dropkit.store.Store` or its folder) and
    write the parameter files: what ``dropkit calibrate`` runs.

    ``spec`` and ``out`` are checked before any work. The model runs on the Dask client of
    :func:`dropkit.studies._engine.optional_client` (``scheduler``, or a LocalCluster of
    ``workers`` processes), or in this process for ``workers=0``. The files' header names the
    campaign, the store, the recordings (with their SHA-256) and the objective. Returns the
    result and the paths of :func:`write_calibrated_params`.
    """
    from functools import partial

    from dropkit.store import Store
    from dropkit.studies._engine import optional_client

    validate_spec(spec)
    st = store if isinstance(store, Store) else Store.existing(store)
    output_paths(out, spec.params_path)  # refuses to overwrite params_path before any work
    with optional_client(scheduler, workers) as client:
        evaluator = serial_evaluator if client is None else partial(dask_evaluator, client=client)
        result, a_ref, a_tr = calibrate_store(st, spec, reference=reference, treated=treated,
                                              evaluator=evaluator, on_evaluations=on_evaluations)
    return result, write_calibrated_params(result, out, params_path=spec.params_path, header=(
        campaign_header(st, spec, (a_ref.section, a_tr.section))))


def campaign_header(st: Any, spec: CalibrationSpec, sections: tuple[str, str]
                    ) -> dict[str, Any]:
    """The calibration files' header: the campaign, the store, the recordings (with their
    SHA-256) of both ``sections`` and the objective of ``spec``."""
    camp = st.campaign() or {}
    return {
        "campaign": (camp.get("campaign") or camp).get("id", "not stated"),
        "store": str(st.root.resolve()) if st.is_local else st.url,
        "sections": f"reference {sections[0]}, treated {sections[1]}",
        "recordings": "; ".join(f"{r.id} sha256 {r.sha256}" for s in sections
                                for r in st.recordings(section=s)),
        "objective": (f"band levels {spec.bands_hz[0]:g}-{spec.bands_hz[1]:g} Hz "
                      + ("whitened by the estimated discrepancy + se^2 (after a first fit / "
                         f"sqrt(se^2 + {spec.model_error_db:g} dB^2))" if spec.posterior else
                         f"/ sqrt(se^2 + {spec.model_error_db:g} dB^2)")
                      + ", flight time (1 ms), ln sleeper/rail first-peak ratio (0.15), priors"),
        **({"holdout": ", ".join(spec.holdout)} if spec.holdout else {}),
    }
