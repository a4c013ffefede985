"""One-third-octave band energies by FFT band summation (the default method for drop events).

The event energy between the exact IEC 61260-1 band edges is the integral of the one-sided energy
spectral density. The ESD is known at the FFT bins ``k·fs/M``; each bin stands for the cell
``[(k − ½)·fs/M, (k + ½)·fs/M]`` (clipped to ``[0, fs/2]``), and a bin that straddles a band edge
is split between the two bands in proportion to the overlap (partial-bin weighting). So:

- the band energies of contiguous bands add up *exactly* to the signal energy over the covered
  range (Parseval: all bands from 0 to fs/2 sum to ``Σ x²/fs``), nothing is lost or counted twice;
- a tone inside a band contributes its whole energy (up to its own spectral leakage past the
  edges); a tone at a band edge is split in proportion, never double counted;
- the cost is one real FFT and a cumulative sum, independent of the number of bands.

Implemented as the piecewise-linear cumulative energy ``C(f)`` evaluated at the edges:
``E_band = C(f2) − C(f1)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dropkit.dsp.iec61260 import Bands
from dropkit.dsp.spectra import esd_bins
from dropkit.errors import AnalysisError


def cumulative_energy(
    esd: np.ndarray, *, fs_hz: float, n_fft: int
) -> tuple[np.ndarray, np.ndarray]:
    """Cell boundaries (Hz) and the cumulative energy at them, (m/s²)²·s.

    ``esd`` are the one-sided ESD values at the ``n_fft//2 + 1`` bins, (m/s²)²·s/Hz.
    """
    df = fs_hz / n_fft
    k = np.arange(esd.size)
    bounds = np.empty(esd.size + 1)
    bounds[0] = 0.0
    bounds[1:] = np.minimum((k + 0.5) * df, fs_hz / 2.0)
    widths = np.diff(bounds)
    cum = np.empty(esd.size + 1)
    cum[0] = 0.0
    np.cumsum(esd * widths, out=cum[1:])
    return bounds, cum


def check_bands_fit(bands: Bands, fs_hz: float) -> None:
    """Raise if a band reaches above the Nyquist frequency."""
    if len(bands) and bands.upper_hz[-1] > fs_hz / 2.0:
        raise AnalysisError(
            f"band {bands.nominal_hz[-1]:g} Hz reaches {bands.upper_hz[-1]:.1f} Hz, above the "
            f"Nyquist frequency {fs_hz / 2:g} Hz"
        )


def band_energies_fft(
    signal: Any, *, fs_hz: float, bands: Bands, n_fft: int | None = None
) -> np.ndarray:
    """Energy of ``signal`` in each band by FFT band summation, (m/s²)²·s.

    Parameters
    ----------
    signal : array_like, shape (n,)
        Samples, m/s² (DC removed; the event window).
    fs_hz : float
        Sample rate, Hz.
    bands : Bands
        Bands to sum (IEC 61260-1:2014 exact edges).
    n_fft : int, optional
        Transform length; default :func:`dropkit.dsp.spectra.default_n_fft` (>= 2n − 1).

    Returns
    -------
    ndarray, shape (n_bands,)
        ``∫_{f1}^{f2} ESD df`` per band with partial-bin weighting at the edges.
    """
    check_bands_fit(bands, fs_hz)
    esd, m = esd_bins(signal, fs_hz=fs_hz, n_fft=n_fft)
    bounds, cum = cumulative_energy(esd, fs_hz=fs_hz, n_fft=m)
    c_lo = np.interp(bands.lower_hz, bounds, cum)
    c_hi = np.interp(bands.upper_hz, bounds, cum)
    return np.maximum(c_hi - c_lo, 0.0)
