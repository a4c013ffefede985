"""Averaging band levels over the drops of a section: mean, spread and a 95 % interval.

Two means (selectable):

- ``"energy"`` (default): ``L = 10·lg(mean_i 10^(L_i/10))`` — the level of the mean energy, what an
  energy-based standard averages (ISO 1996-2 style).
- ``"arithmetic"``: ``L = mean_i L_i`` — the mean of the readings in dB (Chinese practice).

Spread: the sample standard deviation of the per-drop levels in dB (``ddof = 1``).

Interval of the mean (t-based, stated in every result as :data:`INTERVAL_METHOD`):

- arithmetic: ``L ± t_{n−1, 0.975}·s_L/√n`` — exact for normally scattered dB levels;
- energy: delta method on the log of the mean energy, ``se_L = (10/ln 10)·s_E/(√n·Ē)``, with
  ``n − 1`` degrees of freedom.

The standard error and degrees of freedom are kept so :mod:`dropkit.dsp._il` can
combine two sections (Welch–Satterthwaite).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.special import stdtrit

from dropkit.dsp._settings import DEFAULT_CONFIDENCE
from dropkit.dsp.iec61260 import Bands
from dropkit.errors import AnalysisError
from dropkit.options import Averaging, choices

#: the means over drops (:data:`dropkit.options.Averaging`)
AVERAGING_MODES: tuple[str, ...] = choices(Averaging)
INTERVAL_METHOD = (
    "t-based: Student t on the per-drop dB levels (arithmetic mean) or on the log of the mean "
    "energy by the delta method (energy mean); sections combined by Welch-Satterthwaite"
)

_DB = 10.0 / np.log(10.0)


def nan_to_none(values: np.ndarray) -> list[float | None]:
    """JSON-safe list: NaN/inf → ``None``."""
    return [float(v) if np.isfinite(v) else None for v in np.asarray(values, dtype=float)]


@dataclass(frozen=True)
class AveragedLevels:
    """Per-band mean level of several drops with spread and interval.

    Attributes
    ----------
    bands : Bands
    mode : str
        ``"energy"`` or ``"arithmetic"``.
    level_db : ndarray
        Mean level per band, dB (energy levels L_E re 1e-6 m/s² when averaging L_E).
    spread_db : ndarray
        Sample standard deviation of the per-drop levels, dB (NaN for one drop).
    se_db : ndarray
        Standard error of ``level_db``, dB.
    dof : int
        Degrees of freedom of the interval (``n − 1``).
    low_db, high_db : ndarray
        ``confidence`` interval of the mean, dB (NaN for one drop).
    confidence : float
    per_drop_db : ndarray, shape (n_drops, n_bands)
        The levels averaged, dB.
    drop_ids : tuple of str
        Recording id of each row of ``per_drop_db``.

    Examples
    --------
    >>> from dropkit.dsp import AveragedLevels, average_levels, third_octave_bands
    >>> avg = average_levels([[100.0], [110.0]], bands=third_octave_bands(1000, 1000))
    >>> isinstance(avg, AveragedLevels), avg.n_drops, avg.dof, avg.drop_ids
    (True, 2, 1, ('0', '1'))
    >>> avg.spread_db.round(2)  # sample standard deviation, dB
    array([7.07])
    """

    bands: Bands
    mode: Averaging
    level_db: np.ndarray
    spread_db: np.ndarray
    se_db: np.ndarray
    dof: int
    low_db: np.ndarray
    high_db: np.ndarray
    confidence: float
    per_drop_db: np.ndarray
    drop_ids: tuple[str, ...]

    @property
    def n_drops(self) -> int:
        return int(self.per_drop_db.shape[0])

    def to_dict(self) -> dict[str, Any]:
        return {
            "mode": self.mode,
            "n_drops": self.n_drops,
            "drop_ids": list(self.drop_ids),
            "level_db": nan_to_none(self.level_db),
            "spread_db": nan_to_none(self.spread_db),
            "low_db": nan_to_none(self.low_db),
            "high_db": nan_to_none(self.high_db),
            "confidence": self.confidence,
            "interval_method": INTERVAL_METHOD,
            "per_drop_db": [nan_to_none(r) for r in self.per_drop_db],
        }


def mean_level_db(per_drop_db: np.ndarray, *, mode: Averaging,
                  weights: np.ndarray | None = None) -> np.ndarray:
    """Energy or arithmetic mean over axis 0 of levels in dB, each row with its weight
    (default equal)."""
    L = np.asarray(per_drop_db, dtype=np.float64)
    if mode == "energy":
        ref = L.max(axis=0)
        return ref + 10.0 * np.log10(np.average(10.0 ** ((L - ref) / 10.0), axis=0,
                                                weights=weights))
    if mode == "arithmetic":
        return np.average(L, axis=0, weights=weights)
    raise AnalysisError(f"unknown averaging mode {mode!r} (known: {', '.join(AVERAGING_MODES)})")


def standard_error_db(per_drop_db: np.ndarray, *, mode: Averaging) -> np.ndarray:
    """Standard error of :func:`mean_level_db`, dB (NaN for fewer than two drops)."""
    L = np.asarray(per_drop_db, dtype=np.float64)
    n = L.shape[0]
    if n < 2:
        return np.full(L.shape[1], np.nan)
    if mode == "arithmetic":
        return L.std(axis=0, ddof=1) / np.sqrt(n)
    ref = L.max(axis=0)
    e = 10.0 ** ((L - ref) / 10.0)
    return _DB * e.std(axis=0, ddof=1) / (np.sqrt(n) * e.mean(axis=0))


def average_levels(
    per_drop_db: np.ndarray | Sequence[Sequence[float]],
    *,
    bands: Bands,
    mode: Averaging = "energy",
    confidence: float = DEFAULT_CONFIDENCE,
    drop_ids: Sequence[str] = (),
) -> AveragedLevels:
    """Mean, spread and interval of per-drop band levels.

    Parameters
    ----------
    per_drop_db : array_like, shape (n_drops, n_bands)
        Band levels of each drop, dB.
    bands : Bands
    mode : {"energy", "arithmetic"}
    confidence : float
        Two-sided confidence of the interval (default 0.95).
    drop_ids : sequence of str
        Recording ids of the rows.

    Returns
    -------
    AveragedLevels
        Mean, spread and the t-based interval per band (:data:`INTERVAL_METHOD`).

    Examples
    --------
    Two drops at 100 and 110 dB: the energy mean ``10·lg((10^10 + 10^11)/2)`` is 107.4 dB,
    the arithmetic mean 105 dB:

    >>> from dropkit.dsp import average_levels, third_octave_bands
    >>> bands = third_octave_bands(1000, 1000)
    >>> average_levels([[100.0], [110.0]], bands=bands).level_db.round(2)
    array([107.4])
    >>> average_levels([[100.0], [110.0]], bands=bands, mode="arithmetic").level_db
    array([105.])
    """
    L = np.atleast_2d(np.array(per_drop_db, dtype=np.float64, copy=True))
    if L.shape[0] == 0:
        raise AnalysisError("no drops to average")
    if L.shape[1] != len(bands):
        raise AnalysisError(f"{L.shape[1]} levels per drop for {len(bands)} bands")
    if not 0 < confidence < 1:
        raise AnalysisError(f"confidence must be in (0, 1), got {confidence}")
    n = L.shape[0]
    mean = mean_level_db(L, mode=mode)
    se = standard_error_db(L, mode=mode)
    spread = L.std(axis=0, ddof=1) if n > 1 else np.full(L.shape[1], np.nan)
    dof = n - 1
    if n > 1:
        t = float(stdtrit(dof, 0.5 + confidence / 2.0))  # Student t quantile
        low, high = mean - t * se, mean + t * se
    else:
        low = high = np.full(L.shape[1], np.nan)
    ids = tuple(drop_ids) if drop_ids else tuple(str(i) for i in range(n))
    if len(ids) != n:
        raise AnalysisError(f"{len(ids)} drop ids for {n} drops")
    for arr in (mean, spread, se, low, high, L):
        arr.setflags(write=False)
    return AveragedLevels(bands=bands, mode=mode, level_db=mean, spread_db=spread, se_db=se,
                          dof=dof, low_db=low, high_db=high, confidence=confidence,
                          per_drop_db=L, drop_ids=ids)
