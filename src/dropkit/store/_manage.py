"""Store management: remove recordings (one, a section, a campaign) and re-tag them (section,
drop, channel positions).

Both keep the store's invariant (no catalog row without its files): the catalog changes in one
transaction with a ``history`` row saying what changed (the provenance of the change), and
only then are files no row references any more removed (a crash in between leaves orphans,
which ``verify`` lists and its repair removes). A re-tag writes the recording's Parquet file
again (its identity metadata names section and drop) before the transaction and publishes it
inside; the raw source is never touched, and the reader options kept for a rebuild from it
carry the new positions. (A re-tag that keeps the section replaces the file in place: a crash
between that rename and the commit leaves a file whose hash the catalog does not know, which
``verify`` reports and its repair rebuilds from the raw source with the old tags.) The check
for dependent results runs again inside the transaction, under the writers' lock, so a result
saved meanwhile is seen.

Both refuse (:class:`~dropkit.errors.DependentsError`) to touch a recording a saved result
table depends on (``analyze --save``, ``il --save``: the catalog's ``results`` rows list the
recordings used), unless forced; forced, the dependent results are removed with it, so no
stored result describes recordings that changed. Studies are simulations of parameter sets and
depend on no recording.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from contextlib import ExitStack
from datetime import UTC, datetime
from typing import Any

from dropkit.errors import DependentsError, StoreError
from dropkit.manifest import section_name_problem
from dropkit.recording import POSITIONS
from dropkit.store._files import temp_file
from dropkit.store._parquet import write_recording
from dropkit.store._results import RecordingInfo
from dropkit.store._store import Store, parquet_identity

#: saved results named in a refusal (the count says how many in all)
_NAMED = 3


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _version() -> str:
    from dropkit import __version__

    return __version__


def _summary(info: RecordingInfo) -> dict[str, Any]:
    return {"id": info.id, "section": info.section, "drop": info.drop, "source": info.source,
            "sha256": info.sha256, "positions": [c.position for c in info.channels]}


def _dependents(store: Store, campaign: str, ids: set[str], *, force: bool,
                what: str) -> list[dict[str, Any]]:
    """Saved results of ``campaign`` that used any of ``ids``; raises unless ``force``."""
    found = [r for r in store.catalog.results(campaign=campaign) if ids & set(r["recordings"])]
    if found and not force:
        named = ", ".join(r["path"] for r in found[:_NAMED])
        more = f" and {len(found) - _NAMED} more" if len(found) > _NAMED else ""
        raise DependentsError(
            f"{len(found)} saved result(s) depend on the recordings to {what} ({named}{more}); "
            "force it to remove those results as well")
    return found


def _drop_results(store: Store, results: Sequence[Mapping[str, Any]]) -> None:
    """Delete the rows of ``results`` (inside the transaction)."""
    for r in results:
        store.catalog.delete_result(campaign=r["campaign"], kind=r["kind"],
                                    analysis_id=r["analysis_id"])


def _remove_unreferenced(store: Store, paths: Sequence[str]) -> None:
    refs = store.catalog.referenced_files()
    store.objects.delete([rel for rel in dict.fromkeys(paths) if rel not in refs])


def remove_recordings(store: Store, *, ids: Sequence[str] = (), section: str | None = None,
                      whole_campaign: bool = False, force: bool = False) -> dict[str, Any]:
    """Remove recordings of the store's campaign: ``ids`` (unique prefixes), every recording of
    ``section``, or (``whole_campaign``) the campaign itself with its recordings, sections,
    saved results and studies. Returns what was removed (the ``history`` row's detail).

    Raises
    ------
    DependentsError
        A saved result depends on a recording to remove (and not ``force``).
    StoreError
        Nothing named, or nothing matches.
    """
    if not (ids or section or whole_campaign):
        raise StoreError("name the recordings to remove: ids, a section or the whole campaign")
    campaign = store.campaign_id
    if campaign is None:
        raise StoreError(f"store {store.url} holds no campaign")
    if whole_campaign:
        infos = store.catalog.recordings(campaign=campaign)
    elif section is not None:
        infos = store.catalog.recordings(campaign=campaign, section=section)
        if not infos:
            raise StoreError(f"campaign {campaign!r} has no section {section!r} (sections: "
                             f"{', '.join(store.sections()) or 'none'})")
    else:
        infos = [store.catalog.get(key, campaign=campaign) for key in ids]
    infos = list({i.id: i for i in infos}.values())
    target = (f"campaign {campaign}" if whole_campaign else f"section {section}"
              if section is not None else ", ".join(i.id for i in infos))
    with store.writing():
        with store.catalog.transaction():  # the check under the write lock: no result saved
            results = _dependents(store, campaign, {i.id for i in infos}, force=force,
                                  what="remove")
            if whole_campaign:  # every saved result of the campaign goes with it
                results = store.catalog.results(campaign=campaign)
            manifest = store.catalog.manifest_path(campaign) if whole_campaign else None
            studies = store.catalog.study_paths(campaign) if whole_campaign else []
            detail = {"recordings": [_summary(i) for i in infos],
                      "results_removed": [r["path"] for r in results], "forced": force,
                      "whole_campaign": whole_campaign, "studies_removed": studies}
            store.catalog.delete_recordings([i.id for i in infos])
            _drop_results(store, results)
            if whole_campaign:
                store.catalog.delete_campaign(campaign)
            store.catalog.add_history(action="rm", campaign=campaign, target=target,
                                      detail=detail, now=_now(), version=_version())
        _remove_unreferenced(store, [*(p for i in infos for p in (i.parquet_path, i.raw_path)),
                                     *(r["path"] for r in results),
                                     *([manifest] if manifest else []), *studies])
    return detail


def _positions(info: RecordingInfo, given: Mapping[str, str]) -> dict[int, str]:
    """Channel index → new position, from ``given`` (channel name or current position →
    position)."""
    out: dict[int, str] = {}
    for key, position in given.items():
        if position not in POSITIONS:
            raise StoreError(f"position {position!r} is not one of {', '.join(POSITIONS)}")
        hits = [i for i, c in enumerate(info.channels) if c.name == key] or [
            i for i, c in enumerate(info.channels) if c.position == key]
        if len(hits) != 1:
            names = ", ".join(c.name for c in info.channels)
            raise StoreError(f"recording {info.id}: {'no' if not hits else 'more than one'} "
                             f"channel {key!r} (channels: {names})")
        out[hits[0]] = position
    return out


def retag_recordings(store: Store, ids: Sequence[str] = (), *, in_section: str | None = None,
                     section: str | None = None, drop: int | None = None,
                     positions: Mapping[str, str] | None = None, force: bool = False
                     ) -> dict[str, Any]:
    """Give recordings of the store's campaign (``ids``, or every one of ``in_section``) a new
    ``section``, ``drop`` (one recording only) or channel ``positions`` (channel name or
    current position → position). Returns the ``history`` row's detail (from → to).

    Raises
    ------
    DependentsError
        A saved result depends on a recording to re-tag (and not ``force``).
    StoreError
        Nothing to change, a bad section name or position, or a drop already taken.
    """
    campaign = store.campaign_id
    if campaign is None:
        raise StoreError(f"store {store.url} holds no campaign")
    if section is None and drop is None and not positions:
        raise StoreError("nothing to change: give a new section, drop or channel positions")
    if section is not None and (problem := section_name_problem(section)):
        raise StoreError(f"section name {section!r} {problem}")
    if in_section is not None:
        infos = store.catalog.recordings(campaign=campaign, section=in_section)
        if not infos:
            raise StoreError(f"campaign {campaign!r} has no section {in_section!r}")
    elif ids:
        infos = [store.catalog.get(key, campaign=campaign) for key in ids]
    else:
        raise StoreError("name the recordings to re-tag: ids or a section")
    if drop is not None and len(infos) != 1:
        raise StoreError(f"a drop number is one recording's, {len(infos)} named")
    changes = []
    for info in infos:
        new_section = section if section is not None else info.section
        new_drop = drop if drop is not None else info.drop
        taken = [o.id for o in store.catalog.recordings(campaign=campaign, section=new_section)
                 if o.drop == new_drop and new_drop is not None and o.id != info.id
                 and o.id not in {i.id for i in infos}]
        if taken:
            raise StoreError(f"drop {new_drop} of section {new_section!r} is recording "
                             f"{taken[0]} already")
        changes.append((info, new_section, new_drop, _positions(info, positions or {})))
    with store.writing():
        results = _dependents(store, campaign, {i.id for i in infos}, force=force,
                              what="re-tag")
        staged = []
        for info, new_section, new_drop, pos in changes:
            rec = store.load(info.id)
            channels = tuple(dataclasses.replace(c, position=pos.get(i, c.position))
                             for i, c in enumerate(rec.channels))
            meta = {**info.meta, "section": new_section, "drop": new_drop}
            hints = dict((meta.get("ingest_options") or {}).get("hints") or {})
            if pos:  # a rebuild from the raw source must give the new positions
                hints["channel_map"] = {**(hints.get("channel_map") or {}),
                                        **{channels[i].name: p for i, p in pos.items()}}
                meta["ingest_options"] = {**(meta.get("ingest_options") or {}),
                                          "hints": hints}
            rec = rec.replace(channels=channels, meta={**rec.meta, **meta},
                              step=f"retag(section={new_section}, drop={new_drop})")
            staged.append((info, rec, meta, pos, store.parquet_key(rec.meta)))
        detail = {"recordings": [
            {"id": info.id, "from": _summary(info),
             "to": {"section": rec.meta["section"], "drop": rec.meta["drop"],
                    "positions": [c.position for c in rec.channels]}}
            for info, rec, *_ in staged],
            "results_removed": [r["path"] for r in results], "forced": force}
        with ExitStack() as temps:
            written = []
            for _info, rec, *_ in staged:
                tmp = temps.enter_context(temp_file(store.tmp_dir, suffix=".parquet"))
                written.append((tmp, write_recording(rec, tmp,
                                                     identity=parquet_identity(rec.meta))))
            with store.catalog.transaction():
                # again under the write lock: a result saved meanwhile is seen
                results = _dependents(store, campaign, {i.id for i in infos}, force=force,
                                      what="re-tag")
                detail["results_removed"] = [r["path"] for r in results]
                for (info, _rec, meta, pos, rel), (tmp, sha) in zip(staged, written,
                                                                     strict=True):
                    store.objects.put(rel, tmp)
                    store.catalog.retag_recording(
                        info.id, section=meta["section"], drop=meta["drop"], parquet_path=rel,
                        parquet_sha256=sha, meta=meta, positions=pos)
                _drop_results(store, results)
                store.catalog.add_history(
                    action="retag", campaign=campaign,
                    target=", ".join(i.id for i in infos), detail=detail, now=_now(),
                    version=_version())
        _remove_unreferenced(store, [*(i.parquet_path for i in infos),
                                     *(r["path"] for r in results)])
    return detail
