"""Monte Carlo of track variability: the predicted IL band and the level distributions.

Per position and band: the 5th, 50th and 95th percentiles of the N sample ILs (``numpy.percentile``,
linear interpolation between order statistics: Hyndman & Fan 1996, definition 7) and of the N
sample levels per section. With measured sections in the store, the *coverage*
(:func:`coverage`): whether the predicted ensemble holds the measured IL on its reliable bands
(:mod:`dropkit.dsp._il`): the energy score and its exact rank test, and the share of bands
inside the predicted 90 % band [p5, p95] with its error over the effective number of
independent bands (:mod:`dropkit.studies._scores`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dropkit.studies._run import StudyRun, run_study
from dropkit.studies._scores import MIN_TEST_MEMBERS
from dropkit.studies.spec import SECTIONS, MonteCarloSpec
from dropkit.tables import Col, Table

#: the reported percentiles, %
PERCENTILES = (5.0, 50.0, 95.0)


def percentile_band(x: np.ndarray) -> dict[str, list[float]]:
    """``{"p5_db", "p50_db", "p95_db"}`` of ``x`` (samples × bands) along the samples."""
    q = np.percentile(np.asarray(x, dtype=float), PERCENTILES, axis=0)
    return {f"p{p:g}_db": [float(v) for v in row] for p, row in zip(PERCENTILES, q, strict=True)}


def _matrix(table: Any, column: str) -> np.ndarray:
    """A list column (one equal-length list per sample) as a samples × bands float matrix,
    without a Python object per value."""
    col = table.column(column).combine_chunks()
    return np.asarray(col.flatten(), dtype=float).reshape(len(col), -1)


def positions_of(table: Any) -> list[str]:
    """Positions with an IL column (``il_<p>_db``), in table order."""
    return [c[len("il_"):-len("_db")] for c in table.column_names
            if c.startswith("il_") and c.endswith("_db")]


def summarize(table: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """IL percentiles per position and level percentiles per section and position."""
    positions = positions_of(table)
    il = {p: percentile_band(_matrix(table, f"il_{p}_db")) for p in positions}
    levels = {s: {p: percentile_band(_matrix(table, f"{s}_{p}_level_db")) for p in positions}
              for s in SECTIONS}
    return il, levels


def coverage(measured: Any, ensembles: Mapping[str, np.ndarray],
             nominal_hz: np.ndarray) -> dict[str, Any]:
    """How the predicted ensemble holds the measured IL on its reliable bands
    (:func:`dropkit.studies._scores.band_score`), per position and over all positions.

    Parameters
    ----------
    measured : InsertionLoss
        The measured IL (:func:`dropkit.dsp._campaign.campaign_insertion_loss`).
    ensembles : mapping
        ``{position: samples × bands}`` predicted IL, dB, on the bands ``nominal_hz``.
    nominal_hz : ndarray
        Nominal band frequencies of the prediction, Hz; bands are matched by nominal frequency.

    Returns
    -------
    dict
        ``positions{p: {n_reliable, n_inside, share, effective_bands, share_se,
        energy_score_db, p_value, consistent, inside{band: bool}}}`` and the same over all
        positions together (``share``, ``effective_bands``, ``share_se``, ``p_value``,
        ``consistent``): the test of the whole prediction.
    """
    from dropkit.studies._scores import band_score

    out: dict[str, Any] = {}
    mnom = np.asarray(measured.bands.nominal_hz, dtype=float)
    idx = {float(f): i for i, f in enumerate(nominal_hz)}
    all_x, all_y = [], []
    for p, ens in ensembles.items():
        if p not in measured.positions:
            continue
        m = measured.positions[p]
        take = [(i, j) for j, f in enumerate(mnom) if (i := idx.get(float(f))) is not None
                and m.reliable[j] and np.isfinite(m.il_db[j])]
        if not take:
            out[p] = {"n_reliable": 0, "n_inside": 0, "share": None, "inside": {}}
            continue
        x = np.asarray(ens, dtype=float)[:, [i for i, _ in take]]
        y = np.asarray(m.il_db, dtype=float)[[j for _, j in take]]
        score = band_score(x, y)
        inside = score.pop("inside")
        out[p] = {"n_reliable": score.pop("n_bands"), **score,
                  "inside": {float(mnom[j]): v for (_, j), v in zip(take, inside, strict=True)}}
        all_x.append(x)
        all_y.append(y)
    total: dict[str, Any] = {"share": None, "p_value": None, "consistent": None}
    if all_x:
        score = band_score(np.hstack(all_x), np.concatenate(all_y))
        total = {k: score[k] for k in ("share", "effective_bands", "share_se",
                                       "energy_score_db", "p_value", "consistent")}
    return {"reference": measured.reference, "treated": measured.treated,
            "positions": out, **total}


@dataclass(frozen=True)
class MonteCarloResult:
    """Result of :func:`run_montecarlo`; ``to_dict()`` is ``dropkit montecarlo --json``.

    Attributes
    ----------
    run : StudyRun
        The stored study (:class:`dropkit.studies._run.StudyRun`).
    spec : MonteCarloSpec
        Its spec.
    bands : list of dict
        The study's bands (``nominal_hz``, ``centre_hz``, Hz; IEC 61260-1 one-third octaves).
    il : dict
        ``{position: {"p5_db", "p50_db", "p95_db"}}``: percentiles of the sample ILs per band,
        dB (Hyndman & Fan 1996, definition 7).
    levels : dict
        ``{section: {position: {"p5_db", "p50_db", "p95_db"}}}``: percentiles of the band
        levels, dB re the position's reference (1e-6 m/s² for acceleration, ISO 1683).
    coverage : dict or None
        How the predicted ensemble holds the measured IL (:func:`coverage`), when compared
        with the store's measured sections.
    posterior : dict or None
        The posterior a posterior-predictive study drew from
        (:meth:`dropkit.studies._posterior_file.PosteriorSamples.to_dict`).

    Examples
    --------
    Two samples computed in this process (a study normally runs on Dask,
    :func:`run_montecarlo`) and summarised:

    >>> import pyarrow as pa
    >>> from dropkit.sim import load_params
    >>> from dropkit.studies import CovSpec, MonteCarloSpec
    >>> from dropkit.studies.montecarlo import result_of
    >>> from dropkit.studies._run import StudyRun
    >>> from dropkit.studies._tasks import montecarlo_chunk, sim_meta
    >>> spec = MonteCarloSpec(n=2, seed=3, covs=(CovSpec("pad.stiffness_n_m", 0.3),))
    >>> rows, compute_s = montecarlo_chunk([0, 1], spec=spec, params=load_params(None))
    >>> run = StudyRun("example", None, pa.Table.from_pylist(rows), sim_meta(spec),
    ...                computed=2, resumed=0, runtime_s=compute_s, compute_s=compute_s,
    ...                workers=1)
    >>> res = result_of(run, spec)
    >>> sorted(res.il["rail"]), len(res.il["rail"]["p50_db"]) == len(res.bands)
    (['p50_db', 'p5_db', 'p95_db'], True)
    >>> rail = res.il["rail"]
    >>> all(a <= b <= c for a, b, c in zip(rail["p5_db"], rail["p50_db"], rail["p95_db"]))
    True
    >>> print(res.summary()[0])
    study example: n = 2, seed 3 (2 samples computed; ... s on 1 workers)
    >>> res.to_dict()["coverage"] is None
    True
    """

    run: StudyRun
    spec: Any
    bands: list[dict[str, float]]
    il: dict[str, Any]
    levels: dict[str, Any]
    coverage: dict[str, Any] | None
    posterior: dict[str, Any] | None = None

    def summary(self) -> list[Table | str]:
        """What ``dropkit montecarlo`` prints: the study, the predicted IL p5 / p50 / p95 per
        band and position, and the coverage of the measured IL (when compared)."""
        run = self.run
        how = "already stored" if run.computed == 0 else f"{run.computed} samples computed"
        out: list[Table | str] = [
            f"study {run.study_id}: n = {self.spec.n}, seed {self.spec.seed} ({how}; "
            f"{run.runtime_s:.1f} s on {run.workers} workers)",
            Table("predicted insertion loss, dB (p5 / p50 / p95)",
                  ["band [Hz]", *(Col(p, True) for p in self.il)],
                  [[f"{b['nominal_hz']:g}", *(
                      f"{v['p5_db'][i]:.1f} / {v['p50_db'][i]:.1f} / {v['p95_db'][i]:.1f}"
                      for v in self.il.values())] for i, b in enumerate(self.bands)])]
        if self.posterior is not None:
            post, disc = self.posterior, self.posterior.get("discrepancy")
            out.append(f"posterior: {post['n_draws']} draws of {', '.join(post['keys'])} "
                       f"(campaign {post['campaign']}); discrepancy "
                       + ("none added" if not disc or not self.spec.discrepancy else
                          f"σ_d {disc['sigma_db']:.2f} dB, ℓ {disc['correlation_octaves']:.2f} "
                          f"octaves, ρ {disc['position_correlation']:.2f}"))
        cov = self.coverage
        for p, v in (cov or {"positions": {}})["positions"].items():
            if v["share"] is None:
                out.append(f"coverage {p}: no reliable measured band")
                continue
            out.append(f"coverage {p}: {v['n_inside']} of {v['n_reliable']} reliable measured "
                       f"bands inside the 90 % band ({100 * v['share']:.0f} % ± "
                       f"{100 * v['share_se']:.0f} % over {v['effective_bands']:.1f} effective "
                       f"bands); energy score {v['energy_score_db']:.2f} dB, rank test p = "
                       f"{v['p_value']:.2f}")
        if cov is not None and cov["consistent"] is None and cov["p_value"] is not None:
            out.append("the prediction is not tested against the measured IL (the rank test "
                       f"needs at least {MIN_TEST_MEMBERS} samples to refuse)")
        elif cov is not None and cov["p_value"] is not None:
            verdict = "holds" if cov["consistent"] else "does not hold"
            out.append(f"the prediction {verdict} the measured IL (rank test over all "
                       f"positions, p = {cov['p_value']:.2f}; refused at 0.05 or below)")
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "study_id": self.run.study_id,
            "n": self.spec.n,
            "seed": self.spec.seed,
            "spec": self.spec.to_dict(),
            "bands": [{"nominal_hz": b["nominal_hz"], "centre_hz": b["centre_hz"]}
                      for b in self.bands],
            "positions": self.il,
            "levels": self.levels,
            "coverage": self.coverage,
            **({} if self.posterior is None else {"posterior": self.posterior}),
            "runtime_s": self.run.runtime_s,
            "workers": self.run.workers,
        }


def run_montecarlo(
    spec: MonteCarloSpec,
    *,
    store: str | Path,
    params_file: str | Path | None = None,
    compare_with_store: bool = False,
    reference: str | None = None,
    treated: str | None = None,
    **engine: Any,
) -> MonteCarloResult:
    """Run (or find) a Monte Carlo study and summarise it.

    Parameters
    ----------
    spec : MonteCarloSpec
        The study.
    store : path
        The store; the study is kept there (``studies/<id>.parquet`` + catalog row).
    params_file : path, optional
        Base parameter set (default: the shipped one), with ``spec.overrides`` applied.
    compare_with_store : bool
        Score the prediction against the store's measured reference and treated sections
        (``reference`` / ``treated``, default the campaign manifest's; :func:`coverage`).
    reference, treated : str, optional
        The measured sections compared with (``compare_with_store``).
    **engine
        Passed to :func:`dropkit.studies._run.run_study` (``client``, ``workers``,
        ``scheduler``, ``progress``, ``console``, ``on_client``, ``on_chunk``,
        ``restrict_to``, ``max_hours``).

    Returns
    -------
    MonteCarloResult
        The predicted IL percentiles per position and band, dB.

    Raises
    ------
    StudyOptionError
        A varied key the parameter set does not have, checked before any cluster starts.

    Examples
    --------
    A varied key the parameter set does not have is refused before any cluster starts, and
    nothing is written to the store (a study already stored is found by its id and returned
    without computing: :func:`dropkit.studies.band.predicted_band` shows one):

    >>> import os
    >>> import tempfile
    >>> from dropkit.studies import CovSpec, MonteCarloSpec, run_montecarlo
    >>> with tempfile.TemporaryDirectory() as d:
    ...     try:
    ...         run_montecarlo(MonteCarloSpec(n=2, covs=(CovSpec("pad.nope", 0.3),)), store=d)
    ...     except Exception as exc:
    ...         print(type(exc).__name__, str(exc).split(" (")[0], os.listdir(d))
    StudyOptionError covs pad.nope: unknown parameter []
    """
    from dropkit.studies.kind import KINDS

    return run_band_study(KINDS["montecarlo"], spec, store=store, params_file=params_file,
                          compare_with_store=compare_with_store, reference=reference,
                          treated=treated, **engine)


def run_band_study(kind: Any, spec: Any, *, store: str | Path,
                   params_file: str | Path | None = None, compare_with_store: bool = False,
                   reference: str | None = None, treated: str | None = None,
                   **engine: Any) -> MonteCarloResult:
    """Run (or find) a study of a kind whose rows are a Monte Carlo study's (``montecarlo``,
    ``posterior``) and summarise it as :func:`run_montecarlo` does (same parameters, and
    ``kind``: its :class:`~dropkit.studies.kind.StudyKind`)."""
    params = kind.prepare(spec, params_file)
    kind.check_store(spec, params, store)
    measured = None
    if compare_with_store:
        measured = measured_il(store, spec, reference=reference, treated=treated)
    run = run_study(spec, params, chunk_fn=kind.chunk, store=store, meta=kind.meta(spec),
                    **engine)
    return result_of(run, spec, measured, posterior=getattr(params, "posterior", None))


def prepare_params(spec: MonteCarloSpec, params_file: str | Path | None) -> Any:
    """The base parameter set with every varied key checked, before a cluster starts."""
    from dropkit.studies._variability import resolve
    from dropkit.studies.kind import load_base_params

    params = load_base_params(spec, params_file)
    resolve(spec, params)
    return params


def result_of(run: StudyRun, spec: Any, measured: Any = None,
              posterior: dict[str, Any] | None = None) -> MonteCarloResult:
    """The summary of a stored Monte Carlo (or posterior-predictive) study, and how it holds
    ``measured``."""
    il, levels = summarize(run.table)
    bands = run.meta["bands"]
    cov = None
    if measured is not None:
        ens = {p: _matrix(run.table, f"il_{p}_db") for p in il}
        cov = coverage(measured, ens, np.array([b["nominal_hz"] for b in bands]))
    return MonteCarloResult(run=run, spec=spec, bands=bands, il=il, levels=levels, coverage=cov,
                            posterior=posterior)


def measured_il(store: str | Path, spec: Any, *, reference: str | None,
                treated: str | None) -> Any:
    """The measured IL of the store's sections, analysed with the study's window and method."""
    from dropkit.dsp._campaign import campaign_insertion_loss
    from dropkit.dsp._window import WindowSpec
    from dropkit.store import Store

    st = Store.existing(store)
    try:
        return campaign_insertion_loss(
            st, reference=reference, treated=treated, method=spec.sim.method,
            window=WindowSpec(pre_s=spec.sim.window_pre_s, length_s=spec.sim.window_length_s))
    finally:
        st.close()
