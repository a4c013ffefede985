"""The design-sweep kind (``dropkit sweep``; :mod:`dropkit.studies.sweep`).

Settings (the fields of :class:`~dropkit.studies.spec.SweepSpec`): ``params`` (one or two
``section.key=LOW:HIGH:N[:log]``), ``metrics`` (repeatable), ``target``, ``position``,
``duration_s``, ``window_length_s``. The generic command draws no chart (``dropkit sweep``
does).
"""

from __future__ import annotations

from typing import Any

from dropkit.studies import _tasks as tasks
from dropkit.studies import sweep
from dropkit.studies.kind import Settings, StudyKind
from dropkit.studies.kinds import sim_settings
from dropkit.studies.spec import SweepSpec, parse_metric, parse_range, parse_target


def parse(s: Settings, overrides: tuple[tuple[str, str], ...]) -> SweepSpec:
    """:class:`SweepSpec` from named settings (defaults as ``dropkit sweep``)."""
    target = s.text("target")
    return SweepSpec(
        params=tuple(parse_range(p) for p in s.items("params")),
        metrics=tuple(parse_metric(m) for m in s.items("metrics")),
        target=None if target is None else parse_target(target),
        position=s.text("position", "rail") or "rail", overrides=overrides, sim=sim_settings(s))


def summarize(run: Any, spec: SweepSpec) -> sweep.SweepResult:
    return sweep.result_of(run, spec)


def prepare(spec: SweepSpec, params_file: Any) -> Any:
    return sweep.check_params(spec, params_file)


KIND = StudyKind(
    name="sweep",
    help="Design sweep: IL and metrics on a grid of one or two parameters.",
    parse=parse, chunk=tasks.sweep_chunk, summarize=summarize, prepare=prepare,
    meta=tasks.sim_meta)
