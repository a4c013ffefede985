"""The file names of a calibrated parameter set: ``dropkit calibrate --out p.toml`` writes
``p.toml`` (the reference section), ``p.treated.toml`` (the treated section) and
``p.calibration.json`` (the summary), and ``dropkit report --params p.toml`` reads them back.
Pure path functions, below both the studies that write the set and the report that reads it.

Examples
--------
>>> from dropkit.store.paramfiles import summary_path_of, treated_path_of
>>> treated_path_of("out/p.toml").as_posix(), summary_path_of("out/p.toml").as_posix()
('out/p.treated.toml', 'out/p.calibration.json')
"""

from __future__ import annotations

from pathlib import Path


def treated_path_of(out: str | Path) -> Path:
    """The treated section's parameter file beside ``out`` (``<stem>.treated<suffix>``)."""
    out = Path(out)
    return out.with_name(out.stem + ".treated" + (out.suffix or ".toml"))


def summary_path_of(out: str | Path) -> Path:
    """The calibration summary beside ``out`` (``<stem>.calibration.json``): the intervals,
    verdicts and agreement ``dropkit report --params`` shows."""
    out = Path(out)
    return out.with_name(out.stem + ".calibration.json")
