"""The model behind the prediction: parameters, receptance check and its validation."""

from __future__ import annotations

from typing import Any

from dropkit.report import _data as rd
from dropkit.report._prediction import PAPER_RECEPTANCE_PEAKS_HZ
from dropkit.report._section import Section
from dropkit.report.context import ReportContext
from dropkit.report.schema import B, I, N, S, arr, d, nul, obj

#: the JSON schema of ``data["model"]``
SCHEMA = obj(
    "The model behind the prediction.",
    simulated_here=d(B, "true when the report ran the simulator itself"),
    source=S, sections=obj("Predicted sections.", reference=S, treated=S),
    params=arr(obj("One parameter.", name=S, value={"type": ["number", "string",
                                                             "boolean", "null"]},
                   unit=S), ""),
    params_sha256=nul(S), n_modes=nul(I), dt_s=nul(N),
    receptance_peaks_hz=arr(N, "model"), paper_peaks_hz=arr(N, "Hou et al."),
    validation=S,
)


def build(ctx: ReportContext) -> dict[str, Any]:
    """Where the prediction comes from and what the model is."""
    pred = ctx.prediction
    return rd.clean({
        "simulated_here": pred.simulated_here, "source": pred.source,
        "sections": {"reference": pred.sections[0], "treated": pred.sections[1]},
        "params": pred.params, "params_sha256": pred.params_sha256,
        "n_modes": pred.n_modes, "dt_s": pred.dt_s,
        "receptance_peaks_hz": ctx.receptance_peaks_hz,
        "paper_peaks_hz": list(PAPER_RECEPTANCE_PEAKS_HZ), "validation": ctx.validation,
    })


SECTION = Section("model", build=build, schema=SCHEMA)
