"""What a reader module declares: :class:`ReaderSpec` (``READER = ReaderSpec(...)``) and its
:class:`ReaderOption` s — declared once, from which ``dropkit ingest``'s flags,
:func:`dropkit.ingest.file_hints` and the manifest's reader keys are derived.

An option has one of four forms: ``"value"`` (one value: ``--fs 10000``, ``fs_hz = 10000``),
``"pairs"`` (a mapping: repeatable ``--field ROLE=NAME``, a TOML table), ``"names"`` (a list:
repeatable, comma-separated ``--channels a,b``, a TOML array) or ``"switch"`` (a bare flag
``--no-time-column`` that gives the hint :attr:`ReaderOption.switch`; in a manifest the value
itself). Its ``check`` turns the given value into the hint the reader takes (``None`` = leave it
out) and raises :class:`ValueError` with what is wrong; the CLI and the manifest put the flag
or the key in front.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from dropkit.errors import DropkitError
from dropkit.options import parse_pairs
from dropkit.recording import Recording

OptionForm = Literal["value", "pairs", "names", "switch"]


def _as_is(value: Any) -> Any:
    return value


@dataclass(frozen=True)
class ReaderOption:
    """One reader option (a keyword of ``read``), declared once.

    Parameters
    ----------
    name : str
        The keyword of the reader's ``read`` (and of :func:`dropkit.io.read`).
    help : str
        One line for ``dropkit ingest --help``.
    form : {"value", "pairs", "names", "switch"}
        See the module docstring.
    type : type
        CLI type of a ``"value"`` option (``str``, ``float``, ``int``).
    unit : str, optional
        Unit of the value (``"Hz"``), for messages and the docs.
    check : callable
        Given value → hint, or ``None`` to leave the hint out; :class:`ValueError` when refused.
    flag : str or None
        CLI flag; ``""`` (default) is ``--`` + ``name`` with dashes, ``None`` for no flag.
    key : str or None
        Manifest key of a ``[[recordings]]`` entry; ``""`` (default) is ``name``, ``None`` for
        none.
    metavar : str
        Expected form of one ``"pairs"`` item (``ROLE=NAME``), for messages.
    switch : object
        The hint a bare ``"switch"`` flag gives.

    Examples
    --------
    An amplifier gain, a positive number: ``--gain 2`` on the CLI, ``gain = 2`` in a manifest.

    >>> from dropkit.io import ReaderOption
    >>> def positive(value):
    ...     if isinstance(value, bool) or not isinstance(value, int | float) or value <= 0:
    ...         raise ValueError(f"expected a positive number, got {value!r}")
    ...     return float(value)
    >>> gain = ReaderOption("gain", "Amplifier gain to divide out.", type=float, check=positive)
    >>> gain.flag, gain.key, gain.from_cli(2), gain.from_manifest(4)
    ('--gain', 'gain', 2.0, 4.0)
    >>> gain.from_cli(-1)
    Traceback (most recent call last):
    ...
    dropkit.errors.DropkitError: --gain: expected a positive number, got -1

    A ``"pairs"`` option takes ``KEY=VALUE`` items on the CLI:

    >>> ReaderOption("fields", "ROLE=NAME.", form="pairs").from_cli(["time=t", "rail=a1"])
    {'time': 't', 'rail': 'a1'}
    """

    name: str
    help: str
    form: OptionForm = "value"
    type: type = str
    unit: str | None = None
    check: Callable[[Any], Any] = _as_is
    flag: str | None = ""
    key: str | None = ""
    metavar: str = "KEY=VALUE"
    switch: Any = True

    def __post_init__(self) -> None:
        if self.flag == "":
            object.__setattr__(self, "flag", "--" + self.name.replace("_", "-"))
        if self.key == "":
            object.__setattr__(self, "key", self.name)

    def from_cli(self, value: Any) -> Any:
        """The hint for a CLI value (a list of items for ``"pairs"``/``"names"``, a mapping is
        taken too); a :class:`DropkitError` naming the flag when refused."""
        where = self.flag or self.name
        if self.form == "pairs" and not isinstance(value, Mapping):
            value = parse_pairs(value, option=where, what=self.metavar)
        try:
            return self._check(value)
        except ValueError as exc:
            raise DropkitError(f"{where}: {exc}") from None

    def from_manifest(self, value: Any) -> Any:
        """The hint for a manifest value; :class:`ValueError` saying what is wrong."""
        if self.form == "pairs" and not isinstance(value, Mapping):
            raise ValueError(f"expected a table, got {type(value).__name__}")
        if self.form == "names" and not (isinstance(value, str) or (
                isinstance(value, list) and all(isinstance(v, str) for v in value))):
            raise ValueError(f"expected a string or an array of strings, got {value!r}")
        return self._check(value)

    def _check(self, value: Any) -> Any:
        if self.form == "pairs":
            value = dict(value)
        elif self.form == "names":
            items = [value] if isinstance(value, str) else value
            value = [n.strip() for item in items for n in item.split(",") if n.strip()]
        try:
            return self.check(value)
        except DropkitError as exc:  # e.g. an unknown unit from dropkit.units
            raise ValueError(str(exc)) from None


@dataclass(frozen=True)
class ReaderSpec:
    """What a reader module declares as ``READER``.

    Parameters
    ----------
    format : str
        Format name (``"csv"``), as in ``meta["reader"]`` and ``format=``.
    sniff : callable
        ``sniff(path) -> bool``: never raises, leaves the file untouched.
    read : callable
        ``read(path, **hints) -> Recording`` in SI units, or a
        :class:`~dropkit.errors.ReaderError`; takes and ignores hints that do not apply.
    suffixes : tuple of str
        File-name suffixes (lower case, with the dot); they only choose whose error to show
        when no reader recognises a file's content.
    priority : int
        Sniffing order, lowest first: the most specific formats (binary magic) low, a
        catch-all such as delimited text high (dropkit's: mcap 10, lvm 20, csv 90).
    container : bool
        The suffix promises a binary container: other content under that name is refused
        rather than read as whatever it sniffs as.
    options : tuple of ReaderOption
        The reader's own options (the common hints are declared in :mod:`dropkit.io`).

    Examples
    --------
    A reader of one-column text files that start with a ``TOYDAQ`` line (samples in m/s²,
    the sample rate from the ``fs_hz`` hint, in Hz):

    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from dropkit import Channel, Recording
    >>> from dropkit.io import ReaderSpec
    >>> def sniff(path):
    ...     try:
    ...         return path.read_bytes()[:7] == b"TOYDAQ\\n"
    ...     except OSError:
    ...         return False
    >>> def read(path, *, fs_hz=1000.0, **_ignored):
    ...     values = np.loadtxt(path.read_text().splitlines()[1:], ndmin=2).T
    ...     return Recording(values, fs_hz, (Channel("rail_acc", position="rail"),))
    >>> READER = ReaderSpec("toydaq", sniff, read, suffixes=(".toy",), priority=50)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = Path(d) / "drop1.toy"
    ...     _ = path.write_text("TOYDAQ\\n0.0\\n1.5\\n-0.5\\n")
    ...     found = READER.sniff(path)
    ...     rec = READER.read(path, fs_hz=2000.0, units="g")  # ignores the hint it lacks
    >>> found, rec.fs_hz, rec.data.tolist()
    (True, 2000.0, [[0.0, 1.5, -0.5]])
    >>> READER.sniff(Path("missing.toy"))
    False
    """

    format: str
    sniff: Callable[[Path], bool]
    read: Callable[..., Recording]
    suffixes: tuple[str, ...] = ()
    priority: int = 50
    container: bool = False
    options: tuple[ReaderOption, ...] = ()


def non_empty_text(value: Any) -> str:
    """``value`` if it is a non-empty string, else :class:`ValueError`."""
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"expected a non-empty string, got {value!r}")
    return value


def positive_number(unit: str) -> Callable[[Any], float]:
    """A check: a finite positive number in ``unit`` (a bool is not a number)."""
    def check(value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value):
            raise ValueError(f"expected a number ({unit}), got {value!r}")
        if value <= 0:
            raise ValueError(f"must be positive ({unit}), got {value!r}")
        return float(value)
    return check

