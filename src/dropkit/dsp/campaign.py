"""From recordings (or a store) to section analyses, campaign analyses and the insertion loss.

Per-recording work (:func:`analyze_recording`) is pure — a function of one ``Recording`` and the
settings — so it can be mapped over recordings by any engine; sections only aggregate.

Processing of one drop (Hou et al. §3–4):
impacts on the trigger channel → event window from the first onset (one :class:`WindowSpec` for
all) → per position and quantity (first channel of each) band energy levels of the event, of the
whole pre-trigger and of the record's tail after the event window → per-band SNR with its
confidence bound (:mod:`dropkit.dsp.quality`). A section averages the drops per position (energy
mean by default), flags clipped channels and unrepeatable drops, and builds the peak table
(Table 2).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from dropkit.dsp.averaging import DEFAULT_CONFIDENCE, average_levels
from dropkit.dsp.iec61260 import DEFAULT_FMAX_HZ, DEFAULT_FMIN_HZ, Bands, third_octave_bands
from dropkit.dsp.il import InsertionLoss, insertion_loss
from dropkit.dsp.impacts import PeakTable, detect_impacts, peak_table
from dropkit.dsp.levels import METHOD_FFT, band_levels
from dropkit.dsp.quality import (
    DEFAULT_REPEATABILITY_DB,
    DEFAULT_SNR_MIN_DB,
    MIN_TAIL_S,
    band_snr,
    noise_spectrum,
    repeatability,
    snr_bound,
)
from dropkit.dsp.results import (
    CampaignAnalysis,
    PositionAnalysis,
    RecordingAnalysis,
    SectionAnalysis,
)
from dropkit.dsp.window import (
    DEFAULT_NOISE_GUARD_S,
    WindowSpec,
    event_window,
    fill_nan,
    noise_window,
)
from dropkit.errors import AnalysisError, DropkitError
from dropkit.recording import Recording

#: recordings of a section share a rate when within this relative difference (dropkit choice:
#: 1 ppm, far above the float noise of rates read from time columns or headers, ~1e-16, yet
#: far below another logger setting; it moves a 10 kHz band edge by 0.01 Hz)
RATE_RTOL = 1e-6


class StoreLike(Protocol):
    """The part of :class:`dropkit.store.Store` the analysis uses."""

    def recordings(self, *, section: str | None = None, position: str | None = None) -> list[Any]:
        ...

    def load(self, id: str) -> Recording:  # noqa: A002
        ...

    def sections(self) -> list[str]:
        ...

    def campaign(self) -> dict | None:
        ...


def default_bands(fs_hz: float) -> Bands:
    """Bands 1 Hz … 3150 Hz, trimmed to those whose upper edge lies below ``fs_hz/2``."""
    b = third_octave_bands(DEFAULT_FMIN_HZ, DEFAULT_FMAX_HZ)
    keep = b.upper_hz < fs_hz / 2.0
    if not keep.any():
        raise AnalysisError(f"no one-third-octave band fits below {fs_hz / 2:g} Hz")
    return Bands.from_index(b.index[keep])


def _recording_id(rec: Recording) -> str:
    rid = rec.meta.get("id")
    if rid:
        return str(rid)
    return f"{rec.meta.get('section', 'section')}-{rec.meta.get('drop', '?')}"


def level_key(position: str, quantity: str) -> str:
    """Key of a channel's levels and IL: the position for acceleration (``"rail"``), else
    position and quantity (``"base_force"``, ``"wheel_displacement"``)."""
    return position if quantity == "acceleration" else f"{position}_{quantity}"


#: quantities whose band levels are taken besides acceleration, at a known position: the ones a
#: computed insertion loss is stated in (force or velocity below a resilient layer, DIN 45673-4,
#: ISO 14837-1) and the wheel's displacement
LEVEL_QUANTITIES = ("acceleration", "velocity", "displacement", "force")


def _position_rows(rec: Recording) -> dict[str, int]:
    """First channel per position and quantity (:func:`level_key`; for acceleration the
    channel ``rec.signal(position)`` returns). A channel of position ``other`` has none: its
    position is unknown (an unmapped or misspelt name), so it has no level and no IL."""
    rows: dict[str, int] = {}
    for i, c in enumerate(rec.channels):
        if c.quantity not in LEVEL_QUANTITIES or c.position == "other":
            continue  # a trigger, voltage or temperature channel has no vibration level
        key = level_key(c.position, c.quantity)
        if key not in rows:
            rows[key] = i
    return rows


def _unpositioned(rec: Recording) -> tuple[str, ...]:
    """Names of the vibration channels left without a level: position ``other``."""
    return tuple(c.name for c in rec.channels
                 if c.quantity in LEVEL_QUANTITIES and c.position == "other")


def analyze_recording(
    rec: Recording,
    *,
    window: WindowSpec | None = None,
    bands: Bands | None = None,
    method: str = METHOD_FFT,
    trigger_channel: str = "rail",
    snr_min_db: float = DEFAULT_SNR_MIN_DB,
) -> RecordingAnalysis:
    """Impacts, event-window levels and SNR of one drop record.

    Parameters
    ----------
    rec : Recording
        A drop record (m/s²).
    window : WindowSpec, optional
        Event window (default ``WindowSpec()``: 0.05 s pre-trigger, 1.0 s long).
    bands : Bands, optional
        Default :func:`default_bands` of the record's rate.
    method : {"fft", "filterbank"}
    trigger_channel : str
        Channel or position to trigger on, or ``"best"``; falls back to ``"best"`` when the record
        has no such channel.
    snr_min_db : float
        SNR threshold of reliable bands, dB.

    Returns
    -------
    RecordingAnalysis
    """
    spec = window or WindowSpec()
    bands = bands or default_bands(rec.fs_hz)
    rec = fill_nan(rec)
    try:
        rec.index(trigger_channel)
        trig = trigger_channel
    except DropkitError:
        trig = "best"
    imp = detect_impacts(rec, channel=trig)
    if not imp.impacts:
        rid = _recording_id(rec)
        raise AnalysisError(f"{rid}: no impact found on {imp.trigger_channel!r} "
                            f"(leave it out with --exclude {rid})")
    onset = imp.first_onset_s
    win = event_window(rec, onset_s=onset, pre_s=spec.pre_s, length_s=spec.length_s)
    # the whole pre-trigger is noise (up to the guard before the onset)
    noise = noise_window(rec, onset_s=onset, length_s=onset)
    tail = _tail(rec, onset_s=onset, window=spec)
    levels, noise_levels, tail_levels, snr = {}, {}, {}, {}
    for pos, row in _position_rows(rec).items():
        ch = rec.channels[row]
        common = {"fs_hz": rec.fs_hz, "bands": bands, "method": method,
                  "quantity": ch.quantity, "position": pos, "channel": ch.name}
        lv = band_levels(win.data[row], clipped=ch.clipped,
                         flags=tuple(f for f in win.flags if f in ("padded", "nan_filled"))
                         + ch.flags, **common)
        nl = band_levels(noise.data[row], clipped=ch.clipped, **common)
        levels[pos], noise_levels[pos] = lv, nl
        if tail is not None:
            tail_levels[pos] = band_levels(tail[row], **common)
        snr[pos] = band_snr(lv, nl, tail=[tail_levels[pos]] if pos in tail_levels else (),
                            threshold_db=snr_min_db, guard_s=DEFAULT_NOISE_GUARD_S)
    drop = rec.meta.get("drop")
    return RecordingAnalysis(
        id=_recording_id(rec),
        section=str(rec.meta.get("section", "")),
        drop=int(drop) if drop is not None else None,
        fs_hz=rec.fs_hz,
        impacts=imp,
        window=spec,
        levels=levels,
        noise_levels=noise_levels,
        snr=snr,
        flags=tuple(win.flags),
        tail_levels=tail_levels,
        unpositioned=_unpositioned(rec),
    )


def _tail(rec: Recording, *, onset_s: float, window: WindowSpec) -> np.ndarray | None:
    """The record after the event window (and a guard), each channel minus its mean; None when
    shorter than :data:`~dropkit.dsp.quality.MIN_TAIL_S`."""
    start = int(round((onset_s - window.pre_s + window.length_s + DEFAULT_NOISE_GUARD_S)
                      * rec.fs_hz))
    if rec.n_samples - start < MIN_TAIL_S * rec.fs_hz:
        return None
    seg = rec.data[:, start:]
    return seg - seg.mean(axis=1, keepdims=True)


def summarize_section(
    section: str,
    analyses: Sequence[RecordingAnalysis],
    *,
    bands: Bands,
    method: str,
    window: WindowSpec,
    averaging: str = "energy",
    confidence: float = DEFAULT_CONFIDENCE,
    snr_min_db: float = DEFAULT_SNR_MIN_DB,
    repeatability_db: float = DEFAULT_REPEATABILITY_DB,
    excluded: Sequence[str] = (),
) -> SectionAnalysis:
    """Aggregate per-recording analyses of one section (averages, SNR, clipping, Table 2)."""
    if not analyses:
        raise AnalysisError(f"section {section!r}: no recordings to analyse")
    fs_hz = analyses[0].fs_hz
    if any(abs(a.fs_hz - fs_hz) > RATE_RTOL * fs_hz for a in analyses):
        by_rate: dict[str, list[str]] = {}
        for a in analyses:
            by_rate.setdefault(f"{a.fs_hz:.9g} Hz", []).append(a.id)
        listed = "; ".join(f"{r}: {', '.join(ids)}" for r, ids in by_rate.items())
        raise AnalysisError(
            f"section {section!r}: recordings at different rates ({listed}; more than "
            f"{RATE_RTOL:.0e} apart): ingest recordings of another rate into a section of their "
            "own, or re-ingest a file whose rate was misread with --fs (manifest: fs_hz)")
    positions: list[str] = []
    for a in analyses:
        positions.extend(p for p in a.levels if p not in positions)
    out: dict[str, PositionAnalysis] = {}
    for p in positions:
        have = [a for a in analyses if p in a.levels]
        ids = [a.id for a in have]
        L = np.vstack([a.levels[p].level_db for a in have])
        avg = average_levels(L, bands=bands, mode=averaging, confidence=confidence, drop_ids=ids)
        ev = np.mean([a.levels[p].energy_m2_s3 for a in have], axis=0)
        # one noise spectrum from every drop's pre-trigger and quiet tail
        tails = [a.tail_levels[p] for a in have if p in a.tail_levels]
        ns = noise_spectrum([a.noise_levels[p].energy_m2_s3 for a in have],
                            [a.noise_levels[p].duration_s for a in have],
                            bands=bands,
                            tail_energy=[t.energy_m2_s3 for t in tails],
                            tail_duration_s=[t.duration_s for t in tails])
        snr = snr_bound(ev, ns, event_duration_s=window.length_s, threshold_db=snr_min_db,
                        guard_s=DEFAULT_NOISE_GUARD_S, n_events=len(have))
        rep = repeatability(L, bands=bands, drop_ids=ids, threshold_db=repeatability_db)
        first = have[0].levels[p]
        out[p] = PositionAnalysis(
            position=p, levels=avg, snr_db=snr.snr_db, snr_threshold_db=snr_min_db,
            quantity=first.quantity, reference=first.reference,
            clipped_drops=tuple(a.id for a in have if a.levels[p].clipped),
            repeatability=rep,
            noise_scaled=any(a.snr[p].noise_scaled for a in have), snr=snr,
        )
    return SectionAnalysis(
        section=section, bands=bands, method=method, window=window, fs_hz=fs_hz,
        averaging=averaging, recordings=tuple(analyses), positions=out,
        peak_table=_positioned(peak_table([a.impacts for a in analyses])),
        excluded=tuple(excluded),
    )


def _positioned(table: PeakTable) -> PeakTable:
    """Table 2 without a row for ``other``: peaks of channels of unknown position, mixed."""
    return PeakTable(rows={p: r for p, r in table.rows.items() if p != "other"})


def resolve_exclude(exclude: Sequence[str], ids: Sequence[str]) -> tuple[str, ...]:
    """The recording ids ``exclude`` names, each given as an id or a unique id prefix (as
    ``dropkit show`` accepts); :class:`AnalysisError` naming any unknown or ambiguous entry."""
    out: list[str] = []
    for key in exclude:
        key = str(key)
        if key in ids:
            hits = [key]
        else:
            hits = [i for i in ids if i.startswith(key)]
        if not hits:
            raise AnalysisError(f"--exclude {key!r}: no recording with that id (or id prefix) "
                                f"in this section")
        if len(hits) > 1:
            raise AnalysisError(f"--exclude {key!r}: ambiguous id prefix "
                                f"({', '.join(hits[:3])}…)")
        if hits[0] not in out:
            out.append(hits[0])
    return tuple(out)


def _analyze_many(
    section: str,
    ids: Sequence[str],
    load: Callable[[str], Recording],
    *,
    exclude: Sequence[str],
    window: WindowSpec | None,
    bands: Bands | None,
    method: str,
    averaging: str,
    confidence: float,
    trigger_channel: str,
    snr_min_db: float,
    repeatability_db: float,
    on_recording: Callable[[str], None] | None = None,
) -> SectionAnalysis:
    """Shared body of :func:`analyze_recordings` and :func:`analyze_section`: resolve the
    exclusions, analyse the kept recordings (loaded lazily), summarise."""
    spec = window or WindowSpec()
    excluded = resolve_exclude(exclude, ids)
    analyses = []
    for rid in ids:
        if rid in excluded:
            continue
        rec = load(rid)
        if bands is None:
            bands = default_bands(rec.fs_hz)
        analyses.append(analyze_recording(rec, window=spec, bands=bands, method=method,
                                          trigger_channel=trigger_channel,
                                          snr_min_db=snr_min_db))
        if on_recording is not None:
            on_recording(rid)
    if not analyses:
        raise AnalysisError(f"section {section!r}: every recording was excluded")
    assert bands is not None
    return summarize_section(section, analyses, bands=bands, method=method, window=spec,
                             averaging=averaging, confidence=confidence, snr_min_db=snr_min_db,
                             repeatability_db=repeatability_db, excluded=excluded)


def analyze_recordings(
    recordings: Iterable[Recording],
    *,
    section: str,
    exclude: Sequence[str] = (),
    window: WindowSpec | None = None,
    bands: Bands | None = None,
    method: str = METHOD_FFT,
    averaging: str = "energy",
    confidence: float = DEFAULT_CONFIDENCE,
    trigger_channel: str = "rail",
    snr_min_db: float = DEFAULT_SNR_MIN_DB,
    repeatability_db: float = DEFAULT_REPEATABILITY_DB,
) -> SectionAnalysis:
    """Analyse the drops of one section given as Recordings (no store needed).

    ``exclude`` lists recording ids (``meta["id"]``, or ``section-drop``) or unique id prefixes
    to leave out; an entry matching no recording raises :class:`AnalysisError`.
    """
    recs = list(recordings)
    if not recs:
        raise AnalysisError(f"section {section!r}: no recordings")
    by_id = {_recording_id(r): r for r in recs}
    return _analyze_many(section, list(by_id), by_id.__getitem__, exclude=exclude,
                         window=window, bands=bands or default_bands(recs[0].fs_hz),
                         method=method, averaging=averaging, confidence=confidence,
                         trigger_channel=trigger_channel, snr_min_db=snr_min_db,
                         repeatability_db=repeatability_db)


def analyze_section(
    store: StoreLike,
    section: str,
    *,
    exclude: Sequence[str] = (),
    window: WindowSpec | None = None,
    bands: Bands | None = None,
    method: str = METHOD_FFT,
    averaging: str = "energy",
    confidence: float = DEFAULT_CONFIDENCE,
    trigger_channel: str = "rail",
    snr_min_db: float = DEFAULT_SNR_MIN_DB,
    repeatability_db: float = DEFAULT_REPEATABILITY_DB,
    on_recording: Callable[[str], None] | None = None,
) -> SectionAnalysis:
    """Analyse every drop of ``section`` in a store (see :func:`analyze_recordings`).

    ``exclude`` lists recording ids (or unique id prefixes) to leave out — an unknown one raises
    :class:`AnalysisError`; ``on_recording`` is called with each id after it is analysed
    (progress bars).
    """
    infos = [i for i in store.recordings(section=section)]
    if not infos:
        known = ", ".join(store.sections()) or "none"
        raise AnalysisError(f"store has no recordings in section {section!r} (sections: {known})")
    return _analyze_many(section, [str(i.id) for i in infos], store.load, exclude=exclude,
                         window=window, bands=bands, method=method, averaging=averaging,
                         confidence=confidence, trigger_channel=trigger_channel,
                         snr_min_db=snr_min_db, repeatability_db=repeatability_db,
                         on_recording=on_recording)


def _exclude_per_section(store: StoreLike, names: Sequence[str], exclude: Sequence[str]
                         ) -> dict[str, tuple[str, ...]]:
    """Resolve ``exclude`` (ids or unique prefixes) against the recordings of all ``names``
    together — an id belongs to one section — and split it per section."""
    ids = {s: [str(i.id) for i in store.recordings(section=s)] for s in names}
    resolved = set(resolve_exclude(exclude, [i for v in ids.values() for i in v]))
    return {s: tuple(i for i in v if i in resolved) for s, v in ids.items()}


def analyze_campaign(
    store: StoreLike,
    *,
    sections: Sequence[str] | None = None,
    exclude: Sequence[str] = (),
    on_recording: Callable[[str], None] | None = None,
    **settings: Any,
) -> CampaignAnalysis:
    """Analyse several sections (default: every section of the store) with one set of settings.

    ``settings`` are passed to :func:`analyze_section` (``window``, ``bands``, ``method``, …);
    the bands are fixed by the first section so all sections share them.
    """
    names = list(sections) if sections else list(store.sections())
    if not names:
        raise AnalysisError("the store holds no sections to analyse")
    excl = _exclude_per_section(store, names, exclude)
    out: dict[str, SectionAnalysis] = {}
    for s in names:
        sa = analyze_section(store, s, exclude=excl[s], on_recording=on_recording, **settings)
        settings.setdefault("bands", sa.bands)
        out[s] = sa
    first = next(iter(out.values()))
    return CampaignAnalysis(bands=first.bands, sections=out)


def campaign_sections(store: StoreLike, *, reference: str | None = None,
                      treated: str | None = None) -> tuple[str, str]:
    """Reference and treated section names: given, else from ``store.campaign()``."""
    camp: Mapping[str, Any] = store.campaign() or {}
    inner = camp.get("campaign") if isinstance(camp.get("campaign"), Mapping) else {}
    ref = reference or camp.get("reference_section") or inner.get("reference_section")
    tr = treated or camp.get("treated_section") or inner.get("treated_section")
    if not ref or not tr:
        raise AnalysisError(
            "no reference/treated section given and the campaign manifest names none "
            "(use --reference S --treated S)")
    return str(ref), str(tr)


def campaign_insertion_loss(
    store: StoreLike,
    *,
    reference: str | None = None,
    treated: str | None = None,
    exclude: Sequence[str] = (),
    on_recording: Callable[[str], None] | None = None,
    **settings: Any,
) -> InsertionLoss:
    """Insertion loss between two sections of a store (defaults from the campaign manifest)."""
    ref, tr = campaign_sections(store, reference=reference, treated=treated)
    excl = _exclude_per_section(store, [ref, tr], exclude)
    a = analyze_section(store, ref, exclude=excl[ref], on_recording=on_recording, **settings)
    settings.setdefault("bands", a.bands)
    b = analyze_section(store, tr, exclude=excl[tr], on_recording=on_recording, **settings)
    return insertion_loss(a, b)
