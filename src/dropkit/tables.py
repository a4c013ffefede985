"""The tables results print: the same rows on a terminal, in a pipe and in a notebook.

A :class:`Table` is what a result's ``tables()`` returns (e.g.
:meth:`dropkit.dsp.InsertionLoss.tables`) and what ``dropkit`` prints: rich renders it
(``__rich__``: ``rich.print(table)`` in a notebook too) and :meth:`Table.to_tsv` gives
tab-separated text under a ``# title`` line (``pandas.read_csv(sep="\\t", comment="#")`` reads
it). Cells are plain text or :class:`rich.text.Text`, never parsed as markup, so ``onset [s]`` or
``[m/N]`` print as written. A band flagged unreliable carries :data:`UNRELIABLE_MARK` in its text
(dim on a terminal as well), so the flag survives a pipe (dropkit choice: words, not colour).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from rich.text import Text

#: appended to a value of an unreliable band (SNR below threshold, unresolved noise, clipped)
UNRELIABLE_MARK = "*"
UNRELIABLE_NOTE = (f"{UNRELIABLE_MARK} unreliable band (SNR below the threshold, noise not "
                   "resolved, or clipped)")


@dataclass(frozen=True)
class Col:
    """A table column: its header (plain text) and whether numbers align right."""

    header: str
    right: bool = False


def mark(text: str, reliable: bool) -> Text:
    """``text`` as a cell, with :data:`UNRELIABLE_MARK` and dim style when not ``reliable``."""
    return Text(text) if reliable else Text(text + UNRELIABLE_MARK, style="dim")


def fmt(value: float | None, spec: str = ".1f") -> str:
    """``value`` formatted, or "–" for a missing value."""
    return "–" if value is None else format(value, spec)


@dataclass(frozen=True)
class Table:
    """A titled table; ``columns`` are :class:`Col` or plain headers, cells str or Text."""

    title: str
    columns: Sequence[Col | str]
    rows: Sequence[Sequence[str | Text]]
    notes: Sequence[str] = ()

    @property
    def cols(self) -> list[Col]:
        return [c if isinstance(c, Col) else Col(c) for c in self.columns]

    def to_tsv(self) -> str:
        """Tab-separated lines: ``# title``, the headers, the rows, ``# note`` lines."""
        def text(c: str | Text) -> str:
            s = c.plain if isinstance(c, Text) else str(c)
            return s.replace("\t", " ").replace("\n", " ")

        return "\n".join([f"# {self.title}", "\t".join(c.header for c in self.cols),
                          *("\t".join(map(text, r)) for r in self.rows),
                          *(f"# {n}" for n in self.notes)]) + "\n"

    def __rich__(self) -> Any:
        from rich.console import Group
        from rich.table import Table as RichTable

        table = RichTable(title=Text(self.title))
        for c in self.cols:
            table.add_column(Text(c.header), justify="right" if c.right else "left",
                             overflow="fold")
        for r in self.rows:
            table.add_row(*(c if isinstance(c, Text) else Text(str(c)) for c in r))
        return Group(table, *(Text(n, style="dim") for n in self.notes))
