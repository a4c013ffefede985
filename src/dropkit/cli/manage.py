"""`dropkit rm`, `dropkit retag` and `dropkit history`: a thin layer over
:mod:`dropkit.store._manage` and the catalog's ``history``."""

from __future__ import annotations

from typing import Annotated, Any

import typer

from dropkit.cli import opts
from dropkit.cli.app import app, emit
from dropkit.cli.output import say
from dropkit.errors import DependentsError
from dropkit.options import parse_pairs

IdsArg = Annotated[list[str] | None, typer.Argument(
    metavar="[ID]...", help="Recording ids or unique prefixes.", show_default=False)]
ForceOpt = Annotated[bool, typer.Option(
    "--force", help="Also when a saved result (analyze/il --save) depends on the recordings: "
                    "those results are removed.")]


def _forced(fn: Any) -> dict[str, Any]:
    try:
        return fn()
    except DependentsError as exc:
        raise DependentsError(f"{exc} (--force)") from None


def _lines(action: str, detail: dict[str, Any]) -> list[str]:
    out = [f"{action}: {r['id']}" + (f" ({r['section']} drop {r['drop']})" if "section" in r
                                     else "")
           for r in detail["recordings"]]
    out += [f"removed saved result {p}" for p in detail["results_removed"]]
    out += [f"removed study {p}" for p in detail.get("studies_removed", ())]
    return out


@app.command("rm")
def rm(
    ids: IdsArg = None,
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    section: Annotated[str | None, typer.Option(
        "--section", help="Remove every recording of this section.")] = None,
    whole_campaign: Annotated[bool, typer.Option(
        "--whole-campaign", help="Remove the campaign named by --campaign: its recordings, "
                                 "sections, saved results and studies.")] = False,
    force: ForceOpt = False,
    json_out: opts.JsonOpt = False,
) -> None:
    """Remove recordings (IDs, a section, or a whole campaign); recorded in the history."""
    from dropkit.errors import CampaignError
    from dropkit.store._campaigns import current_scope
    from dropkit.store._manage import remove_recordings

    if whole_campaign and current_scope().campaign is None:
        raise CampaignError("--whole-campaign removes the campaign named by --campaign: name "
                            "it")
    st = opts.open_store(store)
    detail = _forced(lambda: remove_recordings(
        st, ids=tuple(ids or ()), section=section, whole_campaign=whole_campaign, force=force))
    emit(detail, json_out, lambda d: say(*_lines("removed", d)))


@app.command("retag")
def retag(
    ids: IdsArg = None,
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    in_section: Annotated[str | None, typer.Option(
        "--in-section", help="Re-tag every recording of this section (instead of IDs).")
    ] = None,
    section: Annotated[str | None, typer.Option("--section", help="New section.")] = None,
    drop: Annotated[int | None, typer.Option(
        "--drop", min=0, help="New drop number (one recording).")] = None,
    position: Annotated[list[str] | None, typer.Option(
        "--position", help="CHANNEL=POSITION: a channel (by name or current position) moved "
                           "to rail, sleeper, ballast, deck, base, wheel or other "
                           "(repeatable).")] = None,
    force: ForceOpt = False,
    json_out: opts.JsonOpt = False,
) -> None:
    """Change the section, drop or channel positions of recordings; recorded in the history."""
    from dropkit.store._manage import retag_recordings

    positions = parse_pairs(position, option="--position", what="CHANNEL=POSITION")
    st = opts.open_store(store)
    detail = _forced(lambda: retag_recordings(
        st, tuple(ids or ()), in_section=in_section, section=section, drop=drop,
        positions=positions, force=force))
    emit(detail, json_out, lambda d: say(*(
        f"retagged {r['id']}: {r['from']['section']} drop {r['from']['drop']} "
        f"[{' '.join(r['from']['positions'])}] -> {r['to']['section']} drop {r['to']['drop']} "
        f"[{' '.join(r['to']['positions'])}]" for r in d["recordings"]),
        *(f"removed saved result {p}" for p in d["results_removed"])))


@app.command("history")
def history(
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    json_out: opts.JsonOpt = False,
) -> None:
    """What rm and retag changed in the store, oldest first (the store's provenance)."""
    from dropkit.tables import Table

    rows = opts.open_store(store, read_only=True).catalog.history()
    emit(rows, json_out, lambda rs: say(Table(
        f"{len(rs)} changes", ["at", "action", "campaign", "target", "recordings", "forced",
                               "results removed"],
        [[r["at"], r["action"], r["campaign"] or "", r["target"],
          str(len(r["detail"].get("recordings", []))), "yes" if r["detail"].get("forced")
          else "", str(len(r["detail"].get("results_removed", [])))] for r in rs])))


store_app = typer.Typer(help="The store as a whole: move it to another place.",
                        no_args_is_help=True, rich_markup_mode=None)
app.add_typer(store_app, name="store")


@store_app.command("migrate")
def store_migrate(
    to_store: Annotated[str, typer.Option(
        "--to-store", metavar="DIR|s3://BUCKET/PREFIX", show_default=False,
        help="Target store: a folder, or an S3 bucket and prefix (created when missing).")],
    to_catalog: Annotated[str | None, typer.Option(
        "--to-catalog", metavar="URL|FILE", show_default=False,
        help="Target catalog: postgresql://USER@HOST/DB or a SQLite file (default: "
             "catalog.sqlite in a target folder; required for an s3:// target).")] = None,
    store: opts.StoreOpt = opts.DEFAULT_STORE,
    catalog: opts.CatalogOpt = None,
    campaign: Annotated[str | None, typer.Option(
        "--campaign", show_default=False, metavar="ID",
        help="Move only this campaign (an id or a unique prefix; default: every campaign).")
    ] = None,
    dry_run: Annotated[bool, typer.Option(
        "--dry-run", help="List what would move; write nothing.")] = False,
    json_out: opts.JsonOpt = False,
) -> None:
    """Copy the store's campaigns (objects, then catalog rows in one transaction) to another
    store, e.g. a folder store to S3 + PostgreSQL; the source is not changed, a campaign
    already there and identical is skipped."""
    from dropkit.cli.app import progress
    from dropkit.store import Store
    from dropkit.store._migrate import MigrationReport, migrate, open_target, plan_migration
    from dropkit.store._redaction import redact

    source = Store.existing(store, read_only=True, catalog=catalog)
    target = open_target(to_store, catalog=to_catalog, dry_run=dry_run)
    try:
        plan = plan_migration(source, target, campaign=campaign,
                              new_target=f"{redact(to_store)} (a new store)")
        if dry_run:
            report = MigrationReport(plan, (), (), dry_run=True)
        else:
            with progress(json_out, "migrating", len(plan.objects())) as tick:
                report = migrate(plan, progress=tick)
    finally:
        source.close()
        if target is not None:
            target.close()
    emit(report.to_dict(), json_out, lambda _d: say(*report.lines()))
