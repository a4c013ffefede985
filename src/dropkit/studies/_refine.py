"""The section emulators refined along the posterior's principal directions.

Why (dropkit choice, measured on synthetic campaigns of the model's own class): the simulated
ensemble of drop heights ripples with the parameters (the interference of the bounces), so a
finite-difference slope at a step of 0.05 in ln θ follows the ripple, and a quadratic without
cross terms cannot follow a curved ridge (a mat and the subgrade under it act in series): along
one such ridge the axis-wise emulator rose by ~1700 in χ² where the simulator rose by 7, and the
truth lay 16 claimed standard deviations from the posterior median.

Method: a response surface (Box & Wilson 1951, JRSS B 13; Myers, Montgomery & Anderson-Cook,
"Response Surface Methodology", 4th ed., 2016, ch. 2 and 7). Each section's targets are fitted by
weighted least squares to

    s(x) ≈ s₀ + J d + ½ Σ_k h_k (u_kᵀ d)²,      d = x − x̂,

on every simulation near the optimum x̂, the u_k the eigenvectors of the current posterior
covariance of the keys the section depends on; new simulations at ±2 and ±4 standard deviations
along each u_k (an axial design in the principal axes) make the fit see the posterior's real
extent. The weights are a Gaussian kernel in the Mahalanobis distance of that covariance
(:data:`WEIGHT_SD` standard deviations), so simulations far outside the posterior do not bend
the fit. Later rounds (at most :data:`ROUNDS` in all) simulate at :data:`DRAW_PROBES` draws
per key of a short emcee run on the refined emulators and refit, until the largest ratio of a
key's posterior standard deviation to the previous round's lies within [1/:data:`GROWTH`,
:data:`GROWTH`] (after one such round at least): a ridge the first covariance was too narrow
for is then simulated where the posterior has moved to.

The weighted residual variance of the fit per band (the simulator's roughness about its smooth
trend, pooled over the positions of a band: the ripple is the contact force's, common to every
position) is noise the drop-to-drop error does not contain: it is added to the drop noise, the
"code uncertainty" of Kennedy & O'Hagan (2001, JRSS B 63, §2.2) in its simplest form, and the
section's discrepancy is re-estimated on the emulator's residuals with that noise.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from dropkit.studies._adequacy import BandLayout, noise_of, section_discrepancy, whitening_of
from dropkit.studies._fit import FitParameter, target_vector
from dropkit.studies._posterior import LogPosterior, SectionEmulator, sample
from dropkit.studies._targets import SectionTargets, SimulatedTargets
from dropkit.studies.discrepancy import Discrepancy

#: most refinement rounds
ROUNDS = 3
#: rounds stop when the largest ratio of a key's posterior sd to the last round's is within
#: [1/GROWTH, GROWTH]
GROWTH = 1.5
#: probes along each principal direction in the first round, in its standard deviations
FIRST_PROBES_SD = (-4.0, -2.0, 2.0, 4.0)
#: later rounds: simulations at this many posterior draws per key a section depends on
DRAW_PROBES = 2
#: kernel width of the regression weights, in standard deviations (Mahalanobis)
WEIGHT_SD = 4.0
#: smallest standard deviation a probe step and the weights' kernel use, in ln θ: below it
#: differences of simulations follow the ripple (the fit's finite-difference step is 2× this)
MIN_SD_LOG = 0.025
#: emcee steps (and burn-in) of the short run that sizes the next round
ROUND_STEPS, ROUND_BURN = 1500, 500

Points = list[tuple[np.ndarray, SimulatedTargets]]


@dataclass(frozen=True)
class RefinedSection:
    """A section's refined emulator and what goes with it.

    Attributes
    ----------
    emulator, noise_only : SectionEmulator
        Weighted by the discrepancy plus noise, and by the noise alone (drop noise and the
        simulator's roughness).
    targets : SectionTargets
        The section's targets with ``se_db`` the drop noise and roughness together, dB.
    discrepancy : Discrepancy
        Re-estimated on the emulator's residuals at the optimum.
    roughness_band_db : ndarray
        The simulator's roughness (rms about the response surface) per band of the layout, dB.
    """

    emulator: SectionEmulator
    noise_only: SectionEmulator
    targets: SectionTargets
    discrepancy: Discrepancy
    roughness_band_db: np.ndarray


def most_probes(*keys_per_section: int) -> int:
    """Most simulations the refinement makes, given the keys each section depends on."""
    return (len(FIRST_PROBES_SD) + (ROUNDS - 1) * DRAW_PROBES) * sum(keys_per_section)


def principal_axes(cov: np.ndarray, dep: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """Standard deviations and n × k directions (zero outside ``dep``) of the covariance of
    the keys ``dep`` plus :data:`MIN_SD_LOG` ² on its diagonal."""
    sub = cov[np.ix_(dep, dep)]
    w, v = np.linalg.eigh(0.5 * (sub + sub.T) + MIN_SD_LOG ** 2 * np.eye(len(dep)))
    basis = np.zeros((cov.shape[0], len(dep)))
    basis[list(dep)] = v
    return np.sqrt(np.clip(w, 1e-12, None)), basis


def probe_points(centre: np.ndarray, sd: np.ndarray, basis: np.ndarray, at_sd: Sequence[float],
                 lo: np.ndarray, hi: np.ndarray) -> list[np.ndarray]:
    """Points ``centre + t·sd_k·u_k`` for each direction and ``t`` in ``at_sd``, shortened to
    stay inside the bounds (a probe shorter than 1e-4 in ln θ is dropped)."""
    out = []
    for k in range(basis.shape[1]):
        for t in at_sd:
            step = t * sd[k] * basis[:, k]
            with np.errstate(divide="ignore", invalid="ignore"):
                room = np.where(step > 0, (hi - centre) / step,
                                np.where(step < 0, (lo - centre) / step, np.inf))
            scale = min(1.0, 0.999 * float(np.min(room)))
            if scale * np.linalg.norm(step) > 1e-4:
                out.append(centre + scale * step)
    return out


def fit_surface(name: str, targets: SectionTargets, points: Points, dep: Sequence[int],
                basis: np.ndarray, cov: np.ndarray) -> tuple[SectionEmulator, np.ndarray]:
    """Weighted least squares of the module docstring's surface → (emulator without weighting,
    residual variance per target, dB² or s²).

    The residual variance is ``Σ w e² / Σ w (1 − h)`` (h the weighted fit's leverages), the
    unbiased estimate for a noise of one variance at every point.
    """
    centre = np.asarray(points[0][0], dtype=float)
    d = np.vstack([x for x, _ in points]) - centre
    f = np.vstack([target_vector(s, targets) for _, s in points])
    prec = np.linalg.pinv(cov[np.ix_(dep, dep)] + MIN_SD_LOG ** 2 * np.eye(len(dep)),
                          hermitian=True)
    q = np.einsum("ij,jk,ik->i", d[:, dep], prec, d[:, dep])
    w = np.exp(-0.5 * q / WEIGHT_SD ** 2)
    u = d @ basis
    phi = np.column_stack([np.ones(len(points)), d[:, dep], 0.5 * u * u])
    sw = np.sqrt(w)[:, None]
    coef, *_ = np.linalg.lstsq(sw * phi, sw * f, rcond=None)
    k = len(dep)
    slope = np.zeros((f.shape[1], centre.size))
    slope[:, list(dep)] = coef[1:1 + k].T
    resid = f - phi @ coef
    a = sw * phi
    lev = np.einsum("ij,ji->i", a, np.linalg.pinv(a))
    dof = max(float(np.sum(w * (1.0 - lev))), 1.0)
    var = np.sum(w[:, None] * resid ** 2, axis=0) / dof
    emu = SectionEmulator(name, targets, centre, coef[0], slope, coef[1 + k:].T, None,
                          basis=basis)
    return emu, var


def _with_roughness(targets: SectionTargets, layout: BandLayout, var: np.ndarray
                    ) -> tuple[SectionTargets, np.ndarray]:
    """``targets`` with the roughness (pooled per band over its positions) added to se²."""
    per_band = np.zeros(layout.freq_hz.size)
    count = np.zeros(layout.freq_hz.size)
    start = 0
    for p, t in targets.positions.items():
        cols = layout.columns[p]
        np.add.at(per_band, cols, var[start:start + t.level_db.size])
        np.add.at(count, cols, 1.0)
        start += t.level_db.size
    per_band = per_band / np.maximum(count, 1.0)
    pos = {p: replace(t, se_db=np.sqrt(np.nan_to_num(t.se_db) ** 2 + per_band[layout.columns[p]]))
           for p, t in targets.positions.items()}
    return replace(targets, positions=pos), np.sqrt(per_band)


def refine_section(name: str, targets: SectionTargets, layout: BandLayout, points: Points,
                   dep: Sequence[int], cov: np.ndarray) -> RefinedSection:
    """One section's refined emulator (module docstring) on ``points`` (the first the
    optimum), curvature along the principal axes of ``cov``."""
    _, basis = principal_axes(cov, dep)
    emu, var = fit_surface(name, targets, points, dep, basis, cov)
    noisy, rough = _with_roughness(targets, layout, var)
    levels = layout.split(emu.value, targets)
    disc = section_discrepancy(layout, noisy, levels)
    white = whitening_of(disc, layout, noisy)
    return RefinedSection(replace(emu, targets=noisy, whitening=white),
                          replace(emu, targets=noisy,
                                  whitening=np.linalg.cholesky(noise_of(layout, noisy))),
                          noisy, disc, rough)


def refine(sections: Sequence[tuple[str, SectionTargets, BandLayout, Points, Sequence[int],
                                    Callable[[list[np.ndarray]], list[SimulatedTargets]]]],
           parameters: Sequence[FitParameter], centre: np.ndarray, cov: np.ndarray, *,
           seed: int = 0) -> tuple[list[RefinedSection], int, list[float]]:
    """Refine every section's emulator in rounds (module docstring).

    ``sections``: per section its name, targets, layout, the simulations so far (the optimum
    first), the indices of the keys it depends on and a function simulating it at ln θ points.
    Returns the refined sections, the simulations made and each round's largest sd growth.
    """
    lo = np.array([p.log_bounds[0] for p in parameters])
    hi = np.array([p.log_bounds[1] for p in parameters])
    rng = np.random.default_rng(seed)
    pts = [list(s[3]) for s in sections]
    n_sims, growth = 0, []
    refined: list[RefinedSection] = []
    draws = np.empty((0, centre.size))
    for r in range(ROUNDS):
        for i, (_, _, _, _, dep, simulate) in enumerate(sections):
            if r == 0:
                sd, basis = principal_axes(cov, dep)
                xs = probe_points(centre, sd, basis, FIRST_PROBES_SD, lo, hi)
            else:
                xs = list(draws[rng.choice(draws.shape[0], DRAW_PROBES * len(dep),
                                           replace=False)])
            if xs:
                pts[i] += list(zip(xs, simulate(xs), strict=True))
                n_sims += len(xs)
        refined = [refine_section(name, t, lay, pts[i], dep, cov)
                   for i, (name, t, lay, _, dep, _) in enumerate(sections)]
        logp = LogPosterior(tuple(s.emulator for s in refined), tuple(parameters))
        draws, _, _ = sample(logp, centre, seed=seed + r, steps=ROUND_STEPS, burn=ROUND_BURN)
        new = np.atleast_2d(np.cov(draws, rowvar=False))
        g = float(np.max(np.sqrt(np.diag(new) / np.maximum(np.diag(cov), 1e-18))))
        growth.append(g)
        cov = new
        if r > 0 and 1 / GROWTH <= g <= GROWTH:
            break
    return refined, n_sims, growth
