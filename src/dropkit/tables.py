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

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from rich.text import Text

#: appended to a value of an unreliable band (SNR below threshold, unresolved noise, clipped)
UNRELIABLE_MARK = "*"
UNRELIABLE_NOTE = (f"{UNRELIABLE_MARK} unreliable band (SNR below the threshold, noise not "
                   "resolved, or clipped)")


@dataclass(frozen=True)
class Col:
    """A table column: its header (plain text), whether numbers align right, and whether its
    cells stay on one line (``no_wrap``: a narrow terminal wraps the other columns instead)."""

    header: str
    right: bool = False
    no_wrap: bool = False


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
                             overflow="fold", no_wrap=c.no_wrap)
        for r in self.rows:
            table.add_row(*(c if isinstance(c, Text) else Text(str(c)) for c in r))
        return Group(table, *(Text(n, style="dim") for n in self.notes))


# -- results of dropkit.sim (its types stay free of presentation) ------------------------------
def simulation_summary(d: Mapping[str, Any]) -> list[Table | str]:
    """What ``dropkit simulate`` prints of a simulated drop's ``to_dict()``
    (:func:`dropkit.sim.drop.simulate_drop`): the impacts (onset, peak force, peak accelerations)
    and the peaks of the whole record."""
    peaks = d["impact_peaks_m_s2"]
    return [
        Table(f"simulated drop on {' / '.join(d['layers'])}: {d['n_impacts']} impacts, first "
              f"bounce {d['first_bounce_mm']:.2f} mm ({d['n_modes']} modes, "
              f"{d['runtime_s']:.2f} s)",
              [Col(c, True) for c in ("impact", "onset [s]", "peak force [kN]",
                                      *(f"{p} [m/s²]" for p in peaks))],
              [[str(i + 1), f"{imp['t_s']:.4f}", f"{imp['peak_force_n'] / 1e3:.1f}",
                *(f"{v[i]:.1f}" if p == "rail" else f"{v[i]:.2f}" for p, v in peaks.items())]
               for i, imp in enumerate(d["impacts"])]),
        f"{d['n_contacts']} contact episodes; impacts are separated by flights above "
        f"{d['min_flight_mm']:g} mm",
        f"peaks: rail {d['peak_rail_m_s2']:.1f}, sleeper {d['peak_sleeper_m_s2']:.2f}, ballast "
        f"{d['peak_ballast_m_s2']:.2f} m/s²; base force {d['peak_base_force_n'] / 1e3:.2f} kN"]


def receptance_summary(r: Any, runtime_s: float) -> list[Table | str]:
    """What ``dropkit receptance`` prints of a :func:`dropkit.sim.receptance.receptance` result:
    |H| and phase at each peak (nearest grid point), and the static end."""
    import numpy as np

    how = "direct FE" if r.method == "direct" else f"modal, {r.n_modes} modes"
    how += " + residual" if r.residual else ""
    if getattr(r, "valid_below_hz", None) is not None:
        how += f" (valid below {r.valid_below_hz:.0f} Hz)"
    rows = []
    for i, fp in enumerate(r.peaks_hz, start=1):
        k = int(np.argmin(np.abs(r.freq_hz - fp)))
        rows.append([str(i), f"{fp:.1f}", f"{r.magnitude_m_per_n[k]:.3e}", f"{r.phase_deg[k]:.1f}"])
    return [Table(f"receptance at {r.at} (x = {r.x_m:g} m), {' / '.join(r.layers)}, {how}, "
                  f"{len(r.freq_hz)} frequencies in {runtime_s:.2f} s",
                  [Col(c, True) for c in ("peak", "f [Hz]", "|H| [m/N]", "phase [deg]")], rows),
            f"static-end |H({r.freq_hz[0]:g} Hz)| = {r.magnitude_m_per_n[0]:.3e} m/N"]
