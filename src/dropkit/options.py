"""The choices dropkit accepts, as ``Literal`` types, and the one check and ``KEY=VALUE`` parser.

The CLI shows these choices in ``--help`` and the library checks values against them with
:func:`check_option`, so the command line, the notebook API and the report refuse the same
things with the same message (dropkit choice: one vocabulary per option, defined once).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Literal, TypeVar, get_args

from dropkit.errors import DropkitError

#: band method (:mod:`dropkit.dsp.levels`: FFT band summation or the IEC 61260-1 filter bank)
Method = Literal["fft", "filterbank"]
#: mean over the drops of a section (:mod:`dropkit.dsp.averaging`)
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


def parse_pairs(items: Iterable[str] | None, *, option: str, what: str = "KEY=VALUE"
                ) -> dict[str, str]:
    """``["a=1", "b = x"]`` → ``{"a": "1", "b": "x"}``: the one ``KEY=VALUE`` parser.

    Key and value are stripped of surrounding spaces; an item without ``=``, with an empty key
    or an empty value is refused (a :class:`DropkitError` naming ``option`` and the expected
    form ``what``). A repeated key keeps its last value, as repeated options do.
    """
    out: dict[str, str] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise DropkitError(f"{option} {item!r}: expected {what}")
        out[key.strip()] = value.strip()
    return out


def parse_numbers(items: Iterable[str] | None, *, option: str) -> dict[str, float]:
    """:func:`parse_pairs` with numbers as values (``--fix KEY=NUMBER``)."""
    out: dict[str, float] = {}
    for key, value in parse_pairs(items, option=option, what="KEY=NUMBER").items():
        try:
            out[key] = float(value)
        except ValueError:
            raise DropkitError(f"{option} {key}={value!r}: expected KEY=NUMBER") from None
    return out
