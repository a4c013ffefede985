"""The one progress bar: a transient rich progress bar around a block of work.

A shared leaf (rank 0), so that both the study engine and the CLI build their bars here; the
caller picks the columns (rich's defaults without any), the console and whether a bar is shown
at all (the CLI: only on an interactive terminal, never with ``--json``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any


@contextmanager
def progress_bar(description: str, total: float | None = None, *columns: Any,
                 console: Any = None, completed: float = 0, enabled: bool = True
                 ) -> Iterator[Callable[..., None]]:
    """A transient rich progress bar (one task) while the block runs.

    Parameters
    ----------
    description : str
        The task's description (``{task.description}`` in a column).
    total : float or None
        Steps to do; ``None`` for an open-ended task (a spinner).
    *columns
        rich ``ProgressColumn`` objects or format strings; rich's default columns without any.
    console : rich.console.Console, optional
        Where the bar is drawn (rich's default console without one).
    completed : float
        Steps already done (a resumed study).
    enabled : bool
        ``False``: no bar, and the update function does nothing.

    Yields
    ------
    callable
        ``update(**fields)``: rich's ``Progress.update`` of the task (``advance=``,
        ``completed=``, ``description=``, …).

    Examples
    --------
    >>> with progress_bar("items", 3, enabled=False) as update:
    ...     update(advance=1)
    """
    if not enabled:
        yield lambda **_fields: None
        return
    from rich.progress import Progress

    with Progress(*columns, console=console, transient=True) as bar:
        task = bar.add_task(description, total=total, completed=completed)
        yield lambda **fields: bar.update(task, **fields)
