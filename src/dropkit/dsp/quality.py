"""Quality checks: per-band signal-to-noise ratio and drop repeatability.

- SNR per band: event energy against the noise energy of an equally long stretch of pre-trigger.
  When the record's pre-trigger is shorter than the event window, the noise energy is scaled to
  the event length by its energy per second (``noise_scaled=True`` says so). Bands below
  :data:`DEFAULT_SNR_MIN_DB` (10 dB) are unreliable, and so are bands whose time–bandwidth
  product with the noise stretch is below :data:`NOISE_MIN_BT` (SNR unknown, NaN): there the
  noise estimate's own scatter, not the signal, would decide.
- Repeatability: a drop whose levels deviate from the section's per-band median by more than
  :data:`DEFAULT_REPEATABILITY_DB` (3 dB) — as the mean absolute deviation over the 10–200 Hz bands
  — is flagged; it stays in the average unless excluded by id.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from dropkit.dsp.averaging import nan_to_none
from dropkit.dsp.iec61260 import Bands
from dropkit.dsp.levels import BandLevels
from dropkit.errors import AnalysisError

#: bands below this SNR are unreliable, dB (dropkit choice: noise 10 dB down changes a band
#: level by at most 0.4 dB)
DEFAULT_SNR_MIN_DB: float = 10.0
#: smallest time–bandwidth product B·T_noise (band width × noise stretch, Hz·s) at which a band's
#: noise energy is estimated. The band energy of Gaussian noise over T is ≈ χ² with 2·B·T degrees
#: of freedom, relative standard deviation 1/√(B·T): at B·T = 2 it is 0.71 (the 10 dB decision
#: then moves by less than ≈ ±3 dB, one third of the margin), at B·T < 1 the estimate is
#: dominated by scatter (and by the stretch's mean removal near DC). With the usual 0.09 s
#: pre-trigger only bands from 100 Hz (B = 23 Hz) qualify; longer pre-triggers lower that.
NOISE_MIN_BT: float = 2.0
#: repeatability threshold, dB, and the band range it is judged over, Hz (dropkit choice)
DEFAULT_REPEATABILITY_DB: float = 3.0
REPEATABILITY_FMIN_HZ: float = 10.0
REPEATABILITY_FMAX_HZ: float = 200.0


@dataclass(frozen=True)
class BandSNR:
    """Signal-to-noise ratio per band.

    Attributes
    ----------
    snr_db : ndarray
        ``10·lg(E_event / E_noise(T_event))`` per band, dB.
    reliable : ndarray of bool
        ``snr_db >= threshold_db``.
    threshold_db : float
    noise_scaled : bool
        The noise stretch was shorter than the event window; its energy was scaled by
        ``T_event / T_noise`` (energy per second).
    noise_duration_s, event_duration_s : float
    """

    snr_db: np.ndarray
    reliable: np.ndarray
    threshold_db: float
    noise_scaled: bool
    noise_duration_s: float
    event_duration_s: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "snr_db": nan_to_none(self.snr_db),
            "reliable": [bool(v) for v in self.reliable],
            "threshold_db": self.threshold_db,
            "noise_scaled": self.noise_scaled,
            "noise_duration_s": self.noise_duration_s,
            "event_duration_s": self.event_duration_s,
        }


def snr_from_energies(event_energy: np.ndarray, noise_energy: np.ndarray, *,
                      event_duration_s: float, noise_duration_s: float,
                      bandwidth_hz: np.ndarray | None = None,
                      threshold_db: float = DEFAULT_SNR_MIN_DB) -> BandSNR:
    """SNR from band energies of the event and of a noise stretch (any lengths).

    ``bandwidth_hz`` (band widths ``f2 − f1``, Hz) marks the bands a noise stretch of ``T_n``
    seconds cannot estimate (``B·T_n <`` :data:`NOISE_MIN_BT`): their SNR is unknown (NaN) and
    they are unreliable. A noise stretch that is
    exactly zero (a noiseless simulation) gives an infinite SNR in every band.
    """
    if not noise_duration_s > 0 or not event_duration_s > 0:
        raise AnalysisError("event and noise durations must be positive")
    scale = event_duration_s / noise_duration_s
    en = np.asarray(noise_energy, dtype=float) * scale
    ee = np.asarray(event_energy, dtype=float)
    if not np.any(en > 0):
        snr = np.full(ee.shape, np.inf)
    else:
        with np.errstate(divide="ignore"):
            snr = 10.0 * np.log10(np.maximum(ee, 1e-300) / np.maximum(en, 1e-300))
        if bandwidth_hz is not None:
            unresolved = np.asarray(bandwidth_hz) * noise_duration_s < NOISE_MIN_BT
            snr = np.where(unresolved, np.nan, snr)
    return BandSNR(snr_db=snr, reliable=snr >= threshold_db, threshold_db=threshold_db,
                   noise_scaled=bool(noise_duration_s < event_duration_s * (1 - 1e-9)),
                   noise_duration_s=float(noise_duration_s),
                   event_duration_s=float(event_duration_s))


def band_snr(event: BandLevels, noise: BandLevels, *,
             threshold_db: float = DEFAULT_SNR_MIN_DB) -> BandSNR:
    """Per-band SNR of an event against a noise estimate (same bands and method)."""
    if event.bands != noise.bands:
        raise AnalysisError("event and noise levels have different bands")
    return snr_from_energies(event.energy_m2_s3, noise.energy_m2_s3,
                             event_duration_s=event.duration_s,
                             noise_duration_s=noise.duration_s,
                             bandwidth_hz=event.bands.bandwidth_hz,
                             threshold_db=threshold_db)


@dataclass(frozen=True)
class Repeatability:
    """Deviation of each drop from the section median.

    Attributes
    ----------
    drop_ids : tuple of str
    deviation_db : ndarray
        Mean ``|L_drop − median|`` over the judged bands, dB, per drop.
    flagged : tuple of str
        Ids whose deviation exceeds ``threshold_db``.
    threshold_db, fmin_hz, fmax_hz : float
    """

    drop_ids: tuple[str, ...]
    deviation_db: np.ndarray
    flagged: tuple[str, ...]
    threshold_db: float
    fmin_hz: float
    fmax_hz: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "deviation_db": dict(zip(self.drop_ids, nan_to_none(self.deviation_db), strict=True)),
            "flagged": list(self.flagged),
            "threshold_db": self.threshold_db,
            "band_range_hz": [self.fmin_hz, self.fmax_hz],
            "metric": "mean absolute deviation from the per-band median",
        }


def repeatability(
    per_drop_db: np.ndarray,
    *,
    bands: Bands,
    drop_ids: Sequence[str],
    threshold_db: float = DEFAULT_REPEATABILITY_DB,
    fmin_hz: float = REPEATABILITY_FMIN_HZ,
    fmax_hz: float = REPEATABILITY_FMAX_HZ,
) -> Repeatability:
    """Flag drops whose levels deviate from the section median (default 3 dB, 10–200 Hz).

    Parameters
    ----------
    per_drop_db : array_like, shape (n_drops, n_bands)
        Band levels of each drop, dB.
    bands : Bands
    drop_ids : sequence of str
    threshold_db, fmin_hz, fmax_hz : float

    Returns
    -------
    Repeatability
    """
    L = np.atleast_2d(np.asarray(per_drop_db, dtype=float))
    if L.shape[0] != len(drop_ids):
        raise AnalysisError(f"{len(drop_ids)} ids for {L.shape[0]} drops")
    sel = bands.select(fmin_hz, fmax_hz)
    if not sel.any() or L.shape[0] < 2:
        dev = np.full(L.shape[0], np.nan)
    else:
        med = np.median(L[:, sel], axis=0)
        dev = np.mean(np.abs(L[:, sel] - med), axis=1)
    flagged = tuple(i for i, d in zip(drop_ids, dev, strict=True) if np.isfinite(d)
                    and d > threshold_db)
    return Repeatability(drop_ids=tuple(drop_ids), deviation_db=dev, flagged=flagged,
                         threshold_db=threshold_db, fmin_hz=fmin_hz, fmax_hz=fmax_hz)
