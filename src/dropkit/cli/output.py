"""What the commands print: tables, lines and warnings that read the same on a terminal and in a
pipe.

- No text is ever parsed as rich markup: cells, titles, headers and messages are
  :class:`rich.text.Text`, so ``onset [s]`` or ``[m/N]`` print as written.
- On a terminal a table is a rich table; when stdout is not a terminal (or with ``--plain``) it is
  tab-separated text, one line per row and never folded, under a ``# title`` line (read it with
  ``pandas.read_csv(sep="\\t", comment="#")``).
- A band flagged unreliable carries :data:`UNRELIABLE_MARK` in its text (dim on a terminal as
  well), so the flag survives a pipe.
- Warnings and errors go to stderr.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from rich.console import Console
from rich.text import Text

console = Console()
err_console = Console(stderr=True)

#: appended to a value of an unreliable band (SNR below threshold, unresolved noise, clipped)
UNRELIABLE_MARK = "*"
UNRELIABLE_NOTE = (f"{UNRELIABLE_MARK} unreliable band (SNR below the threshold, noise not "
                   "resolved, or clipped)")

_state = {"plain": False}


def set_plain(plain: bool) -> None:
    """Force plain tab-separated output (``--plain``); otherwise plain only off a terminal."""
    _state["plain"] = plain


def is_plain() -> bool:
    """Plain output: asked for with ``--plain``, or stdout is not a terminal."""
    return _state["plain"] or not console.is_terminal


@dataclass(frozen=True)
class Col:
    """A table column: its header (plain text) and whether numbers align right."""

    header: str
    right: bool = False


Cell = str | Text


def mark(text: str, reliable: bool) -> Text:
    """``text`` as a cell, with :data:`UNRELIABLE_MARK` and dim style when not ``reliable``."""
    if reliable:
        return Text(text)
    return Text(text + UNRELIABLE_MARK, style="dim")


def styled(text: str, style: str) -> Text:
    """``text`` in a rich style (colour on a terminal only; the words carry the meaning)."""
    return Text(text, style=style)


def _plain(cell: Cell) -> str:
    s = cell.plain if isinstance(cell, Text) else str(cell)
    return s.replace("\t", " ").replace("\n", " ")


def print_table(title: str, columns: Sequence[str | Col], rows: Iterable[Sequence[Cell]], *,
                notes: Sequence[str] = ()) -> None:
    """Print a table: rich on a terminal, tab-separated otherwise (see the module docstring)."""
    cols = [c if isinstance(c, Col) else Col(c) for c in columns]
    rows = [list(r) for r in rows]
    if is_plain():
        out = [f"# {title}", "\t".join(c.header for c in cols)]
        out += ["\t".join(_plain(c) for c in r) for r in rows]
        out += [f"# {n}" for n in notes]
        sys.stdout.write("\n".join(out) + "\n")
        sys.stdout.flush()
        return
    from rich.table import Table

    table = Table(title=Text(title))
    for c in cols:
        table.add_column(Text(c.header), justify="right" if c.right else "left",
                         overflow="fold")
    for r in rows:
        table.add_row(*(c if isinstance(c, Text) else Text(str(c)) for c in r))
    console.print(table)
    for n in notes:
        console.print(Text(n, style="dim"))


def say(message: str | Text) -> None:
    """One line on stdout, never parsed as markup (not wrapped when piped)."""
    if is_plain():
        sys.stdout.write((message.plain if isinstance(message, Text) else message) + "\n")
        sys.stdout.flush()
        return
    console.print(message if isinstance(message, Text) else Text(message))


def warn(message: str) -> None:
    """``warning: …`` on stderr."""
    err_console.print(Text.assemble(("warning:", "yellow"), " ", message), soft_wrap=True)


def error(message: str) -> None:
    """``error: …`` on stderr."""
    err_console.print(Text.assemble(("error:", "bold red"), " ", message), soft_wrap=True)
