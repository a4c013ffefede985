"""What the commands print: tables (:class:`dropkit.tables.Table`), lines and warnings that read
the same on a terminal and in a pipe.

- On a terminal a table is a rich table; when stdout is not a terminal (or with ``--plain``) it is
  tab-separated text, one line per row and never folded, under a ``# title`` line.
- No text is ever parsed as rich markup: ``onset [s]`` or ``[m/N]`` print as written.
- Warnings and errors go to stderr.
"""

from __future__ import annotations

import sys

from rich.console import Console
from rich.text import Text

from dropkit.tables import Table

console = Console()
err_console = Console(stderr=True)

_state = {"plain": False}


def set_plain(plain: bool) -> None:
    """Force plain tab-separated output (``--plain``); otherwise plain only off a terminal."""
    _state["plain"] = plain


def is_plain() -> bool:
    """Plain output: asked for with ``--plain``, or stdout is not a terminal."""
    return _state["plain"] or not console.is_terminal


def say(*items: str | Text | Table) -> None:
    """Tables and lines on stdout (tab-separated tables when plain), never parsed as markup."""
    for item in items:
        if not is_plain():
            console.print(item if isinstance(item, Text | Table) else Text(item))
            continue
        if isinstance(item, Table):
            sys.stdout.write(item.to_tsv())
        else:
            sys.stdout.write((item.plain if isinstance(item, Text) else item) + "\n")
        sys.stdout.flush()


def warn(message: str) -> None:
    """``warning: …`` on stderr."""
    err_console.print(Text.assemble(("warning:", "yellow"), " ", message), soft_wrap=True)


def note(message: str) -> None:
    """``note: …`` on stderr (something to know, not a problem)."""
    err_console.print(Text.assemble(("note:", "cyan"), " ", message), soft_wrap=True)


def error(message: str) -> None:
    """``error: …`` on stderr."""
    err_console.print(Text.assemble(("error:", "bold red"), " ", message), soft_wrap=True)
