"""Unit conversion at the edges: everything inside dropkit is SI.

g_n = 9.80665 m/s² exactly (CGPM 1901, ISO 80000-3).
"""

from __future__ import annotations

import re

from dropkit.errors import DropkitError

STANDARD_GRAVITY_M_S2 = 9.80665

#: factor to SI and the SI unit, keyed by a normalised unit spelling
_FACTORS: dict[str, tuple[float, str]] = {
    "m/s^2": (1.0, "m/s^2"),
    "mm/s^2": (1e-3, "m/s^2"),
    "g": (STANDARD_GRAVITY_M_S2, "m/s^2"),
    "mg": (STANDARD_GRAVITY_M_S2 * 1e-3, "m/s^2"),
    "m/s": (1.0, "m/s"),
    "mm/s": (1e-3, "m/s"),
    "m": (1.0, "m"),
    "mm": (1e-3, "m"),
    "um": (1e-6, "m"),
    "n": (1.0, "N"),
    "kn": (1e3, "N"),
}

_ALIASES = {
    "m/s2": "m/s^2", "m/s²": "m/s^2", "m s^-2": "m/s^2", "m·s^-2": "m/s^2", "ms^-2": "m/s^2",
    "m/sec^2": "m/s^2", "m/sec2": "m/s^2",
    "mm/s2": "mm/s^2", "mm/s²": "mm/s^2",
    "gn": "g", "g0": "g", "g's": "g",
    "µm": "um", "μm": "um",
}


def normalise_unit(unit: str) -> str:
    """Canonical spelling of a unit string (case-insensitive, spaces and brackets dropped)."""
    u = re.sub(r"[\s\[\]()]", "", unit.strip()).lower()
    return _ALIASES.get(u, u)


def to_si(unit: str) -> tuple[float, str]:
    """Return ``(factor, si_unit)`` so that ``value_si = factor * value``.

    Raises :class:`DropkitError` for a unit dropkit does not know.
    """
    key = normalise_unit(unit)
    if key not in _FACTORS:
        known = ", ".join(sorted(_FACTORS))
        raise DropkitError(f"unknown unit {unit!r} (known: {known})")
    return _FACTORS[key]
