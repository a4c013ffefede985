"""The noise of a measured mean of drops: the drop-to-drop scatter and the drop height's.

A section's fitted levels are the mean of n drops released from the nominal height ``H`` on a
manual rig, each from ``H + δ_i`` with δ_i unknown within the rig's tolerance ±a. Two terms:

- the drop-to-drop scatter the drops show (their standard error, correlated between the
  positions of a band: :func:`noise_covariance`);
- the **height scatter** (:func:`height_scatter_db2`): the levels' covariance over a height
  uniform in ``H ± a``, simulated at the fit's optimum, divided by n. A drop's height sets
  its impact velocity and the bounces' interference, so this term changes every band and
  position together (its first principal component carries > 90 % of its variance on
  synthetic drops). Three drops cannot estimate such a covariance (two degrees of freedom;
  three drops from nearly one height show almost none, while their mean may lie 1 mm from
  ``H``), and a noise model independent between bands then weights the fit as if the mean's
  height were known: on one synthetic campaign of the model's own class (three drops from
  25.75–25.90 mm), the truth's χ² over the 51 levels of the treated section was 68 843 under
  the drop-to-drop noise alone and 44 with this term added.

The simulated drops are the midpoints of ``n_heights`` equal cells of ``[H − a, H + a]`` (the
midpoint rule for the uniform distribution's variance, population normalisation). The
term is the "variable input" of Kennedy & O'Hagan (2001, JRSS B 63, §2.1): an input of the
experiment known only in distribution, integrated out here to first order (a Gaussian with
the simulated covariance) rather than fitted.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace

import numpy as np

from dropkit.errors import CalibrationError
from dropkit.studies._fit import Stage, StageResult, target_vector
from dropkit.studies._targets import SectionTargets, SimulatedTargets

#: simulated heights of the height scatter (dropkit choice: the ripple of a drop's levels with
#: its height has a period of about 0.5 mm, so 9 cells of ±1 mm resolve it)
HEIGHTS = 9


def noise_covariance(se_db: np.ndarray, noise_correlation: np.ndarray | None = None,
                     noise_extra: np.ndarray | None = None) -> np.ndarray:
    """Covariance of the noise over the values with a finite se (row-major), dB²:
    ``se_i se_j C_ab`` for values of one band on rows a, b, 0 between bands; C the rows ×
    rows ``noise_correlation`` (None: identity, independent values); plus ``noise_extra``
    (observed × observed, dB²: noise correlated between bands too) where given."""
    se = np.atleast_2d(np.asarray(se_db, dtype=np.float64))
    observed = np.isfinite(se).ravel()
    c = np.eye(se.shape[0]) if noise_correlation is None else np.asarray(noise_correlation)
    if c.shape != (se.shape[0],) * 2:
        raise CalibrationError(f"noise correlation {c.shape} does not match {se.shape[0]} rows")
    s = se.ravel()[observed]
    out = np.kron(c, np.eye(se.shape[1]))[np.ix_(observed, observed)] * np.outer(s, s)
    if noise_extra is None:
        return out
    extra = np.asarray(noise_extra, dtype=np.float64)
    if extra.shape != out.shape:
        raise CalibrationError(f"noise covariance {extra.shape} does not match {s.size} values")
    return out + extra


def scatter_heights_m(height_m: float, half_range_m: float, n: int = HEIGHTS) -> np.ndarray:
    """Midpoints of ``n`` equal cells of ``[height_m − half_range_m, height_m + half_range_m]``."""
    return height_m + half_range_m * (2.0 * np.arange(n) + 1.0 - n) / n


def height_scatter_db2(evaluate: Callable[[list[dict[str, float]]], Sequence[SimulatedTargets]],
                       overrides: Mapping[str, float], targets: SectionTargets, *,
                       height_m: float, half_range_m: float, n: int = HEIGHTS) -> np.ndarray:
    """Covariance of one drop's fitted levels (level order, dB²) over a drop height uniform in
    ``height_m ± half_range_m`` (module docstring); ``evaluate`` simulates single drops at
    the ``overrides`` with ``drop.height_m`` set."""
    sims = evaluate([{**overrides, "drop.height_m": float(h)}
                     for h in scatter_heights_m(height_m, half_range_m, n)])
    m = sum(t.level_db.size for t in targets.positions.values())
    levels = np.vstack([target_vector(s, targets)[:m] for s in sims])
    dev = levels - levels.mean(axis=0)
    return dev.T @ dev / len(sims)


def with_height_scatter(stage: Stage, result: StageResult,
                        evaluate: Callable[[list[dict[str, float]]], Sequence[SimulatedTargets]],
                        *, height_m: float, half_range_m: float,
                        on_evaluations: Callable[[int, float], None] | None = None) -> Stage:
    """``stage`` with its targets' height scatter simulated at the optimum of ``result``
    (``evaluate`` simulates one drop per override set)."""
    c = height_scatter_db2(evaluate, stage.to_overrides(result.values), stage.targets,
                           height_m=height_m, half_range_m=half_range_m)
    if on_evaluations is not None:
        on_evaluations(HEIGHTS, math.inf)
    return replace(stage, targets=replace(stage.targets, height_scatter_db2=c))
