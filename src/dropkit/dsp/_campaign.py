"""From recordings (or a store) to section analyses, campaign analyses and the insertion loss.

Per-recording work (:func:`analyze_recording`) is pure — a function of one ``Recording`` and the
settings — so it can be mapped over recordings by any engine; sections only aggregate.

Processing of one drop (Hou et al. §3–4): the event (:mod:`dropkit.dsp._event`: impacts on
the trigger channel → event window from the first onset, one :class:`WindowSpec` for all → per
position and quantity, first channel of each, band energy levels of the event) → the levels of the
whole pre-trigger and of the record's tail after the event window → per-band SNR with its
confidence bound (:mod:`dropkit.dsp._quality`) → every registered metric
(:mod:`dropkit.dsp.metrics`). A section averages the drops per position (energy mean by
default), flags clipped channels and unrepeatable drops, and summarises each metric (the peak
table, Table 2, among them). One :class:`~dropkit.dsp._settings.AnalysisSettings` fixes it all.

One module because the drivers from one recording to a campaign's insertion loss share their
exclusion, band and summary steps; past 600 lines only through the runnable examples of its
public functions (about 110 of its lines).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from dropkit.dsp._averaging import average_levels
from dropkit.dsp._event import LEVEL_QUANTITIES, drop_event, recording_id
from dropkit.dsp._il import InsertionLoss, insertion_loss
from dropkit.dsp._levels import band_levels
from dropkit.dsp._quality import MIN_TAIL_S, band_snr, noise_spectrum, repeatability, snr_bound
from dropkit.dsp._results import (
    CampaignAnalysis,
    PositionAnalysis,
    RecordingAnalysis,
    SectionAnalysis,
)
from dropkit.dsp._settings import AnalysisSettings
from dropkit.dsp._window import (
    DEFAULT_NOISE_GUARD_S,
    WindowSpec,
    noise_window,
)
from dropkit.dsp.iec61260 import DEFAULT_FMAX_HZ, DEFAULT_FMIN_HZ, Bands, third_octave_bands
from dropkit.dsp.metrics import MetricInput, metrics
from dropkit.errors import AnalysisError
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


def default_bands(fs_hz: float, fmin_hz: float = DEFAULT_FMIN_HZ,
                  fmax_hz: float = DEFAULT_FMAX_HZ) -> Bands:
    """Bands ``fmin_hz`` … ``fmax_hz`` (nominal; default 1 Hz … 3150 Hz), trimmed to those
    whose upper edge lies below ``fs_hz/2``.

    Parameters
    ----------
    fs_hz : float
        Sample rate of the records, Hz.
    fmin_hz, fmax_hz : float
        Nominal frequencies of the first and last band wanted, Hz.

    Returns
    -------
    Bands
        IEC 61260-1 one-third-octave bands; :class:`~dropkit.errors.AnalysisError` if none fits.

    Examples
    --------
    At 2 kHz the 800 Hz band (upper edge 891 Hz) is the last below the 1 kHz Nyquist frequency:

    >>> from dropkit.dsp import default_bands
    >>> default_bands(10_000.0).labels()[-1], len(default_bands(10_000.0))
    ('3150', 36)
    >>> default_bands(2000.0).labels()[-1], len(default_bands(2000.0))
    ('800', 30)
    """
    b = third_octave_bands(fmin_hz, fmax_hz)
    keep = b.upper_hz < fs_hz / 2.0
    if not keep.any():
        raise AnalysisError(f"no one-third-octave band fits below {fs_hz / 2:g} Hz")
    return Bands.from_index(b.index[keep])


def _unpositioned(rec: Recording) -> tuple[str, ...]:
    """Names of the vibration channels left without a level: position ``other``."""
    return tuple(c.name for c in rec.channels
                 if c.quantity in LEVEL_QUANTITIES and c.position == "other")


def analyze_recording(
    rec: Recording,
    *,
    settings: AnalysisSettings | None = None,
    bands: Bands | None = None,
    **changes: Any,
) -> RecordingAnalysis:
    """Impacts, event-window levels, SNR and the registered metrics of one drop record.

    Parameters
    ----------
    rec : Recording
        A drop record (m/s²).
    settings : AnalysisSettings, optional
        Window, impact detector, band method, trigger channel (falls back to ``"best"`` when
        the record has no such channel), SNR threshold … (default ``AnalysisSettings()``).
    bands : Bands, optional
        Default :func:`default_bands` of the record's rate and the settings' band range.
    **changes
        Settings to change (:meth:`AnalysisSettings.replace`: ``window=``, ``method=``, …).

    Returns
    -------
    RecordingAnalysis
        Impacts, event, noise and tail band levels per position, SNR and metrics.

    Examples
    --------
    >>> from dropkit.dsp import analyze_recording, synthetic_drop
    >>> ra = analyze_recording(synthetic_drop(), method="filterbank", fmin_hz=10.0)
    >>> len(ra.impacts), ra.levels["rail"].method, ra.levels["rail"].bands.labels()[0]
    (4, 'filterbank', '10')
    >>> ra.impacts.onsets_s.round(3)
    array([0.2  , 0.287, 0.345, 0.385])
    """
    cfg = (settings or AnalysisSettings()).replace(**changes)
    spec = cfg.window
    bands = bands or default_bands(rec.fs_hz, cfg.fmin_hz, cfg.fmax_hz)
    event = drop_event(rec, settings=cfg, bands=bands)
    rec, imp, win, rows, levels = (event.recording, event.impacts, event.window, event.rows,
                                   event.levels)
    onset = imp.first_onset_s
    # the whole pre-trigger is noise (up to the guard before the onset)
    noise = noise_window(rec, onset_s=onset, length_s=onset)
    tail = _tail(rec, onset_s=onset, window=spec)
    noise_levels, tail_levels, snr = {}, {}, {}
    for pos, row in rows.items():
        ch = rec.channels[row]
        common = {"fs_hz": rec.fs_hz, "bands": bands, "method": cfg.method,
                  "quantity": ch.quantity, "position": pos, "channel": ch.name}
        noise_levels[pos] = band_levels(noise.data[row], clipped=ch.clipped, **common)
        if tail is not None:
            tail_levels[pos] = band_levels(tail[row], **common)
        snr[pos] = band_snr(levels[pos], noise_levels[pos],
                            tail=[tail_levels[pos]] if pos in tail_levels else (),
                            threshold_db=cfg.snr_min_db, guard_s=DEFAULT_NOISE_GUARD_S)
    data = MetricInput(recording=rec, window=win, impacts=imp, levels=levels, rows=rows,
                       settings=cfg)
    drop = rec.meta.get("drop")
    return RecordingAnalysis(
        id=recording_id(rec),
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
        metrics={m.name: m.compute(data) for m in metrics()},
    )


def _tail(rec: Recording, *, onset_s: float, window: WindowSpec) -> np.ndarray | None:
    """The record after the event window (and a guard), each channel minus its mean; None when
    shorter than :data:`~dropkit.dsp._quality.MIN_TAIL_S`."""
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
    settings: AnalysisSettings | None = None,
    excluded: Sequence[str] = (),
    **changes: Any,
) -> SectionAnalysis:
    """Aggregate per-recording analyses of one section (averages, SNR, clipping, the
    registered metrics' summaries: Table 2, …); ``settings`` as the drops were analysed with,
    ``changes`` as in :meth:`AnalysisSettings.replace`."""
    cfg = (settings or AnalysisSettings()).replace(**changes)
    window = cfg.window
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
            "own, or re-ingest a file whose rate was misread with its rate given (reader option "
            "fs_hz)")
    positions: list[str] = []
    for a in analyses:
        positions.extend(p for p in a.levels if p not in positions)
    out: dict[str, PositionAnalysis] = {}
    for p in positions:
        have = [a for a in analyses if p in a.levels]
        ids = [a.id for a in have]
        L = np.vstack([a.levels[p].level_db for a in have])
        avg = average_levels(L, bands=bands, mode=cfg.averaging, confidence=cfg.confidence,
                             drop_ids=ids)
        ev = np.mean([a.levels[p].energy_m2_s3 for a in have], axis=0)
        # one noise spectrum from every drop's pre-trigger and quiet tail
        tails = [a.tail_levels[p] for a in have if p in a.tail_levels]
        ns = noise_spectrum([a.noise_levels[p].energy_m2_s3 for a in have],
                            [a.noise_levels[p].duration_s for a in have],
                            bands=bands,
                            tail_energy=[t.energy_m2_s3 for t in tails],
                            tail_duration_s=[t.duration_s for t in tails])
        snr = snr_bound(ev, ns, event_duration_s=window.length_s, threshold_db=cfg.snr_min_db,
                        guard_s=DEFAULT_NOISE_GUARD_S, n_events=len(have))
        rep = repeatability(L, bands=bands, drop_ids=ids, threshold_db=cfg.repeatability_db)
        first = have[0].levels[p]
        out[p] = PositionAnalysis(
            position=p, levels=avg, snr_db=snr.snr_db, snr_threshold_db=cfg.snr_min_db,
            quantity=first.quantity, reference=first.reference,
            clipped_drops=tuple(a.id for a in have if a.levels[p].clipped),
            repeatability=rep,
            noise_scaled=any(a.snr[p].noise_scaled for a in have), snr=snr,
        )
    ids = [a.id for a in analyses]
    return SectionAnalysis(
        section=section, bands=bands, method=cfg.method, window=window, fs_hz=fs_hz,
        averaging=cfg.averaging, recordings=tuple(analyses), positions=out,
        excluded=tuple(excluded),
        metrics={m.name: m.summarize([a.metrics[m.name] for a in analyses], ids)
                 for m in metrics()},
    )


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
            raise AnalysisError(f"exclude {key!r}: no recording with that id (or id prefix) "
                                f"in this section")
        if len(hits) > 1:
            raise AnalysisError(f"exclude {key!r}: ambiguous id prefix "
                                f"({', '.join(hits[:3])}…)")
        if hits[0] not in out:
            out.append(hits[0])
    return tuple(out)


#: maps :func:`analyze_recording` over stored recordings elsewhere (e.g. Dask workers that
#: load them from the store themselves): (ids, settings, bands, on_recording) → the
#: analyses in the order of ``ids``
RecordingMapper = Callable[[Sequence[str], AnalysisSettings, Bands,
                            Callable[[str], None] | None], Sequence[RecordingAnalysis]]


def _analyze_many(
    section: str,
    ids: Sequence[str],
    load: Callable[[str], Recording],
    *,
    settings: AnalysisSettings,
    exclude: Sequence[str],
    bands: Bands | None,
    on_recording: Callable[[str], None] | None = None,
    mapper: RecordingMapper | None = None,
    fs_hz: Callable[[str], float] | None = None,
) -> SectionAnalysis:
    """Shared body of :func:`analyze_recordings` and :func:`analyze_section`: resolve the
    exclusions, analyse the kept recordings (loaded lazily, or by ``mapper``, the bands then
    from ``fs_hz`` of the first one), summarise."""
    excluded = resolve_exclude(exclude, ids)
    kept = [rid for rid in ids if rid not in excluded]
    if mapper is not None and kept:
        assert fs_hz is not None
        bands = bands or default_bands(fs_hz(kept[0]), settings.fmin_hz, settings.fmax_hz)
        return summarize_section(section, list(mapper(kept, settings, bands, on_recording)),
                                 bands=bands, settings=settings, excluded=excluded)
    analyses = []
    for rid in kept:
        rec = load(rid)
        if bands is None:
            bands = default_bands(rec.fs_hz, settings.fmin_hz, settings.fmax_hz)
        analyses.append(analyze_recording(rec, settings=settings, bands=bands))
        if on_recording is not None:
            on_recording(rid)
    if not analyses:
        raise AnalysisError(f"section {section!r}: every recording was excluded")
    assert bands is not None
    return summarize_section(section, analyses, bands=bands, settings=settings,
                             excluded=excluded)


def analyze_recordings(
    recordings: Iterable[Recording],
    *,
    section: str,
    settings: AnalysisSettings | None = None,
    exclude: Sequence[str] = (),
    bands: Bands | None = None,
    **changes: Any,
) -> SectionAnalysis:
    """Analyse the drops of one section given as Recordings (no store needed).

    Parameters
    ----------
    recordings : iterable of Recording
        The drops of the section (m/s²).
    section : str
        Section name.
    settings : AnalysisSettings, optional
        One set of settings for every drop (default ``AnalysisSettings()``).
    exclude : sequence of str
        Recording ids (``meta["id"]``, or ``section-drop``) or unique id prefixes to leave out;
        an entry matching no recording raises :class:`AnalysisError`.
    bands : Bands, optional
        Default :func:`default_bands` of the first recording's rate.
    **changes
        Settings to change, as in :func:`analyze_recording`.

    Returns
    -------
    SectionAnalysis
        Per-drop analyses and per-position averaged levels, SNR and repeatability.

    Examples
    --------
    >>> from dropkit.dsp import analyze_recordings, synthetic_drop
    >>> drops = [synthetic_drop(drop=i, seed=i) for i in (1, 2, 3)]
    >>> sec = analyze_recordings(drops, section="synthetic", exclude=["synthetic-03"])
    >>> sec.n_drops, sec.excluded, sec.positions["rail"].levels.n_drops
    (2, ('synthetic-03',), 2)
    """
    cfg = (settings or AnalysisSettings()).replace(**changes)
    recs = list(recordings)
    if not recs:
        raise AnalysisError(f"section {section!r}: no recordings")
    by_id = {recording_id(r): r for r in recs}
    return _analyze_many(section, list(by_id), by_id.__getitem__, settings=cfg, exclude=exclude,
                         bands=bands or default_bands(recs[0].fs_hz, cfg.fmin_hz, cfg.fmax_hz))


def analyze_section(
    store: StoreLike,
    section: str,
    *,
    settings: AnalysisSettings | None = None,
    exclude: Sequence[str] = (),
    bands: Bands | None = None,
    on_recording: Callable[[str], None] | None = None,
    mapper: RecordingMapper | None = None,
    **changes: Any,
) -> SectionAnalysis:
    """Analyse every drop of ``section`` in a store (see :func:`analyze_recordings`).

    Parameters
    ----------
    store : Store
        The store (anything with ``recordings``, ``sections`` and ``load``).
    section : str
        Section name.
    settings, exclude, bands, **changes
        As in :func:`analyze_recordings` (``exclude``: ids or unique id prefixes).
    on_recording : callable str → None, optional
        Called with each recording id after it is analysed (progress bars).
    mapper : RecordingMapper, optional
        Analyses the kept recordings by id elsewhere (e.g. on Dask workers); default: each
        loaded with ``store.load`` and analysed here. The bands then follow the catalog's
        sample rate of the first kept recording.

    Returns
    -------
    SectionAnalysis

    Examples
    --------
    Two drops of section ``nomat``, its rail at full amplitude:

    >>> import tempfile
    >>> from dropkit import Store
    >>> from dropkit.dsp import add_synthetic_drops, analyze_section
    >>> tmp = tempfile.TemporaryDirectory()
    >>> store = add_synthetic_drops(Store(tmp.name), {"nomat": 1.0, "mat": 0.5})
    >>> seen = []
    >>> sec = analyze_section(store, "nomat", on_recording=seen.append)
    >>> sec.section, sec.n_drops, len(seen)
    ('nomat', 2, 2)
    >>> analyze_section(store, "x")
    Traceback (most recent call last):
    ...
    dropkit.errors.AnalysisError: store has no recordings in section 'x' (sections: mat, nomat)
    >>> store.close()
    >>> tmp.cleanup()
    """
    infos = [i for i in store.recordings(section=section)]
    if not infos:
        known = ", ".join(store.sections()) or "none"
        raise AnalysisError(f"store has no recordings in section {section!r} (sections: {known})")
    rates = {str(i.id): float(i.fs_hz) for i in infos}
    return _analyze_many(section, list(rates), store.load,
                         settings=(settings or AnalysisSettings()).replace(**changes),
                         exclude=exclude, bands=bands, on_recording=on_recording,
                         mapper=mapper, fs_hz=rates.__getitem__)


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
    settings: AnalysisSettings | None = None,
    bands: Bands | None = None,
    mapper: RecordingMapper | None = None,
    **changes: Any,
) -> CampaignAnalysis:
    """Analyse several sections (default: every section of the store) with one set of settings.

    The bands (unless given) are fixed by the first section so all sections share them.

    Parameters
    ----------
    store : Store
        The store holding the sections.
    sections : sequence of str, optional
        Sections to analyse; default every section of the store.
    exclude, on_recording, settings, bands, mapper, **changes
        As in :func:`analyze_section` (an excluded id belongs to whichever section holds it).

    Returns
    -------
    CampaignAnalysis
        What ``dropkit analyze --json`` prints.

    Examples
    --------
    Two sections of two drops each (:func:`~dropkit.dsp.synthetic.add_synthetic_drops`):

    >>> import tempfile
    >>> from dropkit import Store
    >>> from dropkit.dsp import add_synthetic_drops, analyze_campaign
    >>> tmp = tempfile.TemporaryDirectory()
    >>> store = add_synthetic_drops(Store(tmp.name), {"nomat": 1.0, "mat": 0.5})
    >>> analyze_campaign(store)
    <CampaignAnalysis mat (2 drops), nomat (2 drops); 36 bands 1–3150 Hz>
    >>> store.close()
    >>> tmp.cleanup()
    """
    cfg = (settings or AnalysisSettings()).replace(**changes)
    names = list(sections) if sections else list(store.sections())
    if not names:
        raise AnalysisError("the store holds no sections to analyse")
    excl = _exclude_per_section(store, names, exclude)
    out: dict[str, SectionAnalysis] = {}
    for s in names:
        sa = analyze_section(store, s, settings=cfg, exclude=excl[s], bands=bands,
                             on_recording=on_recording, mapper=mapper)
        bands = bands or sa.bands
        out[s] = sa
    first = next(iter(out.values()))
    return CampaignAnalysis(bands=first.bands, sections=out)


def campaign_sections(store: StoreLike, *, reference: str | None = None,
                      treated: str | None = None) -> tuple[str, str]:
    """Reference and treated section names: given, else from ``store.campaign()``.

    Parameters
    ----------
    store : Store
        Its last ingested campaign manifest may name ``reference_section`` / ``treated_section``.
    reference, treated : str, optional
        Section names that override the manifest's.

    Returns
    -------
    (reference, treated) : tuple of str
        :class:`~dropkit.errors.AnalysisError` when neither names them.

    Examples
    --------
    >>> import tempfile
    >>> from dropkit import Store
    >>> from dropkit.dsp import campaign_sections
    >>> tmp = tempfile.TemporaryDirectory()
    >>> store = Store(tmp.name)  # no manifest ingested: the sections must be given
    >>> campaign_sections(store, reference="nomat", treated="mat")
    ('nomat', 'mat')
    >>> campaign_sections(store)
    Traceback (most recent call last):
    ...
    dropkit.errors.AnalysisError: no reference/treated section given and the campaign manifest ...
    >>> store.close()
    >>> tmp.cleanup()
    """
    camp: Mapping[str, Any] = store.campaign() or {}
    inner = camp.get("campaign") if isinstance(camp.get("campaign"), Mapping) else {}
    ref = reference or camp.get("reference_section") or inner.get("reference_section")
    tr = treated or camp.get("treated_section") or inner.get("treated_section")
    if not ref or not tr:
        raise AnalysisError(
            "no reference/treated section given and the campaign manifest names none "
            "(give the reference and treated sections)")
    return str(ref), str(tr)


def campaign_insertion_loss(
    store: StoreLike,
    *,
    reference: str | None = None,
    treated: str | None = None,
    exclude: Sequence[str] = (),
    on_recording: Callable[[str], None] | None = None,
    settings: AnalysisSettings | None = None,
    bands: Bands | None = None,
    mapper: RecordingMapper | None = None,
    **changes: Any,
) -> InsertionLoss:
    """Insertion loss between two sections of a store (defaults from the campaign manifest);
    the treated section on the reference section's bands.

    Parameters
    ----------
    store : Store
        The store holding both sections.
    reference, treated : str, optional
        Section names; default those of the campaign manifest (:func:`campaign_sections`).
    exclude, on_recording, settings, bands, mapper, **changes
        As in :func:`analyze_section`.

    Returns
    -------
    InsertionLoss
        ``L_reference − L_treated`` per band and position, dB (``dropkit il --json``).

    Examples
    --------
    The ``mat`` drops at half the rail amplitude of the ``nomat`` drops:

    >>> import tempfile
    >>> from dropkit import Store
    >>> from dropkit.dsp import add_synthetic_drops, campaign_insertion_loss
    >>> tmp = tempfile.TemporaryDirectory()
    >>> store = add_synthetic_drops(Store(tmp.name), {"nomat": 1.0, "mat": 0.5})
    >>> il = campaign_insertion_loss(store, reference="nomat", treated="mat")
    >>> k = il.bands.labels().index("100")
    >>> il.n_drops, round(float(il.positions["rail"].il_db[k]), 2)  # 20·lg 2 dB
    ({'nomat': 2, 'mat': 2}, 6.02)
    >>> store.close()
    >>> tmp.cleanup()
    """
    cfg = (settings or AnalysisSettings()).replace(**changes)
    ref, tr = campaign_sections(store, reference=reference, treated=treated)
    excl = _exclude_per_section(store, [ref, tr], exclude)
    a = analyze_section(store, ref, settings=cfg, exclude=excl[ref], bands=bands,
                        on_recording=on_recording, mapper=mapper)
    b = analyze_section(store, tr, settings=cfg, exclude=excl[tr], bands=a.bands,
                        on_recording=on_recording, mapper=mapper)
    return insertion_loss(a, b)
