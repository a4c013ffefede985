"""Model adequacy and validation of a calibration: where the model class cannot follow the site.

- :class:`BandLayout` lays one section's fitted levels (each position its own reliable bands)
  out as the rows × bands table of :mod:`dropkit.studies.discrepancy`, and
  :func:`section_discrepancy` estimates the discrepancy of a section from it.
- :func:`predictive_check`: a posterior-predictive check (Gelman, Meng & Stern 1996, Statistica
  Sinica 6): with the levels whitened by the discrepancy's covariance, a replicated data set at
  a posterior draw θ_s has ``T(y_rep) ~ χ²_m``, so the posterior-predictive p-value is the mean
  over draws of ``P(χ²_m ≥ T(y, θ_s))``, in closed form per draw.
- :func:`discrepancy_bands`: the bands and positions where the estimated discrepancy's 95 %
  interval (Gaussian-process conditional at the posterior median) excludes 0.
- :func:`predictive_band`: the 90 % posterior-predictive band of one drop's band levels
  (simulation at posterior draws + the conditional discrepancy + one drop's scatter) and how
  it holds drops, fitted ones and held-out ones (``--holdout``) counted apart.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

from dropkit.dsp.iec61260 import Bands
from dropkit.errors import CalibrationOptionError
from dropkit.studies._noise import noise_covariance
from dropkit.studies._targets import SectionTargets
from dropkit.studies.discrepancy import Discrepancy, fit_discrepancy

#: smallest drop-to-drop standard error used (dB): identical synthetic drops would give 0
SE_FLOOR_DB = 0.01
#: p-value below which the model class with its discrepancy does not explain the data
PPC_ALPHA = 0.05
#: level of the predictive band of one drop
BAND_LEVEL = 0.90
#: posterior draws used by the checks
CHECK_DRAWS = 400


@dataclass(frozen=True)
class BandLayout:
    """One section's fitted bands: the union of the positions' band sets.

    Attributes
    ----------
    freq_hz, nominal_hz : ndarray
        Exact and nominal centres of the union of bands, Hz.
    columns : mapping position → int array
        Which columns each position's fitted levels fill (in its level order).
    """

    freq_hz: np.ndarray
    nominal_hz: np.ndarray
    columns: Mapping[str, np.ndarray]

    @classmethod
    def of(cls, bands: Bands, masks: Mapping[str, np.ndarray]) -> BandLayout:
        """From the section's bands and each position's band mask (``SimTask.masks``)."""
        union = np.zeros(len(bands), dtype=bool)
        for m in masks.values():
            union |= np.asarray(m, dtype=bool)
        where = np.cumsum(union) - 1
        cols = {p: where[np.asarray(m, dtype=bool)] for p, m in masks.items()}
        return cls(np.asarray(bands.centre_hz)[union], np.asarray(bands.nominal_hz)[union], cols)

    def table(self, values: Mapping[str, np.ndarray], positions: Sequence[str]) -> np.ndarray:
        """Rows (``positions``) × bands, NaN where a position has no level."""
        out = np.full((len(positions), self.freq_hz.size), np.nan)
        for r, p in enumerate(positions):
            out[r, self.columns[p]] = values[p]
        return out

    def split(self, flat: np.ndarray, targets: SectionTargets) -> dict[str, np.ndarray]:
        """The level part of a target vector, per position."""
        out, k = {}, 0
        for p, t in targets.positions.items():
            out[p] = flat[k:k + t.level_db.size]
            k += t.level_db.size
        return out


def se_table(layout: BandLayout, targets: SectionTargets) -> np.ndarray:
    """Drop-to-drop standard errors as a table, floored at :data:`SE_FLOOR_DB`."""
    return layout.table({p: np.maximum(np.nan_to_num(t.se_db), SE_FLOOR_DB)
                         for p, t in targets.positions.items()}, list(targets.positions))


def noise_of(layout: BandLayout, targets: SectionTargets) -> np.ndarray:
    """The noise covariance N over the section's levels, in level order, dB²: the drop noise
    (correlated between the positions of a band) and the height scatter of the mean."""
    return noise_covariance(se_table(layout, targets), targets.noise_correlation,
                            targets.height_noise_db2)


def section_discrepancy(layout: BandLayout, targets: SectionTargets,
                        simulated_levels: Mapping[str, np.ndarray]) -> Discrepancy:
    """The discrepancy of one section's residuals ``measured − simulated`` (rows = positions;
    no offsets: a constant offset is what the stiffnesses are fitted to)."""
    pos = list(targets.positions)
    resid = layout.table({p: targets.positions[p].level_db - simulated_levels[p] for p in pos},
                         pos)
    return fit_discrepancy(resid, se_table(layout, targets), layout.freq_hz,
                           noise_correlation=targets.noise_correlation,
                           noise_extra=targets.height_noise_db2)


def whitening_of(d: Discrepancy, layout: BandLayout, targets: SectionTargets) -> np.ndarray:
    """Cholesky factor of ``K + N`` over the section's levels, in level order (N the drop
    noise, correlated between the positions of a band: ``targets.noise_correlation``, and the
    height scatter: ``targets.height_noise_db2``)."""
    return d.whitening(layout.freq_hz, se_table(layout, targets), targets.noise_correlation,
                       targets.height_noise_db2)


def predictive_check(residuals_at_draws: np.ndarray) -> dict[str, Any]:
    """Posterior-predictive p-value of whitened residuals (draws × m; module docstring)."""
    t = np.sum(residuals_at_draws ** 2, axis=1)
    m = residuals_at_draws.shape[1]
    p = float(np.mean(stats.chi2.sf(t, m)))
    return {"statistic": "chi2 of the whitened residuals", "n_values": int(m),
            "chi2_median": float(np.median(t)), "p_value": p}


def discrepancy_bands(layout: BandLayout, targets: SectionTargets, d: Discrepancy,
                      simulated_levels: Mapping[str, np.ndarray]) -> dict[str, list[dict]]:
    """Per position, the bands whose discrepancy's 95 % interval excludes 0 (empty when no
    discrepancy was detected)."""
    pos = list(targets.positions)
    out: dict[str, list[dict]] = {p: [] for p in pos}
    if not d.significant:
        return out
    resid = layout.table({p: targets.positions[p].level_db - simulated_levels[p] for p in pos},
                         pos)
    pred = d.predict(layout.freq_hz, resid, se_table(layout, targets), layout.freq_hz,
                     targets.noise_correlation, targets.height_noise_db2)
    z = float(stats.norm.ppf(0.975))
    for r, p in enumerate(pos):
        for c in layout.columns[p]:
            mean, sd = float(pred.mean_db[r, c]), float(pred.sd_db[r, c])
            if abs(mean) > z * sd:
                out[p].append({"band_hz": float(layout.nominal_hz[c]),
                               "discrepancy_db": mean, "sd_db": sd})
    return out


def adequacy_verdict(p_value: float, d: Discrepancy) -> str:
    """``inadequate`` (p < :data:`PPC_ALPHA`), ``adequate with model-form error`` (a
    discrepancy detected) or ``adequate``."""
    if p_value < PPC_ALPHA:
        return "inadequate: the model class and its discrepancy do not explain the levels"
    if d.significant:
        return "adequate with model-form error"
    return "adequate"


def predictive_band(levels_at_draws: np.ndarray, targets: SectionTargets, layout: BandLayout,
                    d: Discrepancy, *, seed: int = 0, level: float = BAND_LEVEL
                    ) -> dict[str, np.ndarray]:
    """Lower and upper ends of the ``level`` predictive band of one drop's level per position.

    ``levels_at_draws`` (draws × levels) are the simulated levels at posterior draws θ_s; to
    each the discrepancy's Gaussian-process conditional mean given that draw's residuals,
    ``K Σ⁻¹ (y − s(θ_s))``, is added and a normal draw of its conditional variance
    ``K − K Σ⁻¹ K`` plus one drop's scatter (``se·√n`` and its height scatter; R&W
    eqs. 2.22–2.24 at the fitted bands).
    """
    se = se_table(layout, targets)
    k = d.covariance(layout.freq_hz, se.shape[0])
    obs = np.isfinite(se).ravel()
    k = k[np.ix_(obs, obs)]
    total = k + noise_of(layout, targets)
    gain = np.linalg.solve(total, k).T                 # K Σ⁻¹ (both symmetric)
    cond_var = np.clip(np.diag(k - gain @ k), 0.0, None)
    y = np.concatenate([t.level_db for t in targets.positions.values()])
    mean = levels_at_draws + (y - levels_at_draws) @ gain.T
    one = targets.n_drops * se.ravel()[obs] ** 2
    if targets.height_scatter_db2 is not None:
        one = one + np.diag(targets.height_scatter_db2)
    sd = np.sqrt(cond_var + one)
    draws = mean + sd * np.random.default_rng(seed).standard_normal(mean.shape)
    q = np.quantile(draws, [0.5 - level / 2, 0.5 + level / 2], axis=0)
    out, start = {}, 0
    for p, t in targets.positions.items():
        out[p] = q[:, start:start + t.level_db.size]
        start += t.level_db.size
    return out


def band_coverage(band: Mapping[str, np.ndarray], per_drop: Mapping[str, np.ndarray]
                  ) -> dict[str, Any]:
    """How many per-drop levels (drops × bands per position) lie inside a predictive band."""
    inside = total = 0
    per_pos = {}
    for p, b in band.items():
        lv = per_drop.get(p)
        if lv is None or lv.size == 0:
            continue
        ok = (lv >= b[0]) & (lv <= b[1])
        per_pos[p] = {"inside": int(ok.sum()), "n": int(ok.size)}
        inside += int(ok.sum())
        total += int(ok.size)
    share = inside / total if total else None
    se = math.sqrt(share * (1 - share) / total) if total else None
    return {"inside": inside, "n": total, "share": share, "binomial_se": se,
            "positions": per_pos}


def split_holdout(targets: SectionTargets, held: Sequence[str]
                  ) -> tuple[SectionTargets, dict[str, np.ndarray]]:
    """The targets without the ``held`` drops, and the held drops' levels per position.

    Raises
    ------
    CalibrationOptionError
        Fewer than 2 drops of the section would remain (setting ``holdout``).
    """
    idx = [i for i, rid in enumerate(targets.drop_ids) if rid in set(held)]
    if not idx:
        return targets, {}
    if targets.n_drops - len(idx) < 2:
        raise CalibrationOptionError("holdout", f": leaves {targets.n_drops - len(idx)} drop "
                                     f"of section {targets.section!r} to fit; a calibration "
                                     "needs at least 2 per section")
    held_levels = {p: t.per_drop_db[idx] for p, t in targets.positions.items()}
    fitted = targets
    for i in sorted(idx, reverse=True):
        fitted = fitted.without_drop(i)
    return fitted, held_levels
