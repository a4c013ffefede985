"""Monte Carlo of track variability: the predicted IL band and the level distributions.

Per position and band: the 5th, 50th and 95th percentiles of the N sample ILs (``numpy.percentile``,
linear interpolation between order statistics: Hyndman & Fan 1996, definition 7) and of the N
sample levels per section. With measured sections in the store, the *coverage*: the share of the
measured IL's reliable bands (:mod:`dropkit.dsp.il`) that lie inside the predicted 90 % band
[p5, p95] — about 0.9 when the variability model explains the measured scatter.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dropkit.studies.run import StudyRun, run_study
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


def coverage(measured: Any, predicted: Mapping[str, Mapping[str, list[float]]],
             nominal_hz: np.ndarray) -> dict[str, Any]:
    """Share of reliable measured IL bands inside the predicted [p5, p95] band.

    Parameters
    ----------
    measured : InsertionLoss
        The measured IL (:func:`dropkit.dsp.campaign.campaign_insertion_loss`).
    predicted : mapping
        ``{position: {"p5_db": [...], "p95_db": [...]}}`` on the bands ``nominal_hz``.
    nominal_hz : ndarray
        Nominal band frequencies of the prediction, Hz; bands are matched by nominal frequency.
    """
    out: dict[str, Any] = {}
    n_all = k_all = 0
    mnom = np.asarray(measured.bands.nominal_hz, dtype=float)
    for p, band in predicted.items():
        if p not in measured.positions:
            continue
        m = measured.positions[p]
        lo, hi = np.asarray(band["p5_db"]), np.asarray(band["p95_db"])
        idx = {float(f): i for i, f in enumerate(nominal_hz)}
        inside = []
        bands_hz = []
        for j, f in enumerate(mnom):
            i = idx.get(float(f))
            if i is None or not m.reliable[j] or not np.isfinite(m.il_db[j]):
                continue
            inside.append(bool(lo[i] <= m.il_db[j] <= hi[i]))
            bands_hz.append(float(f))
        n, k = len(inside), int(sum(inside))
        n_all, k_all = n_all + n, k_all + k
        out[p] = {"n_reliable": n, "n_inside": k, "share": k / n if n else None,
                  "inside": dict(zip(bands_hz, inside, strict=True))}
    return {"reference": measured.reference, "treated": measured.treated,
            "positions": out, "share": k_all / n_all if n_all else None}


@dataclass(frozen=True)
class MonteCarloResult:
    """Result of :func:`run_montecarlo`; ``to_dict()`` is ``dropkit montecarlo --json``.

    Attributes
    ----------
    run : StudyRun
        The stored study (:class:`dropkit.studies.run.StudyRun`).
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
        Share of the measured IL's reliable bands inside [p5, p95] (:func:`coverage`), when
        compared with the store's measured sections.

    Examples
    --------
    Two samples computed in this process (a study normally runs on Dask,
    :func:`run_montecarlo`) and summarised:

    >>> import pyarrow as pa
    >>> from dropkit.sim import load_params
    >>> from dropkit.studies import CovSpec, MonteCarloSpec
    >>> from dropkit.studies.montecarlo import result_of
    >>> from dropkit.studies.run import StudyRun
    >>> from dropkit.studies.tasks import montecarlo_chunk, sim_meta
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
    spec: MonteCarloSpec
    bands: list[dict[str, float]]
    il: dict[str, Any]
    levels: dict[str, Any]
    coverage: dict[str, Any] | None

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
        for p, v in (self.coverage or {"positions": {}})["positions"].items():
            share = "–" if v["share"] is None else f"{100 * v['share']:.0f} %"
            out.append(f"coverage {p}: {v['n_inside']} of {v['n_reliable']} reliable measured "
                       f"bands inside the 90 % band ({share})")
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
    on_client: Callable[[Any], None] | None = None,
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
        Compute the coverage against the store's measured reference and treated sections
        (``reference`` / ``treated``, default the campaign manifest's).
    reference, treated : str, optional
        The measured sections compared with (``compare_with_store``).
    on_client, **engine
        Passed to :func:`dropkit.studies.run.run_study` (``client``, ``workers``,
        ``scheduler``, ``progress``, ``console``, ``on_chunk``, ``restrict_to``).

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
    A study already in the store is found by its id (spec and parameter hash) and returned
    without computing; no cluster starts. Here its two samples are computed in this process
    and stored as :func:`dropkit.studies.run.run_study` stores them:

    >>> import tempfile
    >>> from dropkit.sim import load_params
    >>> from dropkit.store.studies import StudyStore
    >>> from dropkit.studies import CovSpec, MonteCarloSpec, run_montecarlo
    >>> from dropkit.studies.spec import study_id
    >>> from dropkit.studies.tasks import montecarlo_chunk, sim_meta
    >>> spec = MonteCarloSpec(n=2, seed=3, covs=(CovSpec("pad.stiffness_n_m", 0.3),))
    >>> params = load_params(None)
    >>> rows, compute_s = montecarlo_chunk([0, 1], spec=spec, params=params)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     ss = StudyStore(d)
    ...     sid = study_id(spec, params.params_hash())
    ...     _ = ss.write_part(sid, rows)
    ...     _ = ss.finalize(sid, kind="montecarlo", spec=spec.to_dict(),
    ...                     params_hash=params.params_hash(), seed=3, n=2,
    ...                     meta=sim_meta(spec), runtime_s=compute_s, workers=1)
    ...     ss.close()
    ...     res = run_montecarlo(spec, store=d)
    >>> res.run.study_id == sid, res.run.computed, res.spec.n
    (True, 0, 2)
    >>> rail = res.il["rail"]  # IL percentiles per band, dB
    >>> all(a <= c for a, c in zip(rail["p5_db"], rail["p95_db"]))
    True
    """
    from dropkit.studies.tasks import montecarlo_chunk, sim_meta

    params = prepare_params(spec, params_file)
    measured = None
    if compare_with_store:
        measured = measured_il(store, spec, reference=reference, treated=treated)
    run = run_study(spec, params, chunk_fn=montecarlo_chunk, store=store, on_client=on_client,
                    meta=sim_meta(spec), **engine)
    return result_of(run, spec, measured)


def prepare_params(spec: MonteCarloSpec, params_file: str | Path | None) -> Any:
    """The base parameter set with every varied key checked, before a cluster starts."""
    from dropkit.studies.kind import load_base_params
    from dropkit.studies.variability import resolve

    params = load_base_params(spec, params_file)
    resolve(spec, params)
    return params


def result_of(run: StudyRun, spec: MonteCarloSpec, measured: Any = None) -> MonteCarloResult:
    """The summary of a stored Monte Carlo study (and its coverage of ``measured``)."""
    il, levels = summarize(run.table)
    bands = run.meta["bands"]
    cov = None
    if measured is not None:
        cov = coverage(measured, il, np.array([b["nominal_hz"] for b in bands]))
    return MonteCarloResult(run=run, spec=spec, bands=bands, il=il, levels=levels, coverage=cov)


def measured_il(store: str | Path, spec: MonteCarloSpec, *, reference: str | None,
                treated: str | None) -> Any:
    """The measured IL of the store's sections, analysed with the study's window and method."""
    from dropkit.dsp.campaign import campaign_insertion_loss
    from dropkit.dsp.window import WindowSpec
    from dropkit.store import Store

    st = Store.existing(store)
    try:
        return campaign_insertion_loss(
            st, reference=reference, treated=treated, method=spec.sim.method,
            window=WindowSpec(pre_s=spec.sim.window_pre_s, length_s=spec.sim.window_length_s))
    finally:
        st.close()
