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

__all__ = [
    "COMMON_OPTIONS",
    "ReaderOption",
    "ReaderSpec",
    "check_regular_file",
    "formats",
    "options",
    "read",
    "reader",
    "readers",
    "sniff",
]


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
    found = discover("readers", "dropkit.io", "READER", entry_type=ReaderSpec, key="format")
    table = tuple(sorted((spec for _, spec in found), key=lambda s: s.priority))
    _merge_options(table)
    return table


def readers() -> tuple[ReaderSpec, ...]:
    """Every registered reader in sniffing order (lowest :attr:`ReaderSpec.priority` first).

    Returns
    -------
    tuple of ReaderSpec
        dropkit's own readers (the modules of this package) and the plugins' (entry points
        ``dropkit.readers``, ``$DROPKIT_PLUGINS``), sorted by priority: binary containers
        first, delimited text last.

    Examples
    --------
    >>> from dropkit.io import readers
    >>> [(spec.format, spec.priority) for spec in readers()]
    [('mcap', 10), ('lvm', 20), ('csv', 90)...]
    """
    return _readers(plugin_module_names("readers"))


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
    sniffing order). An option two readers share (``encoding``) is one declaration.

    Returns
    -------
    tuple of ReaderOption
        The options from which ``dropkit ingest``'s flags and the manifest's reader keys are
        derived.

    Raises
    ------
    PluginError
        Two readers declare an option of the same name differently.

    Examples
    --------
    >>> from dropkit.io import options
    >>> [o.name for o in options()][:6]
    ['channel_map', 'fs_hz', 'units', 'channels', 'sensor_range_g', 'format']
    >>> fs = next(o for o in options() if o.name == "fs_hz")
    >>> fs.flag, fs.key, fs.unit
    ('--fs', 'fs_hz', 'Hz')
    """
    return _merge_options(readers())


def reader(fmt: str) -> ReaderSpec:
    """The reader of format ``fmt`` (a name in :func:`formats`).

    Parameters
    ----------
    fmt : str
        Format name (``"csv"``, ``"lvm"``, ``"mcap"`` or a plugin's).

    Returns
    -------
    ReaderSpec
        Its declaration (``READER`` of its module).

    Raises
    ------
    UnsupportedFormatError
        No reader has that format; the message lists the supported ones.

    Examples
    --------
    >>> from dropkit.io import reader
    >>> spec = reader("csv")
    >>> spec.suffixes, spec.container
    (('.csv', '.txt', '.tsv', '.asc', '.dat'), False)
    >>> reader("wav")
    Traceback (most recent call last):
    ...
    dropkit.errors.UnsupportedFormatError: wav: unknown format; supported: mcap, lvm, csv...
    """
    for spec in readers():
        if spec.format == fmt:
            return spec
    raise UnsupportedFormatError(fmt, f"unknown format; supported: {', '.join(formats())}")


def formats() -> tuple[str, ...]:
    """The format names, in sniffing order.

    Returns
    -------
    tuple of str
        The :attr:`ReaderSpec.format` of every reader of :func:`readers`.

    Examples
    --------
    >>> from dropkit.io import formats
    >>> formats()
    ('mcap', 'lvm', 'csv'...)
    """
    return tuple(spec.format for spec in readers())


def sniff(path: str | Path) -> str | None:
    """Name of the first format whose reader recognises ``path``, else ``None``.

    The readers are tried in :func:`readers` order; none raises or changes the file (a missing
    or unreadable file is recognised by none).

    Parameters
    ----------
    path : str or Path
        The file to recognise by its content (its name is not used).

    Returns
    -------
    str or None
        A name of :func:`formats`, or ``None`` when no reader recognises the content.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from dropkit.io import sniff
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = Path(d) / "drop1.txt"
    ...     _ = path.write_text("time;rail [g]\\n0.0000;0.0\\n0.0001;1.0\\n0.0002;0.5\\n")
    ...     print(sniff(path), sniff(Path(d) / "missing.mcap"))
    csv None
    """
    return next((spec.format for spec in readers() if spec.sniff(Path(path))), None)


def _select(rec: Recording, wanted: Any, path: Path) -> Recording:
    """``rec`` with only the channels named in ``wanted`` (unchanged when it has no others)."""
    from dropkit.io._channels import select_columns

    rows = select_columns(path, wanted, range(len(rec.channels)), rec.names)
    if len(rows) == len(rec.channels):
        return rec
    return rec.replace(data=rec.data[rows], channels=tuple(rec.channels[i] for i in rows),
                       step=f"channels({', '.join(rec.names[i] for i in rows)})")


def check_regular_file(path: Path) -> None:
    """Raise unless ``path`` is a regular file (or a link to one): "no such file", or "not a
    regular file" naming what it is — a FIFO or a device would block or never end, a folder
    holds no samples. Nothing is opened.

    Parameters
    ----------
    path : Path
        The file about to be read.

    Raises
    ------
    UnsupportedFormatError
        ``path`` does not exist, cannot be examined or is not a regular file.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from dropkit.io import check_regular_file
    >>> with tempfile.TemporaryDirectory() as d:
    ...     check_regular_file(Path(d))
    Traceback (most recent call last):
    ...
    dropkit.errors.UnsupportedFormatError: ...: not a regular file (a directory); ...
    """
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
        Reader options (:func:`options`): the common ones of the module docstring (``fs_hz``
        in Hz, ``units``, ``channel_map``, ``sensor_range_g`` in g, ``channels``) and the
        reader's own; a reader ignores those that do not apply.

    Returns
    -------
    Recording
        Samples in SI units (accelerations in m/s², forces in N), ``meta["reader"]`` the
        format and one ``read(...)`` step in its history.

    Raises
    ------
    UnsupportedFormatError
        ``path`` is not a regular file, no reader recognises it, or its content is not the
        container its suffix names.
    ReaderError
        The reader recognises the file but cannot read it (the message names the problem).

    Examples
    --------
    A semicolon-separated export with a time column (0.1 ms steps: 10 kHz) and channels in g:

    >>> import tempfile
    >>> from pathlib import Path
    >>> from dropkit.io import read
    >>> rows = "".join(f"{i / 10000:.4f};{i % 2};0.5\\n" for i in range(100))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = Path(d) / "drop1.csv"
    ...     _ = path.write_text("time;rail [g];sleeper [g]\\n" + rows)
    ...     rec = read(path)
    ...     only = read(path, channels="sleeper")
    >>> rec.fs_hz, rec.names, rec.positions, rec.meta["reader"]
    (10000.0, ('rail', 'sleeper'), ('rail', 'sleeper'), 'csv')
    >>> rec.channels[0].unit, rec.data[0, :2].tolist()  # 1 g = 9.80665 m/s² (3rd CGPM, 1901)
    ('m/s^2', [0.0, 9.80665])
    >>> only.names
    ('sleeper',)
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
