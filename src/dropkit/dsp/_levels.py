"""Band levels, each in dB re its quantity's reference: the energy level L_E and the equivalent
level L_eq.

- References ``x0`` (ISO 1683:2015, Table 1, preferred values for vibratory levels, used as
  given): acceleration 1e-6 m/s² (also Chinese practice, GB/T 13441 / HJ 453), velocity
  1e-9 m/s, displacement 1e-12 m, force 1e-6 N (:data:`LEVEL_REFERENCES`). Every
  :class:`BandLevels` carries its ``quantity`` and ``reference``; an insertion loss (a level
  difference of one quantity) does not depend on it.
- Energy level ``L_E = 10·lg(E / (x0²·T0))`` with ``E = ∫ x² dt`` in (SI unit)²·s and
  ``T0 = 1 s`` (the exposure/energy level form of ISO 1683 / ISO 1996-1 3.1.6 applied to a
  vibration quantity).
- Equivalent level over the window ``L_eq = 10·lg(E / (x0²·T))`` with ``T`` the window length;
  ``L_E = L_eq + 10·lg(T / 1 s)``.

In dropkit "level" means the energy level unless named otherwise (DESIGN.md vocabulary), so
:attr:`BandLevels.level_db` is ``L_E`` and :attr:`BandLevels.leq_db` is ``L_eq``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from dropkit.dsp._bands import band_energies_fft
from dropkit.dsp._filterbank import BAND_ORDER
from dropkit.dsp.iec61260 import Bands
from dropkit.errors import AnalysisError
from dropkit.options import Method, choices

#: quantity → (reference value in its SI unit, the unit): ISO 1683:2015, Table 1
LEVEL_REFERENCES: Mapping[str, tuple[float, str]] = MappingProxyType({
    "acceleration": (1e-6, "m/s²"),
    "velocity": (1e-9, "m/s"),
    "displacement": (1e-12, "m"),
    "force": (1e-6, "N"),
})
#: reference acceleration a0, m/s² (ISO 1683:2015, Table 1)
REFERENCE_ACCEL_M_S2: float = LEVEL_REFERENCES["acceleration"][0]
#: reference duration of the energy level, s
REFERENCE_DURATION_S: float = 1.0
#: band methods (:data:`dropkit.options.Method`)
METHODS: tuple[str, ...] = choices(Method)
METHOD_FFT, METHOD_FILTERBANK = METHODS
#: what each method means, stored with every result
METHOD_DESCRIPTIONS: dict[str, str] = {
    METHOD_FFT: "FFT band summation of the event energy between exact IEC 61260-1 edges, "
                "partial-bin weighting",
    METHOD_FILTERBANK: f"IEC 61260-1 class-1 filter bank: Butterworth order-{BAND_ORDER} "
                       f"({2 * BAND_ORDER}-pole) SOS band filters with multirate decimation",
}

_TINY = 1e-300


def level_reference(quantity: str) -> float:
    """The ISO 1683 reference of ``quantity`` in its SI unit (:data:`LEVEL_REFERENCES`)."""
    try:
        return LEVEL_REFERENCES[quantity][0]
    except KeyError:
        raise AnalysisError(f"no level reference for quantity {quantity!r} (known: "
                            f"{', '.join(LEVEL_REFERENCES)})") from None


def reference_text(quantity: str, reference: float | None = None) -> str:
    """``"1e-6 m/s²"``: the reference (default the quantity's ISO 1683 value) with its unit."""
    ref = level_reference(quantity) if reference is None else float(reference)
    mantissa, exponent = f"{ref:e}".split("e")
    num = f"1e{int(exponent)}" if float(mantissa) == 1 and int(exponent) else f"{ref:g}"
    return f"{num} {LEVEL_REFERENCES[quantity][1]}"


def reference_dict(quantity: str, reference: float) -> dict[str, Any]:
    """What a result's ``level_reference`` holds: quantity, value, SI unit and the text."""
    return {"quantity": quantity, "value": float(reference),
            "unit": LEVEL_REFERENCES[quantity][1], "text": reference_text(quantity, reference)}


def energy_level_db(energy: np.ndarray, *, reference: float = REFERENCE_ACCEL_M_S2
                    ) -> np.ndarray:
    """Energy level ``L_E = 10·lg(E/(x0²·1 s))``, dB (ISO 1683:2015 reference values).

    Parameters
    ----------
    energy : array_like
        Energies ``E = ∫ x² dt`` in (SI unit)²·s, e.g. (m/s²)²·s; zero gives a very low finite
        level (floored at 1e-300), not ``-inf``.
    reference : float
        ``x0`` in the SI unit, default 1e-6 m/s² (ISO 1683:2015, Table 1).

    Returns
    -------
    ndarray
        ``L_E`` in dB re ``x0``²·1 s, the shape of ``energy``.

    Examples
    --------
    1 (m/s²)²·s (a sine of RMS 1 m/s² lasting 1 s) is 120 dB re 1e-6 m/s²; 1 N²·s is 120 dB
    re 1e-6 N:

    >>> from dropkit.dsp import energy_level_db
    >>> energy_level_db([1.0, 0.01]).round(1)
    array([120., 100.])
    >>> float(energy_level_db(1.0, reference=1e-6))
    120.0
    """
    e = np.asarray(energy, dtype=np.float64)
    return 10.0 * np.log10(np.maximum(e, _TINY) / (reference**2 * REFERENCE_DURATION_S))


def equivalent_level_db(energy: np.ndarray, *, duration_s: float,
                        reference: float = REFERENCE_ACCEL_M_S2) -> np.ndarray:
    """Equivalent level ``L_eq = 10·lg(E/(x0²·T))`` over a window of ``T`` seconds, dB.

    Parameters
    ----------
    energy : array_like
        Energies ``E = ∫ x² dt`` in (SI unit)²·s, e.g. (m/s²)²·s.
    duration_s : float
        Window length ``T``, s (> 0).
    reference : float
        ``x0`` in the SI unit, default 1e-6 m/s² (ISO 1683:2015, Table 1).

    Returns
    -------
    ndarray
        ``L_eq`` in dB re ``x0``; ``L_E = L_eq + 10·lg(T / 1 s)``.

    Examples
    --------
    1 (m/s²)²·s spread over 10 s is a mean square of 0.1 (m/s²)²: 110 dB re 1e-6 m/s²,
    10 dB below its energy level:

    >>> from dropkit.dsp import equivalent_level_db
    >>> equivalent_level_db([1.0], duration_s=10.0).round(1)
    array([110.])
    >>> equivalent_level_db(1.0, duration_s=0.0)
    Traceback (most recent call last):
    ...
    dropkit.errors.AnalysisError: duration must be positive, got 0.0 s
    """
    if not duration_s > 0:
        raise AnalysisError(f"duration must be positive, got {duration_s!r} s")
    e = np.asarray(energy, dtype=np.float64)
    return 10.0 * np.log10(np.maximum(e, _TINY) / (reference**2 * duration_s))


@dataclass(frozen=True)
class BandLevels:
    """One-third-octave band energies of one signal, with everything needed to interpret them.

    Attributes
    ----------
    bands : Bands
        The bands (exact edges stored with the result).
    energy_m2_s3 : ndarray
        Band energy ``∫ x² dt`` in (SI unit)²·s: (m/s²)²·s for an acceleration (the name's
        unit), N²·s for a force.
    duration_s : float
        Window length ``T`` the energy was taken over, s (for ``L_eq``).
    method : str
        ``"fft"`` or ``"filterbank"`` (see :data:`METHOD_DESCRIPTIONS`).
    reference : float
        Reference ``x0`` of the levels in the quantity's SI unit (ISO 1683: 1e-6 m/s²).
    quantity : str
        ``"acceleration"``, ``"velocity"``, ``"displacement"`` or ``"force"``.
    position, channel : str
        Where the signal came from (may be empty for a bare array).
    clipped : bool
        The source channel was clipped (sensor overload): the levels are biased.
    flags : tuple of str
        Further flags (``"padded"``, …).

    Examples
    --------
    1 (m/s²)²·s in one band over a 2 s window: ``L_E`` 120 dB, ``L_eq`` 117 dB re 1e-6 m/s²:

    >>> from dropkit.dsp import BandLevels, third_octave_bands
    >>> lv = BandLevels(third_octave_bands(1000, 1000), [1.0], duration_s=2.0, method="fft")
    >>> lv.level_db.round(1), lv.leq_db.round(1), lv.reference_text
    (array([120.]), array([117.]), '1e-6 m/s²')
    """

    bands: Bands
    energy_m2_s3: np.ndarray
    duration_s: float
    method: Method
    reference: float = REFERENCE_ACCEL_M_S2
    quantity: str = "acceleration"
    position: str = ""
    channel: str = ""
    clipped: bool = False
    flags: tuple[str, ...] = field(default=())

    def plot(self, ax: Any = None) -> Any:
        """The band levels (matplotlib, :func:`dropkit.plot.band_levels`); the Axes."""
        from dropkit.plot import band_levels

        return band_levels(self, ax)

    def __post_init__(self) -> None:
        arr = np.array(self.energy_m2_s3, dtype=np.float64, copy=True)
        arr.setflags(write=False)
        object.__setattr__(self, "energy_m2_s3", arr)
        if arr.shape != (len(self.bands),):
            raise AnalysisError(f"{arr.shape} energies for {len(self.bands)} bands")
        if self.method not in METHODS:
            raise AnalysisError(f"unknown band method {self.method!r} (known: {METHODS})")
        level_reference(self.quantity)  # a quantity with a level reference

    kind = "energy"  #: ``level_db`` is the energy level L_E

    @property
    def level_db(self) -> np.ndarray:
        """Energy level ``L_E`` per band, dB re ``reference``² · 1 s."""
        return energy_level_db(self.energy_m2_s3, reference=self.reference)

    @property
    def leq_db(self) -> np.ndarray:
        """Equivalent level ``L_eq`` over the window per band, dB re ``reference``."""
        return equivalent_level_db(self.energy_m2_s3, duration_s=self.duration_s,
                                   reference=self.reference)

    @property
    def reference_text(self) -> str:
        """``"1e-6 m/s²"``, ``"1e-6 N"``: what the levels are re."""
        return reference_text(self.quantity, self.reference)

    def to_dict(self) -> dict[str, Any]:
        return {
            "bands": self.bands.records(),
            "method": self.method,
            "method_description": METHOD_DESCRIPTIONS[self.method],
            "level_reference": reference_dict(self.quantity, self.reference),
            "duration_s": self.duration_s,
            "position": self.position,
            "channel": self.channel,
            "clipped": self.clipped,
            "flags": list(self.flags),
            "energy_m2_s3": self.energy_m2_s3.tolist(),
            "level_db": self.level_db.tolist(),
            "leq_db": self.leq_db.tolist(),
        }


def band_levels(
    signal: Any,
    *,
    fs_hz: float,
    bands: Bands,
    method: Method = METHOD_FFT,
    duration_s: float | None = None,
    quantity: str = "acceleration",
    reference: float | None = None,
    n_fft: int | None = None,
    position: str = "",
    channel: str = "",
    clipped: bool = False,
    flags: tuple[str, ...] = (),
) -> BandLevels:
    """One-third-octave band levels of one signal.

    Parameters
    ----------
    signal : array_like, shape (n,)
        Samples in the SI unit of ``quantity`` (an event window: DC removed, fixed length).
    fs_hz : float
        Sample rate, Hz.
    bands : Bands
        IEC 61260-1 bands (:func:`dropkit.dsp.third_octave_bands`).
    method : {"fft", "filterbank"}
        FFT band summation (default, :mod:`dropkit.dsp._bands`) or the class-1 filter bank
        (:mod:`dropkit.dsp._filterbank`).
    duration_s : float, optional
        Window length ``T`` for ``L_eq``; default the signal length ``n/fs_hz``.
    quantity : str
        What the samples are (:data:`LEVEL_REFERENCES`), default acceleration in m/s².
    reference : float, optional
        ``x0`` in the quantity's SI unit; default its ISO 1683 value (1e-6 m/s², 1e-6 N, …).
    n_fft : int, optional
        FFT length of the ``"fft"`` method.

    Returns
    -------
    BandLevels
        Band energies, (SI unit)²·s, with their ``level_db`` (``L_E``) and ``leq_db``.

    Examples
    --------
    A 1 kHz sine of RMS 1 m/s² lasting 1 s: 120 dB re 1e-6 m/s² in the 1 kHz band
    (IEC 61260-1), both methods; the FFT sums (almost) nothing in the neighbours, the class-1
    filters leak a little into them:

    >>> import numpy as np
    >>> fs_hz = 10_000.0
    >>> x = np.sqrt(2) * np.sin(2 * np.pi * 1000.0 * np.arange(10_000) / fs_hz)  # RMS 1 m/s², 1 s
    >>> from dropkit.dsp import band_levels, third_octave_bands
    >>> bands = third_octave_bands(800, 1250)
    >>> fft = band_levels(x, fs_hz=fs_hz, bands=bands)
    >>> float(fft.leq_db[1].round(2)), bool((fft.leq_db[[0, 2]] < 0).all())
    (120.0, True)
    >>> band_levels(x, fs_hz=fs_hz, bands=bands, method="filterbank").leq_db.round(1)
    array([ 86.2, 120. ,  98.1])
    """
    x = np.asarray(signal, dtype=np.float64)
    if method == METHOD_FFT:
        energy = band_energies_fft(x, fs_hz=fs_hz, bands=bands, n_fft=n_fft)
    elif method == METHOD_FILTERBANK:
        from dropkit.dsp._filterbank import filter_bank

        energy = filter_bank(bands, fs_hz=fs_hz).band_energies(x)
    else:
        raise AnalysisError(f"unknown band method {method!r} (known: {', '.join(METHODS)})")
    return BandLevels(
        bands=bands,
        energy_m2_s3=energy,
        duration_s=float(x.size / fs_hz if duration_s is None else duration_s),
        method=method,
        reference=level_reference(quantity) if reference is None else float(reference),
        quantity=quantity,
        position=position,
        channel=channel,
        clipped=clipped,
        flags=tuple(flags),
    )
