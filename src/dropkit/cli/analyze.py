"""`dropkit analyze` and `dropkit il`: a thin layer over :mod:`dropkit.dsp`.

``analyze --json`` prints ``CampaignAnalysis.to_dict()``; ``il --json`` prints
``InsertionLoss.to_dict()`` — the object the report consumes, so the two never disagree. The
options map onto one :class:`~dropkit.dsp._settings.AnalysisSettings` (:func:`settings`); an
option not given keeps the settings' default.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.text import Text

from dropkit.cli import opts
from dropkit.cli.app import app, emit, err_console, progress, worded
from dropkit.cli.output import say, warn
from dropkit.dsp._settings import AnalysisSettings
from dropkit.errors import DropkitError

SectionOpt = Annotated[list[str] | None, typer.Option(
    "--section", help="Section to analyse (repeatable; default: all).")]
SchedulerOpt = Annotated[str | None, typer.Option(
    "--scheduler", metavar="ADDRESS",
    help="Analyse on the workers of a running Dask scheduler (tcp://HOST:PORT); each worker "
         "reads its recordings from the store location itself.")]
SaveOpt = Annotated[bool, typer.Option(
    "--save", help="Also write the results as Parquet tables under STORE/results/ (for DuckDB, "
                   "pandas).")]


def _saved(path: Path | str) -> None:
    """Where a result table went (stderr: stdout stays the table or the JSON)."""
    err_console.print(Text(f"saved {path}"), soft_wrap=True)


@contextmanager
def _mapper(scheduler: str | None, st: Any) -> Iterator[Callable[..., Any] | None]:
    """The recording mapper of ``--scheduler`` (None: analyse in this process)."""
    if scheduler is None:
        yield None
        return
    from dropkit.studies._engine import dask_client
    from dropkit.studies._stored import dask_mapper

    with dask_client(scheduler=scheduler) as info:
        yield dask_mapper(info.client, st)


def settings(*, method: str, averaging: str, pre: float | None, length: float | None
             ) -> AnalysisSettings:
    """The analysis settings the options ask for: ``--method``, ``--averaging``, ``--pre``
    and ``--length`` onto their fields (None: the default)."""
    return opts.ANALYSIS.replace(method=method, averaging=averaging, pre_s=pre,
                                 length_s=length)


@app.command()
def analyze(
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    section: SectionOpt = None,
    exclude: opts.ExcludeOpt = None,
    method: opts.MethodOpt = opts.ANALYSIS.method,
    averaging: opts.AveragingOpt = opts.ANALYSIS.averaging,
    pre: opts.PreOpt = None,
    length: opts.LengthOpt = None,
    scheduler: SchedulerOpt = None,
    save: SaveOpt = False,
    json_out: opts.JsonOpt = False,
) -> None:
    """Impacts, peak table (Table 2) and one-third-octave levels per recording and section."""
    from dropkit.dsp import analyze_campaign

    st = opts.open_store(store)
    names = list(section) if section else st.sections()
    total = sum(len(st.recordings(section=s)) for s in names)
    with progress(json_out, "analyse", total) as tick, _mapper(scheduler, st) as mapper:
        result = analyze_campaign(st, sections=names, exclude=tuple(exclude or ()),
                                  on_recording=tick, mapper=mapper,
                                  settings=settings(method=method, averaging=averaging,
                                                    pre=pre, length=length))
    if save:
        from dropkit.store.tables import BAND_LEVELS, save_band_levels

        with st.writing():  # the table and its row, so a verify --repair never sees one alone
            for sec in result.sections.values():
                _saved(st.record_result(BAND_LEVELS, save_band_levels(
                    st.objects, sec, campaign=st.campaign_id), recordings=sec.drop_ids))
    emit(result.to_dict(), json_out, lambda _d: say(*result.tables()))
    for w in [] if json_out else result.warnings():
        warn(worded(w))


@app.command(name="il")
def il_command(
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    reference: opts.ReferenceOpt = None,
    treated: opts.TreatedOpt = None,
    exclude: opts.ExcludeOpt = None,
    method: opts.MethodOpt = opts.ANALYSIS.method,
    averaging: opts.AveragingOpt = opts.ANALYSIS.averaging,
    pre: opts.PreOpt = None,
    length: opts.LengthOpt = None,
    csv_out: Annotated[str | None, typer.Option(
        "--csv", metavar="FILE", help="Write the IL table as CSV to FILE ('-': stdout).")] = None,
    scheduler: SchedulerOpt = None,
    save: SaveOpt = False,
    json_out: opts.JsonOpt = False,
) -> None:
    """Insertion loss L_reference − L_treated per band and position, with its 95 % interval."""
    from dropkit.dsp import campaign_insertion_loss, campaign_sections

    if csv_out is not None and json_out:
        raise DropkitError("give either --json or --csv FILE, not both")
    st = opts.open_store(store)
    ref, trt = campaign_sections(st, reference=reference, treated=treated)
    total = sum(len(st.recordings(section=s)) for s in (ref, trt))
    with progress(json_out, "analyse", total) as tick, _mapper(scheduler, st) as mapper:
        result = campaign_insertion_loss(st, reference=ref, treated=trt,
                                         exclude=tuple(exclude or ()), on_recording=tick,
                                         mapper=mapper,
                                         settings=settings(method=method, averaging=averaging,
                                                           pre=pre, length=length))
    if save:
        from dropkit.store.tables import INSERTION_LOSS, save_insertion_loss

        with st.writing():
            _saved(st.record_result(INSERTION_LOSS, save_insertion_loss(
                st.objects, result, campaign=st.campaign_id),
                recordings=[i for ids in result.drop_ids.values() for i in ids]))
    if csv_out == "-":
        result.to_csv(sys.stdout)
        sys.stdout.flush()
    elif csv_out is not None:
        say(f"wrote {result.to_csv(csv_out)} rows to {csv_out}")
    else:
        emit(result.to_dict(), json_out, lambda _d: say(*result.tables()))
    for w in [] if json_out else result.warnings:
        warn(worded(w))
