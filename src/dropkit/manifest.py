"""Campaign manifest (TOML): which files belong to which section and drop, and how to read them.

Schema::

    [campaign]
    id = "site-2026-03"
    sample_rate_hz = 10000          # optional: a check, not a hint
    reference_section = "nomat"
    treated_section = "mat"
    [sections.nomat]
    label = "ballasted track without mat"
    has_mat = false
    [[recordings]]
    file = "nomat_drop1.csv"        # relative to the manifest
    section = "nomat"
    drop = 1
    units = "m/s^2"                 # optional; unit of all channels when the file does not say
    channels = { ch1 = "rail", ch2 = "sleeper", ch3 = "ballast" }   # wins over names
    sensor_range_g = { ch1 = 1000, ch2 = 100 }                      # by name or position

Optional per-recording reader options: the keys of :func:`dropkit.io.options` — the common
ones (``fs_hz``, ``format``, ``units``, ``channels``, ``sensor_range_g``) and those the readers
declare (``fields`` for MCAP role → field, ``encoding``, ``delimiter``, ``decimal``,
``time_column``, and any a plugin reader adds). Keys the schema does not know (a start time, the
wheelset mass, the operator, sign-off names, …) are kept as metadata (:meth:`Manifest.unknown_keys`
lists them); one that is a near miss of a known key (``fs_hx``, ``chanels``, ``[[recording]]``)
is an error whose message says which key was probably meant. The known keys are checked and a
malformed value raises :class:`~dropkit.errors.ManifestError` naming the manifest, the entry
and the key. When the manifest declares its sections (``[sections.*]``), a recording of a
section not declared is an error (a typo would otherwise start a section of its own); a
manifest without ``[sections]`` declares its sections by its recordings.

Section names follow :func:`section_name_problem` (letters, digits and `` -_.+@``; never a path).
A file listed by two entries is an error naming both (one file is one drop). A ``file`` outside
the manifest's folder (``../shared/x.csv``, an absolute path) is allowed — campaigns share
folders — with one :class:`ManifestWarning` per manifest; every entry's ``file`` is the resolved
path (the store records it as ``source_path``, and the text as written as ``manifest_file``).
"""

from __future__ import annotations

import difflib
import hashlib
import math
import tomllib
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dropkit.errors import ManifestError
from dropkit.io import ReaderOption, options

_CAMPAIGN_KNOWN = ("id", "sample_rate_hz", "reference_section", "treated_section")
_TOP_KNOWN = ("campaign", "sections", "recordings")
_SECTION_KNOWN = ("label", "has_mat")
#: keys of a ``[[recordings]]`` entry besides the reader options (:func:`_reader_keys`)
_ENTRY_KEYS = ("file", "section", "drop")
#: how close an unknown key must be to a known one to be refused with a "did you mean" hint
#: (:func:`difflib.get_close_matches` ratio; dropkit choice: ``fs_hx``, ``encodng``, ``unit``,
#: ``gian`` are caught, ``time``, ``operator``, ``weather``, ``remarks`` are not)
_NEAR_MISS = 0.75
#: characters a section name may hold besides Unicode letters and digits (dropkit choice: what
#: campaign sheets use — ``nomat``, ``mat-A``, ``site 2.1``, ``钢轨`` — and no path separator)
SECTION_CHARS = " -_.+@"
#: longest section name (a directory and file-name part; file systems allow 255 bytes)
MAX_SECTION_CHARS = 100
#: outside-folder files named in the one warning of a manifest
_NAMED_IN_WARNING = 3


class ManifestWarning(UserWarning):
    """The manifest was read, but something in it deserves a look (e.g. files outside its
    folder)."""


def section_name_problem(name: object) -> str | None:
    """What is wrong with ``name`` as a section name, or None when it is fine.

    A section name is 1…:data:`MAX_SECTION_CHARS` characters, each a Unicode letter or digit
    or one of :data:`SECTION_CHARS`, without a leading ``.``, a ``..`` or surrounding spaces:
    it names a folder of the store and a part of exported file names, so it can never be read
    as a path (dropkit choice).
    """
    if not isinstance(name, str) or not name.strip():
        return f"must be a non-empty string, got {name!r}"
    if len(name) > MAX_SECTION_CHARS:
        return f"is {len(name)} characters long, more than {MAX_SECTION_CHARS}"
    bad = sorted({c for c in name if not (c.isalnum() or c in SECTION_CHARS)})
    if bad:
        return (f"has {''.join(bad)!r}: only letters, digits and {SECTION_CHARS.strip()!r} or "
                "spaces are allowed (a section name is never a path)")
    if name.startswith(".") or ".." in name or name != name.strip():
        return "must not start with '.', hold '..' or start or end with a space"
    return None


@dataclass(frozen=True)
class ManifestEntry:
    """One ``[[recordings]]`` entry.

    Parameters
    ----------
    file : Path
        Absolute, resolved path of the source file (relative ones against the manifest's
        folder).
    file_as_written : str
        ``file`` as the manifest spells it.
    section, drop : str, int or None
    units : str or None
        Unit of all channels when the file does not say it.
    channel_map : mapping
        Channel name → position; wins over names.
    sensor_range_g : mapping
        Channel name or position → sensor full scale, in g (9.80665 m/s²).
    reader_hints : mapping
        Further reader options (``fs_hz`` in Hz, ``format``, ``fields``, ``encoding``, …).
    extra : mapping
        Keys the schema does not know, kept as recording metadata.
    """

    file: Path
    section: str
    drop: int | None
    file_as_written: str = ""
    units: str | None = None
    channel_map: Mapping[str, str] = field(default_factory=dict)
    sensor_range_g: Mapping[str, float] = field(default_factory=dict)
    reader_hints: Mapping[str, Any] = field(default_factory=dict)
    extra: Mapping[str, Any] = field(default_factory=dict)
    index: int = 0

    def hints(self) -> dict[str, Any]:
        """Keyword hints for :func:`dropkit.io.read` (only those given)."""
        out: dict[str, Any] = dict(self.reader_hints)
        if self.units is not None:
            out["units"] = self.units
        if self.channel_map:
            out["channel_map"] = dict(self.channel_map)
        return out


@dataclass(frozen=True)
class Manifest:
    """A parsed campaign manifest.

    ``campaign`` holds the ``[campaign]`` table (all keys, known and unknown), ``sections`` the
    ``[sections.*]`` tables, ``extra`` any other top-level table or key. ``sha256`` hashes the
    manifest's bytes (stored in the raw zone with the campaign).
    """

    path: Path
    campaign: Mapping[str, Any]
    sections: Mapping[str, Mapping[str, Any]]
    recordings: tuple[ManifestEntry, ...]
    extra: Mapping[str, Any]
    sha256: str
    source_bytes: bytes = field(repr=False, default=b"")

    @property
    def id(self) -> str:
        return str(self.campaign.get("id") or self.path.stem)

    @property
    def sample_rate_hz(self) -> float | None:
        v = self.campaign.get("sample_rate_hz")
        return None if v is None else float(v)

    def unknown_keys(self) -> list[str]:
        """The keys the schema does not know, kept as metadata: ``campaign.site``,
        ``sections.mat.note``, ``recordings.time`` (once however many entries have it), and
        other top-level tables (``signoff``), in the manifest's order."""
        out = [*self.extra, *(f"campaign.{k}" for k in self.campaign if k not in
                              _CAMPAIGN_KNOWN)]
        out += [f"sections.{n}.{k}" for n, sec in self.sections.items() for k in sec
                if k not in _SECTION_KNOWN]
        out += [f"recordings.{k}" for e in self.recordings for k in e.extra]
        return list(dict.fromkeys(out))

    def to_dict(self) -> dict[str, Any]:
        """What :meth:`dropkit.store.Store.campaign` returns: ``[campaign]`` keys at the top,
        ``sections`` and the other unknown top-level keys beside them."""
        return {
            **dict(self.extra),
            **dict(self.campaign),
            "id": self.id,
            "sections": {k: dict(v) for k, v in self.sections.items()},
        }


def _err(path: Path, where: str, problem: str) -> ManifestError:
    return ManifestError(f"{path}: {where}: {problem}")


def _number(path: Path, where: str, value: Any, *, positive: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise _err(path, where, f"expected a number, got {value!r}")
    if positive and value <= 0:
        raise _err(path, where, f"must be positive, got {value!r}")
    return float(value)


def _string(path: Path, where: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise _err(path, where, f"expected a non-empty string, got {value!r}")
    return value


def _table(path: Path, where: str, value: Any) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise _err(path, where, f"expected a table, got {type(value).__name__}")
    return value


def _reader_keys() -> dict[str, ReaderOption]:
    """Manifest key → reader option, for every option with a key (:func:`dropkit.io.options`)."""
    return {opt.key: opt for opt in options() if opt.key}


def _refuse_near_misses(path: Path, where: str, keys: Any, *, known: Any) -> None:
    """Refuse an unknown key close to a ``known`` one (:func:`difflib.get_close_matches`):
    free keys are allowed, but ``chanels`` is a typo, not a note — kept as metadata it would
    leave the channels unmapped without a word."""
    known = list(known)
    for key in keys:
        if key in known:
            continue
        if close := difflib.get_close_matches(key, known, n=1, cutoff=_NEAR_MISS):
            raise _err(path, where, f"unknown key {key!r}: did you mean {close[0]!r}? (keys "
                                    "the schema does not know are kept as metadata, but this "
                                    "one is too close to a known one)")


def _entry(path: Path, i: int, raw: Any) -> ManifestEntry:
    where = f"recordings[{i}]"
    tbl = _table(path, where, raw)
    if "file" not in tbl:
        raise _err(path, where, "missing key 'file'")
    if "section" not in tbl:
        raise _err(path, where, "missing key 'section'")
    written = _string(path, f"{where}.file", tbl["file"])
    file = (path.parent / written).resolve()  # an absolute `written` replaces the folder
    section = tbl["section"]
    if problem := section_name_problem(section):
        raise _err(path, f"{where}.section", f"section name {section!r} {problem}")
    drop = tbl.get("drop")
    if drop is not None and (isinstance(drop, bool) or not isinstance(drop, int) or drop < 0):
        raise _err(path, f"{where}.drop", f"expected a non-negative integer, got {drop!r}")
    given: dict[str, Any] = {}
    keys = _reader_keys()
    for key, opt in keys.items():
        if key in tbl:
            try:
                value = opt.from_manifest(tbl[key])
            except ValueError as exc:
                raise _err(path, f"{where}.{key}", str(exc)) from None
            if value is not None:
                given[opt.name] = value
    units = given.pop("units", None)
    cmap = given.pop("channel_map", {})
    ranges = given.pop("sensor_range_g", {})
    extra = {k: v for k, v in tbl.items() if k not in _ENTRY_KEYS and k not in keys}
    _refuse_near_misses(path, where, extra, known=[*_ENTRY_KEYS, *keys])
    return ManifestEntry(
        file=file, file_as_written=written, section=section, drop=drop, units=units,
        channel_map=cmap,
        sensor_range_g=ranges, reader_hints=given, extra=extra, index=i,
    )


def parse_manifest(text: bytes, *, path: Path) -> Manifest:
    """Parse manifest bytes; ``path`` locates relative files and names the manifest in errors."""
    try:
        doc = tomllib.loads(text.decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise ManifestError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ManifestError(f"{path}: invalid TOML: {exc}") from None
    _refuse_near_misses(path, "top level", doc, known=_TOP_KNOWN)
    campaign = dict(_table(path, "[campaign]", doc.get("campaign", {})))
    _refuse_near_misses(path, "[campaign]", campaign, known=_CAMPAIGN_KNOWN)
    if "id" in campaign:
        _string(path, "campaign.id", campaign["id"])
    if campaign.get("sample_rate_hz") is not None:
        _number(path, "campaign.sample_rate_hz", campaign["sample_rate_hz"])
    sections_raw = _table(path, "[sections]", doc.get("sections", {}))
    sections = {k: dict(_table(path, f"[sections.{k}]", v)) for k, v in sections_raw.items()}
    for k, sec in sections.items():
        if problem := section_name_problem(k):
            raise _err(path, f"[sections.{k}]", f"section name {k!r} {problem}")
        _refuse_near_misses(path, f"[sections.{k}]", sec, known=_SECTION_KNOWN)
        if "has_mat" in sec and not isinstance(sec["has_mat"], bool):
            raise _err(
                path, f"sections.{k}.has_mat", f"expected true/false, got {sec['has_mat']!r}"
            )
    recs_raw = doc.get("recordings", [])
    if not isinstance(recs_raw, list):
        raise _err(path, "recordings", "expected an array of tables ([[recordings]])")
    if not recs_raw:
        raise _err(path, "recordings", "the manifest lists no [[recordings]]")
    entries = tuple(_entry(path, i, r) for i, r in enumerate(recs_raw))
    for e in entries:
        if sections and e.section not in sections:
            close = difflib.get_close_matches(e.section, list(sections), n=1, cutoff=0.6)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise _err(path, f"recordings[{e.index}].section",
                       f"section {e.section!r} is not declared in [sections] (declared: "
                       f"{', '.join(sections)}){hint}")
    known_sections = set(sections) | {e.section for e in entries}
    for key in ("reference_section", "treated_section"):
        if key in campaign:
            name = _string(path, f"campaign.{key}", campaign[key])
            if name not in known_sections:
                raise _err(path, f"campaign.{key}",
                           f"section {name!r} is neither in [sections] nor used by a recording")
    seen: dict[tuple[str, int], int] = {}
    for e in entries:
        if e.drop is not None:
            key2 = (e.section, e.drop)
            if key2 in seen:
                raise _err(path, f"recordings[{e.index}]",
                           f"section {e.section!r} drop {e.drop} already listed as "
                           f"recordings[{seen[key2]}]")
            seen[key2] = e.index
    files: dict[Path, ManifestEntry] = {}
    for e in entries:
        if (first := files.setdefault(e.file, e)) is not e:
            raise _err(path, f"recordings[{e.index}]",
                       f"file {e.file_as_written!r} (section {e.section!r}) is also "
                       f"recordings[{first.index}] (section {first.section!r}); one file is one "
                       "drop: list it once")
    outside = [e for e in entries if not e.file.is_relative_to(path.parent.resolve())]
    if outside:
        named = ", ".join(e.file_as_written for e in outside[:_NAMED_IN_WARNING])
        more = f" and {len(outside) - _NAMED_IN_WARNING} more" if len(outside) > \
            _NAMED_IN_WARNING else ""
        warnings.warn(ManifestWarning(
            f"{path.name}: {len(outside)} file(s) outside the manifest's folder ({named}{more}); "
            "read from there, their resolved paths recorded as source_path"), stacklevel=2)
    extra = {k: v for k, v in doc.items() if k not in {"campaign", "sections", "recordings"}}
    return Manifest(
        path=path, campaign=campaign, sections=sections, recordings=entries, extra=extra,
        sha256=hashlib.sha256(text).hexdigest(), source_bytes=text,
    )


def load_manifest(path: str | Path) -> Manifest:
    """Read and check a campaign manifest (TOML, UTF-8)."""
    path = Path(path)
    try:
        text = path.read_bytes()
    except OSError as exc:
        raise ManifestError(f"{path}: cannot read manifest: {exc.strerror or exc}") from None
    return parse_manifest(text, path=path.resolve())
