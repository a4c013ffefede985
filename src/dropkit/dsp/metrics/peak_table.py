"""Hou et al. Table 2: the first peak of the first and second impact per position and their
ratio, over the drops of a section (:func:`dropkit.dsp._impacts.peak_table`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from dropkit.dsp._impacts import Impacts, PeakTable, peak_table
from dropkit.dsp.metrics import Metric, MetricInput
from dropkit.tables import Col, Table, fmt


def _impacts(data: MetricInput) -> Impacts:
    return data.impacts


def _summarize(values: Sequence[Impacts], drop_ids: Sequence[str]) -> PeakTable:
    """Table 2 without a row for ``other``: peaks of channels of unknown position, mixed."""
    table = peak_table(values)
    return PeakTable(rows={p: r for p, r in table.rows.items() if p != "other"})


def _rows(table: PeakTable) -> list[dict[str, Any]]:
    return [{"position": p, "first_m_s2": r.first_m_s2, "second_m_s2": r.second_m_s2,
             "ratio": r.ratio, "n_drops": r.n_drops} for p, r in table.rows.items()]


def _table(section: str, table: PeakTable) -> Table:
    return Table(
        f"section {section}: Table 2 (|first peak| of impacts 1 and 2, m/s²)",
        ["position", Col("1st impact [m/s²]", True), Col("2nd impact [m/s²]", True),
         Col("ratio", True), Col("drops", True)],
        [[r["position"], fmt(r["first_m_s2"], ".2f"), fmt(r["second_m_s2"], ".2f"),
          fmt(r["ratio"], ".2f"), str(r["n_drops"])] for r in _rows(table)])


METRIC = Metric(
    name="peak_table",
    description="Table 2 (|first peak| of impacts 1 and 2)",
    unit="m/s²",
    compute=_impacts,
    summarize=_summarize,
    drop_json=None,  # the drop's impacts are in its "impacts" entry already
    section_json=PeakTable.to_dict,
    rows=_rows,
    table=_table,
)
