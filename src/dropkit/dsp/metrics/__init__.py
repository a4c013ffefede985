"""Metrics: numbers computed per drop from the analysed window and summarised per section.

A metric is one module of this package (or a plugin module, :mod:`dropkit.plugins`) that
declares ``METRIC = Metric(...)``: its name (the key it is written under in ``analyze --json``,
in each recording and in each section), its unit, what it computes per drop from a
:class:`MetricInput`, how the drops of a section are summarised (default
:func:`mean_per_position`), and how values turn into JSON, table rows (CSV / Parquet /
pandas) and the text table of ``dropkit analyze``. The results serialise every registered
metric the same way (:mod:`dropkit.dsp._results`); nothing else needs an edit.

Examples
--------
>>> from dropkit.dsp.metrics import metrics
>>> [m.name for m in metrics()][:1]
['peak_table']
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from dropkit.dsp._impacts import Impacts
from dropkit.dsp._levels import BandLevels
from dropkit.dsp._settings import AnalysisSettings
from dropkit.plugins import discover
from dropkit.recording import Recording
from dropkit.tables import Col, Table, fmt

#: keys the recordings and sections of ``analyze --json`` already use: no metric may take them
RESERVED_NAMES = frozenset({
    "id", "section", "drop", "fs_hz", "flags", "trigger_channel", "noise_sigma_m_s2",
    "n_impacts", "impacts", "clipped", "unpositioned", "positions", "n_drops", "drop_ids",
    "excluded", "method", "method_description", "level", "averaging", "window", "bands",
})


@dataclass(frozen=True)
class MetricInput:
    """What a metric sees of one analysed drop.

    Attributes
    ----------
    recording : Recording
        The whole record (NaN gaps filled), SI units.
    window : Recording
        The event window cut from it (DC removed; ``settings.window``).
    impacts : Impacts
        The impacts found in it.
    levels : mapping level key → BandLevels
        Event-window band levels per position (and quantity:
        :func:`~dropkit.dsp._event.level_key`).
    rows : mapping level key → int
        The channel row of ``recording`` and ``window`` each level was taken from.
    settings : AnalysisSettings
        The settings of the analysis.

    Examples
    --------
    What :func:`~dropkit.dsp.analyze_recording` hands a metric, here built by hand for the
    rail channel of the synthetic drop:

    >>> from dropkit.dsp import (AnalysisSettings, MetricInput, band_levels, detect_impacts,
    ...                          event_window, synthetic_drop, third_octave_bands)
    >>> rec = synthetic_drop()
    >>> imp = detect_impacts(rec)
    >>> win = event_window(rec, onset_s=imp.first_onset_s, pre_s=0.05, length_s=1.0)
    >>> rail = band_levels(win.data[0], fs_hz=win.fs_hz, bands=third_octave_bands(10, 1000))
    >>> data = MetricInput(recording=rec, window=win, impacts=imp, levels={"rail": rail},
    ...                    rows={"rail": 0}, settings=AnalysisSettings())
    >>> data.window.n_samples, len(data.impacts), data.rows
    (10000, 4, {'rail': 0})
    """

    recording: Recording
    window: Recording
    impacts: Impacts
    levels: Mapping[str, BandLevels]
    rows: Mapping[str, int]
    settings: AnalysisSettings


def mean_per_position(values: Sequence[Mapping[str, float]], drop_ids: Sequence[str]
                      ) -> dict[str, dict[str, Any]]:
    """Arithmetic mean over drops per position of per-drop ``{position: value}`` (dropkit
    choice for a metric that does not say otherwise): ``{position: {"mean", "n_drops",
    "per_drop": {drop id: value}}}``; a position missing in a drop is left out of its mean."""
    positions: list[str] = []
    for v in values:
        positions.extend(p for p in v if p not in positions)
    out = {}
    for p in positions:
        per = {i: float(v[p]) for v, i in zip(values, drop_ids, strict=True) if p in v}
        out[p] = {"mean": float(np.mean(list(per.values()))), "n_drops": len(per),
                  "per_drop": per}
    return out


def position_rows(summary: Mapping[str, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Rows ``{"position", "mean", "n_drops"}`` of a :func:`mean_per_position` summary."""
    return [{"position": p, "mean": v["mean"], "n_drops": v["n_drops"]}
            for p, v in summary.items()]


def _identity(value: Any) -> Any:
    return value


@dataclass(frozen=True)
class Metric:
    """A number (or small table) computed per drop and summarised per section.

    Attributes
    ----------
    name : str
        Identifier and JSON key (in each recording and in each section of ``analyze --json``).
    description : str
        One line: what it is (the title of its text table).
    unit : str
        Unit of its values (SI).
    compute : callable MetricInput → value
        The per-drop value, e.g. ``{position: float}``.
    summarize : callable (values, drop ids) → value
        The section value from the drops' values (default :func:`mean_per_position`).
    drop_json : callable or None
        Per-drop value → JSON (default: as is); None keeps it out of the recording's JSON.
    section_json : callable
        Section value → JSON (default: as is).
    rows : callable
        Section value → table rows (dicts of scalars): CSV, Parquet, pandas and the text table
        (default :func:`position_rows`).
    table : callable or None
        ``(section name, section value) → Table`` for ``dropkit analyze``; default a table of
        :attr:`rows`.

    Examples
    --------
    A metric of the largest ``|a|`` in the event window per position, m/s², applied to the
    synthetic drop (rail amplitude 2960 m/s²) and summarised with a second drop:

    >>> import numpy as np
    >>> from dropkit.dsp import Metric
    >>> peak = Metric("window_peak", "largest |a| in the event window", "m/s²",
    ...               compute=lambda d: {p: float(np.abs(d.window.data[r]).max())
    ...                                  for p, r in d.rows.items()})

    The input needs only what this metric reads, the window and its rows (no band levels;
    a full one is in :class:`MetricInput`'s example):

    >>> from dropkit.dsp import (AnalysisSettings, MetricInput, detect_impacts, event_window,
    ...                          synthetic_drop)
    >>> rec = synthetic_drop()
    >>> imp = detect_impacts(rec)
    >>> first = peak.compute(MetricInput(
    ...     recording=rec, impacts=imp, levels={}, rows={"rail": 0}, settings=AnalysisSettings(),
    ...     window=event_window(rec, onset_s=imp.first_onset_s, pre_s=0.05, length_s=1.0)))
    >>> round(first["rail"])
    2961
    >>> summary = peak.summarize([first, {"rail": 3000.0}], ["synthetic-01", "synthetic-02"])
    >>> round(summary["rail"]["mean"]), summary["rail"]["n_drops"]
    (2980, 2)
    >>> peak.text_table("synthetic", summary).title
    'section synthetic: largest |a| in the event window, m/s²'
    """

    name: str
    description: str
    unit: str
    compute: Callable[[MetricInput], Any]
    summarize: Callable[[Sequence[Any], Sequence[str]], Any] = mean_per_position
    drop_json: Callable[[Any], Any] | None = _identity
    section_json: Callable[[Any], Any] = _identity
    rows: Callable[[Any], list[dict[str, Any]]] = position_rows
    table: Callable[[str, Any], Table] | None = None

    def text_table(self, section: str, value: Any) -> Table:
        """The metric's table for ``dropkit analyze`` (its own, or one of its rows)."""
        if self.table is not None:
            return self.table(section, value)
        rows = self.rows(value)
        cols = list(rows[0]) if rows else ["position"]
        return Table(f"section {section}: {self.description}, {self.unit}",
                     [c if i == 0 else Col(c, True) for i, c in enumerate(cols)],
                     [[v if isinstance(v, str) else fmt(v, ".4g") for v in r.values()]
                      for r in rows])


def metrics() -> tuple[Metric, ...]:
    """Every registered metric: this package's modules by name, then entry points and
    ``DROPKIT_PLUGINS`` modules (:func:`dropkit.plugins.discover`)."""
    found = discover("metrics", __name__, "METRIC", entry_type=Metric, key="name",
                     reserved=RESERVED_NAMES)
    return tuple(entry for _, entry in found)
