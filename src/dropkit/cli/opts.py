"""The options several commands share, each declared once.

A command uses them as ``store: opts.StoreOpt = opts.DEFAULT_STORE``. Defaults of the analysis
come from :class:`dropkit.dsp.settings.AnalysisSettings` (:data:`ANALYSIS`), never copied here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from dropkit.dsp.settings import AnalysisSettings
from dropkit.options import Averaging, Method

#: where the store lives when neither --store nor DROPKIT_STORE says otherwise (``make demo``
#: writes the same folder, so ``dropkit ls`` works after it)
DEFAULT_STORE = Path("dropkit-store")
#: the analysis defaults: what an option not given leaves in place
ANALYSIS = AnalysisSettings()

StoreOpt = Annotated[str, typer.Option(
    "--store", envvar="DROPKIT_STORE", metavar="DIR|s3://BUCKET/PREFIX",
    help="Store: a folder, or an S3 bucket and prefix (endpoint and credentials from the AWS "
         "environment; env DROPKIT_STORE).", show_default=True)]
CatalogOpt = Annotated[str | None, typer.Option(
    "--catalog", envvar="DROPKIT_CATALOG", metavar="FILE",
    help="Catalog (SQLite file; default STORE/catalog.sqlite; required for an s3:// store; "
         "env DROPKIT_CATALOG).")]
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


def open_store(store: str | Path, catalog: str | None, *, existing: bool = True,
               read_only: bool = False) -> Any:
    """The :class:`dropkit.store.Store` that ``--store`` and ``--catalog`` name (``existing``:
    it must exist already); an ``s3://`` store without ``--catalog`` is refused in one line."""
    from dropkit.errors import DropkitError
    from dropkit.store import Store
    from dropkit.store.objects import is_url, redact

    if catalog is None and is_url(str(store)):
        raise DropkitError(f"{redact(str(store))}: an object store needs --catalog FILE (env "
                           "DROPKIT_CATALOG): its SQLite catalog cannot live on S3")
    if existing:
        return Store.existing(store, read_only=read_only, catalog=catalog)
    return Store(store, read_only=read_only, catalog=catalog)
