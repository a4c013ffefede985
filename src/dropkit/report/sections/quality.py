"""The data quality: SNR and why bands are unreliable, clipping, assumed units,
repeatability."""

from __future__ import annotations

from typing import Any

from dropkit.report import _quality as rq
from dropkit.report._section import Section
from dropkit.report.context import ReportContext
from dropkit.report.schema import B, I, N, S, arr, d, nul, obj

#: the JSON schema of ``data["quality"]``
SCHEMA = obj(
    "Data quality.",
    clipped=arr(obj("A clipped channel.", section=S, drop=nul(I), recording=S,
                    channel=S, position=S, n_clipped=I), ""),
    salvaged=arr(obj("A salvaged source file.", section=S, drop=nul(I), recording=S,
                     source=S), ""),
    excluded=arr(obj("An excluded drop.", section=S, drop=nul(I), recording=S,
                     reason=S), ""),
    unit_assumed=arr(obj("A channel whose unit was assumed at ingest.", section=S,
                         drop=nul(I), recording=S, channel=S, position=S, unit_in=S),
                     ""),
    snr_threshold_db=N,
    snr=arr(obj("SNR summary of one position and section.", position=S, section=S,
                min_snr_db=d(nul(N), "lowest known band SNR"),
                unreliable_nominal_hz=arr(N, ""),
                unresolved_nominal_hz=arr(N, "bands whose noise the pre-trigger cannot "
                                             "estimate"),
                pre_trigger_needed_s=d(nul(N), "pre-trigger that would resolve them"),
                reason=d(S, "why bands are unreliable (empty when none is)")), ""),
    repeatability_threshold_db=N,
    repeatability=arr(obj("One drop's deviation from its section median.", section=S,
                          drop=nul(I), recording=S, deviation_db=nul(N), flagged=B), ""),
)


def build(ctx: ReportContext) -> dict[str, Any]:
    """:func:`dropkit.report._quality.quality` of the measured sections."""
    return rq.quality(ctx.measured_infos, [ctx.reference_dict, ctx.treated_dict],
                      positions=ctx.positions, fmax_hz=ctx.request.fmax_hz,
                      noise_duration_s=rq.noise_durations(ctx.reference, ctx.treated))


SECTION = Section("quality", build=build, schema=SCHEMA, needs=("results",))
