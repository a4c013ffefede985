"""The sign-off report: template data, figures, acceptance criteria and the Typst rendering.

Public API (imported lazily so that ``import dropkit.report`` stays cheap)::

    from dropkit.report import ReportRequest, build_report, assemble_report, render_pdf
    from dropkit.report import Section, ReportContext   # a report section of one's own

- :mod:`~dropkit.report.pipeline` — store → DSP (→ simulator) → template data → PDF: it builds
  the data of each section the template lists (``report.toml``), in order;
- :mod:`~dropkit.report.sections` — one module per report section (``SECTION = Section(...)``,
  found by :func:`dropkit.plugins.discover`), each with its schema fragment and its
  ``templates/sections/<name>.typ``; :mod:`~dropkit.report.context` — what they receive;
- :mod:`~dropkit.report._prediction` — the predicted insertion loss (stored or simulated) and
  the model's receptance check;
- :mod:`~dropkit.report._data` — one pure builder per report section (IL numbers copied from
  ``InsertionLoss.to_dict()``, i.e. ``dropkit il --json``);
- :mod:`~dropkit.report._criteria` — acceptance criteria TOML and the PASS / FAIL / INCONCLUSIVE
  decision rule;
- :mod:`~dropkit.report._quality` — the data-quality section (SNR and why bands are
  unreliable, clipping, assumed units, repeatability);
- :mod:`~dropkit.plot._figures` — deterministic SVG figures (text as paths), drawn panel by
  panel; :mod:`~dropkit.plot` draws the same panels for the notebook ``.plot()``
  methods;
- :mod:`~dropkit.report.render` — Typst compilation, atomic write, timestamps;
- :mod:`~dropkit.report.schema` — the template data as a JSON Schema (``schema.json``);
- :mod:`~dropkit.report._provenance` — input hashes, versions, git commit, command.
"""

from __future__ import annotations

from dropkit._lazy import lazy_exports

_EXPORTS = {
    "ReportRequest": "pipeline",
    "ReportOutcome": "pipeline",
    "AssembledReport": "pipeline",
    "build_report": "pipeline",
    "assemble_report": "pipeline",
    "render_pdf": "render",
    "Section": "_section",
    "ReportContext": "context",
}


__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
