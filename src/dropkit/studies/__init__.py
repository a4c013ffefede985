"""Many simulations at once on Dask: Monte Carlo of track variability, posterior predictions of
a calibrated model, design sweeps and Sobol sensitivity.

Public API::

    from dropkit.studies import MonteCarloSpec, SweepSpec, run_montecarlo, run_sweep

Per-sample work is a pure function of (spec, base parameters, sample index)
(:func:`dropkit.studies._tasks.run_chunk`), so it maps over any Dask cluster
(:mod:`dropkit.studies._engine`); results are stored per study in the store
(:mod:`dropkit.store._studies`). A kind of study is one module declaring ``KIND``
(:class:`~dropkit.studies.kind.StudyKind`, found by :data:`~dropkit.studies.kind.KINDS`).
Submodules import lazily so ``import dropkit.studies`` stays cheap
(Dask is imported only when a study runs).
"""

from __future__ import annotations

from dropkit._lazy import lazy_exports

_API: dict[str, str] = {
    "StudyError": "spec", "MonteCarloSpec": "spec", "SweepSpec": "spec", "SimSettings": "spec",
    "CovSpec": "spec", "ParamRange": "spec", "Metric": "_metrics", "Target": "_metrics",
    "parse_cov": "spec", "parse_range": "spec", "parse_metric": "_metrics",
    "parse_target": "_metrics",
    "lognormal_factors": "_variability", "draw_sample": "_variability",
    "run_montecarlo": "montecarlo", "MonteCarloResult": "montecarlo",
    "run_sweep": "sweep", "SweepResult": "sweep",
    "predicted_band": "band",
    "PosteriorSpec": "_predictive", "SensitivitySpec": "_sensitivity", "band_score": "_scores",
    "StudyKind": "kind", "KINDS": "kind", "Summary": "kind", "run_kind": "kind",
}

__all__ = sorted(_API)
__getattr__, __dir__ = lazy_exports(__name__, _API)
