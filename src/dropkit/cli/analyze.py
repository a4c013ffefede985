"""`dropkit analyze` and `dropkit il`: a thin layer over :mod:`dropkit.dsp`.

``analyze --json`` prints ``CampaignAnalysis.to_dict()``; ``il --json`` prints
``InsertionLoss.to_dict()`` — the object the report consumes, so the two never disagree.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.text import Text

from dropkit.cli.app import (
    DEFAULT_STORE,
    AveragingOpt,
    ExcludeOpt,
    JsonOpt,
    LengthOpt,
    MethodOpt,
    PreOpt,
    ReferenceOpt,
    StoreOpt,
    TreatedOpt,
    app,
    emit,
    err_console,
    progress,
)
from dropkit.cli.output import UNRELIABLE_NOTE, Col, mark, print_table, say, warn
from dropkit.errors import DropkitError

SectionOpt = Annotated[list[str] | None, typer.Option(
    "--section", help="Section to analyse (repeatable; default: all).")]
SaveOpt = Annotated[bool, typer.Option(
    "--save", help="Also write the results as Parquet tables under STORE/results/ (for DuckDB, "
                   "pandas).")]


def _saved(path: Path) -> None:
    """Where a result table went (stderr: stdout stays the table or the JSON)."""
    err_console.print(Text(f"saved {path}"), soft_wrap=True)


def _fmt(v: float | None, spec: str = ".1f") -> str:
    return "–" if v is None else format(v, spec)


def _print_analysis(d: dict[str, Any]) -> None:
    rows = []
    for r in d["recordings"]:
        first = r["impacts"][0]["peaks"] if r["impacts"] else {}
        rows.append([r["id"], r["section"], "" if r["drop"] is None else str(r["drop"]),
                     str(r["n_impacts"]), " ".join(f"{i['onset_s']:.4f}" for i in r["impacts"]),
                     ", ".join(f"{p} {v:.1f}" for p, v in first.items()),
                     ", ".join([*r["flags"], *(f"{p} clipped" for p in r["clipped"])])])
    print_table("impacts (first peak per position, m/s²)",
                ["id", "section", "drop", Col("impacts", True), "onsets [s]",
                 "1st peak [m/s²]", "flags"], rows)
    for name, s in d["sections"].items():
        print_table(f"section {name}: Table 2 (|first peak| of impacts 1 and 2, m/s²)",
                    ["position", Col("1st impact [m/s²]", True), Col("2nd impact [m/s²]", True),
                     Col("ratio", True), Col("drops", True)],
                    [[p, _fmt(row["first_m_s2"], ".2f"), _fmt(row["second_m_s2"], ".2f"),
                      _fmt(row["ratio"], ".2f"), str(row["n_drops"])]
                     for p, row in s["peak_table"].items()])
        positions = list(s["positions"])
        print_table(f"section {name}: {s['averaging']}-mean energy level L_E, dB re 1e-6 m/s²"
                    f" ({s['method']}, {s['n_drops']} drops)",
                    ["band [Hz]", *(Col(f"{p} [dB]", True) for p in positions)],
                    [[f"{b['nominal_hz']:g}",
                      *(mark(_fmt(s["positions"][p]["level_db"][i]),
                             s["positions"][p]["reliable"][i]) for p in positions)]
                     for i, b in enumerate(s["bands"])],
                    notes=[UNRELIABLE_NOTE])
        for p, pa in s["positions"].items():
            if pa["repeatability"]["flagged"]:
                warn(f"{name}/{p}: drops deviating > {pa['repeatability']['threshold_db']:g} dB "
                     f"from the median: {', '.join(pa['repeatability']['flagged'])}")
            if pa["clipped"]:
                warn(f"{name}/{p}: clipped in {', '.join(pa['clipped_drops'])}")


@app.command()
def analyze(
    store: StoreOpt = DEFAULT_STORE,
    section: SectionOpt = None,
    exclude: ExcludeOpt = None,
    method: MethodOpt = "fft",
    averaging: AveragingOpt = "energy",
    pre: PreOpt = None,
    length: LengthOpt = None,
    save: SaveOpt = False,
    json_out: JsonOpt = False,
) -> None:
    """Impacts, peak table (Table 2) and one-third-octave levels per recording and section."""
    from dropkit.dsp import WindowSpec, analyze_campaign
    from dropkit.store import Store

    st = Store.existing(store)
    names = list(section) if section else st.sections()
    total = sum(len(st.recordings(section=s)) for s in names)
    with progress(json_out, "analyse", total) as tick:
        result = analyze_campaign(st, sections=names, exclude=tuple(exclude or ()),
                                  on_recording=tick, method=method, averaging=averaging,
                                  window=WindowSpec.of(pre, length))
    if save:
        from dropkit.store.tables import save_band_levels

        for sec in result.sections.values():
            _saved(save_band_levels(st.root, sec))
    emit(result.to_dict(), json_out, _print_analysis)


@app.command(name="il")
def il_command(
    store: StoreOpt = DEFAULT_STORE,
    reference: ReferenceOpt = None,
    treated: TreatedOpt = None,
    exclude: ExcludeOpt = None,
    method: MethodOpt = "fft",
    averaging: AveragingOpt = "energy",
    pre: PreOpt = None,
    length: LengthOpt = None,
    csv_out: Annotated[str | None, typer.Option(
        "--csv", metavar="FILE", help="Write the IL table as CSV to FILE ('-': stdout).")] = None,
    save: SaveOpt = False,
    json_out: JsonOpt = False,
) -> None:
    """Insertion loss L_reference − L_treated per band and position, with its 95 % interval."""
    from dropkit.dsp import WindowSpec, campaign_insertion_loss, campaign_sections
    from dropkit.store import Store

    if csv_out is not None and json_out:
        raise DropkitError("give either --json or --csv FILE, not both")
    st = Store.existing(store)
    ref, trt = campaign_sections(st, reference=reference, treated=treated)
    total = sum(len(st.recordings(section=s)) for s in (ref, trt))
    with progress(json_out, "analyse", total) as tick:
        result = campaign_insertion_loss(st, reference=ref, treated=trt,
                                         exclude=tuple(exclude or ()), on_recording=tick,
                                         method=method, averaging=averaging,
                                         window=WindowSpec.of(pre, length))
    if save:
        from dropkit.store.tables import save_insertion_loss

        _saved(save_insertion_loss(st.root, result))
    if csv_out is not None:
        _write_csv(result.to_csv_rows(), csv_out)
    else:
        emit(result.to_dict(), json_out, _print_il)


def _write_csv(rows: list[dict[str, Any]], target: str) -> None:
    """The IL rows as CSV to the file ``target``, or to stdout for ``-``."""
    import csv
    import sys

    def write(fh: Any) -> None:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)

    if target == "-":
        write(sys.stdout)
        sys.stdout.flush()
        return
    try:
        with open(target, "w", newline="", encoding="utf-8") as fh:
            write(fh)
    except OSError as exc:
        raise DropkitError(f"{target}: cannot write CSV: {exc.strerror or exc}") from None
    say(f"wrote {len(rows)} rows to {target}")


def _print_il(d: dict[str, Any]) -> None:
    positions = list(d["positions"])
    rows = []
    for i, b in enumerate(d["bands"]):
        cells: list[Any] = [f"{b['nominal_hz']:g}"]
        for p in positions:
            v = d["positions"][p]
            il, lo, hi = v["il_db"][i], v["low_db"][i], v["high_db"][i]
            txt = _fmt(il) + ("" if lo is None else f" [{lo:.1f}, {hi:.1f}]")
            cells.append(mark(txt, v["reliable"][i]))
        rows.append(cells)
    print_table(f"insertion loss {d['reference']} → {d['treated']} (dB, positive = reduction; "
                f"{d['n_drops'][d['reference']]} / {d['n_drops'][d['treated']]} drops; "
                "95 % interval)",
                ["band [Hz]", *(Col(p + (" (clipped)" if d["positions"][p]["clipped"] else "")
                                    + " [dB]", True) for p in positions)],
                rows, notes=[UNRELIABLE_NOTE])
