"""The report's prediction: the DSP on predicted sections from the store, or on drops simulated
for the report (the shipped parameter set, or a calibrated one and its treated twin), and the
model's receptance check.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dropkit import dsp, sim
from dropkit.report import _data as rd
from dropkit.report._provenance import InputFile
from dropkit.sim.receptance import receptance
from dropkit.store._paramfiles import CalibrationSet, read_calibration_set

#: receptance peaks reported by Hou et al. (Section 2.2.5, Figures 5–7), Hz
PAPER_RECEPTANCE_PEAKS_HZ: tuple[float, ...] = (51.7, 149.3, 1570.8)

#: margin added before and after the DSP window in a simulated record, s
SIM_PRE_MARGIN_S = 0.05

Progress = Callable[[str], None]


@dataclass(frozen=True)
class Prediction:
    """The predicted insertion loss and what the model section needs."""

    il: Mapping[str, Any]                     # InsertionLoss.to_dict() of the predicted sections
    sections: tuple[str, str]
    simulated_here: bool
    source: str
    params: list[dict[str, Any]]
    params_sha256: str | None
    n_modes: int | None
    dt_s: float | None
    inputs: tuple[InputFile, ...] = ()
    track_params: Any = None  # the TrackParams behind the prediction, when known


@dataclass(frozen=True)
class SimulatorMeta:
    """What the simulator states about a prediction: the keys :func:`dropkit.sim.simulate_drop`
    writes into a simulated recording's ``meta`` (and ``DropSimulation.to_dict()``)."""

    params: Mapping[str, Any]
    params_hash: str | None
    n_modes: int | None
    dt_s: float | None

    @classmethod
    def from_meta(cls, meta: Mapping[str, Any]) -> SimulatorMeta:
        """From a simulated recording's ``meta``; a recording not made by dropkit's simulator
        (no such keys) gives empty values."""
        params = meta.get("params")
        n, dt = meta.get("n_modes"), meta.get("dt_s")
        return cls(params=params if isinstance(params, Mapping) else {},
                   params_hash=None if meta.get("params_hash") is None
                   else str(meta["params_hash"]),
                   n_modes=None if n is None else int(n), dt_s=None if dt is None else float(dt))


def simulate_prediction(*, window: Any, bands: Any, on_step: Progress,
                        params_path: Path | CalibrationSet | None = None) -> Prediction:
    """Simulate one drop without and one with the mat and run the DSP: with the shipped
    parameters, or with a calibrated file (its ``.treated`` twin for the treated section) —
    given by path, or as the set the report read once
    (:func:`~dropkit.store._paramfiles.read_calibration_set`, which refuses a mixed set)."""
    cal = (params_path if isinstance(params_path, CalibrationSet) or params_path is None
           else read_calibration_set(params_path))
    params_path = None if cal is None else cal.path
    params = sim.load_params(params_path)
    treated_params = params
    if cal is not None:
        twin = cal.treated_path
        treated_params = params if cal.treated_data is None else sim.load_params(twin)
    # the record starts at rest before the first contact, like a DAQ pre-trigger: leave the
    # DSP's pre-trigger plus a margin for its onset look-back, and a tail after the window
    pre_trigger_s = float(window.pre_s) + SIM_PRE_MARGIN_S
    duration_s = pre_trigger_s + float(window.length_s) + SIM_PRE_MARGIN_S
    analyses, n_modes, dt_s = {}, None, None
    for mat, name in ((False, "sim-nomat"), (True, "sim-mat")):
        on_step(f"simulating the drop {'with' if mat else 'without'} mat")
        run = sim.simulate_drop(treated_params if mat else params, mat=mat, duration_s=duration_s,
                       pre_trigger_s=pre_trigger_s)
        info = SimulatorMeta.from_meta(run.recording.meta)
        n_modes, dt_s = info.n_modes, info.dt_s
        rec = run.recording
        rec = rec.replace(meta={**rec.meta, "id": f"{name}-1", "section": name, "drop": 1})
        analyses[name] = dsp.analyze_recordings([rec], section=name, window=window, bands=bands)
    il = dsp.insertion_loss(analyses["sim-nomat"], analyses["sim-mat"]).to_dict()
    digest = params.params_hash() if hasattr(params, "params_hash") else None
    if params_path is None:
        ref_with = trt_with = "the shipped parameter set"
        used = "both with the shipped parameter set"
    else:
        ref_with = f"the calibrated parameter set {params_path}"
        trt_with = (f"its treated-section twin {twin}" if cal.treated_data is not None
                    else f"{params_path} too (no treated twin {twin.name} beside it)")
        used = f"the reference with {ref_with}, the treated section with {trt_with}"
    return Prediction(
        il=il, sections=(f"simulated with {ref_with}", f"simulated with {trt_with}"),
        simulated_here=True,
        source=("No predicted sections were given: the prediction was simulated for this "
                f"report, one drop per section, {used}. The simulated drops are used for this "
                "report only (they are not stored)."),
        params=rd.flatten_params(params.to_dict()), params_sha256=digest,
        n_modes=n_modes, dt_s=dt_s, track_params=params,
    )


def stored_prediction(store: Any, ref: str, trt: str, *, infos: Mapping[str, Sequence[Any]],
                      bands: Any, window: Any, on_step: Progress) -> Prediction:
    """The DSP on predicted sections already in the store (e.g. from ``dropkit simulate``)."""
    on_step("analysing the predicted sections")
    a = dsp.analyze_section(store, ref, bands=bands, window=window)
    b = dsp.analyze_section(store, trt, bands=bands, window=window)
    il = dsp.insertion_loss(a, b).to_dict()
    info = SimulatorMeta.from_meta(store.load(infos[ref][0].id).meta)
    digest = info.params_hash or infos[ref][0].sha256
    inputs = tuple(InputFile(i.source, i.sha256, i.section, i.drop)
                   for s in (ref, trt) for i in infos[s])
    track_params = None
    if info.params_hash:  # simulated by dropkit: validate when it is the shipped set
        shipped = sim.load_params()
        if shipped.params_hash() == info.params_hash:
            track_params = shipped
    return Prediction(
        il=il, sections=(ref, trt), simulated_here=False,
        source=f"Predicted sections {ref!r} (reference) and {trt!r} (treated) from the store.",
        params=rd.flatten_params(info.params),
        params_sha256=str(digest) if digest else None, n_modes=info.n_modes, dt_s=info.dt_s,
        inputs=inputs, track_params=track_params,
    )


def receptance_peaks(params: Any, on_step: Progress) -> tuple[list[float], str]:
    """Receptance peaks (no mat, mid-span) of the model with ``params`` and the validation
    status; ``params`` None (a prediction from an unknown parameter set) skips the check."""
    if params is None:
        return [], ("Receptance check not run: the predicted sections were not simulated by "
                    "dropkit with its shipped parameter set, so their model cannot be "
                    "re-evaluated here.")
    on_step("model receptance")
    freq = np.geomspace(10.0, 3000.0, 400)
    r = receptance(params, mat=False, at="midspan", freq_hz=freq)
    peaks = [float(f) for f in getattr(r, "peaks_hz", ())][:3]
    return peaks, ("Receptance of the model (no mat, mid-span between sleepers) by direct "
                   "solution of the full FE system, 10–3000 Hz. The simulator's test suite "
                   "verifies the model against closed forms (single- and two-DOF limits, "
                   "pinned–pinned frequency, Hertz impact) and the modal solution against the "
                   "direct one. The paper's third peak (1570.8 Hz) is close to an Euler–Bernoulli "
                   "rail; a Timoshenko rail gives a lower pinned–pinned frequency.")
