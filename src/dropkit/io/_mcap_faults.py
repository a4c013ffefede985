"""What the MCAP reader says about faulty input: truncation, damaged chunks, skipped topics and
messages that do not decode — never a silently shorter or wrong recording.

:func:`check` turns what :func:`dropkit.io._mcap_scan.scan` and the reader's collection step
found into recording flags, ``meta`` entries and warning texts (a :class:`McapSalvageWarning`
each), or refuses the file with a :class:`~dropkit.errors.ReaderError` when nothing usable is
left or ``strict`` mode asks for a clean file:

==========================  ==========================  ===================================
flag                        ``meta`` key                when
==========================  ==========================  ===================================
``salvaged``                ``salvage``                 the file ends early (power loss)
``damaged_chunks``          ``damaged_chunks``          a chunk skipped as damaged
``undecodable_messages``    ``undecodable_messages``    messages skipped, counted per topic
(none)                      ``skipped_topics``          a topic without recognisable samples
==========================  ==========================  ===================================
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dropkit.errors import ReaderError, UndecodableError  # noqa: F401 - faults.UndecodableError
from dropkit.io._mcap_scan import MAGIC, ScanResult

#: messages of a topic tried before it is skipped as not holding recognisable samples —
#: dropkit choice: a logger cut off while writing leaves one bad first message (two when it
#: restarts), while a topic of other data (logs, images) fails on every message; three tries
#: tell the two apart and bound the decoding spent on topics that are not read
FIRST_MESSAGE_ATTEMPTS = 3


class McapSalvageWarning(UserWarning):
    """An MCAP was read with parts of it left out: a truncated or corrupt tail, a damaged
    chunk, or messages that do not decode (the recording is flagged and ``meta`` says what)."""


@dataclass
class Undecodable:
    """Messages of one MCAP channel that did not decode or did not fit its field plan."""

    seen: int = 0  # messages of the channel so far (1-based number of the current one)
    numbers: list[int] = field(default_factory=list)  # message numbers within the channel
    first_reason: str = ""

    def note(self, exc: BaseException) -> None:
        if not self.numbers:
            self.first_reason = str(exc)
        self.numbers.append(self.seen)

    def to_meta(self) -> dict[str, Any]:
        return {"count": len(self.numbers), "messages": self.numbers[:100],
                "first_reason": self.first_reason}


def skip_entry(channel: Any, res: ScanResult, bad: Undecodable) -> dict[str, Any]:
    """The ``skipped_topics`` entry of an MCAP channel none of whose messages were read."""
    schema = res.schemas.get(channel.schema_id) if channel.schema_id else None
    tried = len(bad.numbers)
    reason = bad.first_reason if tried <= 1 else (
        f"{bad.first_reason} (and the next {tried - 1} message(s) alike)")
    return {"topic": channel.topic, "schema": schema.name if schema is not None else "",
            "reason": reason}


def check(path: Path, res: ScanResult, sources: Mapping[int, Any],
          skipped: Mapping[int, dict[str, Any]], meta: dict[str, Any], *, strict: bool,
          wanted_topics: set[str] | None) -> tuple[list[str], list[str]]:
    """(flags, warning texts) of what was left out; ``meta`` gets the details (see the module
    docstring). ``sources`` are the reader's topics (``.topic``, ``.undecodable``).

    Raises
    ------
    ReaderError
        Nothing readable is left, or ``strict`` and anything was left out.
    """
    flags: list[str] = []
    notes: list[str] = []

    def refuse(empty: str, strict_refuses: str, listing: str) -> None:
        """Raise when nothing is left (``empty``) or in strict mode (``strict_refuses``)."""
        if not sources or strict:
            raise ReaderError(path, f"{strict_refuses if sources else empty} — {listing}")

    if not res.complete:
        where = f"byte {res.stop_offset} of {res.file_size}"
        if not sources:
            raise ReaderError(path, f"truncated or corrupt MCAP with no complete message: "
                                    f"{res.stop_reason} at {where}")
        if strict:
            raise ReaderError(path, f"truncated or corrupt MCAP ({res.stop_reason} at {where}); "
                                    "strict mode refuses salvage")
        lost = res.file_size - res.last_good_offset
        meta["salvage"] = {
            "reason": res.stop_reason, "stop_offset": res.stop_offset,
            "kept_bytes": res.last_good_offset, "lost_bytes": lost,
            "chunks_kept": res.n_chunks, "messages_kept": res.n_messages,
        }
        flags.append("salvaged")
        notes.append(f"{path}: truncated MCAP salvaged — {res.stop_reason} at {where}; kept "
                     f"{res.n_messages} messages in {res.n_chunks} complete chunks, {lost} "
                     "trailing bytes unread")
    if res.damaged:
        damaged = [_damage_entry(d, res) for d in res.damaged]
        listing = "; ".join(
            f"{'chunk ' + str(d['chunk']) if d['chunk'] else 'record'} at byte {d['offset']}"
            f"{' (' + ', '.join(d['topics']) + ')' if d.get('topics') else ''}: {d['reason']}"
            + (f", resumed at byte {d['resumed_at']}" if "resumed_at" in d else "")
            for d in damaged)
        refuse("no readable message: damaged MCAP", "damaged MCAP (strict mode refuses it)",
               listing)
        meta["damaged_chunks"] = damaged
        flags.append("damaged_chunks")
        notes.append(f"{path}: damaged MCAP chunk(s) skipped, their samples are missing (a NaN "
                     f"gap where later samples follow) — {listing}")
    if skipped:
        listing = "; ".join(f"{s['topic']}: {s['reason']}" for s in skipped.values())
        refuse("no recognised samples in any topic", "strict mode refuses unrecognised topics",
               listing)
        meta["skipped_topics"] = list(skipped.values())
    if not sources:
        what = f" on topics {sorted(wanted_topics)}" if wanted_topics is not None else ""
        raise ReaderError(path, f"MCAP holds no messages{what}")
    bad = {s.topic: s.undecodable.to_meta() for s in sources.values() if s.undecodable.numbers}
    if bad:
        listing = "; ".join(f"{t}: {b['count']} message(s), first {b['messages'][0]} "
                            f"({b['first_reason']})" for t, b in bad.items())
        if strict:
            raise ReaderError(path, f"strict mode refuses messages that do not decode — {listing}")
        meta["undecodable_messages"] = bad
        flags.append("undecodable_messages")
        notes.append(f"{path}: messages skipped because they do not decode, their samples "
                     f"are missing — {listing}")
    return flags, notes


def _damage_entry(d: dict[str, Any], res: ScanResult) -> dict[str, Any]:
    """A damaged span of the scan for ``meta``: channel ids as topic names."""
    out = {k: v for k, v in d.items() if k != "channels"}
    if "channels" in d:
        out["topics"] = sorted({res.channels[c].topic for c in d["channels"]
                                if c in res.channels})
    return out


def not_mcap_reason(path: Path) -> str:
    """Why a file without the MCAP magic is not one: cut magic, UTF-16 or other text, binary."""
    with open(path, "rb") as fh:
        head = fh.read(512)
    if len(head) < 8 and MAGIC.startswith(head):
        return "MCAP magic cut short (file truncated inside its first 8 bytes)"
    if head.startswith((b"\xff\xfe", b"\xfe\xff")):
        return "not an MCAP file: it is UTF-16 text (CSV or similar?)"
    try:
        text = head.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = None
    if text is not None and text.isprintable() or (text and "\n" in text):
        first = text.splitlines()[0][:60] if text else ""
        return f"not an MCAP file: it is text (CSV or similar?), first line {first!r}"
    return "not an MCAP file (no MCAP magic at the start; random or unknown binary data)"
