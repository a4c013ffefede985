"""IEC 61260-1:2014 definitions: mid-band frequencies, edges, nominal labels, Table 1 limits."""

from __future__ import annotations

import numpy as np
import pytest

from dropkit.dsp.iec61260 import (
    G,
    breakpoint_omega,
    relative_attenuation_limits,
    third_octave_bands,
)
from dropkit.errors import AnalysisError

#: nominal one-third-octave mid-band frequencies 1 Hz … 3150 Hz, written out from
#: IEC 61260-1:2014 Annex E (R10 preferred numbers, ISO 266)
NOMINAL_1_TO_3150 = [
    1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8,
    10, 12.5, 16, 20, 25, 31.5, 40, 50, 63, 80,
    100, 125, 160, 200, 250, 315, 400, 500, 630, 800,
    1000, 1250, 1600, 2000, 2500, 3150,
]


def test_octave_ratio_is_base_ten() -> None:
    """Formula (1): G = 10^(3/10) = 1.99526… (not 2)."""
    assert G == pytest.approx(1.9952623149688795, rel=1e-15)


def test_bands_1_to_3150_nominal_and_exact() -> None:
    """36 bands; fm = 1000·G^(x/3) (Formula (2)), x = −30 … 5; nominal labels per Annex E."""
    b = third_octave_bands(1.0, 3150.0)
    assert len(b) == 36
    assert b.nominal_hz.tolist() == NOMINAL_1_TO_3150
    x = np.arange(-30, 6)
    np.testing.assert_allclose(b.centre_hz, 1000.0 * 10 ** (0.3 * x / 3), rtol=1e-14)
    # base 10: the exact centres are powers of ten at every 10th band
    assert b.centre_hz[0] == pytest.approx(1.0, rel=1e-13)
    assert b.centre_hz[20] == pytest.approx(100.0, rel=1e-13)


def test_edges_and_contiguity() -> None:
    """Edges fm·G^(∓1/6) (Formulas (4), (5)); band x's upper edge = band x+1's lower edge."""
    b = third_octave_bands(1.0, 3150.0)
    np.testing.assert_allclose(b.upper_hz / b.centre_hz, G ** (1 / 6), rtol=1e-14)
    np.testing.assert_allclose(b.centre_hz / b.lower_hz, G ** (1 / 6), rtol=1e-14)
    np.testing.assert_allclose(b.upper_hz[:-1], b.lower_hz[1:], rtol=1e-13)
    # geometric mean of the edges is the centre
    np.testing.assert_allclose(np.sqrt(b.lower_hz * b.upper_hz), b.centre_hz, rtol=1e-14)


def test_band_selection_by_any_in_band_frequency() -> None:
    assert third_octave_bands(31.5, 80).nominal_hz.tolist() == [31.5, 40, 50, 63, 80]
    assert third_octave_bands(30.0, 82.0).nominal_hz.tolist() == [31.5, 40, 50, 63, 80]
    with pytest.raises(AnalysisError):
        third_octave_bands(100.0, 50.0)


def test_records_for_json() -> None:
    rec = third_octave_bands(1000, 1000).records()
    assert rec == [{"nominal_hz": 1000.0, "centre_hz": 1000.0,
                    "lower_hz": pytest.approx(1000 / G ** (1 / 6)),
                    "upper_hz": pytest.approx(1000 * G ** (1 / 6))}]


def test_breakpoint_mapping_formula_9() -> None:
    """Formula (9) for b = 3: Ω = 1 + (G^(1/6) − 1)/(G^(1/2) − 1)·(G^x − 1); for x = 1/2 the
    mapped breakpoint is the band edge G^(1/6) itself (identity of the formula)."""
    assert breakpoint_omega(0.5, 3) == pytest.approx(G ** (1 / 6), rel=1e-14)
    assert breakpoint_omega(0.0, 3) == 1.0
    assert breakpoint_omega(1.0, 1) == pytest.approx(G, rel=1e-14)  # b = 1: octave unchanged
    expected = 1 + (G ** (1 / 6) - 1) / (G**0.5 - 1) * (G**2 - 1)
    assert breakpoint_omega(2.0, 3) == pytest.approx(expected, rel=1e-14)


def test_table1_class1_values_at_breakpoints() -> None:
    """Table 1, class 1, at the mapped breakpoints: pass band −0.4/+0.4 at Ω = 1, stop band
    ≥ 16.6 dB at the mapped G, ≥ 40.5 at G², ≥ 60 at G³, ≥ 70 dB at and beyond G⁴; mirrored
    below 1 (5.10.4)."""
    om = np.array([breakpoint_omega(x) for x in (0.0, 1.0, 2.0, 3.0, 4.0)] + [20.0])
    lo, hi = relative_attenuation_limits(om)
    np.testing.assert_allclose(lo, [-0.4, 16.6, 40.5, 60.0, 70.0, 70.0])
    assert hi[0] == 0.4 and np.all(np.isinf(hi[1:]))
    lo_m, _ = relative_attenuation_limits(1 / om)
    np.testing.assert_allclose(lo_m, lo)
    lo2, hi2 = relative_attenuation_limits(om, filter_class=2)
    np.testing.assert_allclose(lo2, [-0.6, 15.6, 39.5, 54.0, 60.0, 60.0])
    # just inside the edge: max +5.3 dB (class 1); just outside: min +1.2 dB
    edge = G ** (1 / 6)
    lo_e, hi_e = relative_attenuation_limits(np.array([edge * (1 - 1e-9), edge * (1 + 1e-9)]))
    assert hi_e[0] == pytest.approx(5.3, abs=1e-6) and lo_e[1] == pytest.approx(1.2, abs=1e-6)
