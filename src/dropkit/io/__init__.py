"""Readers: one module per format, each declaring ``READER = ReaderSpec(...)``
(:class:`~dropkit.io._spec.ReaderSpec`: format name, suffixes, sniffing priority, container
flag, ``sniff(path) -> bool``, ``read(path, **hints) -> Recording`` and its own options).

``sniff`` never raises and leaves the file untouched; ``read`` returns SI data or raises a
:class:`~dropkit.errors.ReaderError` naming the file and the problem. :func:`readers` is the one
ordered table, found by :func:`dropkit.plugins.discover` (the modules of this package, entry
points ``dropkit.readers``, ``$DROPKIT_PLUGINS``) and sorted by priority: :func:`read` tries the
readers in that order (most specific first).

Common hints (:data:`COMMON_OPTIONS`; every reader accepts and ignores what does not apply):
``fs_hz`` (float, Hz), ``units`` (str, the unit of all channels when the file does not say),
``channel_map`` (mapping name → position), ``sensor_range_g`` (mapping name → full scale in g),
``channels`` (names of the channels to keep, a sequence or a comma-separated string: the text
readers leave the others unread, so a channel in a unit dropkit does not know need not lose the
file; :func:`read` applies it to every format). Each option is declared once, here or in its
reader's spec; ``dropkit ingest``'s flags and the manifest's keys are derived from them
(:func:`options`).
"""

from __future__ import annotations

import stat
from functools import cache
from pathlib import Path
from typing import Any

from dropkit.errors import UnsupportedFormatError
from dropkit.io._spec import ReaderOption, ReaderSpec, non_empty_text, positive_number
from dropkit.plugins import PluginError, discover, plugin_module_names
from dropkit.recording import POSITIONS, Recording
from dropkit.units import to_si


def _positions(cmap: dict[str, str]) -> dict[str, str] | None:
    for name, pos in cmap.items():
        if pos not in POSITIONS:
            raise ValueError(f"{name}: position {pos!r} is not one of {', '.join(POSITIONS)}")
    return cmap or None


def _ranges_g(ranges: dict[str, Any]) -> dict[str, float] | None:
    check = positive_number("g")
    out = {}
    for name, value in ranges.items():
        try:
            out[name] = check(value)
        except ValueError as exc:
            raise ValueError(f"{name}: {exc}") from None
    return out or None


def _unit(value: Any) -> str:
    to_si(non_empty_text(value))  # raises for a unit dropkit does not know
    return value


def _selection(names: list[str]) -> list[str]:
    if not names:
        raise ValueError("give at least one channel name")
    return names


#: the hints every reader takes (in the order ``dropkit ingest --help`` shows them)
COMMON_OPTIONS: tuple[ReaderOption, ...] = (
    ReaderOption("channel_map", "COLUMN=POSITION (rail, sleeper, ballast, wheel, other).",
                 form="pairs", check=_positions, flag="--map", key="channels",
                 metavar="COLUMN=POSITION"),
    ReaderOption("fs_hz", "Sample rate in Hz when the file lacks it.", type=float, unit="Hz",
                 check=positive_number("Hz"), flag="--fs"),
    ReaderOption("units", "Unit of all channels when the file lacks it.", check=_unit),
    ReaderOption("channels", "Keep only these channels (NAME, repeatable or comma-separated); "
                 "the others are not read.", form="names", check=_selection, key=None),
    ReaderOption("sensor_range_g", "Sensor full scale in g by channel name or position.",
                 form="pairs", unit="g", check=_ranges_g, flag=None),
    ReaderOption("format", "Read with this reader instead of sniffing.",
                 check=non_empty_text, flag=None),
)


@cache
def _readers(_plugins: tuple[str, ...]) -> tuple[ReaderSpec, ...]:
    specs: dict[str, tuple[str, ReaderSpec]] = {}
    for module, spec in discover("readers", "dropkit.io", "READER"):
        if not isinstance(spec, ReaderSpec):
            raise PluginError(f"{module}.READER must be a dropkit.io.ReaderSpec, got "
                              f"{type(spec).__name__}")
        if spec.format in specs:
            raise PluginError(f"reader format {spec.format!r} is declared by both "
                              f"{specs[spec.format][0]} and {module}")
        specs[spec.format] = (module, spec)
    table = tuple(sorted((s for _, s in specs.values()), key=lambda s: s.priority))
    _merge_options(table)
    return table


def readers() -> tuple[ReaderSpec, ...]:
    """Every registered reader in sniffing order (lowest :attr:`ReaderSpec.priority` first)."""
    return _readers(plugin_module_names("readers"))


def __getattr__(name: str) -> Any:
    if name == "READERS":  # the table's name before readers were discovered
        return readers()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _merge_options(table: tuple[ReaderSpec, ...]) -> tuple[ReaderOption, ...]:
    merged = {o.name: o for o in COMMON_OPTIONS}
    owner = dict.fromkeys(merged, "dropkit.io")
    for spec in table:
        for opt in spec.options:
            if merged.setdefault(opt.name, opt) != opt:
                raise PluginError(f"reader {spec.format!r} declares option {opt.name!r}, "
                                  f"which {owner[opt.name]} declares differently")
            owner.setdefault(opt.name, f"reader {spec.format!r}")
    return tuple(merged.values())


def options() -> tuple[ReaderOption, ...]:
    """Every reader option, each once: :data:`COMMON_OPTIONS`, then the readers' own (in
    sniffing order). An option two readers share (``encoding``) is one declaration."""
    return _merge_options(readers())


def reader(fmt: str) -> ReaderSpec:
    """The reader of format ``fmt`` (a name in :func:`formats`)."""
    for spec in readers():
        if spec.format == fmt:
            return spec
    raise UnsupportedFormatError(fmt, f"unknown format; supported: {', '.join(formats())}")


def formats() -> tuple[str, ...]:
    """The format names, in sniffing order."""
    return tuple(spec.format for spec in readers())


def sniff(path: str | Path) -> str | None:
    """Name of the first format whose reader recognises ``path``, else ``None``."""
    return next((spec.format for spec in readers() if spec.sniff(Path(path))), None)


def _select(rec: Recording, wanted: Any, path: Path) -> Recording:
    """``rec`` with only the channels named in ``wanted`` (unchanged when it has no others)."""
    from dropkit.io.channels import select_columns

    rows = select_columns(path, wanted, range(len(rec.channels)), rec.names)
    if len(rows) == len(rec.channels):
        return rec
    return rec.replace(data=rec.data[rows], channels=tuple(rec.channels[i] for i in rows),
                       step=f"channels({', '.join(rec.names[i] for i in rows)})")


def check_regular_file(path: Path) -> None:
    """Raise unless ``path`` is a regular file (or a link to one): "no such file", or "not a
    regular file" naming what it is — a FIFO or a device would block or never end, a folder
    holds no samples. Nothing is opened."""
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise UnsupportedFormatError(path, "no such file") from None
    except OSError as exc:
        raise UnsupportedFormatError(path, f"cannot read: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode):
        kind = next((name for test, name in _FILE_KINDS if test(mode)), "special file")
        raise UnsupportedFormatError(path, f"not a regular file (a {kind}); give a recording "
                                     "file")


#: what a path that is not a regular file is, for the error
_FILE_KINDS = ((stat.S_ISDIR, "directory"), (stat.S_ISFIFO, "FIFO (named pipe)"),
               (stat.S_ISCHR, "character device"), (stat.S_ISBLK, "block device"),
               (stat.S_ISSOCK, "socket"))


def read(path: str | Path, *, format: str | None = None, **hints: Any) -> Recording:  # noqa: A002
    """Read ``path`` into a :class:`Recording` in SI units.

    Parameters
    ----------
    path : path-like
        Source file.
    format : str, optional
        Force a reader (one of :func:`formats`) instead of sniffing.
    **hints
        Reader options, see the module docstring.
    """
    path = Path(path)
    check_regular_file(path)
    fmt = format or sniff(path)
    claimed = [spec for spec in readers() if path.suffix.lower() in spec.suffixes]
    if format is None and fmt is not None and claimed and claimed[0].container \
            and fmt != claimed[0].format:
        raise UnsupportedFormatError(path, f"named {path.suffix} but the content is {fmt}, not "
                                     f"{claimed[0].format} (pass format={fmt!r} if this is "
                                     "intended)")
    if fmt is None:
        # no reader recognises the content: the reader its name claims says precisely why
        # (e.g. "empty file (0 bytes)" for a zero-length .mcap)
        if not claimed:
            raise UnsupportedFormatError(path, "not a recognised recording (supported formats: "
                                         f"{', '.join(formats())})")
        fmt = claimed[0].format
    rec = reader(fmt).read(path, **hints)
    if hints.get("channels") is not None:
        rec = _select(rec, hints["channels"], path)
    return rec.replace(meta={**rec.meta, "reader": fmt}, step=f"read({fmt}: {path.name})")
