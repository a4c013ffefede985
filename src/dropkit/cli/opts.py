"""The options several commands share, each declared once.

A command uses them as ``store: opts.StoreOpt = opts.DEFAULT_STORE``. Defaults of the analysis
come from :class:`dropkit.dsp.settings.AnalysisSettings` (:data:`ANALYSIS`), never copied here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from dropkit.dsp.settings import AnalysisSettings
from dropkit.options import Averaging, Method

#: where the store lives when neither --store nor DROPKIT_STORE says otherwise (``make demo``
#: writes the same folder, so ``dropkit ls`` works after it)
DEFAULT_STORE = Path("dropkit-store")
#: the analysis defaults: what an option not given leaves in place
ANALYSIS = AnalysisSettings()

StoreOpt = Annotated[Path, typer.Option(
    "--store", envvar="DROPKIT_STORE", help="Store folder (env DROPKIT_STORE).", show_default=True)]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print machine-readable JSON on stdout.")]
MethodOpt = Annotated[Method, typer.Option(
    "--method", help="Band method: FFT band summation or the IEC 61260-1 filter bank.")]
AveragingOpt = Annotated[Averaging, typer.Option(
    "--averaging", help="Mean over drops: of the energies, or of the dB values.")]
PreOpt = Annotated[float | None, typer.Option(
    "--pre", help="Event window pre-trigger before the first onset [s] "
                  f"(default {ANALYSIS.window.pre_s}).")]
LengthOpt = Annotated[float | None, typer.Option(
    "--length", help=f"Event window length [s] (default {ANALYSIS.window.length_s}).")]
ExcludeOpt = Annotated[list[str] | None, typer.Option(
    "--exclude", help="Recording id to leave out (repeatable).")]
ParamsOpt = Annotated[Path | None, typer.Option(
    "--params", help="TOML parameter set (default: paper Table 1).")]
MatOpt = Annotated[bool | None, typer.Option(
    "--mat/--no-mat", help="Insert the ballast mat above the base / remove it (default: the "
                           "stack as the parameters list it, stack.layers).")]
ReferenceOpt = Annotated[str | None, typer.Option(
    "--reference", help="Reference section (default: manifest).")]
TreatedOpt = Annotated[str | None, typer.Option(
    "--treated", help="Treated section (default: manifest).")]
SetOpt = Annotated[list[str] | None, typer.Option(
    "--set", help="Override a parameter: section.key=value, e.g. pad.stiffness_n_m=1e8 "
                  "(repeatable).")]
