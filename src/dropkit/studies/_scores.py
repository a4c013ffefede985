"""How well a predicted ensemble holds a measured spectrum: a test that can fail.

The share of bands inside the predicted 90 % band counts correlated bands as independent: one
track realisation (or one model error) moves a whole range of neighbouring bands, and the
positions, together, so the count behaves like a binomial of a few *effective* bands, not of
all of them. Its spread between equally good predictions is ``sqrt(p (1 − p) / n_eff)``, with
``n_eff`` the participation ratio of the ensemble's band correlation (Bretherton et al. 1999,
:func:`dropkit.studies.discrepancy.effective_bands`), not ``sqrt(p (1 − p) / n)``.

The score that replaces it is the **energy score** of the measured vector against the ensemble
(Gneiting & Raftery 2007, "Strictly proper scoring rules, prediction, and estimation", JASA 102,
eq. (22) with β = 1; lower is better, dB), a proper score of the whole multivariate prediction,
and its **rank test** (Gneiting et al. 2008, "Assessing probabilistic forecasts of multivariate
quantities", TEST 17, §3; the energy-score pre-rank of Thorarinsdottir, Scheuerer & Heinz 2016,
SIAM/ASA JUQ 4): in the pool of the m members and the measurement, each vector is scored
against the other m; when the measurement is a draw of the predicted distribution the pool is
exchangeable, so the measurement's rank is uniform and
``p = #{v : S(v) ≥ S(y)} / (m + 1)`` is an exact p-value, whatever the band correlation.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: the nominal coverage of the [p5, p95] band
NOMINAL_COVERAGE = 0.90
#: level of the rank test: a p-value at or below it says the prediction does not hold the
#: measurement (the size is then ⌊0.05 (m + 1)⌋/(m + 1) ≤ 0.05 for m members, 0.05 exactly when
#: m + 1 is a multiple of 20)
TEST_LEVEL = 0.05
#: members the rank test needs to refuse at all: its smallest p-value is 1/(m + 1)
MIN_TEST_MEMBERS = round(1.0 / TEST_LEVEL) - 1


def pool_energy_scores(ensemble: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """Energy score of every vector of the pool (the m members, then the measurement) against
    the m others, dB: ``S(a) = mean_b ‖x_b − x_a‖ − ½ mean_{b,c} ‖x_b − x_c‖`` over the
    others (Gneiting & Raftery 2007, eq. (22), β = 1; the ensemble estimator of their §4.3).

    Examples
    --------
    >>> import numpy as np
    >>> from dropkit.studies._scores import pool_energy_scores
    >>> ens = np.array([[0.0], [2.0]])            # two members, one band, dB
    >>> pool_energy_scores(ens, np.array([1.0])).round(3).tolist()  # y midway: the best
    [1.25, 1.25, 0.5]
    """
    from scipy.spatial.distance import pdist, squareform

    pool = np.vstack([np.asarray(ensemble, dtype=float), np.asarray(measured, dtype=float)])
    d = squareform(pdist(pool))
    m = pool.shape[0] - 1
    row = d.sum(1)
    return row / m - 0.5 * (d.sum() - 2.0 * row) / m ** 2


def band_score(ensemble: np.ndarray, measured: np.ndarray) -> dict[str, Any]:
    """Score a measured spectrum against an ensemble of predicted ones (module docstring).

    Parameters
    ----------
    ensemble : ndarray
        Predicted values, samples × bands (e.g. IL, dB); the bands compared only.
    measured : ndarray
        The measured values on those bands, dB.

    Returns
    -------
    dict
        ``n_bands``; ``n_inside`` and ``share``: bands inside the ensemble's [p5, p95];
        ``effective_bands`` (participation ratio of the ensemble's band correlation) and
        ``share_se`` (binomial standard error of the share over the effective bands, at the
        nominal 0.9); ``energy_score_db``; ``p_value`` of the rank test; ``consistent``
        (``p_value > 0.05``; None with fewer than :data:`MIN_TEST_MEMBERS` members, whose
        smallest p-value 1/(m + 1) is above the level: the test could not refuse).

    Examples
    --------
    Ten perfectly correlated bands are one effective band: the share is 0 or 1, and its error
    is that of one Bernoulli trial.

    >>> import numpy as np
    >>> from dropkit.studies._scores import band_score
    >>> z = np.random.default_rng(1).standard_normal((400, 1))
    >>> ens = np.repeat(z, 10, axis=1)                       # dB
    >>> s = band_score(ens + 1e-6 * np.arange(10), np.full(10, 0.1))
    >>> s["share"], round(s["effective_bands"], 2), round(s["share_se"], 2)
    (1.0, 1.0, 0.3)
    >>> band_score(ens, np.full(10, 5.0))["consistent"]      # 5 sd out: refused
    False
    >>> band_score(ens[:10], np.full(10, 5.0))["consistent"] is None  # p ≥ 1/11: no test
    True
    """
    from dropkit.studies.discrepancy import effective_bands

    x = np.asarray(ensemble, dtype=float)
    y = np.asarray(measured, dtype=float)
    lo, hi = np.percentile(x, [5.0, 95.0], axis=0)
    inside = (lo <= y) & (y <= hi)
    k = int(y.size)
    cov = np.cov(x, rowvar=False).reshape(k, k)
    sd = np.sqrt(np.diag(cov))
    n_eff = float(effective_bands(cov[np.ix_(sd > 0, sd > 0)])) if np.any(sd > 0) else 0.0
    scores = pool_energy_scores(x, y)
    p = float(np.mean(scores >= scores[-1]))
    p_nom = NOMINAL_COVERAGE
    return {"n_bands": k, "n_inside": int(inside.sum()),
            "share": float(inside.mean()) if k else None,
            "effective_bands": n_eff,
            "share_se": math.sqrt(p_nom * (1 - p_nom) / n_eff) if n_eff > 0 else None,
            "energy_score_db": float(scores[-1]), "p_value": p,
            "consistent": p > TEST_LEVEL if x.shape[0] >= MIN_TEST_MEMBERS else None,
            "inside": [bool(v) for v in inside]}
