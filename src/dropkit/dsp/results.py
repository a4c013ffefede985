"""Typed results of the analysis of recordings, sections and campaigns (each with ``to_dict()``).

``CampaignAnalysis.to_dict()`` is what ``dropkit analyze --json`` prints;
``InsertionLoss.to_dict()`` (in :mod:`dropkit.dsp.il`) is ``dropkit il --json``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dropkit.dsp.averaging import AveragedLevels, nan_to_none
from dropkit.dsp.iec61260 import Bands
from dropkit.dsp.impacts import Impacts, PeakTable
from dropkit.dsp.levels import METHOD_DESCRIPTIONS, BandLevels
from dropkit.dsp.quality import BandSNR, Repeatability
from dropkit.dsp.window import WindowSpec


@dataclass(frozen=True)
class RecordingAnalysis:
    """Impacts, event-window band levels and SNR of one recording (one drop).

    Attributes
    ----------
    id, section : str
    drop : int or None
    fs_hz : float
    impacts : Impacts
    window : WindowSpec
    levels : mapping position → BandLevels
        Event levels (first channel per position and quantity, keyed by
        :func:`dropkit.dsp.campaign.level_key`: ``rail``, …, ``base_force``).
    noise_levels : mapping position → BandLevels
    snr : mapping position → BandSNR
    flags : tuple of str
        Recording and window flags (``"salvaged"``, ``"padded"``, …).
    """

    id: str
    section: str
    drop: int | None
    fs_hz: float
    impacts: Impacts
    window: WindowSpec
    levels: Mapping[str, BandLevels]
    noise_levels: Mapping[str, BandLevels]
    snr: Mapping[str, BandSNR]
    flags: tuple[str, ...] = ()

    @property
    def clipped_positions(self) -> tuple[str, ...]:
        return tuple(p for p, lv in self.levels.items() if lv.clipped)

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "section": self.section,
            "drop": self.drop,
            "fs_hz": self.fs_hz,
            "flags": list(self.flags),
            "trigger_channel": self.impacts.trigger_channel,
            "noise_sigma_m_s2": self.impacts.noise_sigma_m_s2,
            "n_impacts": len(self.impacts),
            # Impact.to_dict(): onset_s and peaks {position: peak_m_s2}, plus the
            # per-impact clipped positions
            "impacts": [i.to_dict() for i in self.impacts.impacts],
            "clipped": list(self.clipped_positions),
            "positions": {
                p: {
                    "channel": lv.channel,
                    "clipped": lv.clipped,
                    "level_db": nan_to_none(lv.level_db),
                    "leq_db": nan_to_none(lv.leq_db),
                    "snr_db": nan_to_none(self.snr[p].snr_db),
                    "reliable": [bool(v) for v in self.snr[p].reliable],
                    "noise_scaled": self.snr[p].noise_scaled,
                }
                for p, lv in self.levels.items()
            },
        }


@dataclass(frozen=True)
class PositionAnalysis:
    """One position of one section: averaged levels, SNR, clipping and repeatability.

    Attributes
    ----------
    position : str
    levels : AveragedLevels
        Energy levels L_E of the drops and their mean (mode as chosen).
    snr_db : ndarray
        Section SNR per band: mean event energy against mean (length-scaled) noise energy, dB.
    reliable : ndarray of bool
        ``snr_db >= snr_threshold_db`` and the position is not clipped.
    clipped_drops : tuple of str
        Ids of the drops whose channel at this position was clipped.
    repeatability : Repeatability
    noise_scaled : bool
        At least one drop's noise estimate was shorter than the window (energy per second used).
    """

    position: str
    levels: AveragedLevels
    snr_db: np.ndarray
    snr_threshold_db: float
    clipped_drops: tuple[str, ...]
    repeatability: Repeatability
    noise_scaled: bool

    @property
    def clipped(self) -> bool:
        return bool(self.clipped_drops)

    @property
    def reliable(self) -> np.ndarray:
        ok = self.snr_db >= self.snr_threshold_db
        return ok & (not self.clipped)

    def to_dict(self) -> dict[str, Any]:
        lv = self.levels
        return {
            "n_drops": lv.n_drops,
            "drop_ids": list(lv.drop_ids),
            "averaging": lv.mode,
            "level_db": nan_to_none(lv.level_db),
            "spread_db": nan_to_none(lv.spread_db),
            "low_db": nan_to_none(lv.low_db),
            "high_db": nan_to_none(lv.high_db),
            "confidence": lv.confidence,
            "per_drop_db": [nan_to_none(r) for r in lv.per_drop_db],
            "snr_db": nan_to_none(self.snr_db),
            "snr_threshold_db": self.snr_threshold_db,
            "noise_scaled": self.noise_scaled,
            "reliable": [bool(v) for v in self.reliable],
            "clipped": self.clipped,
            "clipped_drops": list(self.clipped_drops),
            "repeatability": self.repeatability.to_dict(),
        }


@dataclass(frozen=True)
class SectionAnalysis:
    """All drops of one section analysed the same way.

    Attributes
    ----------
    section : str
    bands : Bands
    method : str
        Band method (``"fft"`` / ``"filterbank"``).
    window : WindowSpec
        The one window all drops were cut with.
    fs_hz : float
    averaging : str
    recordings : tuple of RecordingAnalysis
    positions : mapping position → PositionAnalysis
    peak_table : PeakTable
        Hou et al. Table 2 for this section.
    excluded : tuple of str
        Ids left out on request.
    """

    section: str
    bands: Bands
    method: str
    window: WindowSpec
    fs_hz: float
    averaging: str
    recordings: tuple[RecordingAnalysis, ...]
    positions: Mapping[str, PositionAnalysis]
    peak_table: PeakTable
    excluded: tuple[str, ...] = field(default=())

    @property
    def n_drops(self) -> int:
        return len(self.recordings)

    @property
    def drop_ids(self) -> tuple[str, ...]:
        return tuple(r.id for r in self.recordings)

    def to_dict(self) -> dict[str, Any]:
        return {
            "section": self.section,
            "n_drops": self.n_drops,
            "drop_ids": list(self.drop_ids),
            "excluded": list(self.excluded),
            "method": self.method,
            "method_description": METHOD_DESCRIPTIONS[self.method],
            "level": "energy level L_E = 10 lg(E/(a0^2 * 1 s)) dB, a0 = 1e-6 m/s^2",
            "averaging": self.averaging,
            "window": self.window.to_dict(),
            "fs_hz": self.fs_hz,
            "bands": self.bands.records(),
            "positions": {p: pa.to_dict() for p, pa in self.positions.items()},
            "peak_table": self.peak_table.to_dict(),
        }


@dataclass(frozen=True)
class CampaignAnalysis:
    """Sections analysed together (``dropkit analyze``)."""

    bands: Bands
    sections: Mapping[str, SectionAnalysis]

    def to_dict(self) -> dict[str, Any]:
        recs = [r.to_dict() for s in self.sections.values() for r in s.recordings]
        return {
            "bands": self.bands.records(),
            "recordings": recs,
            "sections": {name: s.to_dict() for name, s in self.sections.items()},
        }
