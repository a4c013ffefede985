"""Output like a data-acquisition system: anti-alias lowpass, then decimation to ``fs_out_hz``.

The integrator runs at a step much finer than the recording rate (e.g. 100 kHz internal for a
10 kHz record). Point-sampling such a signal folds everything above the output Nyquist
frequency into the recorded band; for an impact whose rail response is rich up to several kHz
that corrupts the low-band one-third-octave levels by tens of dB. A real DAQ lowpasses before
sampling (a delta-sigma converter's digital decimation filter), and so does this module: a
linear-phase Kaiser-window FIR (zero delay after compensation, so impact times are kept),
applied by polyphase filtering (``scipy.signal.resample_poly``) that only computes the kept
samples.

Default design (named constants below): flat passband up to 0.4 fs_out (4 kHz at 10 kHz, above
the 2.5 kHz band of interest), stopband from 0.5 fs_out (nothing above the output Nyquist
frequency survives), ≥ 100 dB stopband attenuation — typical of a delta-sigma DAQ's decimation
filter (e.g. passband 0.45 fs, stopband 0.55 fs, 100 dB for an NI 9234 module), but with the
stopband starting at Nyquist so that no alias lands anywhere in the record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import firwin, kaiserord, resample_poly

from dropkit.errors import ModelError

#: passband edge as a fraction of the output rate (flat to 1e-4 dB below it)
DAQ_PASSBAND_FRACTION = 0.4
#: stopband edge as a fraction of the output rate (0.5 = the output Nyquist frequency)
DAQ_STOPBAND_FRACTION = 0.5
#: minimum stopband attenuation, dB
DAQ_STOPBAND_ATTENUATION_DB = 100.0


@dataclass(frozen=True)
class AntiAliasFilter:
    """A linear-phase FIR lowpass for decimation by an integer ``factor``.

    Attributes
    ----------
    taps : ndarray
        Odd number of FIR coefficients (type I: integer group delay (len−1)/2), unit DC gain.
    fs_in_hz, fs_out_hz : float
        Input and output sample rates, Hz.
    passband_hz, stopband_hz : float
        Edges of the design, Hz.
    attenuation_db : float
        Design stopband attenuation, dB.
    """

    taps: np.ndarray
    fs_in_hz: float
    fs_out_hz: float
    passband_hz: float
    stopband_hz: float
    attenuation_db: float

    @property
    def factor(self) -> int:
        return int(round(self.fs_in_hz / self.fs_out_hz))


def decimation_factor(*, fs_in_hz: float, fs_out_hz: float) -> int:
    """The integer ratio fs_in/fs_out; :class:`ModelError` if it is not (near) an integer."""
    if not (fs_in_hz > 0 and fs_out_hz > 0):
        raise ModelError("sample rates must be > 0")
    ratio = fs_in_hz / fs_out_hz
    factor = int(round(ratio))
    if factor < 1 or abs(ratio - factor) > 1e-9 * ratio:
        raise ModelError(
            f"internal rate {fs_in_hz:g} Hz is not an integer multiple of the output rate "
            f"{fs_out_hz:g} Hz (choose dt_s = 1/(N·fs_out))"
        )
    return factor


def design_antialias(
    *,
    fs_in_hz: float,
    fs_out_hz: float,
    passband_fraction: float = DAQ_PASSBAND_FRACTION,
    stopband_fraction: float = DAQ_STOPBAND_FRACTION,
    attenuation_db: float = DAQ_STOPBAND_ATTENUATION_DB,
) -> AntiAliasFilter:
    """Kaiser-window FIR lowpass (Kaiser 1974 design formulas via ``scipy.signal.kaiserord``).

    Parameters
    ----------
    fs_in_hz, fs_out_hz : float
        Internal and output sample rates, Hz (integer ratio).
    passband_fraction, stopband_fraction : float
        Band edges as fractions of ``fs_out_hz``.
    attenuation_db : float
        Stopband attenuation (and passband ripple 10^(−A/20)), dB.
    """
    decimation_factor(fs_in_hz=fs_in_hz, fs_out_hz=fs_out_hz)
    if not (0 < passband_fraction < stopband_fraction <= 0.5 * fs_in_hz / fs_out_hz):
        raise ModelError("anti-alias filter: need 0 < passband < stopband <= fs_in/2")
    f_pass = passband_fraction * fs_out_hz
    f_stop = stopband_fraction * fs_out_hz
    numtaps, beta = kaiserord(attenuation_db, (f_stop - f_pass) / (0.5 * fs_in_hz))
    numtaps |= 1  # odd: integer group delay, exactly compensated
    taps = firwin(numtaps, 0.5 * (f_pass + f_stop), window=("kaiser", beta), fs=fs_in_hz)
    return AntiAliasFilter(
        taps=taps / taps.sum(),
        fs_in_hz=float(fs_in_hz),
        fs_out_hz=float(fs_out_hz),
        passband_hz=f_pass,
        stopband_hz=f_stop,
        attenuation_db=float(attenuation_db),
    )


def acquire(data: np.ndarray, filt: AntiAliasFilter) -> np.ndarray:
    """Lowpass and decimate ``data`` (…, n_in) like a DAQ: output sample k is at input k·factor.

    Zero-phase after compensation of the FIR delay. Before filtering, each end of the record is
    extended by its odd reflection (2 x₀ − x₋ₖ, as ``scipy.signal.filtfilt`` pads), which keeps
    value and slope continuous, so a signal that does not start at zero (the falling wheel)
    gets no edge transient.

    Parameters
    ----------
    data : ndarray (..., n_in)
        Samples at ``filt.fs_in_hz`` along the last axis.
    filt : AntiAliasFilter

    Returns
    -------
    ndarray (..., ceil(n_in / factor))
    """
    x = np.asarray(data, dtype=float)
    factor = filt.factor
    if factor == 1:
        return x.copy()
    n = x.shape[-1]
    pad = min(n - 1, math.ceil(filt.taps.size / factor) * factor)
    pad -= pad % factor
    if pad > 0:
        left = 2.0 * x[..., :1] - x[..., pad:0:-1]
        right = 2.0 * x[..., -1:] - x[..., -2 : -pad - 2 : -1]
        x = np.concatenate([left, x, right], axis=-1)
    y = resample_poly(x, 1, factor, axis=-1, window=filt.taps, padtype="constant")
    k0 = pad // factor
    return y[..., k0 : k0 + math.ceil(n / factor)]
