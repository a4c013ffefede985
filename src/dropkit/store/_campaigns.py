"""Which campaign a store operation works on, and which catalog it uses.

A store holds many campaigns; a read (recordings, sections, the campaign's manifest data)
works on one: the one named (its id or a unique prefix), else the store's only one. With
several and none named, it refuses with one line that lists them (:class:`CampaignError`), so
two campaigns never mix in one result. A write without a manifest goes to the campaign named
(created when new: exact ids only, never a prefix), else the store's only campaign, else
:data:`~dropkit.store._schema.DEFAULT_CAMPAIGN` in an empty store.

:func:`store_scope` sets the catalog and the campaign for every :class:`~dropkit.store.Store`
opened inside it without its own (the command line opens the store through the library
functions it calls, which take the store's folder).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass

from dropkit.errors import CampaignError
from dropkit.store._schema import DEFAULT_CAMPAIGN


@dataclass(frozen=True)
class Scope:
    """The catalog (a SQLite file or ``postgresql://`` URL; None: the store's own) and the
    campaign (an id or a unique prefix; None: the store's only one) of the stores opened."""

    catalog: str | None = None
    campaign: str | None = None


_SCOPE: ContextVar[Scope] = ContextVar("dropkit_store_scope", default=Scope())  # noqa: B039 - frozen


@contextmanager
def store_scope(*, catalog: str | None = None, campaign: str | None = None) -> Iterator[Scope]:
    """Open every :class:`~dropkit.store.Store` inside the block with this catalog and
    campaign (those a Store is given win).

    Examples
    --------
    >>> from dropkit.store._campaigns import current_scope, store_scope
    >>> with store_scope(campaign="site-a"):
    ...     current_scope().campaign
    'site-a'
    >>> current_scope().campaign is None
    True
    """
    token = _SCOPE.set(Scope(catalog=catalog, campaign=campaign))
    try:
        yield _SCOPE.get()
    finally:
        _SCOPE.reset(token)


def current_scope() -> Scope:
    """The scope of :func:`store_scope` in effect (empty outside one)."""
    return _SCOPE.get()


def _listed(ids: Sequence[str]) -> str:
    return ", ".join(ids)


def for_reading(ids: Sequence[str], wanted: str | None, *, where: str) -> str | None:
    """The campaign a read works on: ``wanted`` (an id or a unique prefix), else the only one
    of ``ids`` (None when there is none).

    Raises
    ------
    CampaignError
        Several campaigns and none wanted; ``wanted`` matches none or several.

    Examples
    --------
    >>> from dropkit.store._campaigns import for_reading
    >>> for_reading(["site-a-2025", "site-b-2026"], "site-b", where="store S")
    'site-b-2026'
    >>> for_reading(["site-a-2025", "site-b-2026"], None, where="store S")
    Traceback (most recent call last):
    ...
    dropkit.errors.CampaignError: store S holds 2 campaigns (site-a-2025, site-b-2026): name one
    """
    if wanted is None:
        if len(ids) > 1:
            raise CampaignError(f"{where} holds {len(ids)} campaigns ({_listed(ids)}): name one")
        return ids[0] if ids else None
    if wanted in ids:
        return wanted
    hits = [i for i in ids if i.startswith(wanted)]
    if len(hits) == 1:
        return hits[0]
    if hits:
        raise CampaignError(f"campaign {wanted!r} is ambiguous in {where} ({_listed(hits)})")
    raise CampaignError(f"no campaign {wanted!r} in {where} (campaigns: "
                        f"{_listed(ids) or 'none'})")


def for_writing(ids: Sequence[str], wanted: str | None, *, where: str) -> str:
    """The campaign a recording without a manifest goes to: ``wanted`` (exactly; a new one is
    created), else the only one of ``ids``, else :data:`DEFAULT_CAMPAIGN` when there is none.

    Examples
    --------
    >>> from dropkit.store._campaigns import for_writing
    >>> for_writing([], None, where="store S"), for_writing(["a"], None, where="store S")
    ('default', 'a')
    >>> for_writing(["a", "b"], "c", where="store S")
    'c'
    """
    if wanted is not None:
        if not wanted.strip() or wanted != wanted.strip():
            raise CampaignError(f"campaign id {wanted!r} must be non-empty, without surrounding "
                                "spaces")
        return wanted
    if len(ids) > 1:
        raise CampaignError(f"{where} holds {len(ids)} campaigns ({_listed(ids)}): name the one "
                            "to add to")
    return ids[0] if ids else DEFAULT_CAMPAIGN
