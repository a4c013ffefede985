"""Posterior-predictive study: the IL band a calibrated model predicts for a site
(``dropkit montecarlo --posterior p.toml``; the kind ``posterior``).

Sample ``i`` (seed sequence :func:`~dropkit.studies._variability.sample_seed`) takes one draw of
the calibration's joint posterior (a row of ``p.posterior.parquet``, uniformly at random:
the draws are equally weighted posterior samples) and maps it to both sections exactly as the
calibration maps its estimates (:mod:`dropkit.studies._calset`): the reference section is the
calibrated set with the drawn values (shear tied to the ballast), the treated section the same
with the drawn site factors applied to the stiffness each scales. Both are simulated and
analysed through the study DSP (:func:`dropkit.studies._tasks.simulate_pair`). The model
discrepancy of the calibration (Kennedy & O'Hagan 2001; :mod:`dropkit.studies.discrepancy`) is
then added to the band levels of the measured positions (:data:`DISCREPANCY_POSITIONS`): per
section, as the calibration estimates it, one Gaussian-process draw ``δ = L z`` over rows (the
section's positions, equicorrelation ρ) × bands (exponential kernel in log₂ f, length ℓ),
independent between the sections, so a sample's IL carries ``δ_reference − δ_treated``. The δ
is the discrepancy's *prior* (zero mean, σ_d, ℓ, ρ as fitted), extended
over every band of the study (dropkit choice: the prediction is for a drop or a design that
was not fitted, where the fitted residuals do not carry over). Each section's levels also
get an independent normal draw of the noise of a measured mean (:func:`noise_sd`): the
prediction is for the mean of as many drops as the calibration fitted per section, whose levels
scatter from drop to drop, about a simulator whose response is rough in its parameters.

``--set KEY=VALUE`` (the spec's ``overrides``) is a rig or design change applied to both
sections: it replaces the key's posterior draws when the key was calibrated (another mat); the
treated section's site factors still scale the stiffness they act on. The percentiles are
those of a Monte Carlo study (:func:`dropkit.studies.montecarlo.summarize`).
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dropkit.errors import StudyOptionError
from dropkit.studies.spec import SECTIONS, SimSettings, check_n_seed

#: the positions the discrepancy is added to: those a campaign measures and a calibration fits
#: (dropkit choice: the simulated-only channels, wheel and base force, have no measured
#: residual to estimate a discrepancy from)
DISCREPANCY_POSITIONS = ("rail", "sleeper", "ballast")


@dataclass(frozen=True)
class PosteriorSpec:
    """A posterior-predictive study.

    Attributes
    ----------
    n : int
        Number of samples (each one posterior draw, one drop per section).
    seed : int
        Root seed (sample ``i``: ``SeedSequence(seed, spawn_key=(i,))``).
    discrepancy : bool
        Add the calibration's model discrepancy to the band levels (when it has one).
    overrides : tuple of (key, value)
        ``--set`` changes of both sections (sorted).
    sim : SimSettings
        How each drop is simulated and analysed.

    Examples
    --------
    >>> from dropkit.studies._predictive import PosteriorSpec
    >>> spec = PosteriorSpec(n=64, overrides=(("drop.height_m", "0.05"),))
    >>> d = spec.to_dict()
    >>> d["kind"], d["n"], d["discrepancy"], d["overrides"]
    ('posterior', 64, True, {'drop.height_m': '0.05'})
    >>> PosteriorSpec(n=0)
    Traceback (most recent call last):
    ...
    dropkit.errors.StudyOptionError: n 0: need at least one sample
    """

    n: int
    seed: int = 0
    discrepancy: bool = True
    overrides: tuple[tuple[str, str], ...] = ()
    sim: SimSettings = field(default_factory=SimSettings)

    def __post_init__(self) -> None:
        check_n_seed(self.n, self.seed)
        object.__setattr__(self, "overrides", tuple(sorted(self.overrides)))

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["overrides"] = dict(self.overrides)
        d["kind"] = "posterior"
        return d


@dataclass(frozen=True)
class PredictiveBase:
    """What every sample of a predictive study shares (picklable; the ``params`` of the chunk).

    Attributes
    ----------
    params : TrackParams
        The calibrated reference set with the ``--set`` changes.
    keys : tuple of str
        The drawn calibration keys (those not replaced by a ``--set``).
    draws : ndarray
        Posterior draws of ``keys``, draws × keys, SI.
    discrepancy : dict or None
        Per section role (``reference``, ``treated``): ``sigma_db``, ``correlation_octaves``,
        ``position_correlation``; a role left out, or None: none added.
    posterior : dict
        :meth:`dropkit.studies._posterior_file.PosteriorSamples.to_dict` (set, campaign, file hash).
    """

    params: Any
    keys: tuple[str, ...]
    draws: np.ndarray
    discrepancy: dict[str, Any] | None
    posterior: dict[str, Any]

    def params_hash(self) -> str:
        """Hash of the base set, the posterior file and the discrepancy: the study id's."""
        doc = {"params": self.params.params_hash(), "keys": list(self.keys),
               "posterior": self.posterior["sha256"], "discrepancy": self.discrepancy}
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode("utf-8")).hexdigest()


def section_params(base: Any, values: Mapping[str, float]) -> dict[str, Any]:
    """Both sections' parameter sets at calibration values ``values`` (key → SI value or site
    factor) on the calibrated set ``base``: the mapping of
    :func:`dropkit.studies._calset.section_overrides` (each section's shear tied to its own
    ballast, the site factors applied to the treated section only)."""
    from dropkit.sim.params import with_overrides
    from dropkit.studies._calset import flat_values, section_overrides

    ref, treated = section_overrides({k: float(v) for k, v in values.items()},
                                     flat_values(base))
    return {SECTIONS[0]: with_overrides(base, ref), SECTIONS[1]: with_overrides(base, treated)}


def prepare(spec: PosteriorSpec, params_file: str | Path | None) -> PredictiveBase:
    """Read the posterior beside ``params_file`` (:func:`~dropkit.studies._posterior_file.
    read_posterior`), apply the ``--set`` changes and map the first draw to both sections, so
    a bad key or value is refused before any cluster starts."""
    from dropkit.studies._posterior_file import read_posterior
    from dropkit.studies.kind import load_base_params

    if params_file is None:
        raise StudyOptionError("posterior", ": a posterior-predictive study needs the "
                                            "calibrated parameter set (p.toml)")
    post = read_posterior(params_file)
    params = load_base_params(spec, params_file)
    fixed = {k for k, _ in spec.overrides}
    take = [i for i, k in enumerate(post.keys) if k not in fixed]
    base = PredictiveBase(params=params, keys=tuple(post.keys[i] for i in take),
                          draws=post.draws[:, take],
                          discrepancy=post.discrepancy if spec.discrepancy else None,
                          posterior=post.to_dict())
    try:
        section_params(params, dict(zip(base.keys, base.draws[0], strict=True)))
    except Exception as exc:  # noqa: BLE001 - a posterior key the parameter set refuses
        raise StudyOptionError("posterior", f" {post.params_path}: its draws do not map to the "
                                            f"parameter set ({exc})") from None
    return base


def check_store(_spec: PosteriorSpec, base: PredictiveBase, store: str | Path) -> None:
    """Refuse a posterior fitted to another campaign than the store's."""
    from dropkit.studies._posterior_file import store_campaign

    own, theirs = store_campaign(store), base.posterior["campaign"]
    if own != theirs:
        raise StudyOptionError("posterior", f" {base.posterior['params']}: a posterior of "
                                            f"campaign {theirs!r}; the store holds campaign "
                                            f"{own!r}")


def _factor(disc: Mapping[str, Any], centre_hz: np.ndarray, n_rows: int) -> np.ndarray:
    from dropkit.studies.discrepancy import discrepancy_factor

    return discrepancy_factor(centre_hz, n_rows, sigma_db=disc["sigma_db"],
                              correlation_octaves=disc["correlation_octaves"],
                              position_correlation=disc["position_correlation"])


def noise_sd(noise: Mapping[str, Any], centre_hz: np.ndarray, positions: Sequence[str]
             ) -> np.ndarray:
    """Standard deviation of a mean of ``n_drops`` measured drops about the simulation, per
    position × band ``centre_hz`` (dB): ``√(s²/n + r²)`` with s one drop's drop-to-drop sd and r
    the simulator's roughness (:func:`dropkit.studies._joint.drop_noise`), interpolated in
    log f and held constant beyond the fitted bands (dropkit choice); a position without
    fitted bands takes the roughness alone."""
    f = np.log2(np.asarray(noise["freq_hz"], dtype=float))
    at = np.log2(centre_hz)
    rough = np.interp(at, f, np.asarray(noise["roughness_db"], dtype=float))
    out = np.empty((len(positions), at.size))
    for b, p in enumerate(positions):
        sd = np.array([np.nan if v is None else v
                       for v in (noise.get("drop_sd_db") or {}).get(p, [None] * f.size)])
        ok = np.isfinite(sd)
        drop = np.interp(at, f[ok], sd[ok]) if ok.any() else np.zeros(at.size)
        out[b] = np.sqrt(drop ** 2 / noise["n_drops"] + rough ** 2)
    return out


def predictive_chunk(indices: Sequence[int], *, spec: PosteriorSpec, params: PredictiveBase
                     ) -> tuple[list[dict[str, Any]], float]:
    """Posterior-predictive samples ``indices`` (module docstring): rows and the compute
    time, s. Columns as a Monte Carlo study's (:mod:`dropkit.studies._tasks`) and ``draw`` (the
    posterior row), ``param_{key}`` (its values)."""
    from dropkit.studies._tasks import simulate_pair
    from dropkit.studies._variability import sample_seed

    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    chol: dict[str, np.ndarray] = {}
    for i in indices:
        rng = np.random.default_rng(sample_seed(spec.seed, int(i)))
        j = int(rng.integers(params.draws.shape[0]))
        values = dict(zip(params.keys, params.draws[j], strict=True))
        row = simulate_pair(section_params(params.params, values), spec.sim)
        bands = row.pop("_bands")
        positions = [p for p in DISCREPANCY_POSITIONS if f"il_{p}_db" in row]
        centre_hz = np.asarray(bands.centre_hz, dtype=float)
        for s, disc in (params.discrepancy or {}).items():  # one draw per section
            delta = np.zeros((len(positions), centre_hz.size))
            if "sigma_db" in disc:
                if s not in chol:
                    chol[s] = _factor(disc, centre_hz, len(positions))
                delta += (chol[s] @ rng.standard_normal(chol[s].shape[0])).reshape(
                    len(positions), -1)
            if "noise" in disc:
                delta += noise_sd(disc["noise"], centre_hz, positions) * rng.standard_normal(
                    delta.shape)
            for b, p in enumerate(positions):
                key = f"{s}_{p}_level_db"
                row[key] = (np.asarray(row[key]) + delta[b]).tolist()
        if params.discrepancy:
            for p in positions:
                row[f"il_{p}_db"] = (np.asarray(row[f"{SECTIONS[0]}_{p}_level_db"])
                                     - np.asarray(row[f"{SECTIONS[1]}_{p}_level_db"])).tolist()
        rows.append({"sample": int(i), "draw": j,
                     **{f"param_{k}": float(v) for k, v in values.items()}, **row})
    return rows, time.perf_counter() - t0


def predictive_meta(spec: PosteriorSpec) -> dict[str, Any]:
    """The stored description: a simulated study's (bands, sections)."""
    from dropkit.studies._tasks import sim_meta

    return sim_meta(spec)
