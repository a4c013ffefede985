"""IEC 61260-1:2014 class-1 one-third-octave filter bank with multirate decimation.

Design
------
- Band filters: digital Butterworth band-pass, prototype order :data:`BAND_ORDER` = 4 (8 poles,
  4 second-order sections), designed by scipy with pre-warped exact band edges ``fm·G**(±1/6)``
  (so the −3 dB points are exact). Analytically (low-pass prototype at
  ``Ω = (f/fm − fm/f)/(G^(1/6) − G^(−1/6))``) an order-4 Butterworth band-pass meets the
  class-1 mask of Table 1 with margin (e.g. 38.8 dB ≥ 22.2 dB at ``f/fm = G^(1/2)``, 65.0 dB ≥
  43.0 dB at one octave) and its effective bandwidth is ``(π/8)/sin(π/8) = 1.026·B_r``
  (+0.11 dB, within ±0.4 dB of 5.12).
- Multirate: each band runs at the lowest rate ``fs/2**s`` at which ``fm <= R_MAX·rate``
  (:data:`R_MAX` = 0.32), so every band filter sees ``fm/rate`` in (0.16, 0.32] and the poles stay
  far from z = 1: no instability at 1 Hz with fs = 10 kHz (the 1 Hz band runs at 4.88 Hz).
- Decimation by 2 between stages through one elliptic low-pass (order 8, 0.005 dB ripple up to
  0.18·rate, ≥ 80 dB from 0.27·rate): what survives aliasing is attenuated enough for Table 1
  (checked against the mask, aliasing included, by :meth:`ThirdOctaveFilterBank.power_response`).
- Band energies flush each filter's ringing with zeros (continuing the filter state), so the energy
  of a short event is complete.

All filtering is causal (``sosfilt``), so the band outputs are usable as band time histories.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import signal as ssig

from dropkit.dsp._bands import check_bands_fit
from dropkit.dsp.iec61260 import Bands
from dropkit.errors import AnalysisError

#: highest ``fm / rate`` a band filter runs at before the band moves to the next lower rate
R_MAX: float = 0.32
#: Butterworth prototype order of the band filters (2·BAND_ORDER = 8-pole band-pass)
BAND_ORDER: int = 4
#: decimation low-pass: pass-band edge and stop-band edge as fractions of the input rate,
#: pass-band ripple and stop-band attenuation, dB
DECIMATOR_PASS: float = 0.18
DECIMATOR_STOP: float = 0.27
DECIMATOR_RIPPLE_DB: float = 0.005
DECIMATOR_ATTEN_DB: float = 80.0
#: ringing flushed after the signal, in units of 1/bandwidth of the band
FLUSH_PER_BANDWIDTH: float = 12.0


@lru_cache(maxsize=1)
def decimator_sos() -> np.ndarray:
    """SOS of the anti-alias low-pass used before each decimation by 2 (normalized design)."""
    order, wn = ssig.ellipord(2 * DECIMATOR_PASS, 2 * DECIMATOR_STOP, DECIMATOR_RIPPLE_DB,
                              DECIMATOR_ATTEN_DB)
    return ssig.ellip(order, DECIMATOR_RIPPLE_DB, DECIMATOR_ATTEN_DB, wn, btype="low",
                      output="sos")


@dataclass(frozen=True)
class _Band:
    stage: int
    rate_hz: float
    sos: np.ndarray


@dataclass(frozen=True)
class RunningLevels:
    """Running L_eq per band on a common time grid (band time histories → levels).

    Attributes
    ----------
    bands : Bands
    time_s : ndarray
        End of each averaging window, s from the first sample.
    leq_db : ndarray, shape (n_bands, n_times)
        Running equivalent level, dB re ``reference_m_s2``.
    window_s, reference_m_s2 : float
        Averaging time ``τ``, s, and the reference ``a0``, m/s² (ISO 1683: 1e-6 m/s²).

    Examples
    --------
    A steady sine of RMS 1 m/s² reads 120 dB re 1e-6 m/s² in its band once the filter has
    settled (0.1 s linear averaging, IEC 61260-1 class-1 filters):

    >>> import numpy as np
    >>> fs_hz = 10_000.0
    >>> x = np.sqrt(2) * np.sin(2 * np.pi * 1000.0 * np.arange(10_000) / fs_hz)  # RMS 1 m/s², 1 s
    >>> from dropkit.dsp import ThirdOctaveFilterBank, third_octave_bands
    >>> bank = ThirdOctaveFilterBank(third_octave_bands(1000, 1000), fs_hz=fs_hz)
    >>> run = bank.running_leq(x, window_s=0.1, step_s=0.1)
    >>> run.time_s[:3].round(2), run.leq_db[0, -3:].round(1)
    (array([0.1, 0.2, 0.3]), array([120., 120., 120.]))
    """

    bands: Bands
    time_s: np.ndarray
    leq_db: np.ndarray
    window_s: float
    reference_m_s2: float

    def to_dict(self) -> dict[str, object]:
        return {"bands": self.bands.records(), "time_s": self.time_s.tolist(),
                "leq_db": self.leq_db.tolist(), "window_s": self.window_s,
                "reference_m_s2": self.reference_m_s2, "averaging": "linear"}


def _stage(fm_hz: float, fs_hz: float) -> int:
    return max(0, int(math.floor(math.log2(R_MAX * fs_hz / fm_hz))))


class ThirdOctaveFilterBank:
    """Class-1 one-third-octave filter bank (IEC 61260-1:2014) for one sample rate.

    Parameters
    ----------
    bands : Bands
        Bands to filter (upper edges below the Nyquist frequency).
    fs_hz : float
        Sample rate of the input, Hz.

    Attributes
    ----------
    bands : Bands
    fs_hz : float
    n_stages : int
        Number of rates ``fs/2**s`` in use (``s = 0 … n_stages − 1``, decimation by 2).

    Examples
    --------
    A sine of RMS 1 m/s² lasting 1 s: 1 (m/s²)²·s in its band (120 dB re 1e-6 m/s²), the
    filter skirts leak a little into the neighbours. Each band runs at the lowest rate
    ``fs/2**s`` with ``fm <= R_MAX·rate`` (0.32): 2.5 kHz for 800 Hz, 5 kHz above:

    >>> import numpy as np
    >>> fs_hz = 10_000.0
    >>> x = np.sqrt(2) * np.sin(2 * np.pi * 1000.0 * np.arange(10_000) / fs_hz)  # RMS 1 m/s², 1 s
    >>> from dropkit.dsp import ThirdOctaveFilterBank, energy_level_db, third_octave_bands
    >>> bank = ThirdOctaveFilterBank(third_octave_bands(800, 1250), fs_hz=fs_hz)
    >>> bank.rates_hz
    array([2500., 5000., 5000.])
    >>> energy_level_db(bank.band_energies(x)).round(1)
    array([ 86.2, 120. ,  98.1])
    >>> [y.size for y in bank.filter(x)]
    [2500, 5000, 5000]
    """

    def __init__(self, bands: Bands, *, fs_hz: float) -> None:
        check_bands_fit(bands, fs_hz)
        self.bands = bands
        self.fs_hz = float(fs_hz)
        self._bands: list[_Band] = []
        for lo, hi, fm in zip(bands.lower_hz, bands.upper_hz, bands.centre_hz, strict=True):
            s = _stage(float(fm), self.fs_hz)
            rate = self.fs_hz / 2**s
            sos = ssig.butter(BAND_ORDER, [lo, hi], btype="bandpass", output="sos", fs=rate)
            self._bands.append(_Band(stage=s, rate_hz=rate, sos=sos))
        self.n_stages = 1 + max((b.stage for b in self._bands), default=0)

    @property
    def rates_hz(self) -> np.ndarray:
        """Sample rate each band is filtered at, Hz."""
        return np.array([b.rate_hz for b in self._bands])

    # -- filtering ---------------------------------------------------------------------------
    def _stage_signals(self, x: np.ndarray, *, flush: bool) -> list[np.ndarray]:
        """The input at every stage rate (each decimated copy includes the decimator's tail)."""
        dec = decimator_sos()
        out = [x]
        y = x
        # the decimator's tail (a few dozen samples) is appended so no energy is cut off
        tail = np.zeros(64) if flush else np.zeros(0)
        for _ in range(1, self.n_stages):
            y = ssig.sosfilt(dec, np.concatenate([y, tail]))[::2]
            out.append(y)
        return out

    def filter(self, signal: np.ndarray) -> tuple[np.ndarray, ...]:
        """Band time histories, one array per band at :attr:`rates_hz` (causal, no flush)."""
        x = np.asarray(signal, dtype=np.float64)
        stages = self._stage_signals(x, flush=False)
        return tuple(ssig.sosfilt(b.sos, stages[b.stage]) for b in self._bands)

    def band_energies(self, signal: np.ndarray, *, flush: bool = True) -> np.ndarray:
        """Energy ``Σ y²/rate`` of each band output, (m/s²)²·s.

        With ``flush`` the filters' ringing after the last sample is included (the state is run
        on zeros for :data:`FLUSH_PER_BANDWIDTH` / bandwidth seconds).
        """
        x = np.asarray(signal, dtype=np.float64)
        if x.ndim != 1 or x.size == 0:
            raise AnalysisError(f"expected a non-empty 1-D signal, got shape {x.shape}")
        stages = self._stage_signals(x, flush=flush)
        energies = np.empty(len(self._bands))
        for i, b in enumerate(self._bands):
            zi = np.zeros((b.sos.shape[0], 2))
            y, zf = ssig.sosfilt(b.sos, stages[b.stage], zi=zi)
            e = float(np.dot(y, y))
            if flush:
                bw = float(self.bands.bandwidth_hz[i])
                n_tail = int(math.ceil(FLUSH_PER_BANDWIDTH * b.rate_hz / bw))
                yt, _ = ssig.sosfilt(b.sos, np.zeros(n_tail), zi=zf)
                e += float(np.dot(yt, yt))
            energies[i] = e / b.rate_hz
        return energies

    def running_leq(self, signal: np.ndarray, *, window_s: float, step_s: float,
                    reference_m_s2: float = 1e-6) -> RunningLevels:
        """Running equivalent level of every band: ``10·lg(∫_{t−τ}^{t} y² dt / (τ·a0²))``.

        Parameters
        ----------
        signal : ndarray
            Input samples, m/s².
        window_s : float
            Averaging time ``τ``, s (e.g. 0.125 s "fast", 1 s "slow" in the IEC 61672 sense, but
            linear averaging, not exponential).
        step_s : float
            Spacing of the common output time grid, s.
        reference_m_s2 : float
            ``a0``, default 1e-6 m/s² (ISO 1683).

        Returns
        -------
        RunningLevels
        """
        if not window_s > 0 or not step_s > 0:
            raise AnalysisError("window_s and step_s must be positive")
        x = np.asarray(signal, dtype=np.float64)
        ys = self.filter(x)
        duration = x.size / self.fs_hz
        t = np.arange(window_s, duration + 1e-12, step_s)
        out = np.empty((len(ys), t.size))
        for i, (y, b) in enumerate(zip(ys, self._bands, strict=True)):
            cum = np.concatenate([[0.0], np.cumsum(y * y) / b.rate_hz])
            ti = np.arange(cum.size) / b.rate_hz
            e = np.interp(t, ti, cum) - np.interp(t - window_s, ti, cum)
            out[i] = 10.0 * np.log10(np.maximum(e, 1e-300) / (window_s * reference_m_s2**2))
        return RunningLevels(bands=self.bands, time_s=t, leq_db=out, window_s=window_s,
                             reference_m_s2=reference_m_s2)

    # -- verification ------------------------------------------------------------------------
    def power_response(self, freq_hz: np.ndarray, *, only: int | None = None) -> np.ndarray:
        """Power gain ``|H_eff(f)|²`` of every band for a steady input tone at ``freq_hz``.

        Exact for the multirate chain: a tone decimated by 2 stays a tone at the folded frequency,
        so the gain is the product of the decimators' gains at the tone's frequency at each stage
        and the band filter's gain at its frequency at the band's rate — aliasing included.

        Parameters
        ----------
        freq_hz : array_like
            Input tone frequencies, Hz (0 … fs/2).
        only : int, optional
            Compute the response of this band index only (row 0 of the result).

        Returns
        -------
        ndarray, shape (n_bands, n_freq), or (1, n_freq) with ``only``
        """
        f = np.asarray(freq_hz, dtype=np.float64)
        dec = decimator_sos()
        todo = list(range(len(self._bands))) if only is None else [only]
        n_stages = 1 + max(self._bands[i].stage for i in todo)
        # tone frequency and cumulative decimator power gain at every stage
        freqs = [f]
        gains = [np.ones_like(f)]
        rate = self.fs_hz
        for _ in range(1, n_stages):
            _, h = ssig.sosfreqz(dec, worN=freqs[-1], fs=rate)
            g = gains[-1] * np.abs(h) ** 2
            rate /= 2.0
            folded = np.mod(freqs[-1], rate)
            folded = np.where(folded > rate / 2.0, rate - folded, folded)
            freqs.append(folded)
            gains.append(g)
        out = np.empty((len(todo), f.size))
        for row, i in enumerate(todo):
            b = self._bands[i]
            _, h = ssig.sosfreqz(b.sos, worN=freqs[b.stage], fs=b.rate_hz)
            out[row] = gains[b.stage] * np.abs(h) ** 2
        return out


@lru_cache(maxsize=16)
def filter_bank(bands: Bands, *, fs_hz: float) -> ThirdOctaveFilterBank:
    """A (cached) :class:`ThirdOctaveFilterBank` — designs are reused across recordings.

    Parameters
    ----------
    bands : Bands
    fs_hz : float
        As in :class:`ThirdOctaveFilterBank` (the bands' upper edges below ``fs_hz / 2``, Hz).

    Returns
    -------
    ThirdOctaveFilterBank
        The same object for equal bands and rate (up to 16 designs are kept).

    Examples
    --------
    >>> from dropkit.dsp import filter_bank, third_octave_bands
    >>> bank = filter_bank(third_octave_bands(10, 1000), fs_hz=10_000.0)
    >>> bank is filter_bank(third_octave_bands(10, 1000), fs_hz=10_000.0), bank.n_stages
    (True, 9)
    """
    return ThirdOctaveFilterBank(bands, fs_hz=fs_hz)
