"""The options several commands share, each declared once.

A command uses them as ``store: opts.StoreOpt = opts.DEFAULT_STORE``. Defaults of the analysis
come from :class:`dropkit.dsp._settings.AnalysisSettings` (:data:`ANALYSIS`), never copied here.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer

from dropkit.dsp._settings import AnalysisSettings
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
    "--catalog", envvar="DROPKIT_CATALOG", show_default=False, metavar="URL|FILE",
    help="Catalog: a SQLite file or postgresql://USER@HOST/DB (env DROPKIT_CATALOG; default: "
         "catalog.sqlite in the store; required for an s3:// store).")]
CampaignOpt = Annotated[str | None, typer.Option(
    "--campaign", show_default=False, metavar="ID",
    help="Campaign id, or a unique prefix (default: the store's only campaign).")]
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


def open_store(store: str | Path, *, existing: bool = True, read_only: bool = False) -> Any:
    """The :class:`dropkit.store.Store` that ``--store`` names, with the ``--catalog`` and
    ``--campaign`` of the command (:func:`store_scoped`; ``existing``: it must exist
    already); an ``s3://`` store without a catalog is refused in one line naming the flag."""
    from dropkit.errors import DropkitError
    from dropkit.store import Store
    from dropkit.store._campaigns import current_scope
    from dropkit.store._objects import is_url
    from dropkit.store._redaction import redact

    if current_scope().catalog is None and is_url(str(store)):
        raise DropkitError(f"{redact(str(store))}: an object store needs --catalog URL|FILE "
                           "(env DROPKIT_CATALOG): a postgresql:// URL or a local SQLite file")
    if existing:
        return Store.existing(store, read_only=read_only)
    return Store(store, read_only=read_only)


#: commands that take ``--catalog`` but no ``--campaign`` (they work on the whole store)
WHOLE_STORE = frozenset({"verify", "history", "query"})


def _scoped(command: Callable[..., Any], *, campaign: bool) -> Callable[..., Any]:
    """``command`` with ``--catalog`` (and ``--campaign``) after its ``--store``, run inside
    :func:`dropkit.store._campaigns.store_scope`; a campaign not chosen becomes one line naming
    the flag."""
    from dropkit.errors import CampaignError
    from dropkit.store._campaigns import store_scope

    sig = inspect.signature(command)
    params = list(sig.parameters.values())
    at = [p.name for p in params].index("store") + 1
    added = {"catalog": CatalogOpt, **({"campaign": CampaignOpt} if campaign else {})}
    extra = [inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY if params[at - 1].kind ==
                               inspect.Parameter.KEYWORD_ONLY else
                               inspect.Parameter.POSITIONAL_OR_KEYWORD, default=None,
                               annotation=annotation) for name, annotation in added.items()]

    @functools.wraps(command)
    def run(*args: Any, catalog: str | None = None, campaign: str | None = None,
            **kwargs: Any) -> Any:
        try:
            with store_scope(catalog=catalog, campaign=campaign):
                return command(*args, **kwargs)
        except CampaignError as exc:
            raise CampaignError(f"{exc} (--campaign ID)") from None

    run.__signature__ = sig.replace(parameters=[*params[:at], *extra, *params[at:]])  # type: ignore[attr-defined]
    run.__annotations__ = {**command.__annotations__, **added}
    return run


def store_scoped(command: Callable[..., Any], name: str | None = None) -> Callable[..., Any]:
    """``command`` as registered: when it takes ``--store``, with the ``--catalog`` and
    ``--campaign`` options (declared once, here; :data:`WHOLE_STORE`: ``--catalog`` only);
    otherwise unchanged. ``name``: the command's name (default: the function's, ``_`` → ``-``).
    :class:`dropkit.cli.app.DropkitTyper` applies it to every command as it is registered."""
    if "store" not in inspect.signature(command).parameters:
        return command
    name = name or command.__name__.replace("_", "-")
    return _scoped(command, campaign=name not in WHOLE_STORE)
