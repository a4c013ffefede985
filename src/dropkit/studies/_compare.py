"""Model classes compared: each candidate parameter set calibrated, its evidence, and P(M | y).

A candidate is a parameter file: a model class of the track (its layer stack and layer models,
e.g. an isolated or an overlapping ballast pyramid, an under-sleeper pad or none, a Kelvin–Voigt
or a standard-linear-solid mat). :func:`compare_campaign` calibrates every candidate on the same
campaign with the same options (:func:`dropkit.studies._calibrate.calibrate_store`: the stage fits,
the discrepancy and the joint posterior), computes each one's log evidence
(:func:`dropkit.studies._evidence.log_evidence`) and the posterior model probabilities
``P(M_k | y) = Z_k P(M_k) / Σ_j Z_j P(M_j)`` (Lam, Hu & Wong 2014; Beck & Yuen 2004), equal prior
probabilities unless given.

Ranking (dropkit choice): the best candidate is *favoured* only when its ln Z exceeds every
other's by more than their combined error, ``2 √(δ_a² + δ_b²) + ε_a + ε_b`` (δ the sampler's
ln Z error, about a standard deviation; ε the emulator's largest error in ln L at posterior draws,
:func:`dropkit.studies._posterior.emulator_check`, a bound on what the emulator does to ln Z, added
as a systematic error); a candidate within it is *not distinguishable* from the best. The
evidence is conditional on each candidate's discrepancy at its maximum-likelihood σ_d, ℓ, ρ (a
plug-in that does not charge for those hyperparameters), and depends on the bounds of keys
without a prior, so the candidates must share the bounds and priors of their common keys
(:func:`check_candidates` refuses them otherwise).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from dropkit.errors import CalibrationError, CalibrationOptionError, DropkitError, OptionError
from dropkit.store._paramfiles import posterior_path_of, summary_path_of, treated_path_of
from dropkit.studies._calibrate import (
    CalibrationSpec,
    build_parameters,
    calibrate_store,
    campaign_header,
    evaluation_budget,
    validate_spec,
)
from dropkit.studies._calresult import CalibrationResult
from dropkit.studies._calset import output_paths, write_calibrated_params
from dropkit.studies._evidence import log_evidence, model_probabilities

#: the label of the base candidate when it is the shipped parameter set
SHIPPED = "shipped"
#: the sampler errors (standard deviations) a ln Z difference must exceed to rank
RANK_SIGMAS = 2.0
#: the nested sampler's posterior mean this many MCMC standard deviations from the MCMC's:
#: the evidence is unreliable (dropkit choice; the mean of 19 200 draws is known to ~0.05 sd)
SHIFT_MAX_SD = 3.0


@dataclass(frozen=True)
class Candidate:
    """One model class: its parameter file (None: the shipped set), label and output file."""

    name: str
    params_path: str | None
    out: Path


def _error_of(exc: DropkitError, path: str) -> DropkitError:
    """``exc`` naming the candidate it is about (an option error keeps its setting)."""
    if isinstance(exc, OptionError):
        return type(exc)(exc.setting, f"{exc.detail} (candidate {path})")
    return CalibrationOptionError("compare", f" {path}: {exc}")


def candidate_out(out: Path, name: str) -> Path:
    """Where a further candidate's calibration set goes: ``<out stem>.<name>.toml`` beside
    ``out`` (``params.toml`` and candidate ``isolated.toml`` → ``params.isolated.toml``)."""
    return out.with_name(f"{out.stem}.{name}{out.suffix or '.toml'}")


def _prior_of(spec: CalibrationSpec) -> dict[str, tuple[float, float, Any]]:
    p1, p2 = build_parameters(spec)
    return {p.key: (p.low, p.high, p.prior) for p in (*p1, *p2)}


def _same(a: tuple[float, float, Any], b: tuple[float, float, Any]) -> bool:
    def close(x: float, y: float) -> bool:
        return math.isclose(x, y, rel_tol=1e-9)

    if not (close(a[0], b[0]) and close(a[1], b[1])):
        return False
    if (a[2] is None) != (b[2] is None):
        return False
    return a[2] is None or (close(a[2][0], b[2][0]) and close(a[2][1], b[2][1]))


def check_candidates(spec: CalibrationSpec, others: Sequence[str | Path], out: str | Path
                     ) -> list[Candidate]:
    """The candidates (``spec.params_path`` first, then ``others``), checked before any work.

    Each candidate's file must exist and load, ``spec`` must apply to it
    (:func:`~dropkit.studies._calibrate.validate_spec`), keys it shares with the base must have
    the same bounds and prior, and the output names must be distinct and overwrite no
    candidate. Raises a one-line :class:`~dropkit.errors.CalibrationError` (setting
    ``compare``, or the option it is about) naming the candidate.
    """
    from dropkit.sim import load_params

    if not spec.posterior:
        raise CalibrationOptionError("compare", ": model classes are compared by their "
                                     "evidence, which needs the joint posterior")
    out = Path(out)
    base = spec.params_path
    cands = [Candidate(Path(base).stem if base else SHIPPED, base, out)]
    for other in others:
        path = str(other)
        if not Path(path).is_file():
            raise CalibrationOptionError("compare", f" {path}: no such parameter file")
        name = Path(path).stem
        cands.append(Candidate(name, path, candidate_out(out, name)))
    names = [c.name for c in cands]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise CalibrationOptionError("compare", f": two candidates are named {dup[0]!r} (the "
                                     "file stem names a candidate's output); rename one")
    files = {p.resolve() for c in cands for p in (c.out, treated_path_of(c.out),
                                                  summary_path_of(c.out),
                                                  posterior_path_of(c.out))}
    priors: dict[str, tuple[float, float, Any]] = {}
    for c in cands:
        where = c.params_path or SHIPPED
        if c.params_path and Path(c.params_path).resolve() in files:
            raise CalibrationOptionError("compare", f" {where}: a calibration output would "
                                         "overwrite it; choose another out")
        own = replace(spec, params_path=c.params_path)
        try:
            load_params(c.params_path)
            validate_spec(own)
            output_paths(c.out, c.params_path)
            mine = _prior_of(own)
        except DropkitError as exc:
            raise _error_of(exc, where) from None
        for k, v in mine.items():
            if k in priors and not _same(priors[k], v):
                lo, hi, pr = priors[k]
                raise CalibrationOptionError(
                    "compare", f" {where}: {k} has bounds {v[0]:g}:{v[1]:g}"
                    + (f", prior sigma_ln {v[2][1]:g}" if v[2] else "")
                    + f" against {lo:g}:{hi:g}" + (f", prior sigma_ln {pr[1]:g}" if pr else "")
                    + f" in {cands[0].params_path or SHIPPED}; the evidence depends on the "
                    "prior: state the key's bounds (and prior) so the candidates share them")
            priors.setdefault(k, v)
    return cands


def log_prior_odds_of(probabilities: Sequence[float]) -> list[float]:
    """ln of the candidates' prior probabilities (any positive weights; normalised).

    Raises
    ------
    CalibrationOptionError
        A weight that is not a finite number > 0 (setting ``log_prior_odds``).

    Examples
    --------
    >>> [round(v, 4) for v in log_prior_odds_of([1.0, 3.0])]
    [-1.3863, -0.2877]
    """
    bad = [v for v in probabilities if not (math.isfinite(v) and v > 0)]
    if bad:
        raise CalibrationOptionError("log_prior_odds", f" {bad[0]:g}: a prior probability "
                                     "must be a finite number > 0")
    total = math.fsum(probabilities)
    return [math.log(v / total) for v in probabilities]


def comparison_budget(spec: CalibrationSpec, candidates: Sequence[Candidate]) -> int:
    """Most section evaluations of all candidates' calibrations (the progress bar's total)."""
    return sum(evaluation_budget(replace(spec, params_path=c.params_path)) for c in candidates)


def rank(entries: Sequence[Mapping[str, Any]],
         log_prior_odds: Sequence[float] | None = None) -> list[dict[str, Any]]:
    """Probabilities and verdicts of candidates' evidences (module docstring).

    ``entries``: per candidate ``{"name", "log_z", "log_z_err", "log_likelihood_error"}``
    (nats) and optionally ``nested_vs_mcmc_shift_sd``. Returns them in order with
    ``probability``, ``log_bayes_factor`` (against the best) and ``verdict`` (*favoured*, *not
    distinguishable from NAME*, *disfavoured*; *unreliable evidence* above
    :data:`SHIFT_MAX_SD`, and then *not ranked* for the others when it is the best's).

    Examples
    --------
    >>> r = rank([{"name": "a", "log_z": -10.0, "log_z_err": 0.2, "log_likelihood_error": 0},
    ...           {"name": "b", "log_z": -14.0, "log_z_err": 0.2, "log_likelihood_error": 0}])
    >>> [(e["name"], round(e["probability"], 3), e["verdict"]) for e in r]
    [('a', 0.982, 'favoured'), ('b', 0.018, 'disfavoured')]
    """
    log_z = [float(e["log_z"]) for e in entries]
    prob = model_probabilities(log_z, log_prior_odds)
    best = max(range(len(entries)), key=lambda i: log_z[i] + (
        log_prior_odds[i] if log_prior_odds is not None else 0.0))
    b = entries[best]
    out = []
    close = []
    for i, e in enumerate(entries):
        err = (RANK_SIGMAS * math.hypot(e["log_z_err"], b["log_z_err"])
               + e["log_likelihood_error"] + b["log_likelihood_error"])
        diff = log_z[i] - log_z[best]
        row = dict(e) | {"probability": float(prob[i]), "log_bayes_factor": diff,
                         "rank_error": err if i != best else 0.0}
        if i != best and -diff <= err:
            close.append(e["name"])
            row["verdict"] = f"not distinguishable from {b['name']}"
        elif i != best:
            row["verdict"] = "disfavoured"
        out.append(row)
    out[best]["verdict"] = (f"not distinguishable from {', '.join(close)}" if close
                            else "favoured")
    for row in out:
        shift = row.get("nested_vs_mcmc_shift_sd")
        if shift is not None and shift > SHIFT_MAX_SD:
            row["verdict"] = (f"unreliable evidence (nested-sampling and MCMC posteriors "
                              f"{shift:.1f} sd apart)")
    if out[best]["verdict"].startswith("unreliable"):
        for row in out:
            if not row["verdict"].startswith("unreliable"):
                row["verdict"] = f"not ranked ({b['name']}'s evidence is unreliable)"
    return out


@dataclass(frozen=True)
class Comparison:
    """The candidates' calibrations and their ranking (``to_dict`` → ``"comparison"``)."""

    candidates: tuple[Candidate, ...]
    results: tuple[CalibrationResult, ...]
    ranking: tuple[Mapping[str, Any], ...]
    paths: tuple[tuple[Path, ...], ...]

    def to_dict(self) -> list[dict[str, Any]]:
        return [dict(r) | {"params": c.params_path or SHIPPED, "out": str(p[0])}
                for c, r, p in zip(self.candidates, self.ranking, self.paths, strict=True)]


def _entry(c: Candidate, result: CalibrationResult) -> dict[str, Any]:
    post = result.posterior
    assert post is not None  # check_candidates asked for the posterior
    ev = post.evidence
    return {"name": c.name, "log_z": ev["log_z"], "log_z_err": ev["log_z_err"],
            "laplace_log_z": ev["laplace_log_z"],
            "log_likelihood_error": post.emulator.get("log_likelihood_error_max", 0.0),
            "nested_vs_mcmc_shift_sd": ev.get("shift_sd_max"),
            "emulator_max_error_db": post.emulator.get("max_error_db"),
            "n_keys": len(post.keys),
            "discrepancy_sigma_db": {s: d["sigma_db"]
                                     for s, d in post.discrepancy["sections"].items()},
            "adequacy": post.adequacy["verdict"],
            "discrepancy": "plug-in: sigma_d, correlation length and position correlation at "
                           "their maximum-likelihood values per candidate"}


def _check_same_data(cands: Sequence[Candidate], results: Sequence[CalibrationResult]) -> None:
    """Evidences compare only over the same data: the same sections and residuals."""
    def data(r: CalibrationResult) -> tuple[tuple[str, int], ...]:
        assert r.posterior is not None and r.posterior.model is not None
        return tuple((e.targets.section, e.value.size) for e in r.posterior.model.emulators)

    first = data(results[0])
    for c, r in zip(cands[1:], results[1:], strict=True):
        if data(r) != first:
            raise CalibrationError(f"{c.params_path}: fitted to other data than "
                                   f"{cands[0].params_path or SHIPPED} (sections and residuals "
                                   f"{data(r)} against {first}); its evidence does not compare")


def compare_campaign(store: Any, spec: CalibrationSpec, others: Sequence[str | Path],
                     out: str | Path, *, reference: str | None = None,
                     treated: str | None = None, scheduler: str | None = None, workers: int = 0,
                     log_prior_odds: Sequence[float] | None = None,
                     on_evaluations: Callable[[int, float], None] | None = None,
                     on_candidate: Callable[[int, Candidate], None] | None = None,
                     ) -> Comparison:
    """Calibrate the campaign with each candidate parameter set and rank them by evidence.

    Parameters
    ----------
    store : Store or path
        The campaign's store.
    spec : CalibrationSpec
        The calibration options, shared by all candidates; ``spec.params_path`` is the first
        candidate (None: the shipped set).
    others : sequence of paths
        The further candidates' parameter files.
    out : path
        The first candidate's calibration set (``params.toml``); a further candidate's goes
        beside it (:func:`candidate_out`).
    reference, treated, scheduler, workers
        As :func:`dropkit.studies._calibrate.calibrate_campaign` (one cluster for all).
    log_prior_odds : sequence of float, optional
        ln prior probabilities of the candidates (up to a constant; default equal).
    on_evaluations : callable, optional
        Called with (new evaluations, best χ² so far) after each batch.
    on_candidate : callable, optional
        Called with (index, candidate) as each candidate's calibration starts.

    Returns
    -------
    Comparison
        Every candidate's result, its ranking entry and its written files. Nothing is
        written until every candidate is calibrated; bad input is refused before any work
        (:func:`check_candidates`).
    """
    from functools import partial

    from dropkit.store import Store
    from dropkit.studies._calibrate import dask_evaluator, serial_evaluator
    from dropkit.studies._engine import optional_client

    cands = check_candidates(spec, others, out)
    if log_prior_odds is not None and len(log_prior_odds) != len(cands):
        raise CalibrationOptionError("log_prior_odds", f": {len(log_prior_odds)} values for "
                                     f"{len(cands)} candidates")
    st = store if isinstance(store, Store) else Store.existing(store)
    results, headers = [], []
    with optional_client(scheduler, workers) as client:
        evaluator = serial_evaluator if client is None else partial(dask_evaluator, client=client)
        for i, c in enumerate(cands):
            if on_candidate is not None:
                on_candidate(i, c)
            own = replace(spec, params_path=c.params_path)
            try:
                result, a_ref, a_tr = calibrate_store(st, own, reference=reference,
                                                      treated=treated, evaluator=evaluator,
                                                      on_evaluations=on_evaluations)
            except CalibrationError as exc:
                raise _error_of(exc, c.params_path or SHIPPED) from None
            post = result.posterior
            assert post is not None and post.model is not None
            ev = log_evidence(post.model, start=post.median_log, seed=spec.seed,
                              reference_draws=post.draws_log)
            results.append(replace(result, posterior=post.with_checks(evidence=ev.to_dict())))
            headers.append(campaign_header(st, own, (a_ref.section, a_tr.section)))
    _check_same_data(cands, results)
    ranking = rank([_entry(c, r) for c, r in zip(cands, results, strict=True)], log_prior_odds)
    paths, final = [], []
    for c, r, h, row in zip(cands, results, headers, ranking, strict=True):
        post = r.posterior
        assert post is not None
        ev = dict(post.evidence) | {
            "probability": row["probability"], "verdict": row["verdict"],
            "compared_with": [{"name": o["name"], "params": d.params_path or SHIPPED,
                               "log_z": o["log_z"], "probability": o["probability"]}
                              for d, o in zip(cands, ranking, strict=True) if d is not c]}
        final.append(replace(r, posterior=post.with_checks(evidence=ev)))
        paths.append(tuple(write_calibrated_params(final[-1], c.out, params_path=c.params_path,
                                                   header=h | {"model class": c.name})))
    return Comparison(tuple(cands), tuple(final), tuple(ranking), tuple(paths))


def comparison_summary(comparison: Comparison) -> list[Any]:
    """What ``dropkit calibrate --compare`` prints: the candidates' table and the reading."""
    from dropkit.tables import Col, Table

    rows = []
    for r in comparison.to_dict():
        sig = ", ".join(f"{s} {v:.2f}" for s, v in r["discrepancy_sigma_db"].items())
        rows.append([r["name"], r["params"], str(r["n_keys"]),
                     f"{r['log_z']:.2f} ± {r['log_z_err']:.2f}",
                     f"{r['log_likelihood_error']:.2f}", f"{r['probability']:.3f}",
                     sig, r["adequacy"], r["verdict"]])
    out: list[Any] = [Table(
        "model classes compared (log evidence, nats)",
        [Col("candidate", no_wrap=True), "parameters", "keys", "ln Z ± err", "emulator ln L err",
         "probability", "discrepancy sigma dB", "adequacy", "verdict"], rows)]
    out.append("ln Z: nested sampling (dynesty) on each candidate's emulator of the targets, "
               "prior uniform in ln(value) within the bounds (log-normal where given): it "
               "depends on those bounds. The discrepancy is a plug-in at its maximum-likelihood "
               "values per candidate, not integrated over; a difference within 2 sampler errors "
               "plus the emulators' ln L errors is not distinguishable.")
    return out
