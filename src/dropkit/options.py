"""The choices dropkit accepts, as ``Literal`` types, the one check, and the one grammar of
``KEY=VALUE`` items.

The CLI shows these choices in ``--help`` and the library checks values against them with
:func:`check_option`, so the command line, the notebook API and the report refuse the same
things with the same message (dropkit choice: one vocabulary per option, defined once).

The grammar (every ``--set``, ``--cov``, ``--param``, ``--fix``, ``--prior``, ``--bounds``):

- ``KEY=VALUE`` (:func:`parse_pairs`, :func:`split_pair`; :func:`parse_numbers` for numbers);
- ``KEY=LOW:HIGH[:N[:lin|log]]`` (:func:`parse_span`; ``LOW:HIGH`` alone: :func:`parse_interval`);
- ``KEY=VALUE±SD`` (also ``+-`` and ``+/-``; :func:`parse_uncertain`).

A refused item is one :class:`~dropkit.errors.OptionError` (or the caller's subclass of it)
``"{setting} {item!r}: {what is wrong}"``, where ``setting`` is the library's argument name
and the CLI renames it to its flag (:func:`named_as`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Literal, TypeVar, get_args

from dropkit.errors import DropkitError, OptionError

#: band method (:mod:`dropkit.dsp._levels`: FFT band summation or the IEC 61260-1 filter bank)
Method = Literal["fft", "filterbank"]
#: mean over the drops of a section (:mod:`dropkit.dsp._averaging`)
Averaging = Literal["energy", "arithmetic"]
#: report status printed on every page
ReportStatus = Literal["draft", "final"]
#: the overall verdict at which ``dropkit report --fail-on`` exits non-zero
FailOn = Literal["fail", "inconclusive"]

S = TypeVar("S", bound=str)


def choices(literal: object) -> tuple[str, ...]:
    """The values of a ``Literal[...]`` type, in declaration order."""
    values = get_args(literal)
    if not values or not all(isinstance(v, str) for v in values):
        raise TypeError(f"{literal!r} is not a Literal of strings")
    return values


def check_option(name: str, value: str, literal: object) -> str:
    """``value`` if it is one of the ``literal``'s choices, else a :class:`DropkitError`.

    Parameters
    ----------
    name : str
        How the user gave the value (``"--method"`` or ``"method"``), for the message.
    value : str
    literal : Literal type
        e.g. :data:`Method`.
    """
    allowed = choices(literal)
    if value not in allowed:
        raise DropkitError(f"{name} {value!r}: must be one of {', '.join(allowed)}")
    return value


def _refuse(error: type[OptionError], setting: str, item: str, problem: str) -> OptionError:
    return error(setting, f" {item!r}: {problem}")


def split_pair(item: str, *, setting: str, form: str = "KEY=VALUE", dotted: bool = False,
               error: type[OptionError] = OptionError) -> tuple[str, str]:
    """``"a = x"`` → ``("a", "x")``: key and value stripped, neither empty.

    ``dotted``: the key must be ``section.field``. Refused items name ``setting`` and the
    expected ``form``.
    """
    key, sep, value = item.partition("=")
    key, value = key.strip(), value.strip()
    if not sep or not key or not value or (dotted and "." not in key):
        raise _refuse(error, setting, item, f"expected {form}")
    return key, value


def parse_number(text: str, *, setting: str, item: str,
                 error: type[OptionError] = OptionError) -> float:
    """A finite float from ``text`` (part of ``item``), or the error naming both."""
    try:
        x = float(text)
    except ValueError:
        raise _refuse(error, setting, item, f"{text.strip()!r} is not a number") from None
    if not math.isfinite(x):
        raise _refuse(error, setting, item, "must be finite")
    return x


def parse_pairs(items: Iterable[str] | None, *, option: str, what: str = "KEY=VALUE"
                ) -> dict[str, str]:
    """``["a=1", "b = x"]`` → ``{"a": "1", "b": "x"}``: :func:`split_pair` over many items.

    A repeated key keeps its last value, as repeated options do. ``option`` names the setting
    (or flag) in a refusal, ``what`` the expected form.
    """
    return dict(split_pair(item, setting=option, form=what) for item in items or ())


def parse_numbers(items: Iterable[str] | None, *, option: str) -> dict[str, float]:
    """:func:`parse_pairs` with numbers as values (``--fix KEY=NUMBER``)."""
    out: dict[str, float] = {}
    for item in items or ():
        key, value = split_pair(item, setting=option, form="KEY=NUMBER")
        try:
            out[key] = float(value)
        except ValueError:
            raise OptionError(option, f" {key}={value!r}: expected KEY=NUMBER") from None
    return out


@dataclass(frozen=True)
class Span:
    """``KEY=LOW:HIGH[:N[:lin|log]]``: ``n`` is None when not given."""

    key: str
    low: float
    high: float
    n: int | None = None
    log: bool = False


def parse_interval(text: str, *, setting: str, item: str | None = None, form: str = "LOW:HIGH",
                   error: type[OptionError] = OptionError) -> tuple[float, float]:
    """``"16:630"`` → ``(16.0, 630.0)`` (no ordering check: the caller's)."""
    item = text if item is None else item
    lo, sep, hi = text.partition(":")
    if not sep or ":" in hi:
        raise _refuse(error, setting, item, f"expected {form}")
    return (parse_number(lo, setting=setting, item=item, error=error),
            parse_number(hi, setting=setting, item=item, error=error))


def parse_span(item: str, *, setting: str, points: Literal["none", "optional", "required"],
               form: str, dotted: bool = False, error: type[OptionError] = OptionError) -> Span:
    """``"mat.k=1e7:1e8:8:log"`` → :class:`Span`; ``points`` says whether ``:N`` (and the
    spacing after it) may or must follow. Ordering and count checks are the caller's."""
    key, rest = split_pair(item, setting=setting, form=form, dotted=dotted, error=error)
    parts = [p.strip() for p in rest.split(":")]
    allowed = {"none": (2,), "optional": (2, 3, 4), "required": (3, 4)}[points]
    if len(parts) not in allowed:
        raise _refuse(error, setting, item, f"expected {form}")
    low, high = parse_interval(":".join(parts[:2]), setting=setting, item=item, form=form,
                               error=error)
    n = None
    if len(parts) >= 3:
        try:
            n = int(parts[2])
        except ValueError:
            raise _refuse(error, setting, item, f"N {parts[2]!r} is not an integer") from None
    log = False
    if len(parts) == 4:
        if parts[3] not in ("log", "lin"):
            raise _refuse(error, setting, item,
                          f"the spacing must be 'lin' or 'log', not {parts[3]!r}")
        log = parts[3] == "log"
    return Span(key, low, high, n, log)


_UNCERTAIN = re.compile(r"^([^±]+?)\s*(?:±|\+/-|\+-)\s*(.+)$")


def parse_uncertain(item: str, *, setting: str, form: str = "KEY=VALUE±SD (or KEY=VALUE+-SD)",
                    error: type[OptionError] = OptionError) -> tuple[str, float, float]:
    """``"pad.k=1e8±2e7"`` (also ``+-``, ``+/-``) → ``("pad.k", 1e8, 2e7)``."""
    key, rest = split_pair(item, setting=setting, form=form, error=error)
    m = _UNCERTAIN.match(rest)
    if m is None:
        raise _refuse(error, setting, item, f"expected {form}")
    return (key, parse_number(m.group(1), setting=setting, item=item, error=error),
            parse_number(m.group(2), setting=setting, item=item, error=error))


@contextmanager
def named_as(names: Mapping[str, str]) -> Iterator[None]:
    """Re-raise an :class:`~dropkit.errors.OptionError` whose setting is in ``names`` under
    the name given there (the CLI: library argument name → flag)."""
    try:
        yield
    except OptionError as exc:
        if exc.setting not in names:
            raise
        raise exc.renamed(names[exc.setting]) from None
