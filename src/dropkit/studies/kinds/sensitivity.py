"""The Sobol sensitivity kind (``dropkit sensitivity``; :mod:`dropkit.studies._sensitivity`).

Settings (the fields of :class:`~dropkit.studies._sensitivity.SensitivitySpec`): ``params``
(repeatable ``section.key=LOW:HIGH[:log|:lin]``; a range is required here: the default ranges
of ``dropkit sensitivity --param KEY`` need the parameter set), ``base_n``, ``seed``,
``duration_s``, ``window_length_s``. The generic command draws no chart (``dropkit
sensitivity`` does).
"""

from __future__ import annotations

from typing import Any

from dropkit.studies import _sensitivity as sensitivity
from dropkit.studies._tasks import sim_meta
from dropkit.studies.kind import Settings, StudyKind
from dropkit.studies.kinds import sim_settings


def parse(s: Settings, overrides: tuple[tuple[str, str], ...]) -> sensitivity.SensitivitySpec:
    """:class:`SensitivitySpec` from named settings (defaults as ``dropkit sensitivity``)."""
    return sensitivity.SensitivitySpec(
        factors=tuple(sensitivity.parse_factor(p) for p in s.items("params")),
        base_n=s.integer("base_n", 64), seed=s.integer("seed", 0), overrides=overrides,
        sim=sim_settings(s))


def summarize(run: Any, spec: sensitivity.SensitivitySpec) -> sensitivity.SensitivityResult:
    return sensitivity.result_of(run, spec)


KIND = StudyKind(
    name="sensitivity",
    help="Sobol first-order and total indices of the IL and levels per band and position.",
    parse=parse, chunk=sensitivity.sensitivity_chunk, summarize=summarize,
    prepare=sensitivity.prepare, meta=sim_meta)
