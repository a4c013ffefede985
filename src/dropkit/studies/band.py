"""The predicted IL band of a stored Monte Carlo study, for the report's IL figure.

``predicted_band(store, study_id)`` reads the study's rows back from the store and returns the
p5 / p50 / p95 IL per position and band (:func:`dropkit.studies.montecarlo.summarize`);
:meth:`PredictedBand.on_bands` aligns it to another band list (the report's) by nominal
frequency. The figure side is :func:`dropkit.plot._figures.draw_predicted_band`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dropkit.errors import StudyError, StudyOptionError

#: the kinds whose rows are a Monte Carlo study's: a sampled IL band per position
BAND_KINDS = ("montecarlo", "posterior")


@dataclass(frozen=True)
class PredictedBand:
    """Percentiles of a Monte Carlo or posterior-predictive study's IL per position (dB), on
    the study's bands (Hz)."""

    study_id: str
    n: int
    kind: str
    nominal_hz: np.ndarray
    centre_hz: np.ndarray
    positions: dict[str, dict[str, np.ndarray]]

    @property
    def label(self) -> str:
        what = "posterior-predictive " if self.kind == "posterior" else "predicted "
        return f"{what}5–95 % (study {self.study_id}, n = {self.n})"

    def on_bands(self, position: str, nominal_hz: np.ndarray) -> dict[str, np.ndarray]:
        """``{"p5_db", "p50_db", "p95_db"}`` on the bands ``nominal_hz`` (NaN where the study
        has no such band); :class:`StudyError` when the study has no ``position``."""
        if position not in self.positions:
            raise StudyError(f"study {self.study_id} has no position {position!r} "
                             f"({', '.join(self.positions)})")
        idx = {float(f): i for i, f in enumerate(self.nominal_hz)}
        take = np.array([idx.get(float(f), -1) for f in np.asarray(nominal_hz, dtype=float)])
        out = {}
        for k, v in self.positions[position].items():
            out[k] = np.where(take >= 0, v[np.maximum(take, 0)], np.nan)
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"study_id": self.study_id, "n": self.n, "kind": self.kind,
                "nominal_hz": self.nominal_hz.tolist(), "centre_hz": self.centre_hz.tolist(),
                "positions": {p: {k: v.tolist() for k, v in d.items()}
                              for p, d in self.positions.items()}}


def predicted_band(store: str | Path, study_id: str) -> PredictedBand:
    """The IL band of the stored Monte Carlo or posterior-predictive study ``study_id`` (a
    unique prefix is enough); the report draws it in its IL figure.

    Parameters
    ----------
    store : path
        The store holding the study.
    study_id : str
        The study's id, or a prefix of it that names one stored study.

    Returns
    -------
    PredictedBand
        The p5 / p50 / p95 IL per position, dB, on the study's bands (Hz).

    Raises
    ------
    StudyOptionError
        Setting ``study``: no stored study or more than one with that id, or a study of
        another kind (:data:`BAND_KINDS`).

    Examples
    --------
    >>> import math
    >>> import tempfile
    >>> from dropkit.sim import load_params
    >>> from dropkit.studies import CovSpec, MonteCarloSpec, predicted_band
    >>> from dropkit.studies._run import store_study
    >>> from dropkit.studies._tasks import montecarlo_chunk, sim_meta
    >>> spec = MonteCarloSpec(n=2, seed=3, covs=(CovSpec("pad.stiffness_n_m", 0.3),))
    >>> params = load_params(None)
    >>> rows, _ = montecarlo_chunk([0, 1], spec=spec, params=params)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     sid = store_study(d, spec, params, rows, meta=sim_meta(spec))
    ...     band = predicted_band(d, sid[:6])
    >>> band.label == f"predicted 5–95 % (study {sid}, n = 2)"
    True
    >>> on = band.on_bands("rail", [63.0, 1e5])  # IL in dB; no 100 kHz band: NaN
    >>> bool(on["p5_db"][0] <= on["p50_db"][0] <= on["p95_db"][0]), math.isnan(on["p5_db"][1])
    (True, True)
    """
    from dropkit.studies.montecarlo import summarize

    info, table, meta = find_study(store, study_id, kinds=BAND_KINDS)
    il, _ = summarize(table)
    bands = meta["bands"]
    return PredictedBand(
        study_id=info.id, n=info.n, kind=info.kind,
        nominal_hz=np.array([b["nominal_hz"] for b in bands]),
        centre_hz=np.array([b["centre_hz"] for b in bands]),
        positions={p: {k: np.asarray(v) for k, v in d.items()} for p, d in il.items()})


def find_study(store: str | Path, study_id: str, *, kinds: tuple[str, ...]
               ) -> tuple[Any, Any, dict[str, Any]]:
    """The stored study ``study_id`` (or a unique prefix of it) of one of ``kinds``: its
    catalog row, table and stored description; :class:`StudyOptionError` (setting ``study``)
    for no study, more than one, or another kind."""
    from dropkit.store._studies import StudyStore

    ss = StudyStore(store)
    try:
        hits = [s for s in ss.studies() if s.id.startswith(study_id)]
        if len(hits) != 1:
            what = "no" if not hits else "more than one"
            raise StudyOptionError("study", f" {study_id}: {what} stored study with that id")
        info = hits[0]
        if info.kind not in kinds:
            raise StudyOptionError("study", f" {info.id}: a {info.kind} study, not "
                                            f"{' or '.join(kinds)}")
        table, meta = ss.load(info.id)
    finally:
        ss.close()
    return info, table, meta


def study_kind(store: str | Path, study_id: str) -> str | None:
    """The kind of the stored study ``study_id`` (or a unique prefix), None when no one study
    matches (the caller that needs it refuses then, through :func:`find_study`)."""
    from dropkit.store._studies import StudyStore

    ss = StudyStore(store)
    try:
        hits = [s for s in ss.studies() if s.id.startswith(study_id)]
    finally:
        ss.close()
    return hits[0].kind if len(hits) == 1 else None
