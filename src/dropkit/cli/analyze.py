"""`dropkit analyze` and `dropkit il`: a thin layer over :mod:`dropkit.dsp`.

``analyze --json`` prints ``CampaignAnalysis.to_dict()``; ``il --json`` prints
``InsertionLoss.to_dict()`` — the object the report consumes, so the two never disagree.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer

from dropkit.cli.app import (
    DEFAULT_STORE,
    JsonOpt,
    StoreOpt,
    app,
    console,
    err_console,
    print_json,
    show_progress,
)
from dropkit.errors import DropkitError

SectionOpt = Annotated[
    list[str] | None,
    typer.Option("--section", help="Section to analyse (repeatable; default: all)."),
]
ExcludeOpt = Annotated[
    list[str] | None,
    typer.Option("--exclude", help="Recording id to leave out (repeatable)."),
]
MethodOpt = Annotated[
    str, typer.Option("--method", help="Band method: fft (default) or filterbank."),
]
AveragingOpt = Annotated[
    str, typer.Option("--averaging", help="energy (default) or arithmetic (mean of dB)."),
]
PreOpt = Annotated[
    float | None, typer.Option("--pre", help="Pre-trigger before the first onset, s (0.05).")
]
LengthOpt = Annotated[
    float | None, typer.Option("--length", help="Event window length, s (1.0).")
]


def _settings(method: str, averaging: str, pre: float | None, length: float | None
              ) -> dict[str, Any]:
    from dropkit.dsp.averaging import AVERAGING_MODES
    from dropkit.dsp.levels import METHODS
    from dropkit.dsp.window import DEFAULT_LENGTH_S, DEFAULT_PRE_S, WindowSpec

    if method not in METHODS:
        raise DropkitError(f"--method {method}: must be one of {', '.join(METHODS)}")
    if averaging not in AVERAGING_MODES:
        raise DropkitError(f"--averaging {averaging}: must be one of {', '.join(AVERAGING_MODES)}")
    window = WindowSpec(pre_s=DEFAULT_PRE_S if pre is None else pre,
                        length_s=DEFAULT_LENGTH_S if length is None else length)
    return {"method": method, "averaging": averaging, "window": window}


@contextmanager
def _progress(enabled: bool, total: int) -> Iterator[Callable[[str], None] | None]:
    if not enabled:
        yield None
        return
    from rich.progress import Progress

    bar = Progress(console=err_console, transient=True)
    task = bar.add_task("analyse", total=total)
    bar.start()
    try:
        yield lambda _id: bar.advance(task)
    finally:
        bar.stop()


def _fmt(v: float | None, spec: str = ".1f") -> str:
    return "–" if v is None else format(v, spec)


def _print_analysis(d: dict[str, Any]) -> None:
    from rich.table import Table

    t = Table(title="impacts (first peak per position, m/s²)")
    for col in ("id", "section", "drop", "impacts", "onsets [s]", "1st peak", "flags"):
        t.add_column(col, overflow="fold")
    for r in d["recordings"]:
        first = r["impacts"][0]["peaks"] if r["impacts"] else {}
        t.add_row(r["id"], r["section"], "" if r["drop"] is None else str(r["drop"]),
                  str(r["n_impacts"]), " ".join(f"{i['onset_s']:.4f}" for i in r["impacts"]),
                  ", ".join(f"{p} {v:.1f}" for p, v in first.items()),
                  ", ".join([*r["flags"], *(f"{p} clipped" for p in r["clipped"])]))
    console.print(t)
    for name, s in d["sections"].items():
        pt = Table(title=f"section {name}: Table 2 (|first peak| of impacts 1 and 2, m/s²)")
        for col in ("position", "1st impact", "2nd impact", "ratio", "drops"):
            pt.add_column(col)
        for p, row in s["peak_table"].items():
            pt.add_row(p, _fmt(row["first_m_s2"], ".2f"), _fmt(row["second_m_s2"], ".2f"),
                       _fmt(row["ratio"], ".2f"), str(row["n_drops"]))
        console.print(pt)
        lt = Table(title=f"section {name}: {s['averaging']}-mean energy level L_E, dB re 1e-6 m/s²"
                         f" ({s['method']}, {s['n_drops']} drops)")
        lt.add_column("band [Hz]")
        positions = list(s["positions"])
        for p in positions:
            lt.add_column(p, justify="right")
        for i, b in enumerate(s["bands"]):
            cells = []
            for p in positions:
                pa = s["positions"][p]
                v = pa["level_db"][i]
                txt = _fmt(v)
                if not pa["reliable"][i]:
                    txt = f"[dim]{txt}[/]"
                cells.append(txt)
            lt.add_row(f"{b['nominal_hz']:g}", *cells)
        console.print(lt)
        for p, pa in s["positions"].items():
            if pa["repeatability"]["flagged"]:
                console.print(f"[yellow]{name}/{p}: drops deviating > "
                              f"{pa['repeatability']['threshold_db']:g} dB from the median: "
                              f"{', '.join(pa['repeatability']['flagged'])}[/]")
            if pa["clipped"]:
                console.print(f"[red]{name}/{p}: clipped in {', '.join(pa['clipped_drops'])}[/]")


@app.command()
def analyze(
    store: StoreOpt = DEFAULT_STORE,
    section: SectionOpt = None,
    exclude: ExcludeOpt = None,
    method: MethodOpt = "fft",
    averaging: AveragingOpt = "energy",
    pre: PreOpt = None,
    length: LengthOpt = None,
    json_out: JsonOpt = False,
) -> None:
    """Impacts, peak table (Table 2) and one-third-octave levels per recording and section."""
    from dropkit.dsp import analyze_campaign
    from dropkit.store import Store

    settings = _settings(method, averaging, pre, length)
    st = Store.existing(store)
    names = list(section) if section else st.sections()
    total = sum(len(st.recordings(section=s)) for s in names)
    with _progress(show_progress() and not json_out, total) as tick:
        result = analyze_campaign(st, sections=names, exclude=tuple(exclude or ()),
                                  on_recording=tick, **settings)
    d = result.to_dict()
    if json_out:
        print_json(d)
    else:
        _print_analysis(d)


@app.command(name="il")
def il_command(
    store: StoreOpt = DEFAULT_STORE,
    reference: Annotated[
        str | None, typer.Option("--reference", help="Reference section (default: manifest).")
    ] = None,
    treated: Annotated[
        str | None, typer.Option("--treated", help="Treated section (default: manifest).")
    ] = None,
    exclude: ExcludeOpt = None,
    method: MethodOpt = "fft",
    averaging: AveragingOpt = "energy",
    pre: PreOpt = None,
    length: LengthOpt = None,
    csv_out: Annotated[
        Path | None, typer.Option("--csv", help="Write the IL table as CSV to FILE.")
    ] = None,
    json_out: JsonOpt = False,
) -> None:
    """Insertion loss L_reference − L_treated per band and position, with its 95 % interval."""
    from dropkit.dsp import campaign_insertion_loss, campaign_sections
    from dropkit.store import Store

    if csv_out is not None and json_out:
        raise DropkitError("give either --json or --csv FILE, not both")
    settings = _settings(method, averaging, pre, length)
    st = Store.existing(store)
    ref, trt = campaign_sections(st, reference=reference, treated=treated)
    total = sum(len(st.recordings(section=s)) for s in (ref, trt))
    with _progress(show_progress() and not json_out, total) as tick:
        result = campaign_insertion_loss(st, reference=ref, treated=trt,
                                         exclude=tuple(exclude or ()), on_recording=tick,
                                         **settings)
    if json_out:
        print_json(result.to_dict())
        return
    if csv_out is not None:
        import csv

        rows = result.to_csv_rows()
        try:
            with open(csv_out, "w", newline="", encoding="utf-8") as fh:
                w = csv.DictWriter(fh, fieldnames=list(rows[0]))
                w.writeheader()
                w.writerows(rows)
        except OSError as exc:
            raise DropkitError(f"{csv_out}: cannot write CSV: {exc.strerror or exc}") from None
        console.print(f"wrote {len(rows)} rows to {csv_out}")
        return
    _print_il(result.to_dict())


def _print_il(d: dict[str, Any]) -> None:
    from rich.table import Table

    t = Table(title=f"insertion loss {d['reference']} → {d['treated']} (dB, positive = "
                    f"reduction; {d['n_drops'][d['reference']]} / {d['n_drops'][d['treated']]} "
                    f"drops; 95 % interval)")
    t.add_column("band [Hz]")
    positions = list(d["positions"])
    for p in positions:
        t.add_column(p + (" (clipped)" if d["positions"][p]["clipped"] else ""), justify="right")
    for i, b in enumerate(d["bands"]):
        cells = []
        for p in positions:
            v = d["positions"][p]
            il, lo, hi = v["il_db"][i], v["low_db"][i], v["high_db"][i]
            txt = _fmt(il) + ("" if lo is None else f" [{lo:.1f}, {hi:.1f}]")
            cells.append(txt if v["reliable"][i] else f"[dim]{txt}[/]")
        t.add_row(f"{b['nominal_hz']:g}", *cells)
    console.print(t)
    console.print("[dim]greyed: unreliable (SNR < 10 dB, unresolved noise, or clipped)[/]")
