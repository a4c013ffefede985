"""Typed results of the analysis of recordings, sections and campaigns (each with ``to_dict()``).

``CampaignAnalysis.to_dict()`` is what ``dropkit analyze --json`` prints;
``InsertionLoss.to_dict()`` (in :mod:`dropkit.dsp._il`) is ``dropkit il --json``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dropkit.dsp._averaging import AveragedLevels, nan_to_none
from dropkit.dsp._impacts import Impacts, PeakTable
from dropkit.dsp._levels import (
    LEVEL_REFERENCES,
    METHOD_DESCRIPTIONS,
    REFERENCE_ACCEL_M_S2,
    BandLevels,
    reference_dict,
    reference_text,
)
from dropkit.dsp._quality import REASON_CLIPPED, REASON_SNR_LOW, BandSNR, Repeatability
from dropkit.dsp._window import WindowSpec
from dropkit.dsp.iec61260 import Bands
from dropkit.dsp.metrics import metrics
from dropkit.options import Averaging, Method
from dropkit.tables import UNRELIABLE_NOTE, Col, Table, fmt, mark


# -- shared by the reprs and tables of the results (and of InsertionLoss in dsp.il) --------------
def bands_text(bands: Bands) -> str:
    """``"36 bands 1–3150 Hz"`` (nominal frequencies)."""
    if len(bands) == 0:
        return "no bands"
    return f"{len(bands)} bands {bands.nominal_hz[0]:g}–{bands.nominal_hz[-1]:g} Hz"


def reliable_text(reliable: np.ndarray) -> str:
    """``"23/36 reliable"``."""
    r = np.asarray(reliable, dtype=bool)
    return f"{int(r.sum())}/{r.size} reliable"


def band_frame(bands: Bands, columns: Mapping[str, Any], **constant: Any) -> Any:
    """A pandas DataFrame, one row per band: the band's nominal, centre and edge frequencies
    (Hz), the per-band ``columns`` and the ``constant`` ones (e.g. ``section``, ``position``)."""
    import pandas as pd

    n = len(bands)
    data = {**{k: [v] * n for k, v in constant.items()},
            "nominal_hz": bands.nominal_hz, "centre_hz": bands.centre_hz,
            "lower_hz": bands.lower_hz, "upper_hz": bands.upper_hz,
            **{k: np.asarray(v) for k, v in columns.items()}}
    return pd.DataFrame(data)


#: the order level tables are printed in: acceleration first
QUANTITY_ORDER = tuple(LEVEL_REFERENCES)
#: the ``level`` entry of a result: what its levels are (each position's reference is its own)
LEVEL_TEXT = ("energy level L_E = 10 lg(E/(x0^2 * 1 s)) dB, x0 = the position's "
              "level_reference (ISO 1683: 1e-6 m/s^2, 1e-9 m/s, 1e-12 m, 1e-6 N)")


def concat_frames(frames: list[Any]) -> Any:
    """The DataFrames one below the other (an empty DataFrame for none)."""
    import pandas as pd

    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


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
        :func:`dropkit.dsp._event.level_key`: ``rail``, …, ``base_force``).
    noise_levels : mapping position → BandLevels
        Levels of the whole pre-trigger (up to the guard before the onset).
    snr : mapping position → BandSNR
    tail_levels : mapping position → BandLevels
        Levels of the record's tail after the event window (empty when there is none).
    flags : tuple of str
        Recording and window flags (``"salvaged"``, ``"padded"``, …).
    unpositioned : tuple of str
        Vibration channels of position ``other`` (no level: the position is unknown).
    metrics : mapping name → value
        Per-drop value of each registered metric (:mod:`dropkit.dsp.metrics`).

    Examples
    --------
    The synthetic drop (10 kHz, 1.5 s, impacts from 0.2 s) in the default 1 s window: the
    pre-trigger noise runs up to 0.01 s before the onset, the tail from the window's end:

    >>> from dropkit.dsp import analyze_recording, synthetic_drop
    >>> ra = analyze_recording(synthetic_drop())
    >>> ra
    <RecordingAnalysis synthetic-01 synthetic drop 1: 4 impacts, rail, sleeper, ballast>
    >>> list(ra.levels), ra.levels["rail"].duration_s, round(ra.noise_levels["rail"].duration_s, 2)
    (['rail', 'sleeper', 'ballast'], 1.0, 0.19)
    >>> round(ra.tail_levels["rail"].duration_s, 2), list(ra.metrics)
    (0.34, ['peak_table'])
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
    tail_levels: Mapping[str, BandLevels] = field(default_factory=dict)
    unpositioned: tuple[str, ...] = ()
    metrics: Mapping[str, Any] = field(default_factory=dict)

    @property
    def clipped_positions(self) -> tuple[str, ...]:
        return tuple(p for p, lv in self.levels.items() if lv.clipped)

    def __repr__(self) -> str:
        clipped = f"; clipped: {', '.join(self.clipped_positions)}" if self.clipped_positions \
            else ""
        return (f"<RecordingAnalysis {self.id} {self.section} drop {self.drop}: "
                f"{len(self.impacts)} impacts, {', '.join(self.levels)}{clipped}>")

    def to_pandas(self) -> Any:
        """Per position and band: event level L_E, L_eq (dB re ``level_re``, the position's
        reference), SNR (dB) and reliability, with ``recording_id``, ``section`` and ``drop``."""
        frames = [band_frame(lv.bands, {"level_db": lv.level_db, "leq_db": lv.leq_db,
                                        "snr_db": self.snr[p].snr_db,
                                        "reliable": self.snr[p].reliable},
                             recording_id=self.id, section=self.section, drop=self.drop,
                             position=p, level_re=lv.reference_text)
                  for p, lv in self.levels.items()]
        return concat_frames(frames)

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
            "unpositioned": list(self.unpositioned),
            "positions": {
                p: {
                    "channel": lv.channel,
                    "level_reference": reference_dict(lv.quantity, lv.reference),
                    "clipped": lv.clipped,
                    "level_db": nan_to_none(lv.level_db),
                    "leq_db": nan_to_none(lv.leq_db),
                    **self.snr[p].to_dict(),
                }
                for p, lv in self.levels.items()
            },
            **_metrics_json(self.metrics, drop=True),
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
        Section SNR per band: mean event energy against the noise power pooled over every drop's
        pre-trigger and quiet tail and the neighbouring bands, dB
        (:func:`dropkit.dsp._quality.snr_bound`).
    reliable : ndarray of bool
        The SNR's lower confidence bound reaches ``snr_threshold_db`` and the position is not
        clipped.
    clipped_drops : tuple of str
        Ids of the drops whose channel at this position was clipped.
    repeatability : Repeatability
    noise_scaled : bool
        At least one drop's noise estimate was shorter than the window (energy per second used).
    snr : BandSNR, optional
        The bound, reasons and required pre-trigger behind ``reliable``.
    quantity : str
        What the levels are of (``"acceleration"``, ``"force"``, …).
    reference : float
        Their reference in the quantity's SI unit (ISO 1683, :mod:`dropkit.dsp._levels`).

    Examples
    --------
    Two synthetic drops, the second one's ballast channel flagged as clipped: no ballast band
    is reliable then.

    >>> from dropkit.dsp import analyze_recordings, synthetic_drop
    >>> drops = [synthetic_drop(drop=1), synthetic_drop(drop=2, seed=2, clipped=("ballast",))]
    >>> sec = analyze_recordings(drops, section="synthetic")
    >>> rail, ballast = sec.positions["rail"], sec.positions["ballast"]
    >>> rail
    <PositionAnalysis rail: energy mean of 2 drops, 36 bands 1–3150 Hz, 36/36 reliable>
    >>> ballast.clipped_drops, bool(ballast.reliable.any()), rail.quantity, rail.reference
    (('synthetic-02',), False, 'acceleration', 1e-06)
    """

    position: str
    levels: AveragedLevels
    snr_db: np.ndarray
    snr_threshold_db: float
    clipped_drops: tuple[str, ...]
    repeatability: Repeatability
    noise_scaled: bool
    snr: BandSNR | None = None
    quantity: str = "acceleration"
    reference: float = REFERENCE_ACCEL_M_S2

    @property
    def reference_text(self) -> str:
        """``"1e-6 m/s²"``: what the levels are re."""
        return reference_text(self.quantity, self.reference)

    @property
    def clipped(self) -> bool:
        return bool(self.clipped_drops)

    @property
    def reliable(self) -> np.ndarray:
        ok = self.snr.reliable if self.snr is not None else self.snr_db >= self.snr_threshold_db
        return ok & (not self.clipped)

    @property
    def reasons(self) -> tuple[str | None, ...]:
        """Why each band is unreliable (``"clipped"`` first), None where it is reliable."""
        if self.clipped:
            return (REASON_CLIPPED,) * self.snr_db.size
        if self.snr is not None:
            return self.snr.reasons
        return tuple(None if ok else REASON_SNR_LOW for ok in self.reliable)

    def __repr__(self) -> str:
        lv = self.levels
        return (f"<PositionAnalysis {self.position}: {lv.mode} mean of {lv.n_drops} drops, "
                f"{bands_text(lv.bands)}, {reliable_text(self.reliable)}"
                f"{', clipped' if self.clipped else ''}>")

    def to_pandas(self) -> Any:
        """Per band: mean level, spread, interval (dB re ``level_re``), SNR (dB) and
        reliability."""
        lv = self.levels
        return band_frame(lv.bands, {"level_db": lv.level_db, "spread_db": lv.spread_db,
                                     "low_db": lv.low_db, "high_db": lv.high_db,
                                     "snr_db": self.snr_db, "reliable": self.reliable},
                          position=self.position, n_drops=lv.n_drops,
                          level_re=self.reference_text)

    def to_dict(self) -> dict[str, Any]:
        lv = self.levels
        return {
            "n_drops": lv.n_drops,
            "drop_ids": list(lv.drop_ids),
            "level_reference": reference_dict(self.quantity, self.reference),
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
            "reliability_reason": list(self.reasons),
            **({} if self.snr is None else {
                "snr_low_db": nan_to_none(self.snr.snr_low_db),
                "required_pre_trigger_s": nan_to_none(self.snr.required_pre_trigger_s),
                "noise_dof": nan_to_none(self.snr.noise_dof),
                "noise_confidence": self.snr.confidence,
                "noise_duration_s": self.snr.noise_duration_s}),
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
    excluded : tuple of str
        Ids left out on request.
    metrics : mapping name → value
        Section summary of each registered metric (:mod:`dropkit.dsp.metrics`), among them
        ``peak_table`` (Hou et al. Table 2).

    Examples
    --------
    >>> from dropkit.dsp import analyze_recordings, synthetic_drop
    >>> sec = analyze_recordings([synthetic_drop(drop=i, seed=i) for i in (1, 2)],
    ...                          section="synthetic")
    >>> sec
    <SectionAnalysis synthetic: 2 drops, fft, energy mean, 36 bands 1–3150 Hz, window 0.05 + 1 s...>
    >>> [r.id for r in sec.recordings], round(sec.metrics["peak_table"].rows["rail"].ratio, 2)
    (['synthetic-01', 'synthetic-02'], 1.8)
    """

    section: str
    bands: Bands
    method: Method
    window: WindowSpec
    fs_hz: float
    averaging: Averaging
    recordings: tuple[RecordingAnalysis, ...]
    positions: Mapping[str, PositionAnalysis]
    excluded: tuple[str, ...] = field(default=())
    metrics: Mapping[str, Any] = field(default_factory=dict)

    @property
    def peak_table(self) -> PeakTable:
        """Hou et al. Table 2 of the section (the ``peak_table`` metric)."""
        return self.metrics["peak_table"]

    @property
    def n_drops(self) -> int:
        return len(self.recordings)

    @property
    def drop_ids(self) -> tuple[str, ...]:
        return tuple(r.id for r in self.recordings)

    def __repr__(self) -> str:
        pos = ", ".join(f"{p} ({reliable_text(pa.reliable)})" for p, pa in self.positions.items())
        return (f"<SectionAnalysis {self.section}: {self.n_drops} drops, {self.method}, "
                f"{self.averaging} mean, {bands_text(self.bands)}, window "
                f"{self.window.pre_s:g} + {self.window.length_s:g} s; {pos}>")

    def to_pandas(self) -> Any:
        """The section means: one row per position and band (``section`` column included)."""
        return concat_frames([pa.to_pandas().assign(section=self.section)
                              for pa in self.positions.values()])

    def drops_to_pandas(self) -> Any:
        """Every drop's event levels: one row per drop, position and band, with
        ``recording_id``, ``section`` and ``drop`` (what ``dropkit analyze --save`` stores)."""
        return concat_frames([r.to_pandas() for r in self.recordings])

    def metric_rows(self) -> list[dict[str, Any]]:
        """Every metric's table rows (:attr:`Metric.rows <dropkit.dsp.metrics.Metric.rows>`),
        each with ``section``, ``metric`` and ``unit`` first (CSV, Parquet, pandas)."""
        return [{"section": self.section, "metric": m.name, "unit": m.unit, **row}
                for m in metrics() if m.name in self.metrics
                for row in m.rows(self.metrics[m.name])]

    def plot(self, ax: Any = None, *, position: str | None = None) -> Any:
        """Mean levels per position (matplotlib; unreliable bands greyed); returns the Axes."""
        from dropkit.plot import section_levels

        return section_levels(self, ax, position=position)

    def to_dict(self) -> dict[str, Any]:
        return {
            "section": self.section,
            "n_drops": self.n_drops,
            "drop_ids": list(self.drop_ids),
            "excluded": list(self.excluded),
            "method": self.method,
            "method_description": METHOD_DESCRIPTIONS[self.method],
            "level": LEVEL_TEXT,
            "averaging": self.averaging,
            "window": self.window.to_dict(),
            "fs_hz": self.fs_hz,
            "bands": self.bands.records(),
            "positions": {p: pa.to_dict() for p, pa in self.positions.items()},
            **_metrics_json(self.metrics, drop=False),
        }


def _metrics_json(values: Mapping[str, Any], *, drop: bool) -> dict[str, Any]:
    """The registered metrics' JSON entries of a recording (``drop``) or a section."""
    out = {}
    for m in metrics():
        to_json = m.drop_json if drop else m.section_json
        if m.name in values and to_json is not None:
            out[m.name] = to_json(values[m.name])
    return out


def _drops_text(counts: Mapping[str, int]) -> str:
    """``"5 drops"`` when every position has as many, else ``"drops: rail 2, sleeper 5"``."""
    if len(set(counts.values())) == 1:
        k = next(iter(counts.values()))
        return f"{k} drop{'' if k == 1 else 's'}"
    return "drops: " + ", ".join(f"{p} {k}" for p, k in counts.items())


def drop_count_warnings(section: SectionAnalysis,
                        positions: Sequence[str] | None = None) -> list[str]:
    """What a mean over fewer drops than the section has must say: per position measured in
    only some drops, how many (the mean is of those); in fewer than two, that it has no
    interval; and the recordings whose vibration channels have position ``other`` (no level)."""
    n, name = section.n_drops, section.section
    out = [f"{name}: 1 drop only: no interval (2 or more drops needed)"] if n < 2 else []
    for p in section.positions if positions is None else positions:
        k = section.positions[p].levels.n_drops
        if k < n:
            out.append(f"{name}/{p}: in {k} of {n} drops only; "
                       + ("no interval (2 or more drops needed)" if k < 2
                          else f"its mean is of those {k}"))
    unpos = [f"{r.id} ({', '.join(r.unpositioned)})" for r in section.recordings
             if r.unpositioned]
    if unpos:
        more = f" and {len(unpos) - 5} more" if len(unpos) > 5 else ""
        out.append(f"{name}: channels of position 'other' have no level: "
                   f"{'; '.join(unpos[:5])}{more} (give them a position: "
                   "ingest with the channel_map hint NAME=POSITION, or the manifest)")
    return out


@dataclass(frozen=True)
class CampaignAnalysis:
    """Sections analysed together (``dropkit analyze``).

    Attributes
    ----------
    bands : Bands
        The bands every section shares.
    sections : mapping name → SectionAnalysis

    Examples
    --------
    >>> from dropkit.dsp import analyze_recordings, synthetic_drop
    >>> sec = analyze_recordings([synthetic_drop(drop=i, seed=i) for i in (1, 2)],
    ...                          section="synthetic")
    >>> from dropkit.dsp import CampaignAnalysis
    >>> CampaignAnalysis(bands=sec.bands, sections={"synthetic": sec})
    <CampaignAnalysis synthetic (2 drops); 36 bands 1–3150 Hz>
    """

    bands: Bands
    sections: Mapping[str, SectionAnalysis]

    def __repr__(self) -> str:
        secs = ", ".join(f"{n} ({s.n_drops} drops)" for n, s in self.sections.items())
        return f"<CampaignAnalysis {secs}; {bands_text(self.bands)}>"

    def to_pandas(self) -> Any:
        """The section means of every section (see :meth:`SectionAnalysis.to_pandas`)."""
        return concat_frames([s.to_pandas() for s in self.sections.values()])

    def metrics_to_pandas(self) -> Any:
        """Every section's metric rows (see :meth:`SectionAnalysis.metric_rows`)."""
        import pandas as pd

        return pd.DataFrame([r for s in self.sections.values() for r in s.metric_rows()])

    def drops_to_pandas(self) -> Any:
        """Every drop of every section (see :meth:`SectionAnalysis.drops_to_pandas`)."""
        return concat_frames([s.drops_to_pandas() for s in self.sections.values()])

    def tables(self) -> list[Table]:
        """What ``dropkit analyze`` prints: the impacts of every recording, then per section
        the registered metrics' tables (Hou et al. Table 2 among them) and the mean levels
        (unreliable bands marked)."""
        d = self.to_dict()
        rows = []
        for r in d["recordings"]:
            first = r["impacts"][0]["peaks"] if r["impacts"] else {}
            rows.append([r["id"], r["section"], "" if r["drop"] is None else str(r["drop"]),
                         str(r["n_impacts"]), " ".join(f"{i['onset_s']:.4f}" for i in r["impacts"]),
                         ", ".join(f"{p} {v:.1f}" for p, v in first.items()),
                         ", ".join([*r["flags"], *(f"{p} clipped" for p in r["clipped"])])])
        out = [Table("impacts (first peak per position, m/s²)",
                     ["id", "section", "drop", Col("impacts", True), "onsets [s]",
                      "1st peak [m/s²]", "flags"], rows)]
        for name, s in d["sections"].items():
            sa = self.sections[name]
            out.extend(m.text_table(name, sa.metrics[m.name]) for m in metrics()
                       if m.name in sa.metrics)
            pos = s["positions"]
            by_ref: dict[str, list[str]] = {}  # one table per reference: one unit per table
            for p, v in sorted(pos.items(), key=lambda kv: QUANTITY_ORDER.index(
                    kv[1]["level_reference"]["quantity"])):
                by_ref.setdefault(v["level_reference"]["text"], []).append(p)
            for ref, ps in by_ref.items():
                out.append(Table(
                    f"section {name}: {s['averaging']}-mean energy level L_E, dB re {ref} "
                    f"({s['method']}, {_drops_text({p: pos[p]['n_drops'] for p in ps})})",
                    ["band [Hz]", *(Col(f"{p} [dB]", True) for p in ps)],
                    [[f"{b['nominal_hz']:g}",
                      *(mark(fmt(pos[p]["level_db"][i]), pos[p]["reliable"][i]) for p in ps)]
                     for i, b in enumerate(s["bands"])],
                    notes=[UNRELIABLE_NOTE]))
        return out

    def warnings(self) -> list[str]:
        """Per section and position: drops without the position's channel
        (:func:`drop_count_warnings`), drops off the median (repeatability) and clipped
        drops."""
        out = []
        for name, s in self.sections.items():
            out.extend(drop_count_warnings(s))
            for p, pa in s.positions.items():
                rep = pa.repeatability
                if rep.flagged:
                    out.append(f"{name}/{p}: drops deviating > {rep.threshold_db:g} dB from the "
                               f"median: {', '.join(rep.flagged)}")
                if pa.clipped:
                    out.append(f"{name}/{p}: clipped in {', '.join(pa.clipped_drops)}")
        return out

    def to_dict(self) -> dict[str, Any]:
        recs = [r.to_dict() for s in self.sections.values() for r in s.recordings]
        return {
            "bands": self.bands.records(),
            "recordings": recs,
            "sections": {name: s.to_dict() for name, s in self.sections.items()},
        }
