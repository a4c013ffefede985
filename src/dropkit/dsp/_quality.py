"""Quality checks: per-band signal-to-noise ratio with a confidence bound, and drop repeatability.

- Noise spectrum (:func:`noise_spectrum`): the band energies of every noise stretch — the whole
  pre-trigger of each drop and, where the record has one, its quiet tail after the event window —
  pooled per band with its :data:`NOISE_POOL_BANDS` neighbours on each side (the noise spectrum of
  an accelerometer chain is smooth on a one-third-octave scale: its density is estimated as the
  pooled energy over the pooled bandwidth–time, then times the band's width). A band of width
  ``B`` over ``T`` seconds holds ``B·T`` independent complex DFT bins, each a χ² with 2 degrees
  of freedom for Gaussian noise; removing the stretch's mean takes the fraction ``1 − g``
  (:func:`mean_removal_gain`) out of the bands near ``1/T``. The pooled estimate is therefore
  divided by ``Σ B_j·T_s·g_j`` (unbiased for noise white across the pool) and has
  ``ν = 2·Σ B_j·T_s·g_j`` effective degrees of freedom (the χ² description of spectral
  estimates, e.g. Bendat & Piersol, *Random Data*, ch. 8). A tail enters a band only where an
  F-test does not find it louder than the pre-trigger (a tail that still rings is not noise;
  :data:`TAIL_TEST_ALPHA`).
- SNR per band (:func:`snr_bound`): ``SNR = 10·lg(E_event / (P_noise·T_event))``, and its lower
  confidence bound: the noise power's one-sided upper bound ``P_up = P_noise·ν / χ²_{1−c}(ν)``
  (``c`` = :data:`DEFAULT_NOISE_CONFIDENCE`) against the signal's lower bound (the event energy
  minus the upper bound of the noise the event window holds itself). A band is reliable when the
  *bound* is at least :data:`~dropkit.dsp._settings.DEFAULT_SNR_MIN_DB` (10 dB): a short noise
  stretch widens the bound
  instead of deciding by itself. Each unreliable band carries a reason
  (:data:`REASON_SNR_LOW`: no noise record of any length would make the bound pass;
  :data:`REASON_NOISE_SHORT`: the SNR estimate would pass with a longer noise record) and, for
  the latter, the pre-trigger per drop that makes the bound pass at the current estimate
  (:func:`required_pretrigger_s`).
- Repeatability: a drop whose levels deviate from the section's per-band median by more than
  :data:`~dropkit.dsp._settings.DEFAULT_REPEATABILITY_DB` (3 dB) — as the mean absolute deviation
  over the 10–200 Hz bands
  — is flagged; it stays in the average unless excluded by id.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import optimize, special, stats

from dropkit.dsp._averaging import nan_to_none
from dropkit.dsp._levels import BandLevels
from dropkit.dsp._settings import DEFAULT_REPEATABILITY_DB, DEFAULT_SNR_MIN_DB
from dropkit.dsp.iec61260 import Bands
from dropkit.errors import AnalysisError

#: one-sided confidence of the noise power's upper bound (dropkit choice: the usual 95 %; a
#: band passes when its SNR is ≥ 10 dB with 95 % confidence)
DEFAULT_NOISE_CONFIDENCE: float = 0.95
#: neighbouring bands pooled on each side of a band for its noise estimate (dropkit choice:
#: ±2/3 octave; for pink noise, constant power per band, the pooled estimate is 0.1 dB low, for
#: white noise exact, while ν grows 5×)
NOISE_POOL_BANDS: int = 2
#: shortest quiet tail after the event window that is used as noise, s (dropkit choice: 50 ms,
#: shorter adds less than one degree of freedom in the bands below 10 Hz)
MIN_TAIL_S: float = 0.05
#: significance of the test that a tail is louder than the pre-trigger (then it is not noise),
#: dropkit choice: 0.1 % — a quiet tail is wrongly refused in 1 band in 1000, a ringing tail
#: 3 dB over the noise is refused from ν ≈ 60 (one-third-octave bands from 50 Hz in 0.3 s)
TAIL_TEST_ALPHA: float = 0.001
#: reasons of an unreliable band
REASON_SNR_LOW = "snr_below_threshold"
REASON_NOISE_SHORT = "noise_estimate_too_short"
REASON_CLIPPED = "clipped"
#: the band range repeatability is judged over, Hz (dropkit choice; the threshold is
#: :data:`dropkit.dsp._settings.DEFAULT_REPEATABILITY_DB`)
REPEATABILITY_FMIN_HZ: float = 10.0
REPEATABILITY_FMAX_HZ: float = 200.0


def chi2_upper_factor(dof: np.ndarray, confidence: float = DEFAULT_NOISE_CONFIDENCE
                      ) -> np.ndarray:
    """``ν / χ²_{1−c}(ν)``: the one-sided upper confidence bound of a power estimated with
    ``ν`` degrees of freedom (estimate ≈ power·χ²_ν/ν), relative to the estimate."""
    nu = np.asarray(dof, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = nu / stats.chi2.ppf(1.0 - confidence, nu)
    return np.where(nu > 0, f, np.inf)


def mean_removal_gain(lower_hz: np.ndarray, upper_hz: np.ndarray, duration_s: float
                      ) -> np.ndarray:
    """Expected fraction of a band's noise energy left in a stretch of ``T`` seconds after its
    mean is removed, for noise that is white across the band.

    Removing the mean projects out the DC component: the expected periodogram becomes
    ``S(f)·T·(1 − sinc²(π f T))``; over ``[f1, f2]``, with
    ``∫ sin²x/x² dx = Si(2x) − sin²x/x``, the gain is
    ``1 − [Si(2x) − sin²x/x]_{x1}^{x2} / (π T (f2 − f1))``, ``x = π f T``.
    """
    lo = np.asarray(lower_hz, dtype=float)
    hi = np.asarray(upper_hz, dtype=float)

    def prim(f: np.ndarray) -> np.ndarray:
        x = np.pi * f * duration_s
        return special.sici(2.0 * x)[0] - np.sin(x) ** 2 / x

    return np.clip(1.0 - (prim(hi) - prim(lo)) / (np.pi * duration_s * (hi - lo)), 0.0, 1.0)


@dataclass(frozen=True)
class NoiseSpectrum:
    """Band noise power pooled over noise stretches and neighbouring bands (module docstring).

    Attributes
    ----------
    bands : Bands
    power_m2_s4 : ndarray
        Noise energy per second in each band, (m/s²)².
    dof : ndarray
        Effective degrees of freedom of each band's estimate.
    upper_m2_s4 : ndarray
        One-sided upper confidence bound of ``power_m2_s4`` at ``confidence``, (m/s²)².
    pretrigger_s : float
        Summed length of the pre-trigger stretches, s.
    tail_dof : ndarray
        Degrees of freedom the quiet tails add per band (0 where a tail is not quiet).
    tail_s : float
        Summed length of the tails used in at least one band, s.
    n_stretches : int
        Number of pre-trigger stretches (drops).
    confidence : float
        One-sided confidence of ``upper_m2_s4``.
    pool_bands : int
        Neighbouring bands pooled on each side.

    Examples
    --------
    One 0.5 s stretch of white noise, 1e-4 (m/s²)²/Hz: the 10 Hz band, pooled with the 12.5
    and 16 Hz bands (8.9 Hz together), has ``ν = 2·ΣB·T ≈ 8.9`` degrees of freedom, so its
    95 % upper bound is ``ν/χ²_0.05(ν) = 2.7`` times the estimate:

    >>> from dropkit.dsp import NoiseSpectrum, noise_spectrum, third_octave_bands
    >>> bands = third_octave_bands(10, 100)
    >>> ns = noise_spectrum([bands.bandwidth_hz * 1e-4 * 0.5], [0.5], bands=bands)
    >>> isinstance(ns, NoiseSpectrum), ns.n_stretches, ns.pretrigger_s
    (True, 1, 0.5)
    >>> round(float(ns.dof[0]), 1), round(float(ns.upper_m2_s4[0] / ns.power_m2_s4[0]), 2)
    (8.9, 2.73)
    """

    bands: Bands
    power_m2_s4: np.ndarray
    dof: np.ndarray
    upper_m2_s4: np.ndarray
    pretrigger_s: float
    tail_dof: np.ndarray
    tail_s: float
    n_stretches: int
    confidence: float
    pool_bands: int

    def pretrigger_dof(self, duration_s: float) -> np.ndarray:
        """Degrees of freedom ``n`` pre-trigger stretches of ``duration_s`` each would give."""
        return self.n_stretches * 2.0 * _pooled_bt(self.bands, duration_s, self.pool_bands)


def _pool(values: np.ndarray, m: int) -> np.ndarray:
    """Sum of ``values`` over each band and its ``m`` neighbours on each side (truncated at the
    ends of the band set)."""
    c = np.concatenate([[0.0], np.cumsum(values)])
    k = np.arange(values.size)
    return c[np.minimum(k + m + 1, values.size)] - c[np.maximum(k - m, 0)]


def _pooled_bt(bands: Bands, duration_s: float, m: int) -> np.ndarray:
    """Pooled ``Σ_j B_j·T·g_j(T)`` (Hz·s): the expected pooled energy per unit noise density of
    one mean-removed stretch, and half its degrees of freedom."""
    g = mean_removal_gain(bands.lower_hz, bands.upper_hz, duration_s)
    return _pool(bands.bandwidth_hz * duration_s * g, m)


def noise_spectrum(
    pre_energy: Sequence[np.ndarray], pre_duration_s: Sequence[float], *, bands: Bands,
    tail_energy: Sequence[np.ndarray] = (), tail_duration_s: Sequence[float] = (),
    confidence: float = DEFAULT_NOISE_CONFIDENCE, pool_bands: int = NOISE_POOL_BANDS,
) -> NoiseSpectrum:
    """Pooled band noise power with its degrees of freedom and upper bound (module docstring).

    Each mean-removed stretch of ``T`` seconds contributes its band energies and
    ``B·T·g(T)`` (:func:`mean_removal_gain`) per band to the pool: the density estimate is
    unbiased for noise white across the pooled bands, with ``ν = 2·Σ B·T·g`` degrees of freedom.

    Parameters
    ----------
    pre_energy : sequence of ndarray
        Band energies of each mean-removed pre-trigger stretch (one per drop), (m/s²)²·s.
    pre_duration_s : sequence of float
        Their lengths, s.
    bands : Bands
    tail_energy, tail_duration_s : sequences, optional
        The same for the quiet tails after the event windows.
    confidence : float
        One-sided confidence of the upper bound.
    pool_bands : int
        Neighbouring bands pooled on each side.

    Returns
    -------
    NoiseSpectrum
        Noise power per band, (m/s²)², its degrees of freedom and upper bound.

    Examples
    --------
    White noise of density 1e-4 (m/s²)²/Hz over 0.5 s: the estimate is ``B·1e-4`` (m/s²)² per
    band, to within the mean removal near ``1/T``:

    >>> from dropkit.dsp import noise_spectrum, third_octave_bands
    >>> bands = third_octave_bands(10, 100)
    >>> white = bands.bandwidth_hz * 1e-4
    >>> ns = noise_spectrum([white * 0.5], [0.5], bands=bands)
    >>> (ns.power_m2_s4 / white).round(2)
    array([1., 1., 1., 1., 1., 1., 1., 1., 1., 1., 1.])
    """
    if not pre_energy or not all(t > 0 for t in pre_duration_s):
        raise AnalysisError("the noise estimate needs pre-trigger stretches of positive length")

    def pooled(energy: Sequence[np.ndarray], durations: Sequence[float]
               ) -> tuple[np.ndarray, np.ndarray]:
        num = _pool(np.sum(energy, axis=0), pool_bands)
        den = np.sum([_pooled_bt(bands, t, pool_bands) for t in durations], axis=0)
        return num, den

    num, den = pooled(pre_energy, pre_duration_s)
    with np.errstate(divide="ignore", invalid="ignore"):
        dens = np.where(den > 0, num / den, 0.0)
    tail_den = np.zeros_like(den)
    if len(tail_energy):
        num_t, den_t = pooled(tail_energy, tail_duration_s)
        # F-test of the two density estimates (each ≈ χ²/ν): the tail is noise where its
        # density/pre-trigger density ratio stays below the F(ν_t, ν_p) quantile
        with np.errstate(divide="ignore", invalid="ignore"):
            f_max = np.where(den > 0, stats.f.ppf(1.0 - TAIL_TEST_ALPHA, 2.0 * den_t,
                                                   2.0 * den), np.inf)
            quiet = (den_t > 0) & ~(num_t * den > f_max * num * den_t)
        tail_den = np.where(quiet, den_t, 0.0)
        num = num + np.where(quiet, num_t, 0.0)
        den = den + tail_den
        with np.errstate(divide="ignore", invalid="ignore"):
            dens = np.where(den > 0, num / den, 0.0)
    dof = 2.0 * den
    power = dens * bands.bandwidth_hz
    with np.errstate(invalid="ignore"):
        upper = power * chi2_upper_factor(dof, confidence)
    upper[np.isnan(upper)] = np.inf  # 0·inf: (almost) no degrees of freedom, nothing bounds it
    return NoiseSpectrum(bands=bands, power_m2_s4=power, dof=dof, upper_m2_s4=upper,
                         pretrigger_s=float(np.sum(pre_duration_s)), tail_dof=2.0 * tail_den,
                         tail_s=float(np.sum(tail_duration_s)) if np.any(tail_den > 0) else 0.0,
                         n_stretches=len(pre_energy), confidence=confidence,
                         pool_bands=pool_bands)


def required_pretrigger_s(noise: NoiseSpectrum, band: int, margin_db: float) -> float:
    """Pre-trigger noise per drop (s) whose bound factor ``ν/χ²_{1−c}(ν)`` in ``band``, with the
    tails' degrees of freedom, is at most ``margin_db``; ``inf`` when ``margin_db ≤ 0`` (no
    finite noise record bounds the noise that tightly)."""
    if not margin_db > 0:
        return float("inf")
    target = np.log(10.0 ** (margin_db / 10.0))

    def f(t: float) -> float:
        nu = noise.pretrigger_dof(t)[band] + noise.tail_dof[band]
        return float(np.log(chi2_upper_factor(np.array(nu), noise.confidence)) - target)

    lo = noise.pretrigger_s / noise.n_stretches
    if f(lo) <= 0:
        return lo
    hi = 2.0 * lo
    while f(hi) > 0:
        lo, hi = hi, 4.0 * hi
        if hi > 1e7:
            return float("inf")
    return float(optimize.brentq(f, lo, hi, rtol=1e-4))


@dataclass(frozen=True)
class BandSNR:
    """Signal-to-noise ratio per band, its lower confidence bound and the reliability decision.

    Attributes
    ----------
    snr_db : ndarray
        ``10·lg(E_event / (P_noise·T_event))`` per band, dB (``inf`` for a noiseless record).
    snr_low_db : ndarray
        Lower confidence bound of the SNR: the signal's lower bound over the noise power's upper
        bound (:func:`snr_bound`), dB.
    reliable : ndarray of bool
        ``snr_low_db >= threshold_db``.
    reasons : tuple of (str or None)
        Why a band is unreliable, None if it is reliable: :data:`REASON_NOISE_SHORT` when a
        longer pre-trigger would make the bound pass at the current estimate,
        :data:`REASON_SNR_LOW` when none would (the SNR itself is too low).
    required_pre_trigger_s : ndarray
        For :data:`REASON_NOISE_SHORT` bands, the pre-trigger (per drop, guard included) that
        makes the bound pass at the current SNR estimate, s; NaN elsewhere.
    noise_dof : ndarray
        Degrees of freedom of the noise estimate per band.
    threshold_db, confidence : float
    noise_scaled : bool
        The noise stretches were shorter than the event window (energy per second compared).
    noise_duration_s, event_duration_s : float
        Noise time per drop (pre-trigger + tail, where quiet) and event window length, s.

    Examples
    --------
    The noise and event of :func:`band_snr`'s example (band energies of 5e-5 and 1e-2
    (m/s²)²·s per Hz of bandwidth over 0.5 s and 1 s), 20 dB apart:

    >>> from dropkit.dsp import BandLevels, BandSNR, band_snr, third_octave_bands
    >>> bands = third_octave_bands(10, 100)
    >>> snr = band_snr(BandLevels(bands, bands.bandwidth_hz * 1e-2, duration_s=1.0, method="fft"),
    ...                BandLevels(bands, bands.bandwidth_hz * 5e-5, duration_s=0.5, method="fft"))
    >>> isinstance(snr, BandSNR), snr.noise_duration_s, snr.event_duration_s
    (True, 0.5, 1.0)
    >>> snr.to_dict()["reliable"][:3], snr.to_dict()["reliability_reason"][:3]
    ([True, True, True], [None, None, None])
    """

    snr_db: np.ndarray
    snr_low_db: np.ndarray
    reliable: np.ndarray
    reasons: tuple[str | None, ...]
    required_pre_trigger_s: np.ndarray
    noise_dof: np.ndarray
    threshold_db: float
    confidence: float
    noise_scaled: bool
    noise_duration_s: float
    event_duration_s: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "snr_db": nan_to_none(self.snr_db),
            "snr_low_db": nan_to_none(self.snr_low_db),
            "reliable": [bool(v) for v in self.reliable],
            "reliability_reason": list(self.reasons),
            "required_pre_trigger_s": nan_to_none(self.required_pre_trigger_s),
            "noise_dof": nan_to_none(self.noise_dof),
            "threshold_db": self.threshold_db,
            "noise_confidence": self.confidence,
            "noise_scaled": self.noise_scaled,
            "noise_duration_s": self.noise_duration_s,
            "event_duration_s": self.event_duration_s,
        }


def snr_bound(event_energy: np.ndarray, noise: NoiseSpectrum, *, event_duration_s: float,
              threshold_db: float = DEFAULT_SNR_MIN_DB, guard_s: float = 0.0,
              n_events: int = 1) -> BandSNR:
    """SNR, its lower bound and the reliability decision of an event against a noise estimate.

    The bound compares the signal's lower bound with the noise's upper bound: the event window
    holds noise too, ``N_ev ≤ P_up·T_event·χ²_c(ν_ev)/ν_ev`` with ``ν_ev = 2·B·T_event·n_events``
    (it matters only where ``B·T_event`` is small: a band of 0.23 Hz in a 1 s window), so
    ``SNR_low = 10·lg((E_event − N_ev,up) / (P_up·T_event))``.

    Parameters
    ----------
    event_energy : ndarray
        Band energies of the event window (mean over drops for a section), (m/s²)²·s.
    noise : NoiseSpectrum
    event_duration_s : float
        Event window length, s.
    threshold_db : float
        Reliable when the SNR lower bound reaches it, dB.
    guard_s : float
        Gap between the noise stretch and the onset, s (added to the required pre-trigger).
    n_events : int
        Number of event windows averaged in ``event_energy``.

    Returns
    -------
    BandSNR
        SNR, its lower bound, the reliability and its reasons per band.

    Examples
    --------
    An event with 100 times the noise power of a 0.5 s white-noise stretch (1e-4 (m/s²)²/Hz)
    in a 1 s window: SNR 20 dB, and the bound passes 10 dB in every band:

    >>> from dropkit.dsp import noise_spectrum, snr_bound, third_octave_bands
    >>> bands = third_octave_bands(10, 100)
    >>> white = bands.bandwidth_hz * 1e-4
    >>> ns = noise_spectrum([white * 0.5], [0.5], bands=bands)
    >>> snr = snr_bound(100 * white * 1.0, ns, event_duration_s=1.0)
    >>> snr.snr_db.round(1), bool(snr.reliable.all())
    (array([20., 20., 20., 20., 20., 20., 20., 20., 20., 20., 20.]), True)
    """
    if not event_duration_s > 0:
        raise AnalysisError("the event duration must be positive")
    ee = np.asarray(event_energy, dtype=float)
    nu_ev = 2.0 * noise.bands.bandwidth_hz * event_duration_s * n_events
    q_ev = stats.chi2.ppf(noise.confidence, nu_ev) / nu_ev
    ratio_needed = 10.0 ** (threshold_db / 10.0) + q_ev  # E_event / (P_up·T) at the threshold
    if not np.any(noise.power_m2_s4 > 0):  # a noiseless (simulated) record
        snr = np.full(ee.shape, np.inf)
        low = snr.copy()
    else:
        with np.errstate(divide="ignore"):
            t_p = np.maximum(noise.power_m2_s4 * event_duration_s, 1e-300)
            t_up = np.maximum(noise.upper_m2_s4 * event_duration_s, 1e-300)
            snr = 10.0 * np.log10(np.maximum(ee, 1e-300) / t_p)
            sig_low = ee - q_ev * t_up  # the signal's lower bound
            low = np.where(sig_low > 0, 10.0 * np.log10(np.maximum(sig_low, 1e-300) / t_up),
                           -np.inf)
    reliable = low >= threshold_db
    reasons: list[str | None] = []
    req = np.full(ee.shape, np.nan)
    margin_db = snr - 10.0 * np.log10(ratio_needed)  # what the bound factor may cost, dB
    for k in range(ee.size):
        if reliable[k]:
            reasons.append(None)
        elif not margin_db[k] > 0:
            reasons.append(REASON_SNR_LOW)
        else:
            reasons.append(REASON_NOISE_SHORT)
            req[k] = required_pretrigger_s(noise, k, float(margin_db[k])) + guard_s
    t_noise = (noise.pretrigger_s + noise.tail_s) / noise.n_stretches
    return BandSNR(snr_db=snr, snr_low_db=low, reliable=reliable, reasons=tuple(reasons),
                   required_pre_trigger_s=req, noise_dof=noise.dof, threshold_db=threshold_db,
                   confidence=noise.confidence,
                   noise_scaled=bool(t_noise < event_duration_s * (1 - 1e-9)),
                   noise_duration_s=float(t_noise), event_duration_s=float(event_duration_s))


def band_snr(event: BandLevels, noise: BandLevels | Sequence[BandLevels], *,
             tail: Sequence[BandLevels] = (), threshold_db: float = DEFAULT_SNR_MIN_DB,
             confidence: float = DEFAULT_NOISE_CONFIDENCE, guard_s: float = 0.0) -> BandSNR:
    """Per-band SNR and reliability of an event against pre-trigger noise (and quiet tails),
    all with the same bands and method (module docstring).

    Parameters
    ----------
    event : BandLevels
        Band levels of the event window.
    noise : BandLevels or sequence of BandLevels
        Band levels of the mean-removed pre-trigger stretch of each drop
        (:func:`~dropkit.dsp.noise_window`).
    tail : sequence of BandLevels
        Quiet tails after the event windows (used where an F-test finds them no louder).
    threshold_db : float
        Reliable when the SNR lower bound reaches it, dB (default 10 dB).
    confidence : float
        One-sided confidence of the noise power's upper bound.
    guard_s : float
        Gap between the noise stretch and the onset, s (added to the required pre-trigger).

    Returns
    -------
    BandSNR
        See :func:`snr_bound`.

    Examples
    --------
    White noise of density 1e-4 (m/s²)²/Hz over a 0.5 s pre-trigger, and an event with 100
    times its energy per second in every 10–100 Hz band (1 s window): SNR 20 dB; the lower
    bound is lower where few degrees of freedom back the noise estimate (the low bands):

    >>> from dropkit.dsp import BandLevels, third_octave_bands
    >>> bands = third_octave_bands(10, 100)
    >>> white = bands.bandwidth_hz * 1e-4  # noise power per band, (m/s²)²
    >>> noise = BandLevels(bands, white * 0.5, duration_s=0.5, method="fft")
    >>> event = BandLevels(bands, 100 * white * 1.0, duration_s=1.0, method="fft")
    >>> from dropkit.dsp import band_snr
    >>> snr = band_snr(event, noise)
    >>> snr.snr_db.round(1)
    array([20., 20., 20., 20., 20., 20., 20., 20., 20., 20., 20.])
    >>> snr.snr_low_db[[0, -1]].round(1), snr.noise_scaled
    (array([15.3, 18.4]), True)

    At a 17 dB threshold the two lowest bands fail for want of noise record, not of signal:
    1.03 s and 0.67 s of pre-trigger would make them pass:

    >>> strict = band_snr(event, noise, threshold_db=17.0)
    >>> strict.reasons[:3], strict.required_pre_trigger_s[:2].round(2)
    (('noise_estimate_too_short', 'noise_estimate_too_short', None), array([1.03, 0.67]))
    """
    pre = [noise] if isinstance(noise, BandLevels) else list(noise)
    for lv in (*pre, *tail):
        if lv.bands != event.bands:
            raise AnalysisError("event and noise levels have different bands")
    ns = noise_spectrum([lv.energy_m2_s3 for lv in pre], [lv.duration_s for lv in pre],
                        bands=event.bands,
                        tail_energy=[lv.energy_m2_s3 for lv in tail],
                        tail_duration_s=[lv.duration_s for lv in tail], confidence=confidence)
    return snr_bound(event.energy_m2_s3, ns, event_duration_s=event.duration_s,
                     threshold_db=threshold_db, guard_s=guard_s)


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
        Flagging threshold, dB, and the nominal band range judged, Hz.

    Examples
    --------
    >>> import numpy as np
    >>> from dropkit.dsp import Repeatability, repeatability, third_octave_bands
    >>> bands = third_octave_bands(10, 100)
    >>> rep = repeatability(np.full((2, len(bands)), 100.0), bands=bands, drop_ids=["a", "b"])
    >>> isinstance(rep, Repeatability), rep.flagged, rep.deviation_db
    (True, (), array([0., 0.]))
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
        Recording id of each row.
    threshold_db, fmin_hz, fmax_hz : float
        Flagging threshold, dB, and the nominal band range judged, Hz.

    Returns
    -------
    Repeatability
        Mean absolute deviation from the per-band median per drop, dB, and the flagged ids.

    Examples
    --------
    Three drops, the third 7 dB above the others in every 10–100 Hz band: it deviates 7 dB
    from the median, more than 3 dB, and is flagged:

    >>> import numpy as np
    >>> from dropkit.dsp import repeatability, third_octave_bands
    >>> bands = third_octave_bands(10, 100)
    >>> levels = np.full((3, len(bands)), 100.0)
    >>> levels[2] += 7.0
    >>> rep = repeatability(levels, bands=bands, drop_ids=["s-01", "s-02", "s-03"])
    >>> rep.deviation_db, rep.flagged
    (array([0., 0., 7.]), ('s-03',))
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
