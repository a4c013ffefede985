"""IEC 61260-1:2014 one-third-octave bands, base 10, and the class-1/2 acceptance limits.

Everything here is a definition of the standard; no signal processing.

- Octave frequency ratio ``G = 10**(3/10)`` (Formula (1), 5.2) and reference frequency
  ``f_r = 1000 Hz`` (5.3).
- Exact mid-band frequencies for an odd bandwidth designator ``b``: ``fm = f_r·G**(x/b)``
  (Formula (2), 5.4); band edges ``fm·G**(±1/(2b))`` (Formulas (4), (5), 5.5).
- Nominal mid-band frequencies for one-third octaves: the R10 preferred numbers of
  IEC 61260-1 Annex E / ISO 266 (1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8 × 10^k Hz); for base 10
  each exact ``fm`` is ``10**(3 + x/10)``, so band ``x`` has the mantissa ``R10[x mod 10]``.
- Table 1 (5.10): acceptance limits on the relative attenuation, shipped as data in
  ``data/iec61260_1_2014_table1.csv``; Formula (9) maps the octave breakpoints to ``1/b``-octave
  filters; the effective-bandwidth deviation limits of 5.12.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np

from dropkit.errors import AnalysisError

#: octave frequency ratio, base 10 (IEC 61260-1:2014, Formula (1))
G: float = 10.0 ** (3.0 / 10.0)
#: reference frequency, Hz (IEC 61260-1:2014, 5.3)
F_R_HZ: float = 1000.0
#: bandwidth designator of one-third-octave bands (1/b octave)
B_THIRD_OCTAVE: int = 3
#: R10 mantissas of the nominal one-third-octave mid-band frequencies (IEC 61260-1 Annex E)
R10_MANTISSAS: tuple[float, ...] = (1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0)
#: effective-bandwidth deviation limit |10·lg(B_e/B_r)|, dB, per class (IEC 61260-1:2014, 5.12)
EFFECTIVE_BANDWIDTH_LIMIT_DB: dict[int, float] = {1: 0.4, 2: 0.6}
#: the band range dropkit uses by default: nominal 1 Hz … 3150 Hz (rail model valid to 3 kHz,
#: Hou et al. §2.2.2; 1 Hz covers the low-frequency amplification of Fig. 19)
DEFAULT_FMIN_HZ: float = 1.0
DEFAULT_FMAX_HZ: float = 3150.0

STANDARD = "IEC 61260-1:2014, base 10, 1/3 octave"


def exact_centre_hz(x: np.ndarray | int) -> np.ndarray:
    """Exact mid-band frequency of one-third-octave band index ``x``, Hz (Formula (2)).

    ``1000·G**(x/3)`` evaluated as the identical ``10**(3 + x/10)``, so decades are exact.
    """
    return 10.0 ** (3.0 + np.asarray(x, dtype=np.float64) / 10.0)  # G**(x/3) = 10**(x/10)


def nominal_hz(x: np.ndarray | int) -> np.ndarray:
    """Nominal (labelled) mid-band frequency of band index ``x``, Hz (Annex E, R10 series)."""
    xi = np.atleast_1d(np.asarray(x, dtype=np.int64))
    mant = np.array(R10_MANTISSAS)[np.mod(xi, 10)]
    decade = 3 + np.floor_divide(xi, 10)
    out = mant * 10.0 ** decade.astype(np.float64)
    return out if np.ndim(x) else out.reshape(())


@dataclass(frozen=True)
class Bands:
    """A contiguous set of one-third-octave bands (IEC 61260-1:2014, base 10).

    Attributes
    ----------
    index : ndarray of int
        Band number ``x`` (``fm = 1000·G**(x/3)`` Hz; 0 is the 1 kHz band).
    nominal_hz, centre_hz, lower_hz, upper_hz : ndarray
        Nominal label, exact mid-band frequency and exact edges ``fm·G**(∓1/6)``, Hz.

    Examples
    --------
    >>> from dropkit.dsp import Bands
    >>> b = Bands.from_index([-1, 0, 1])
    >>> b.labels(), len(b)
    (['800', '1000', '1250'], 3)
    >>> b.lower_hz.round(1), b.upper_hz.round(1)
    (array([ 707.9,  891.3, 1122. ]), array([ 891.3, 1122. , 1412.5]))
    """

    index: np.ndarray
    nominal_hz: np.ndarray
    centre_hz: np.ndarray
    lower_hz: np.ndarray
    upper_hz: np.ndarray

    def __post_init__(self) -> None:
        for name in ("index", "nominal_hz", "centre_hz", "lower_hz", "upper_hz"):
            arr = np.array(getattr(self, name), copy=True)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @classmethod
    def from_index(cls, index: np.ndarray) -> Bands:
        x = np.asarray(index, dtype=np.int64)
        fm = exact_centre_hz(x)
        half = 10.0 ** (0.3 / (2 * B_THIRD_OCTAVE))  # G**(1/6) = 10**(1/20)
        return cls(index=x, nominal_hz=nominal_hz(x), centre_hz=fm, lower_hz=fm / half,
                   upper_hz=fm * half)

    def __len__(self) -> int:
        return int(self.index.size)

    @property
    def bandwidth_hz(self) -> np.ndarray:
        """Reference bandwidth ``B_r = f2 − f1`` of each band, Hz."""
        return self.upper_hz - self.lower_hz

    def select(self, fmin_hz: float, fmax_hz: float) -> np.ndarray:
        """Boolean mask of the bands whose nominal frequency lies in ``[fmin_hz, fmax_hz]``."""
        return (self.nominal_hz >= fmin_hz * (1 - 1e-9)) & (self.nominal_hz <= fmax_hz * (1 + 1e-9))

    def labels(self) -> list[str]:
        """Nominal frequencies as text (``"1"``, ``"1.25"``, … ``"3150"``)."""
        return [f"{f:g}" for f in self.nominal_hz]

    def records(self) -> list[dict[str, float]]:
        """The JSON ``bands`` list: ``{nominal_hz, centre_hz, lower_hz, upper_hz}`` per band."""
        return [
            {"nominal_hz": float(n), "centre_hz": float(c), "lower_hz": float(lo),
             "upper_hz": float(hi)}
            for n, c, lo, hi in zip(self.nominal_hz, self.centre_hz, self.lower_hz,
                                    self.upper_hz, strict=True)
        ]

    def to_dict(self) -> dict[str, Any]:
        return {"standard": STANDARD, "bands": self.records()}

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Bands) and np.array_equal(self.index, other.index)

    def __hash__(self) -> int:
        return hash(tuple(self.index.tolist()))


def band_index(freq_hz: float) -> int:
    """Index ``x`` of the one-third-octave band whose exact mid-band frequency is nearest."""
    if not freq_hz > 0:
        raise AnalysisError(f"band frequency must be positive, got {freq_hz!r} Hz")
    return int(round(B_THIRD_OCTAVE * math.log(freq_hz / F_R_HZ) / math.log(G)))


def third_octave_bands(fmin_hz: float = DEFAULT_FMIN_HZ,
                       fmax_hz: float = DEFAULT_FMAX_HZ) -> Bands:
    """One-third-octave bands from the band of ``fmin_hz`` to the band of ``fmax_hz``.

    Parameters
    ----------
    fmin_hz, fmax_hz : float
        Nominal (or any in-band) frequencies of the first and last band, Hz.
        Defaults: 1 Hz and 3150 Hz (:data:`DEFAULT_FMIN_HZ`, :data:`DEFAULT_FMAX_HZ`).

    Returns
    -------
    Bands
        Exact centres ``1000·G**(x/3)`` Hz and edges ``fm·G**(±1/6)`` (IEC 61260-1:2014,
        Formulas (2), (4), (5)).

    Examples
    --------
    The default range, and the 1 kHz band with its exact edges ``1000·G**(∓1/6)`` Hz:

    >>> from dropkit.dsp import third_octave_bands
    >>> b = third_octave_bands()
    >>> len(b), b.labels()[0], b.labels()[-1]
    (36, '1', '3150')
    >>> k = third_octave_bands(1000, 1000)
    >>> float(k.centre_hz[0]), k.lower_hz.round(2), k.upper_hz.round(2)
    (1000.0, array([891.25]), array([1122.02]))
    """
    lo, hi = band_index(fmin_hz), band_index(fmax_hz)
    if hi < lo:
        raise AnalysisError(f"empty band range: {fmin_hz} Hz … {fmax_hz} Hz")
    return Bands.from_index(np.arange(lo, hi + 1))


# -- Table 1 ---------------------------------------------------------------------------------


@lru_cache(maxsize=1)
def _table1() -> tuple[tuple[str, float, float, float, float, float], ...]:
    text = resources.files("dropkit.dsp").joinpath("data/iec61260_1_2014_table1.csv").read_text(
        encoding="utf-8"
    )
    rows = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    out = []
    for r in csv.DictReader(rows):
        out.append((r["region"], float(r["exponent"]), float(r["class1_min_db"]),
                    float(r["class1_max_db"]), float(r["class2_min_db"]),
                    float(r["class2_max_db"])))
    return tuple(out)


def breakpoint_omega(exponent: float, b: int = B_THIRD_OCTAVE) -> float:
    """Normalized breakpoint frequency of a ``1/b``-octave filter (IEC 61260-1:2014, Formula (9)).

    ``Omega_b = 1 + (G**(1/(2b)) − 1)/(G**(1/2) − 1) · (G**exponent − 1)`` for the high side.
    """
    return 1.0 + (G ** (1.0 / (2 * b)) - 1.0) / (G**0.5 - 1.0) * (G**exponent - 1.0)


def relative_attenuation_limits(
    omega: np.ndarray, *, filter_class: int = 1, b: int = B_THIRD_OCTAVE
) -> tuple[np.ndarray, np.ndarray]:
    """Acceptance limits on relative attenuation ``ΔA(Ω)`` (IEC 61260-1:2014, 5.10, Table 1).

    Parameters
    ----------
    omega : array_like
        Normalized frequency ``f / fm`` (> 0).
    filter_class : {1, 2}
        Performance class.
    b : int
        Bandwidth designator (3 for one-third octaves).

    Returns
    -------
    (min_db, max_db) : tuple of ndarray
        Lower and upper limits in dB (``max_db`` is ``inf`` in the stop band). Between the table's
        breakpoints the limits are interpolated linearly in ``lg Ω`` (5.10.6); the low side
        mirrors the high side (5.10.4).

    Examples
    --------
    Class 1 at the mid-band frequency (±0.4 dB) and one octave either side (stop band, at
    least 42.96 dB of attenuation, no upper limit):

    >>> from dropkit.dsp import relative_attenuation_limits
    >>> lo, hi = relative_attenuation_limits([1.0, 2.0, 0.5])
    >>> lo.round(2), hi
    (array([-0.4 , 42.96, 42.96]), array([0.4, inf, inf]))
    """
    if filter_class not in (1, 2):
        raise AnalysisError(f"filter_class must be 1 or 2, got {filter_class!r}")
    om = np.asarray(omega, dtype=np.float64)
    if np.any(om <= 0):
        raise AnalysisError("normalized frequencies must be positive")
    oh = np.where(om < 1.0, 1.0 / om, om)
    lg = np.log10(oh)
    c = 0 if filter_class == 1 else 2
    rows = _table1()
    pas = [r for r in rows if r[0] == "pass"]
    stop = [r for r in rows if r[0] == "stop"]
    px = np.log10([breakpoint_omega(r[1], b) for r in pas])
    sx = np.log10([breakpoint_omega(r[1], b) for r in stop])
    edge = px[-1]
    in_pass = lg <= edge
    lo = np.where(in_pass, np.interp(lg, px, [r[2 + c] for r in pas]),
                  np.interp(lg, sx, [r[2 + c] for r in stop]))
    hi = np.where(in_pass, np.interp(lg, px, [r[3 + c] for r in pas]), np.inf)
    return lo, hi
