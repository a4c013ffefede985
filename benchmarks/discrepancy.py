"""The discrepancy estimator on campaigns drawn from its own model (the numbers of
``docs/discrepancy.md``).

    python benchmarks/discrepancy.py [--draws 500]

Residual tables of 3 positions × 24 third-octave bands (16–3150 Hz), drop noise se uniform in
0.05–0.07 dB. For each case (σ_d dB, ℓ octaves, ρ; offsets estimated or not) it fits DRAWS tables
(:func:`dropkit.studies.discrepancy.fit_discrepancy`) and prints the median and 16–84 %
range of σ_d, ℓ, ρ, the coverage of the 95 % profile interval of σ_d with its binomial sd, the
share of draws where a discrepancy is detected and the largest reported σ_d. Then the linear
toy of the generalised least-squares covariance (lag-1 band correlation 0.8, positions 0.75).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from dropkit.dsp.iec61260 import exact_centre_hz
from dropkit.studies.discrepancy import effective_bands, fit_discrepancy, gls_covariance

FREQ_HZ = exact_centre_hz(np.arange(-18, 6))
N_POS = 3
CASES = ((2.0, 1.0, 0.7), (2.0, 1.0 / 3.0, 0.7), (1.0, 3.0, 0.3), (0.3, 1.0, 0.7),
         (0.0, 1.0, 0.0))


def _covariance(sigma_db: float, ell_oct: float, rho: float) -> np.ndarray:
    x = np.log2(FREQ_HZ)
    band = np.exp(-np.abs(x[:, None] - x[None, :]) / ell_oct)
    return sigma_db ** 2 * np.kron((1 - rho) * np.eye(N_POS) + rho, band)


def _case(sigma_db: float, ell_oct: float, rho: float, offsets: bool, draws: int) -> None:
    chol = np.linalg.cholesky(_covariance(sigma_db, ell_oct, rho) + 1e-12 * np.eye(72))
    rows = []
    for seed in range(draws):
        rng = np.random.default_rng(seed)
        se = rng.uniform(0.05, 0.07, (N_POS, FREQ_HZ.size))
        r = (chol @ rng.standard_normal(72)).reshape(se.shape) + se * rng.standard_normal(se.shape)
        d = fit_discrepancy(r, se, FREQ_HZ, offsets=offsets)
        rows.append((d.sigma_ml_db, d.correlation_octaves or math.nan,
                     d.position_correlation if d.position_correlation is not None else math.nan,
                     d.sigma_low_db <= sigma_db <= d.sigma_high_db, d.sigma_db > 0, d.sigma_db))
    a = np.array(rows, dtype=float)

    def q(col: np.ndarray) -> str:
        col = col[np.isfinite(col)]
        if not col.size:
            return "—"
        lo, med, hi = np.quantile(col, [0.16, 0.5, 0.84])
        return f"{med:.3g} ({lo:.3g}–{hi:.3g})"

    cover = a[:, 3].mean()
    print(f"| {sigma_db:g} | {ell_oct:.3g} | {rho:g} | {'yes' if offsets else 'no'} | "
          f"{q(a[:, 0])} | {q(a[:, 1])} | {q(a[:, 2])} | "
          f"{cover:.3f} ± {math.sqrt(cover * (1 - cover) / draws):.3f} | "
          f"{a[:, 4].mean():.3f} | {a[:, 5].max():.3g} |")


def _gls_toy(draws: int) -> None:
    rng = np.random.default_rng(11)
    x = np.log2(FREQ_HZ)
    ell = (1.0 / 3.0) / math.log(1.25)
    sigma = _covariance(1.0, ell, 0.75) + 0.06 ** 2 * np.eye(72)
    cols = [np.tanh(x - np.log2(40.0)), np.exp(-0.5 * (x - np.log2(100.0)) ** 2),
            (x - x.mean()) / 4.0]
    scale = np.array([[1.0, 0.8, 0.6], [1.0, 1.2, 0.7], [0.5, 1.0, 1.1]])
    j = np.concatenate([np.stack([scale[a, k] * cols[k] for k in range(3)], axis=1)
                        for a in range(N_POS)])
    e = rng.standard_normal((draws, 72)) @ np.linalg.cholesky(sigma).T
    cov_gls = gls_covariance(j, sigma)
    z_gls = (e @ (np.linalg.inv(sigma) @ j @ cov_gls)) / np.sqrt(np.diag(cov_gls))
    sd = np.sqrt(np.diag(sigma))
    jw = j / sd[:, None]
    cov_floor = np.linalg.inv(jw.T @ jw)
    est = (e / sd) @ (jw @ cov_floor)
    chi2 = np.sum(((e - est @ j.T) / sd) ** 2, axis=1)
    se_floor = np.sqrt(np.maximum(1.0, chi2 / 69)[:, None] * np.diag(cov_floor))
    print(f"\nGLS toy ({draws} draws), effective bands {effective_bands(sigma):.1f} of 72")
    print("  GLS 95 % coverage       ", np.round(np.mean(np.abs(z_gls) <= 1.96, axis=0), 3))
    print("  floor 95 % coverage     ", np.round(np.mean(np.abs(est) <= 1.96 * se_floor, 0), 3))
    print("  floor: true sd / claimed", np.round(est.std(axis=0) / np.sqrt(np.diag(cov_floor)), 2))
    print("  GLS sd / floor claimed  ", np.round(np.sqrt(np.diag(cov_gls) / np.diag(cov_floor)),
                                                 2))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=500)
    args = parser.parse_args()
    t0 = time.perf_counter()
    print("| σ_d dB | ℓ oct | ρ | offsets | σ̂_d (ML) | ℓ̂ | ρ̂ | 95 % coverage | detected | "
          "max reported σ_d |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for sigma, ell, rho in CASES:
        for offsets in (False, True):
            _case(sigma, ell, rho, offsets, args.draws)
    _gls_toy(20000)
    print(f"\n{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
