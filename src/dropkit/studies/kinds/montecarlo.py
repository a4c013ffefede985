"""The Monte Carlo kind (``dropkit montecarlo``; :mod:`dropkit.studies.montecarlo`).

Settings (the fields of :class:`~dropkit.studies.spec.MonteCarloSpec`): ``n``, ``seed``,
``covs`` (repeatable ``section.key=COV``), ``per_support``, ``hanging_fraction``,
``hanging_factor``, ``drop_height_sd_m``, ``paired``, ``duration_s``, ``window_length_s``.
"""

from __future__ import annotations

from typing import Any

from dropkit.studies import _tasks as tasks
from dropkit.studies import montecarlo
from dropkit.studies.kind import Settings, StudyKind
from dropkit.studies.kinds import sim_settings
from dropkit.studies.spec import MonteCarloSpec, parse_cov


def parse(s: Settings, overrides: tuple[tuple[str, str], ...]) -> MonteCarloSpec:
    """:class:`MonteCarloSpec` from named settings (defaults as ``dropkit montecarlo``)."""
    return MonteCarloSpec(
        n=s.integer("n", 0), seed=s.integer("seed", 0),
        covs=tuple(parse_cov(c) for c in s.items("covs")),
        per_support=s.flag("per_support", True),
        hanging_fraction=s.number("hanging_fraction", 0.0),
        hanging_factor=s.number("hanging_factor", 0.1),
        drop_height_sd_m=s.number("drop_height_sd_m", 0.0), paired=s.flag("paired", True),
        overrides=overrides, sim=sim_settings(s))


def summarize(run: Any, spec: MonteCarloSpec) -> montecarlo.MonteCarloResult:
    return montecarlo.result_of(run, spec)


KIND = StudyKind(
    name="montecarlo",
    help="Monte Carlo of track variability: predicted IL p5/p50/p95 per position and band.",
    parse=parse, chunk=tasks.montecarlo_chunk, summarize=summarize,
    prepare=montecarlo.prepare_params, meta=tasks.sim_meta)
