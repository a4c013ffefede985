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

Implemented as the piecewise-linear cumulative energy ``C(f)`` evaluated at the edges only:
``E_band = C(f2) − C(f1)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import fft as sfft

from dropkit.dsp._spectra import _as_1d
from dropkit.dsp.iec61260 import Bands
from dropkit.errors import AnalysisError

#: the default transform has at least this many bins across the narrowest band (short events:
#: the 0.23 Hz wide 1 Hz band then spans 4 bins instead of a fraction of one)
MIN_BINS_PER_BAND: int = 4


def check_bands_fit(bands: Bands, fs_hz: float) -> None:
    """Raise if a band reaches above the Nyquist frequency."""
    if len(bands) and bands.upper_hz[-1] > fs_hz / 2.0:
        raise AnalysisError(
            f"band {bands.nominal_hz[-1]:g} Hz reaches {bands.upper_hz[-1]:.1f} Hz, above the "
            f"Nyquist frequency {fs_hz / 2:g} Hz"
        )


def band_n_fft(n_samples: int, *, fs_hz: float, bands: Bands,
               bins_per_band: int = MIN_BINS_PER_BAND) -> int:
    """Default transform length of :func:`band_energies_fft`: the next fast real-FFT length
    ``>= max(n, bins_per_band·fs/B_min)`` (``B_min`` the narrowest band, Hz; default
    :data:`MIN_BINS_PER_BAND` bins across it).

    No ``2N − 1`` padding: a band integral needs the spectrum resolved *across the band*, not the
    linear autocorrelation. Short drop events (``T < MIN_BINS_PER_BAND/B_min`` ≈ 17 s for bands
    from 1 Hz) are padded far beyond ``2N`` anyway, and their spectrum is smooth on the ``1/T``
    scale, so the band sums equal the exact DTFT band integrals within 0.01 dB (tested). Long
    records use ``M = N`` (≥ 4 bins per band by the condition): for stationary noise the band sum
    and the DTFT integral then differ by a fraction of the bins at the two edges — a scatter far
    below the estimate's own ``1/√(B·T)`` (e.g. 0.16 dB vs 1.2 dB in the 1 Hz band of 60 s) and
    no bias; tones on the record's bin grid are exact.
    """
    b_min = float(np.min(bands.bandwidth_hz)) if len(bands) else fs_hz
    m_bins = int(np.ceil(bins_per_band * fs_hz / b_min))
    return int(sfft.next_fast_len(max(int(n_samples), m_bins, 1), real=True))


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
        Transform length; default :func:`band_n_fft` (the next fast length >= ``n`` and >=
        ``MIN_BINS_PER_BAND·fs/B_min``: :data:`MIN_BINS_PER_BAND` bins across the narrowest band).

    Returns
    -------
    ndarray, shape (n_bands,)
        ``∫_{f1}^{f2} ESD df`` per band with partial-bin weighting at the edges.

    Notes
    -----
    With the one-sided density ``S_k = 2|X_k|²/fs²`` on cells ``[(k − ½)·df, (k + ½)·df]``
    (the DC and Nyquist cells halved by the axis ends) the cumulative energy at ``f`` in cell ``k``
    is ``df·Σ_{j<k} S_j + S_k·(f − (k − ½)·df) − S_0·df/2`` — evaluated at the band edges only.

    Examples
    --------
    A sine of RMS 1 m/s² lasting 1 s holds 1 (m/s²)²·s, all of it in its band:

    >>> import numpy as np
    >>> fs_hz = 10_000.0
    >>> x = np.sqrt(2) * np.sin(2 * np.pi * 1000.0 * np.arange(10_000) / fs_hz)  # RMS 1 m/s², 1 s
    >>> from dropkit.dsp import band_energies_fft, third_octave_bands
    >>> band_energies_fft(x, fs_hz=fs_hz, bands=third_octave_bands(1000, 1000)).round(6)
    array([1.])
    """
    check_bands_fit(bands, fs_hz)
    x = _as_1d(signal)
    m = band_n_fft(x.size, fs_hz=fs_hz, bands=bands) if n_fft is None else int(n_fft)
    if m < x.size:
        raise AnalysisError(f"n_fft={m} is shorter than the signal ({x.size} samples)")
    # one worker: on shared cores a thread pool only adds contention (and it keeps the
    # benchmark comparison with the single-threaded libraries fair)
    spec = sfft.rfft(x, m)
    p = np.square(spec.real)
    p += np.square(spec.imag)
    df = fs_hz / m
    cs = np.empty(p.size + 1)
    cs[0] = 0.0
    np.cumsum(p, out=cs[1:])

    def cumulative(f: np.ndarray) -> np.ndarray:
        k = np.minimum(np.floor(f / df + 0.5).astype(np.int64), p.size - 1)
        c = df * cs[k] + p[k] * (f - (k - 0.5) * df) - p[0] * df / 2.0
        return np.where(f < df / 2.0, p[0] * f, c)

    e = (cumulative(bands.upper_hz) - cumulative(bands.lower_hz)) * (2.0 / fs_hz**2)
    return np.maximum(e, 0.0)
