"""`dropkit query`: read-only SQL across every campaign of the store, a thin layer over
:func:`dropkit.store._query.run_query`."""

from __future__ import annotations

import csv
import io
import sys
from pathlib import Path
from typing import Annotated

import typer

from dropkit.cli import opts
from dropkit.cli.app import app, emit
from dropkit.cli.output import say, warn
from dropkit.errors import DropkitError


def _csv_text(columns: list[str], records: list[dict]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows({k: "" if v is None else v for k, v in r.items()} for r in records)
    return buf.getvalue()


@app.command("query")
def query(
    sql: Annotated[str, typer.Argument(
        metavar="SQL", help="One SELECT (WITH, FROM, DESCRIBE, SHOW, EXPLAIN) statement over "
                            "the views campaigns, sections, recordings, channels, "
                            "band_levels, insertion_loss, results.", show_default=False)],
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    csv_out: Annotated[str | None, typer.Option(
        "--csv", metavar="FILE", help="Write the rows as CSV to FILE ('-': stdout).")] = None,
    json_out: opts.JsonOpt = False,
) -> None:
    """Read-only SQL (DuckDB) over every campaign of the store: the catalog and the results
    saved by analyze/il --save."""
    from dropkit.store._files import write_atomic
    from dropkit.store._query import run_query

    if csv_out is not None and json_out:
        raise DropkitError("give either --json or --csv FILE, not both")
    st = opts.open_store(store, read_only=True)
    try:
        result = run_query(st, sql)
    finally:
        st.close()
    for note in result.notes:
        warn(note)
    if csv_out is None:
        emit(result.records(), json_out, lambda _: say(result.table()))
        return
    text = _csv_text(result.columns, result.records())
    if csv_out == "-":
        sys.stdout.write(text)
        return
    write_atomic(Path(csv_out), text.encode("utf-8"))
    say(f"wrote {len(result.rows)} rows to {csv_out}")
