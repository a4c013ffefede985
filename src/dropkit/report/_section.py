"""What a report section is, where the registry finds them and which ones a template draws.

A report section is one module that defines ``SECTION = Section(...)``: its name, the function
that builds its part of the template data from a :class:`~dropkit.report.context.ReportContext`,
the JSON-schema fragment of that data and the Typst file that draws it. The registry is
:func:`dropkit.plugins.discover` over ``dropkit.report.sections`` (plus entry points and
``DROPKIT_PLUGINS``); the set and the order of the sections a report has are data: the list
``sections`` of the template folder's ``report.toml`` (:func:`section_names`).
"""

from __future__ import annotations

import re
import sys
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from dropkit.errors import ReportError
from dropkit.plugins import discover

#: the file of a template folder that lists its sections, in order
SECTION_LIST = "report.toml"
#: a section name: the template data key and the file ``sections/<name>.typ`` (no path can
#: hide in it)
NAME = re.compile(r"[a-z][a-z0-9_]*")


@dataclass(frozen=True)
class Section:
    """One report section (dropkit choice: a frozen spec, one per module, as ``SECTION``).

    Attributes
    ----------
    name : str
        Lower-case identifier: the key of its data in the template data and the Typst file
        ``sections/<name>.typ`` that draws it (that file defines ``section(data)``).
    build : callable, optional
        ``build(ctx) -> value``: the JSON value of ``data[name]`` from the
        :class:`~dropkit.report.context.ReportContext`; None for a section that only draws (the
        cover, the contents).
    schema : mapping, optional
        The JSON-schema fragment of that value (given exactly when ``build`` is).
    template : Path, optional
        The ``.typ`` file, used when the template folder has no ``sections/<name>.typ``; None:
        ``<name>.typ`` beside the module when there is one (a plugin ships its file so), else
        the shipped template's ``sections/<name>.typ``.
    needs : tuple of str
        Other sections whose data its Typst file reads (built even when not listed).

    Examples
    --------
    >>> from dropkit.report import Section
    >>> Section("drop_count", build=lambda ctx: {"n": 2},
    ...         schema={"type": "object", "properties": {"n": {"type": "integer"}}}).name
    'drop_count'
    """

    name: str
    build: Callable[[Any], Any] | None = None
    schema: Mapping[str, Any] | None = None
    template: Path | None = None
    needs: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not NAME.fullmatch(self.name):
            raise ReportError(f"report section name {self.name!r} is not a lower-case "
                              "identifier (letters, digits, _)")
        if (self.build is None) != (self.schema is None):
            raise ReportError(f"report section {self.name!r}: give both build and schema, "
                              "or neither (a section that only draws)")

    def template_file(self, template_dir: Path) -> Path:
        """The Typst file that draws the section: the template folder's
        ``sections/<name>.typ``, else :attr:`template` (from :func:`registry`: the file beside
        the module), else the shipped one."""
        own = Path(template_dir) / "sections" / f"{self.name}.typ"
        if own.is_file():
            return own
        if self.template is not None:
            return Path(self.template)
        return _shipped_dir() / "sections" / f"{self.name}.typ"


def _shipped_dir() -> Path:
    from dropkit.report.render import default_template_dir

    return default_template_dir()


def registry() -> dict[str, Section]:
    """Every report section known: dropkit's own, entry points, then ``DROPKIT_PLUGINS``; a
    section without :attr:`Section.template` gets ``<name>.typ`` beside its module, if any."""
    out: dict[str, Section] = {}
    for module, entry in discover("sections", "dropkit.report.sections", "SECTION",
                                  entry_type=Section, key="name"):
        beside = _beside_module(module, entry.name)
        out[entry.name] = entry if entry.template or beside is None else replace(
            entry, template=beside)
    return out


def _beside_module(module: str, name: str) -> Path | None:
    """``<name>.typ`` in the folder of the (imported) module, when there is one."""
    file = getattr(sys.modules.get(module), "__file__", None)
    typ = None if file is None else Path(file).with_name(f"{name}.typ")
    return typ if typ is not None and typ.is_file() else None


def section_names(template_dir: Path | None = None) -> tuple[str, ...]:
    """The ``sections`` list of ``template_dir/report.toml``; a folder without that file (an
    older custom template) gets the shipped template's list."""
    path = Path(template_dir or _shipped_dir()) / SECTION_LIST
    if not path.is_file():
        path = _shipped_dir() / SECTION_LIST
    try:
        names = tomllib.loads(path.read_text(encoding="utf-8")).get("sections")
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ReportError(f"{path}: cannot read the section list ({exc})") from None
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ReportError(f"{path}: `sections` must be a list of section names")
    if len(set(names)) != len(names):
        raise ReportError(f"{path}: a section is listed twice in `sections`")
    return tuple(names)


def sections_of(template_dir: Path | None = None) -> list[Section]:
    """The sections a template draws, in its order; an unknown name is a one-line error."""
    known = registry()
    names = section_names(template_dir)
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ReportError(f"{Path(template_dir or _shipped_dir()) / SECTION_LIST} lists "
                          f"section {unknown[0]!r}, which no module declares (known: "
                          f"{', '.join(sorted(known))})")
    return [known[n] for n in names]


def with_needs(sections: list[Section]) -> list[Section]:
    """``sections`` followed by the sections they need and are not among them: the ones whose
    data the report builds."""
    known = registry()
    out = list(sections)
    for s in out:  # grows while it is walked: a need's needs are added too
        for n in s.needs:
            if n not in known:
                raise ReportError(f"report section {s.name!r} needs section {n!r}, which no "
                                  "module declares")
            if known[n] not in out:
                out.append(known[n])
    return out
