"""What a calibration compares: band levels, flight time and first-peak ratio of one section.

The same numbers are taken from a measured section (:func:`measured_targets`, from a
:class:`~dropkit.dsp._results.SectionAnalysis`) and from a simulated drop
(:func:`simulated_targets`, from the simulator's recording run through the same DSP, window and
bands), so measured and predicted values are alike by construction.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dropkit.dsp._averaging import mean_level_db, standard_error_db
from dropkit.dsp._event import DropEvent
from dropkit.dsp._impacts import Impacts
from dropkit.dsp._results import SectionAnalysis
from dropkit.dsp.iec61260 import Bands
from dropkit.errors import AnalysisError

#: positions whose levels the objective compares (the accelerometer positions of a drop test)
LEVEL_POSITIONS = ("rail", "sleeper", "ballast")
#: shrinkage of the drops' position correlation towards the identity (:func:`drop_correlation`)
NOISE_CORRELATION_SHRINK = 0.05


@dataclass(frozen=True)
class PositionTarget:
    """Measured levels of one position in the fitted bands.

    Attributes
    ----------
    level_db : ndarray
        Mean band level per fitted band, dB re 1e-6 m/s².
    se_db : ndarray
        Drop-to-drop standard error of the mean, dB.
    per_drop_db : ndarray, shape (n_drops, n_bands)
        Levels of each drop (leave-one-drop-out).
    """

    level_db: np.ndarray
    se_db: np.ndarray
    per_drop_db: np.ndarray


@dataclass(frozen=True)
class SectionTargets:
    """Measured targets of one section.

    Attributes
    ----------
    section : str
    bands : Bands
        The fitted bands (reliable at every position used and inside the band range).
    positions : mapping position → PositionTarget
    flight_s : float or None
        Mean time between the onsets of the first two impacts, s (None: no drop bounced).
    per_drop_flight_s : tuple of float or None
    log_peak_ratio : float or None
        Mean of ln(first sleeper peak / first rail peak) over the drops.
    per_drop_log_peak_ratio : tuple of float or None
    drop_ids : tuple of str
    noise_correlation : ndarray or None
        Correlation of the drop-to-drop scatter between the positions (in ``positions``
        order) within one band (:func:`drop_correlation`); None: independent.
    height_scatter_db2 : ndarray or None
        Covariance of one drop's levels (level order, dB²) over the rig's drop-height
        tolerance, simulated (:mod:`dropkit.studies._noise`); None: not included.
    """

    section: str
    bands: Bands
    positions: Mapping[str, PositionTarget]
    flight_s: float | None
    per_drop_flight_s: tuple[float | None, ...]
    log_peak_ratio: float | None
    per_drop_log_peak_ratio: tuple[float | None, ...]
    drop_ids: tuple[str, ...]
    noise_correlation: np.ndarray | None = None
    height_scatter_db2: np.ndarray | None = None

    @property
    def n_drops(self) -> int:
        return len(self.drop_ids)

    @property
    def height_noise_db2(self) -> np.ndarray | None:
        """The height scatter of the mean of the drops: ``height_scatter_db2 / n``, dB²."""
        return None if self.height_scatter_db2 is None else self.height_scatter_db2 / self.n_drops

    def without_drop(self, i: int) -> SectionTargets:
        """The targets with drop ``i`` left out (leave-one-drop-out check)."""
        keep = [j for j in range(self.n_drops) if j != i]
        pos = {}
        for p, t in self.positions.items():
            sub = t.per_drop_db[keep]
            pos[p] = PositionTarget(level_db=_mean_db(sub), se_db=_se_db(sub), per_drop_db=sub)
        flights = tuple(self.per_drop_flight_s[j] for j in keep)
        ratios = tuple(self.per_drop_log_peak_ratio[j] for j in keep)
        return SectionTargets(
            section=self.section, bands=self.bands, positions=pos, flight_s=_mean_opt(flights),
            per_drop_flight_s=flights, log_peak_ratio=_mean_opt(ratios),
            per_drop_log_peak_ratio=ratios, drop_ids=tuple(self.drop_ids[j] for j in keep),
            noise_correlation=self.noise_correlation, height_scatter_db2=self.height_scatter_db2,
        )


@dataclass(frozen=True)
class SimulatedTargets:
    """The same quantities from one simulated drop (levels on the section's fitted bands)."""

    level_db: Mapping[str, np.ndarray]
    flight_s: float | None
    log_peak_ratio: float | None
    info: Mapping[str, Any] = field(default_factory=dict)


def _mean_db(per_drop: np.ndarray) -> np.ndarray:
    """Energy mean of per-drop levels, dB (the analysis' default averaging)."""
    return mean_level_db(per_drop, mode="energy")


def _se_db(per_drop: np.ndarray) -> np.ndarray:
    """Standard error of the mean level in dB: s / √n of the per-drop levels (n ≥ 2)."""
    return standard_error_db(per_drop, mode="arithmetic")


def _mean_opt(values: Sequence[float | None],
              weights: Sequence[float] | None = None) -> float | None:
    """Weighted mean (default equal) of the values that are not None, None if none is."""
    have = [i for i, x in enumerate(values) if x is not None]
    if not have:
        return None
    w = None if weights is None else [weights[i] for i in have]
    return float(np.average([values[i] for i in have], weights=w))


def flight_time_s(impacts: Impacts) -> float | None:
    """Time between the onsets of the first two impacts, s (None with fewer than two)."""
    on = impacts.onsets_s
    return float(on[1] - on[0]) if len(on) >= 2 else None


def log_peak_ratio(impacts: Impacts) -> float | None:
    """ln(|first sleeper peak| / |first rail peak|) of the first impact (None if absent)."""
    if not impacts.impacts:
        return None
    peaks = impacts.impacts[0].peaks
    if "rail" not in peaks or "sleeper" not in peaks:
        return None
    r, s = peaks["rail"].abs_peak_m_s2, peaks["sleeper"].abs_peak_m_s2
    return math.log(s / r) if r > 0 and s > 0 else None


def band_selection(bands: Bands, *, fmin_hz: float, fmax_hz: float) -> np.ndarray:
    """Mask of the bands whose nominal centre lies in [fmin_hz, fmax_hz]."""
    if not fmax_hz >= fmin_hz > 0:
        raise AnalysisError(f"bands_hz {fmin_hz:g}:{fmax_hz:g}: need 0 < low <= high")
    nominal = np.asarray(bands.nominal_hz, dtype=float)
    return (nominal >= fmin_hz * 0.999) & (nominal <= fmax_hz * 1.001)


def measured_targets(sa: SectionAnalysis, *, fmin_hz: float, fmax_hz: float,
                     positions: Sequence[str] = LEVEL_POSITIONS) -> SectionTargets:
    """Targets of a measured section: reliable bands in [fmin_hz, fmax_hz] of each position.

    Raises
    ------
    AnalysisError
        Fewer than two drops, or no reliable band in the range at any position.
    """
    if sa.n_drops < 2:
        raise AnalysisError(f"section {sa.section!r}: {sa.n_drops} drop; a calibration needs "
                            "at least 2 (the drop-to-drop standard error weights the fit)")
    in_range = band_selection(sa.bands, fmin_hz=fmin_hz, fmax_hz=fmax_hz)
    pos: dict[str, PositionTarget] = {}
    masks: dict[str, np.ndarray] = {}
    for p in positions:
        pa = sa.positions.get(p)
        if pa is None:
            continue
        keep = in_range & pa.reliable
        per = pa.levels.per_drop_db[:, keep]
        if not keep.any() or not np.all(np.isfinite(per)):
            continue
        pos[p] = PositionTarget(level_db=_mean_db(per), se_db=_se_db(per), per_drop_db=per)
        masks[p] = keep
    if not pos:
        raise AnalysisError(f"section {sa.section!r}: no reliable band between {fmin_hz:g} and "
                            f"{fmax_hz:g} Hz at {', '.join(positions)}")
    flights = tuple(flight_time_s(r.impacts) for r in sa.recordings)
    ratios = tuple(log_peak_ratio(r.impacts) for r in sa.recordings)
    return SectionTargets(
        section=sa.section, bands=sa.bands, positions=pos, flight_s=_mean_opt(flights),
        per_drop_flight_s=flights, log_peak_ratio=_mean_opt(ratios),
        per_drop_log_peak_ratio=ratios, drop_ids=sa.drop_ids,
        noise_correlation=drop_correlation({p: t.per_drop_db for p, t in pos.items()}, masks),
    )


def drop_correlation(per_drop: Mapping[str, np.ndarray], masks: Mapping[str, np.ndarray]
                     ) -> np.ndarray | None:
    """Correlation between positions of the drop-to-drop scatter of a band level.

    The mean over the bands every position has of each band's sample correlation over the
    drops (each band's correlation matrix is positive semi-definite, so is the mean), shrunk by
    :data:`NOISE_CORRELATION_SHRINK` towards the identity to keep it positive definite (dropkit
    choice). A drop's band levels at every position share its contact force, so their scatter
    is correlated (0.7–0.95 on synthetic drops whose height scatters by ±1 mm). None with one
    position, fewer than 3 drops or fewer than 3 common bands.

    ``per_drop``: position → drops × its bands (dB); ``masks``: position → which of the
    section's bands those are.
    """
    pos = list(per_drop)
    n = next(iter(per_drop.values())).shape[0] if pos else 0
    if len(pos) < 2 or n < 3:
        return None
    common = np.logical_and.reduce([np.asarray(masks[p], dtype=bool) for p in pos])
    if common.sum() < 3:
        return None
    z = []
    for p in pos:
        cols = (np.cumsum(masks[p]) - 1)[common]
        e = per_drop[p][:, cols] - per_drop[p][:, cols].mean(axis=0)
        norm = np.sqrt(np.sum(e * e, axis=0))
        z.append(e / np.where(norm > 0, norm, np.inf))
    stack = np.stack(z)
    c = np.einsum("aki,bki->ab", stack, stack) / common.sum()
    np.fill_diagonal(c, 1.0)
    return (1.0 - NOISE_CORRELATION_SHRINK) * c + NOISE_CORRELATION_SHRINK * np.eye(len(pos))


def position_masks(sa: SectionAnalysis, targets: SectionTargets, *, fmin_hz: float,
                   fmax_hz: float) -> dict[str, np.ndarray]:
    """Band mask (over ``sa.bands``) of each target position, as :func:`measured_targets` chose."""
    in_range = band_selection(sa.bands, fmin_hz=fmin_hz, fmax_hz=fmax_hz)
    return {p: in_range & sa.positions[p].reliable for p in targets.positions}


def simulated_targets(event: DropEvent, masks: Mapping[str, np.ndarray],
                      info: Mapping[str, Any] | None = None) -> SimulatedTargets:
    """Levels (on each position's fitted bands: ``masks`` over the event's bands), flight time
    and peak ratio of a simulated drop."""
    levels = {}
    for p, m in masks.items():
        if p not in event.levels:
            raise AnalysisError(f"the simulated drop has no {p!r} channel")
        levels[p] = np.asarray(event.levels[p].level_db, dtype=float)[m]
    return SimulatedTargets(level_db=levels, flight_s=flight_time_s(event.impacts),
                            log_peak_ratio=log_peak_ratio(event.impacts),
                            info=dict(info or {}))


def mean_of_drops(drops: Sequence[SimulatedTargets],
                  weights: Sequence[float] | None = None) -> SimulatedTargets:
    """Energy mean of the levels, arithmetic mean of flight times and ln ratios of drops, each
    drop with its weight (default equal; a drop without a flight time or ratio leaves the
    others' weights to carry it)."""
    levels = {p: mean_level_db(np.vstack([d.level_db[p] for d in drops]), mode="energy",
                               weights=weights) for p in drops[0].level_db}
    return SimulatedTargets(
        level_db=levels, flight_s=_mean_opt([d.flight_s for d in drops], weights),
        log_peak_ratio=_mean_opt([d.log_peak_ratio for d in drops], weights),
        info={"first_bounce_mm": _mean_opt([d.info.get("first_bounce_mm") for d in drops],
                                           weights)})
