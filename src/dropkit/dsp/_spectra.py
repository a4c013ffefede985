"""Energy spectral density of an event (rectangular window) and Welch power spectral density.

Conventions (one-sided, SI): for a signal ``x[n]`` in m/s² sampled at ``fs_hz``, with the DFT
``X_k = Σ x[n]·e^(−j2πkn/M)`` of the zero-padded length ``M``,

- ESD ``S_k = c_k·|X_k|²/fs²`` in (m/s²)²·s/Hz, ``c_k = 2`` except at DC and Nyquist (1);
  Parseval: ``Σ_k S_k·fs/M = Σ x²/fs`` = the signal energy in (m/s²)²·s, exactly.
- PSD (Welch, scipy density scaling) in (m/s²)²/Hz; ``∫ PSD df`` = mean square.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import fft as sfft

from dropkit.errors import AnalysisError

#: the window used for Welch PSDs unless told otherwise (Hann: the usual choice for the broadband
#: comparison plots of Hou et al. Figs. 13–15; scipy's default too)
DEFAULT_WELCH_WINDOW = "hann"
#: Welch segment overlap as a fraction of the segment (50 %, the usual choice for Hann)
DEFAULT_WELCH_OVERLAP = 0.5


@dataclass(frozen=True)
class Spectrum:
    """A one-sided spectrum on a uniform frequency grid.

    Attributes
    ----------
    freq_hz : ndarray
        Frequencies, Hz.
    values : ndarray
        Spectrum values in ``unit``.
    unit : str
        e.g. ``"(m/s^2)^2 s/Hz"`` (ESD) or ``"(m/s^2)^2/Hz"`` (PSD).
    kind : str
        ``"esd"`` or ``"psd"``.
    fs_hz : float
        Sample rate of the signal, Hz.
    n_samples, n_fft : int
        Signal length and transform length (zero padding = ``n_fft − n_samples``; Welch: the
        segment length).
    window : str
        ``"rectangular"`` for the ESD; the Welch window name otherwise.

    Examples
    --------
    >>> import numpy as np
    >>> from dropkit.dsp import energy_spectral_density
    >>> esd = energy_spectral_density(np.ones(4), fs_hz=1000.0, n_fft=8)
    >>> esd.kind, esd.unit, esd.freq_hz.tolist(), esd.df_hz
    ('esd', '(m/s^2)^2 s/Hz', [0.0, 125.0, 250.0, 375.0, 500.0], 125.0)
    """

    freq_hz: np.ndarray
    values: np.ndarray
    unit: str
    kind: str
    fs_hz: float
    n_samples: int
    n_fft: int
    window: str

    def __post_init__(self) -> None:
        for name in ("freq_hz", "values"):
            arr = np.array(getattr(self, name), dtype=np.float64, copy=True)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def df_hz(self) -> float:
        """Bin spacing, Hz."""
        return self.fs_hz / self.n_fft

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "unit": self.unit,
            "fs_hz": self.fs_hz,
            "n_samples": self.n_samples,
            "n_fft": self.n_fft,
            "window": self.window,
            "freq_hz": self.freq_hz.tolist(),
            "values": self.values.tolist(),
        }


def _as_1d(signal: Any) -> np.ndarray:
    x = np.asarray(signal, dtype=np.float64)
    if x.ndim != 1 or x.size == 0:
        raise AnalysisError(f"expected a non-empty 1-D signal, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise AnalysisError("signal contains NaN or infinite samples")
    return x


def default_n_fft(n_samples: int, *, min_n_fft: int = 1) -> int:
    """Transform length used when none is given: the next fast length >= ``2·n − 1``
    (and >= ``min_n_fft``).

    With ``M >= 2N − 1`` the periodogram samples the DTFT of the *linear* autocorrelation
    (no circular aliasing), at twice the record's resolution.
    """
    return int(sfft.next_fast_len(max(2 * n_samples - 1, min_n_fft, 1), real=True))


def esd_bins(signal: Any, *, fs_hz: float, n_fft: int | None = None) -> tuple[np.ndarray, int]:
    """One-sided ESD values at the ``n_fft//2 + 1`` bins, (m/s²)²·s/Hz, and the length used."""
    x = _as_1d(signal)
    m = default_n_fft(x.size) if n_fft is None else int(n_fft)
    if m < x.size:
        raise AnalysisError(f"n_fft={m} is shorter than the signal ({x.size} samples)")
    spec = sfft.rfft(x, m, workers=-1)
    esd = (spec.real**2 + spec.imag**2) * (2.0 / fs_hz**2)
    esd[0] *= 0.5
    if m % 2 == 0:
        esd[-1] *= 0.5
    return esd, m


def energy_spectral_density(
    signal: Any, *, fs_hz: float, n_fft: int | None = None, unit: str = "m/s^2"
) -> Spectrum:
    """Energy spectral density of an event, rectangular window, Parseval-exact.

    Parameters
    ----------
    signal : array_like, shape (n,)
        Event samples in ``unit`` (m/s² for acceleration), DC already removed.
    fs_hz : float
        Sample rate, Hz.
    n_fft : int, optional
        Transform length (zero padding); default :func:`default_n_fft`.
    unit : str
        Unit of the samples.

    Returns
    -------
    Spectrum
        ``kind="esd"``, values in ``(unit)^2 s/Hz``; ``Σ values·df_hz`` equals ``Σ x²/fs_hz``
        to rounding.

    Examples
    --------
    A sine of RMS 1 m/s² lasting 1 s holds 1 (m/s²)²·s (Parseval), peaked at its 1 kHz:

    >>> import numpy as np
    >>> fs_hz = 10_000.0
    >>> x = np.sqrt(2) * np.sin(2 * np.pi * 1000.0 * np.arange(10_000) / fs_hz)  # RMS 1 m/s², 1 s
    >>> from dropkit.dsp import energy_spectral_density
    >>> esd = energy_spectral_density(x, fs_hz=fs_hz)
    >>> round(float(esd.values.sum() * esd.df_hz), 6), float(esd.freq_hz[esd.values.argmax()])
    (1.0, 1000.0)
    """
    esd, m = esd_bins(signal, fs_hz=fs_hz, n_fft=n_fft)
    return Spectrum(
        freq_hz=sfft.rfftfreq(m, 1.0 / fs_hz),
        values=esd,
        unit=f"({unit})^2 s/Hz",
        kind="esd",
        fs_hz=float(fs_hz),
        n_samples=int(np.size(signal)),
        n_fft=m,
        window="rectangular",
    )


def welch_psd(
    signal: Any,
    *,
    fs_hz: float,
    segment_s: float,
    overlap: float = DEFAULT_WELCH_OVERLAP,
    window: str = DEFAULT_WELCH_WINDOW,
    unit: str = "m/s^2",
) -> Spectrum:
    """Welch power spectral density (one-sided, density scaling), for the plots of Figs. 13–15.

    Parameters
    ----------
    signal : array_like, shape (n,)
        Samples in ``unit``.
    fs_hz : float
        Sample rate, Hz.
    segment_s : float
        Segment length, s (explicit: it sets the resolution ``1/segment_s`` Hz).
    overlap : float
        Overlap as a fraction of the segment, default 0.5.
    window : str
        scipy window name, default ``"hann"``.

    Returns
    -------
    Spectrum
        ``kind="psd"``, values in ``(unit)^2/Hz``; ``Σ values·df_hz`` ≈ mean square.

    Examples
    --------
    A sine of RMS 1 m/s²: mean square 1 (m/s²)², resolution ``1/0.1 s = 10 Hz``:

    >>> import numpy as np
    >>> fs_hz = 10_000.0
    >>> x = np.sqrt(2) * np.sin(2 * np.pi * 1000.0 * np.arange(10_000) / fs_hz)  # RMS 1 m/s², 1 s
    >>> from dropkit.dsp import welch_psd
    >>> psd = welch_psd(x, fs_hz=fs_hz, segment_s=0.1)
    >>> psd.unit, psd.df_hz, round(float(psd.values.sum() * psd.df_hz), 3)
    ('(m/s^2)^2/Hz', 10.0, 1.0)
    """
    from scipy import signal as ssig

    x = _as_1d(signal)
    nper = int(round(segment_s * fs_hz))
    if nper < 2:
        raise AnalysisError(f"Welch segment of {segment_s} s is shorter than two samples")
    nper = min(nper, x.size)
    if not 0 <= overlap < 1:
        raise AnalysisError(f"Welch overlap must be in [0, 1), got {overlap}")
    f, p = ssig.welch(x, fs=fs_hz, window=window, nperseg=nper,
                      noverlap=int(round(overlap * nper)), detrend=False, scaling="density")
    return Spectrum(freq_hz=f, values=p, unit=f"({unit})^2/Hz", kind="psd", fs_hz=float(fs_hz),
                    n_samples=x.size, n_fft=nper, window=window)
