"""The posterior-predictive kind (``dropkit montecarlo --posterior p.toml``;
:mod:`dropkit.studies._predictive`).

Settings (the fields of :class:`~dropkit.studies._predictive.PosteriorSpec`): ``n``, ``seed``,
``discrepancy``, ``duration_s``, ``window_length_s``; the calibrated parameter set is the
study's parameter file (``--params p.toml``), its posterior samples found beside it.
"""

from __future__ import annotations

from typing import Any

from dropkit.studies import _predictive as predictive
from dropkit.studies import montecarlo
from dropkit.studies.kind import Settings, StudyKind
from dropkit.studies.kinds import sim_settings


def parse(s: Settings, overrides: tuple[tuple[str, str], ...]) -> predictive.PosteriorSpec:
    """:class:`PosteriorSpec` from named settings (defaults as ``dropkit montecarlo
    --posterior``)."""
    return predictive.PosteriorSpec(
        n=s.integer("n", 0), seed=s.integer("seed", 0),
        discrepancy=s.flag("discrepancy", True), overrides=overrides, sim=sim_settings(s))


def summarize(run: Any, spec: predictive.PosteriorSpec) -> montecarlo.MonteCarloResult:
    return montecarlo.result_of(run, spec)


KIND = StudyKind(
    name="posterior",
    help="Posterior-predictive IL p5/p50/p95 of a calibrated model (its posterior and "
         "discrepancy).",
    parse=parse, chunk=predictive.predictive_chunk, summarize=summarize,
    prepare=predictive.prepare, meta=predictive.predictive_meta,
    check_store=predictive.check_store)
