"""Unit spellings against their definitions: BIPM SI Brochure (9th ed., 2019) prefixes (Table 7)
and the degree Celsius (§2.3.1); g_n = 9.80665 m/s² exactly (3rd CGPM 1901); pound-force and
inch from NIST SP 811 appendix B (1 lbf = 4.4482216152605 N, 1 psi = 6894.757293168 Pa)."""

from __future__ import annotations

import pytest

from dropkit.errors import DropkitError
from dropkit.recording import QUANTITY_UNITS
from dropkit.units import SI_QUANTITY, conversion, is_known_unit, normalise_unit, to_si

G_N = 9.80665  # m/s², by definition

#: (spelling, factor to SI, SI unit) — the factor written out from the definition
SPELLINGS = [
    # acceleration
    ("m/s^2", 1.0, "m/s^2"), ("m/s²", 1.0, "m/s^2"), ("m/s2", 1.0, "m/s^2"),
    ("m/s/s", 1.0, "m/s^2"), ("m s-2", 1.0, "m/s^2"), ("ms-2", 1.0, "m/s^2"),
    ("m s^-2", 1.0, "m/s^2"), ("m·s⁻²", 1.0, "m/s^2"), ("m·s^-2", 1.0, "m/s^2"),
    ("ms2", 1.0, "m/s^2"), ("m/sec^2", 1.0, "m/s^2"), ("[m/s²]", 1.0, "m/s^2"),
    ("mm/s²", 1e-3, "m/s^2"), ("mm/s^2", 1e-3, "m/s^2"), ("mm/s/s", 1e-3, "m/s^2"),
    ("g", G_N, "m/s^2"), ("G", G_N, "m/s^2"), ("gn", G_N, "m/s^2"), ("g's", G_N, "m/s^2"),
    ("mg", 1e-3 * G_N, "m/s^2"), ("milli-g", 1e-3 * G_N, "m/s^2"),
    # velocity (stays velocity)
    ("m/s", 1.0, "m/s"), ("m s-1", 1.0, "m/s"), ("mm/s", 1e-3, "m/s"), ("mm/sec", 1e-3, "m/s"),
    ("µm/s", 1e-6, "m/s"), ("μm/s", 1e-6, "m/s"), ("um/s", 1e-6, "m/s"),
    ("in/s", 0.0254, "m/s"),
    # displacement
    ("m", 1.0, "m"), ("mm", 1e-3, "m"), ("um", 1e-6, "m"), ("µm", 1e-6, "m"),
    # force
    ("N", 1.0, "N"), ("Newtons", 1.0, "N"), ("kN", 1e3, "N"), ("lbf", 4.4482216152605, "N"),
    # voltage
    ("V", 1.0, "V"), ("Volts", 1.0, "V"), ("mV", 1e-3, "V"),
    # pressure
    ("Pa", 1.0, "Pa"), ("kPa", 1e3, "Pa"), ("MPa", 1e6, "Pa"), ("bar", 1e5, "Pa"),
    ("psi", 6894.757293168, "Pa"),
    # temperature without offset
    ("K", 1.0, "K"), ("kelvin", 1.0, "K"),
    # the other accepted spellings
    ("m/sec/sec", 1.0, "m/s^2"), ("mps2", 1.0, "m/s^2"), ("mms-2", 1e-3, "m/s^2"),
    ("mm/sec2", 1e-3, "m/s^2"), ("g0", G_N, "m/s^2"), ("gs", G_N, "m/s^2"),
    ("millig", 1e-3 * G_N, "m/s^2"), ("m/sec", 1.0, "m/s"), ("mps", 1.0, "m/s"),
    ("mm s-1", 1e-3, "m/s"), ("µm s⁻¹", 1e-6, "m/s"), ("um/sec", 1e-6, "m/s"),
    ("ips", 0.0254, "m/s"), ("in/sec", 0.0254, "m/s"), ("micron", 1e-6, "m"),
    ("microns", 1e-6, "m"), ("newton", 1.0, "N"), ("kilonewton", 1e3, "N"),
    ("kilonewtons", 1e3, "N"), ("volt", 1.0, "V"), ("millivolt", 1e-3, "V"),
    ("millivolts", 1e-3, "V"), ("pascal", 1.0, "Pa"), ("MPA", 1e6, "Pa"),
]
OFFSET_SPELLINGS = ["Deg C", "degC", "°C", "℃", "deg C", "degrees C", "degree C", "Celsius",
                    "degF", "°F", "degrees F", "Fahrenheit"]


@pytest.mark.parametrize(("spelling", "factor", "si"), SPELLINGS)
def test_spellings_convert_by_definition(spelling, factor, si):
    assert is_known_unit(spelling)
    got_factor, got_si = to_si(spelling)
    assert got_si == si
    assert got_factor == pytest.approx(factor, rel=1e-12)
    assert conversion(spelling).offset == 0.0


def test_celsius_and_fahrenheit_have_offsets():
    """T/K = t/°C + 273.15; T/K = (t/°F + 459.67) × 5/9 (NIST SP 811 B.8)."""
    for spelling in (s for s in OFFSET_SPELLINGS if "F" not in s):
        c = conversion(spelling)
        assert (c.si_unit, c.quantity) == ("K", "temperature")
        assert c.factor * 0.0 + c.offset == pytest.approx(273.15)
        assert c.factor * 100.0 + c.offset == pytest.approx(373.15)
    for spelling in (s for s in OFFSET_SPELLINGS if "F" in s):
        f = conversion(spelling)
        for t_f in (-459.67, 32.0, 212.0):
            want = (t_f + 459.67) * 5.0 / 9.0
            assert f.factor * t_f + f.offset == pytest.approx(want, abs=1e-9)
    with pytest.raises(DropkitError, match="offset"):
        to_si("Deg C")  # a factor alone would be 273 K wrong


def test_prefix_case_is_not_guessed_and_unknowns_are_refused():
    assert normalise_unit("MPa") == "MPa"
    for bad in ("mPa", "furlong/fortnight", "ms", "s", ""):  # ms, s: time units, not channels
        assert not is_known_unit(bad)
        with pytest.raises(DropkitError, match="unknown unit"):
            conversion(bad)


def test_every_si_unit_is_a_recording_quantity():
    assert {q: u for u, q in SI_QUANTITY.items()} == dict(QUANTITY_UNITS)


def test_every_accepted_spelling_is_checked_here():
    """The spellings above cover the whole table: a spelling added to dropkit.units without a
    definition check here fails this test."""
    from dropkit import units

    tested = {normalise_unit(sp) for sp, _, _ in SPELLINGS} | {normalise_unit(sp)
                                                              for sp in OFFSET_SPELLINGS}
    assert set(units._UNITS) <= tested
    compact_tested = {units._compact(sp).lower() for sp, _, _ in SPELLINGS}
    compact_tested |= {units._compact(sp).lower() for sp in OFFSET_SPELLINGS}
    assert set(units._ALIASES) <= compact_tested, set(units._ALIASES) - compact_tested
    assert set(units._CASED) <= {units._compact(sp) for sp, _, _ in SPELLINGS}
