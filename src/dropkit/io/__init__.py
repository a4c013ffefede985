"""Readers: one module per format, each exposing ``sniff(path) -> bool`` and
``read(path, **hints) -> Recording``.

``sniff`` never raises and leaves the file untouched; ``read`` returns SI data or raises a
:class:`~dropkit.errors.ReaderError` naming the file and the problem. :data:`READERS` is the one
ordered table: :func:`read` tries the readers in that order (most specific first).

Common hints (every reader accepts and ignores what does not apply):
``fs_hz`` (float, Hz), ``units`` (str, the unit of all channels when the file does not say),
``channel_map`` (mapping name → position), ``sensor_range_g`` (mapping name → full scale in g),
``channels`` (names of the channels to keep, a sequence or a comma-separated string: the text
readers leave the others unread, so a channel in a unit dropkit does not know need not lose the
file; :func:`read` applies it to every format).
"""

from __future__ import annotations

import importlib
import stat
from pathlib import Path
from types import ModuleType
from typing import Any

from dropkit.errors import UnsupportedFormatError
from dropkit.recording import Recording

#: (format name, module, file-name suffixes) in sniffing order — the most specific formats first.
#: The suffixes only choose whose error to show when no reader recognises a file's content.
READERS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("mcap", "dropkit.io.mcap", (".mcap",)),
    ("lvm", "dropkit.io.lvm", (".lvm",)),
    ("csv", "dropkit.io.csv", (".csv", ".txt", ".tsv", ".asc", ".dat")),
)

#: formats whose file name promises a binary container: other content under that name (a CSV
#: saved as ``.mcap``) is refused rather than read as whatever it sniffs as
CONTAINER_FORMATS: tuple[str, ...] = ("mcap",)


def reader_module(fmt: str) -> ModuleType:
    """The reader module of format ``fmt`` (a name in :data:`READERS`)."""
    for name, module, _ in READERS:
        if name == fmt:
            return importlib.import_module(module)
    raise UnsupportedFormatError(fmt, f"unknown format; supported: {', '.join(formats())}")


def formats() -> tuple[str, ...]:
    return tuple(name for name, _, _ in READERS)


def sniff(path: str | Path) -> str | None:
    """Name of the first format whose reader recognises ``path``, else ``None``."""
    for name, _, _ in READERS:
        if reader_module(name).sniff(Path(path)):
            return name
    return None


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
    claimed = [name for name, _, sfx in READERS if path.suffix.lower() in sfx]
    if format is None and fmt is not None and claimed and claimed[0] in CONTAINER_FORMATS \
            and fmt != claimed[0]:
        raise UnsupportedFormatError(path, f"named {path.suffix} but the content is {fmt}, not "
                                     f"{claimed[0]} (pass format={fmt!r} if this is intended)")
    if fmt is None:
        # no reader recognises the content: the reader its name claims says precisely why
        # (e.g. "empty file (0 bytes)" for a zero-length .mcap)
        if not claimed:
            raise UnsupportedFormatError(path, "not a recognised recording (supported formats: "
                                         f"{', '.join(formats())})")
        fmt = claimed[0]
    rec = reader_module(fmt).read(path, **hints)
    if hints.get("channels") is not None:
        rec = _select(rec, hints["channels"], path)
    return rec.replace(meta={**rec.meta, "reader": fmt}, step=f"read({fmt}: {path.name})")
