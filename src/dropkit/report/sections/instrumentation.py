"""The instrumentation: channels as recorded, sensors and the DAQ."""

from __future__ import annotations

from typing import Any

from dropkit.report import _data as rd
from dropkit.report._section import Section
from dropkit.report.context import ReportContext
from dropkit.report.schema import I, N, S, arr, d, nul, obj

#: the JSON schema of ``data["instrumentation"]``
SCHEMA = obj(
    "Channels as recorded.",
    channels=arr(obj("One channel name in one section.",
                     section=S, name=S, position=S, quantity=S, unit_in=S,
                     sensor_range_g=d(nul(N), "full scale, g"), fs_hz=N,
                     n_recordings=I,
                     model=d(nul(S), "sensor model (manifest)"),
                     serial=d(nul(S), "sensor serial number (manifest)"),
                     sensitivity=d(nul(S), "sensor sensitivity with its unit (manifest)"),
                     calibration_date=d(nul(S), "last calibration (manifest)")), ""),
    daq=obj("Data acquisition system ([instrumentation.daq] of the manifest).",
            model=nul(S), serial=nul(S),
            settings=arr(obj("One further DAQ key.", key=S, value=S), "")),
    notes=arr(S, ""),
)


def build(ctx: ReportContext) -> dict[str, Any]:
    """The channels of the measured sections' drops."""
    return rd.instrumentation(ctx.measured_infos, ctx.campaign)


SECTION = Section("instrumentation", build=build, schema=SCHEMA)
