"""Unit conversion at the edges: everything inside dropkit is SI.

Definitions: BIPM, *The International System of Units* (SI Brochure, 9th ed., 2019) — decimal
prefixes (Table 7: m = 1e-3, µ = 1e-6, k = 1e3, M = 1e6), units with special names (Table 4:
N, Pa, V) and the degree Celsius (t/°C = T/K − 273.15, §2.3.1); standard acceleration of gravity
g_n = 9.80665 m/s² exactly (3rd CGPM 1901, ISO 80000-3); pound-force = 0.45359237 kg × g_n and
inch = 0.0254 m exactly (NIST SP 811, appendix B).

The SI unit of each physical quantity (:data:`SI_QUANTITY`) is what ``Recording`` stores.
Spellings are matched after :func:`normalise_unit` (case-insensitive except where case tells
prefixes apart: ``MPa`` is megapascal, and ``mPa`` is refused rather than guessed).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from dropkit.errors import DropkitError

STANDARD_GRAVITY_M_S2 = 9.80665
#: pound-force, N (0.45359237 kg × g_n, NIST SP 811 B.8)
POUND_FORCE_N = 0.45359237 * STANDARD_GRAVITY_M_S2
#: inch, m (NIST SP 811 B.8)
INCH_M = 0.0254
#: 0 °C in kelvin (SI Brochure §2.3.1)
ZERO_CELSIUS_K = 273.15

#: SI unit → physical quantity of the samples stored in it
SI_QUANTITY: dict[str, str] = {
    "m/s^2": "acceleration",
    "m/s": "velocity",
    "m": "displacement",
    "N": "force",
    "V": "voltage",
    "K": "temperature",
    "Pa": "pressure",
}


@dataclass(frozen=True)
class Conversion:
    """``value_si = factor * value + offset``, in ``si_unit`` (a key of :data:`SI_QUANTITY`)."""

    factor: float
    si_unit: str
    offset: float = 0.0

    @property
    def quantity(self) -> str:
        return SI_QUANTITY[self.si_unit]


#: canonical spelling → conversion to SI
_UNITS: dict[str, Conversion] = {
    "m/s^2": Conversion(1.0, "m/s^2"),
    "mm/s^2": Conversion(1e-3, "m/s^2"),
    "g": Conversion(STANDARD_GRAVITY_M_S2, "m/s^2"),
    "mg": Conversion(STANDARD_GRAVITY_M_S2 * 1e-3, "m/s^2"),
    "m/s": Conversion(1.0, "m/s"),
    "mm/s": Conversion(1e-3, "m/s"),
    "um/s": Conversion(1e-6, "m/s"),
    "in/s": Conversion(INCH_M, "m/s"),
    "m": Conversion(1.0, "m"),
    "mm": Conversion(1e-3, "m"),
    "um": Conversion(1e-6, "m"),
    "N": Conversion(1.0, "N"),
    "kN": Conversion(1e3, "N"),
    "lbf": Conversion(POUND_FORCE_N, "N"),
    "V": Conversion(1.0, "V"),
    "mV": Conversion(1e-3, "V"),
    "K": Conversion(1.0, "K"),
    "degC": Conversion(1.0, "K", ZERO_CELSIUS_K),
    "degF": Conversion(5.0 / 9.0, "K", ZERO_CELSIUS_K - 32.0 * 5.0 / 9.0),
    "Pa": Conversion(1.0, "Pa"),
    "kPa": Conversion(1e3, "Pa"),
    "MPa": Conversion(1e6, "Pa"),
    "bar": Conversion(1e5, "Pa"),
    "psi": Conversion(POUND_FORCE_N / INCH_M**2, "Pa"),
}

#: spellings where case carries the prefix (checked before lower-casing)
_CASED = {"MPa": "MPa", "MPA": "MPa"}
#: lower-cased spellings whose prefix is unclear (mPa or MPa): refused rather than guessed
_UNCLEAR = {"mpa"}
#: lower-cased compact spelling (see :func:`_compact`) → canonical spelling
_ALIASES = {
    # acceleration: m/s², m/s/s, m s-2, m·s⁻², ms-2, ms2 (as in CH1_ms2), mps2
    "m/s2": "m/s^2", "m/s/s": "m/s^2", "ms-2": "m/s^2", "ms2": "m/s^2", "m/sec2": "m/s^2",
    "m/sec/sec": "m/s^2", "mps2": "m/s^2",
    "mm/s2": "mm/s^2", "mm/s/s": "mm/s^2", "mms-2": "mm/s^2", "mm/sec2": "mm/s^2",
    "gn": "g", "g0": "g", "g's": "g", "gs": "g",
    "milli-g": "mg", "millig": "mg",
    # velocity
    "m/s": "m/s", "ms-1": "m/s", "m/sec": "m/s", "mps": "m/s",
    "mm/s": "mm/s", "mms-1": "mm/s", "mm/sec": "mm/s",
    "um/s": "um/s", "ums-1": "um/s", "um/sec": "um/s",
    "in/s": "in/s", "ips": "in/s", "in/sec": "in/s",
    # displacement
    "m": "m", "mm": "mm", "um": "um", "micron": "um", "microns": "um",
    # force
    "n": "N", "newton": "N", "newtons": "N", "kn": "kN", "kilonewton": "kN",
    "kilonewtons": "kN", "lbf": "lbf",
    # voltage
    "v": "V", "volt": "V", "volts": "V", "mv": "mV", "millivolt": "mV", "millivolts": "mV",
    # temperature
    "k": "K", "kelvin": "K", "degc": "degC", "degreesc": "degC", "degreec": "degC",
    "celsius": "degC", "degf": "degF", "degreesf": "degF", "fahrenheit": "degF",
    # pressure
    "pa": "Pa", "pascal": "Pa", "kpa": "kPa", "bar": "bar", "psi": "psi",
}
_REPLACE = (("¹", "1"), ("²", "2"), ("³", "3"), ("⁻", "-"), ("−", "-"), ("–", "-"), ("µ", "u"),
            ("μ", "u"), ("℃", "degC"), ("℉", "degF"), ("°", "deg"), ("º", "deg"))


def _compact(unit: str) -> str:
    """``unit`` without spaces, brackets, product signs and ``^``, superscripts spelled out."""
    u = unit.strip()
    for a, b in _REPLACE:
        u = u.replace(a, b)
    return re.sub(r"[\s\[\]()·⋅*^.]", "", u)


def normalise_unit(unit: str) -> str:
    """Canonical spelling of a unit string (a key of the conversion table when dropkit knows
    it, else the compact lower-case spelling, e.g. ``"ms"`` or ``"s"`` for time units).

    >>> normalise_unit("m s⁻²"), normalise_unit("m/s/s"), normalise_unit("Newtons")
    ('m/s^2', 'm/s^2', 'N')
    """
    c = _compact(unit)
    if c in _CASED:
        return _CASED[c]
    low = c.lower()
    if low in _UNCLEAR:
        return low
    return _ALIASES.get(low, low)


def conversion(unit: str) -> Conversion:
    """How to convert values in ``unit`` to SI.

    Raises :class:`DropkitError` for a unit dropkit does not know.
    """
    key = normalise_unit(unit)
    if key not in _UNITS:
        known = ", ".join(_UNITS)
        raise DropkitError(f"unknown unit {unit!r} (known: {known})")
    return _UNITS[key]


def is_known_unit(unit: str) -> bool:
    """True when :func:`conversion` knows ``unit``."""
    return normalise_unit(unit) in _UNITS


def to_si(unit: str) -> tuple[float, str]:
    """Return ``(factor, si_unit)`` so that ``value_si = factor * value``.

    Raises :class:`DropkitError` for a unit dropkit does not know, and for a unit whose
    conversion has an offset (°C, °F: use :func:`conversion`).
    """
    conv = conversion(unit)
    if conv.offset:
        raise DropkitError(f"unit {unit!r} converts to {conv.si_unit} with an offset; "
                           "a scale factor alone would be wrong")
    return conv.factor, conv.si_unit
