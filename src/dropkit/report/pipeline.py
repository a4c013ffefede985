"""``dropkit report`` as a Python function: store → DSP (→ simulator) → template data → PDF.

The measured insertion loss is ``dsp.insertion_loss(...)`` of the store's reference and treated
sections, and its ``to_dict()`` (= ``dropkit il --json``) is what the report prints. The
prediction is the same DSP run on predicted sections: either sections already in the store
(``predicted_reference`` / ``predicted_treated``, e.g. written by ``dropkit simulate``) or, when
none are given, drops simulated here with the shipped parameter set (kept in memory, not added
to the store; the report says so).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dropkit.errors import DropkitError, ReportError
from dropkit.options import ReportStatus, check_option
from dropkit.plot import figures as fg
from dropkit.report import criteria as crit
from dropkit.report import data as rd
from dropkit.report import quality as rq
from dropkit.report.calibration import calibration_section
from dropkit.report.provenance import InputFile, provenance

#: acceleration positions compared between sections
TRACK_POSITIONS: tuple[str, ...] = ("rail", "sleeper", "ballast")

#: receptance peaks reported by Hou et al. (Section 2.2.5, Figures 5–7), Hz
PAPER_RECEPTANCE_PEAKS_HZ: tuple[float, ...] = (51.7, 149.3, 1570.8)

#: time-history plot: from 5 ms before to 60 ms after the first impact onset
TIME_PRE_S, TIME_POST_S = 0.005, 0.060
#: Welch segment for the PSD comparison plots (resolution 1/segment = 5 Hz)
PSD_SEGMENT_S = 0.2

#: margin added before and after the DSP window in a simulated record, s
SIM_PRE_MARGIN_S = 0.05

Progress = Callable[[str], None]


@dataclass(frozen=True)
class ReportRequest:
    """What to report on (the CLI options; see ``dropkit report --help``)."""

    store: Path
    out: Path
    reference: str | None = None
    treated: str | None = None
    predicted_reference: str | None = None
    predicted_treated: str | None = None
    criteria: Path | None = None
    template: Path | None = None
    fmax_hz: float = 600.0
    date: str | None = None
    status: ReportStatus = "draft"
    prepared: str | None = None
    checked: str | None = None
    approved: str | None = None
    number: str | None = None
    revision: str | None = None
    title: str | None = None
    command: str = "dropkit report"
    exclude: tuple[str, ...] = ()
    pre_s: float | None = None        # event window as `dropkit il --pre/--length`, s;
    length_s: float | None = None     # None: the DSP defaults
    export_data: Path | None = None   # also write data.json + figures/ here (template authors)
    study: str | None = None          # Monte Carlo study id: its predicted band in the IL figure
    params: Path | None = None        # calibrated parameter file (dropkit calibrate --out)


@dataclass(frozen=True)
class ReportOutcome:
    """What :func:`build_report` produced; ``timings_s`` per step, s."""

    path: Path
    n_bytes: int
    overall: str | None
    simulated: bool
    timings_s: Mapping[str, float] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"path": str(self.path), "n_bytes": self.n_bytes, "overall": self.overall,
                "simulated": self.simulated, "timings_s": dict(self.timings_s),
                "warnings": list(self.warnings)}


# -- input checks (one-line errors naming what is missing) ---------------------------------------
def open_store(path: Path):  # noqa: ANN201 - dropkit.store.Store
    from dropkit.store import Store

    path = Path(path)
    if not path.is_dir():
        raise ReportError(f"store {path} not found (give --store DIR or set DROPKIT_STORE)")
    return Store(path)


def resolve_sections(req: ReportRequest, campaign: Mapping[str, Any] | None) -> tuple[str, str]:
    c = rd.campaign_keys(campaign)
    ref = req.reference or c.get("reference_section")
    trt = req.treated or c.get("treated_section")
    if not ref:
        raise ReportError("no reference section: give --reference or set reference_section "
                          "in the campaign manifest")
    if not trt:
        raise ReportError("no treated section: give --treated or set treated_section in the "
                          "campaign manifest")
    if ref == trt:
        raise ReportError(f"reference and treated section are the same ({ref!r})")
    return str(ref), str(trt)


def accel_positions(infos: Sequence[Any]) -> set[str]:
    return {ch.position for i in infos for ch in i.channels
            if ch.quantity == "acceleration" and ch.position in TRACK_POSITIONS}


def check_sections(store: Any, sections: Sequence[tuple[str, str]]) -> dict[str, list[Any]]:
    """Catalog entries per section; raises when a section is missing or holds no drops."""
    known = store.sections()
    campaign_secs = set((store.campaign() or {}).get("sections") or {})
    out = {}
    for role, s in sections:
        infos = store.recordings(section=s)
        if not infos:
            if s in known or s in campaign_secs:
                raise ReportError(f"{role} section {s!r} has no drops in the store {store.root}")
            have = ", ".join(known) or "none"
            raise ReportError(f"{role} section {s!r} is not in the store {store.root} "
                              f"(sections: {have})")
        out[s] = infos
    return out


def check_positions(ref: str, trt: str, infos: Mapping[str, Sequence[Any]]) -> list[str]:
    """Positions measured in both sections; raises when one is measured in one section only."""
    a, b = accel_positions(infos[ref]), accel_positions(infos[trt])
    for p in TRACK_POSITIONS:
        if (p in a) != (p in b):
            only, other = (ref, trt) if p in a else (trt, ref)
            raise ReportError(f"position {p!r} is measured in section {only!r} only, not in "
                              f"{other!r}: the insertion loss needs it in both")
    common = [p for p in TRACK_POSITIONS if p in a]
    if not common:
        raise ReportError(f"sections {ref!r} and {trt!r} have no rail, sleeper or ballast "
                          "acceleration channel")
    return common


# -- prediction ---------------------------------------------------------------------------------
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
                        params_path: Path | None = None) -> Prediction:
    """Simulate one drop without and one with the mat and run the DSP: with the shipped
    parameters, or with a calibrated file (its ``.treated`` twin for the treated section)."""
    from dropkit import dsp, sim

    try:
        simulate = sim.simulate_drop
    except (AttributeError, ImportError):  # the time-domain simulator is not installed
        raise ReportError("no predicted sections given (--predicted-reference/--predicted-"
                          "treated) and the simulator is not available in this build") from None
    params = sim.load_params(params_path)
    treated_params = params
    if params_path is not None:
        from dropkit.studies.calibrate import check_calibration_set, treated_path_of

        check_calibration_set(params_path)
        twin = treated_path_of(params_path)
        treated_params = sim.load_params(twin) if twin.is_file() else params
    # the record starts at rest before the first contact, like a DAQ pre-trigger: leave the
    # DSP's pre-trigger plus a margin for its onset look-back, and a tail after the window
    pre_trigger_s = float(window.pre_s) + SIM_PRE_MARGIN_S
    duration_s = pre_trigger_s + float(window.length_s) + SIM_PRE_MARGIN_S
    analyses, n_modes, dt_s = {}, None, None
    for mat, name in ((False, "sim-nomat"), (True, "sim-mat")):
        on_step(f"simulating the drop {'with' if mat else 'without'} mat")
        run = simulate(treated_params if mat else params, mat=mat, duration_s=duration_s,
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
        trt_with = (f"its treated-section twin {twin}" if twin.is_file()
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
    from dropkit import dsp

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
        from dropkit import sim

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
    try:
        # the function from its module: ``sim.receptance`` turns into the submodule once that
        # is imported (a lazy-export name equal to its module's name)
        from dropkit.sim.receptance import receptance as fn
    except ImportError:  # the simulator's receptance module is not installed
        return [], "Receptance not available in this dropkit build: model validation not shown."
    freq = np.geomspace(10.0, 3000.0, 400)
    r = fn(params, mat=False, at="midspan", freq_hz=freq)
    peaks = [float(f) for f in getattr(r, "peaks_hz", ())][:3]
    return peaks, ("Receptance of the model (no mat, mid-span between sleepers) by direct "
                   "solution of the full FE system, 10–3000 Hz. The simulator's test suite "
                   "verifies the model against closed forms (single- and two-DOF limits, "
                   "pinned–pinned frequency, Hertz impact) and the modal solution against the "
                   "direct one. The paper's third peak (1570.8 Hz) is close to an Euler–Bernoulli "
                   "rail; a Timoshenko rail gives a lower pinned–pinned frequency.")


# -- figures -------------------------------------------------------------------------------------
def _first_onset(section: Any, rec_id: str) -> float | None:
    for r in section.recordings:
        if r.id == rec_id and r.impacts.impacts:
            return float(r.impacts.impacts[0].onset_s)
    return None


def measured_figures(
    store: Any, ref: Any, trt: Any, *, il: Mapping[str, Any], pred: Prediction,
    positions: Sequence[str], fmax_hz: float, interval_label: str,
    labels: Mapping[str, str] | None = None, study_band: Any = None,
) -> tuple[dict[str, bytes], dict[str, Any]]:
    """The four result figures (SVG) and their ``results.figures`` entries; ``labels`` names the
    sections in legends (the manifest's labels; the section name otherwise); ``study_band``
    (:class:`dropkit.studies.band.PredictedBand`) adds a Monte Carlo band to the IL figure."""
    labels = dict(labels or {})
    from dropkit import dsp

    time_traces: dict[str, dict[str, fg.Trace]] = {p: {} for p in positions}
    psd: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = {p: {} for p in positions}
    for sec in (ref, trt):
        win = sec.window
        sums: dict[str, np.ndarray] = {}
        freq = None
        for k, ra in enumerate(sec.recordings):
            onset = _first_onset(sec, ra.id)
            if onset is None:
                continue
            rec = store.load(ra.id)
            ev = dsp.event_window(rec, onset_s=onset, pre_s=win.pre_s, length_s=win.length_s)
            for p in positions:
                x = ev.signal(p)
                sp = dsp.welch_psd(x, fs_hz=ev.fs_hz, segment_s=min(PSD_SEGMENT_S,
                                                                    win.length_s / 2))
                freq = np.asarray(sp.freq_hz)
                sums[p] = sums.get(p, 0.0) + np.asarray(sp.values)
                if k == 0:
                    i0 = int(round((win.pre_s - TIME_PRE_S) * ev.fs_hz))
                    i1 = int(round((win.pre_s + TIME_POST_S) * ev.fs_hz))
                    seg = x[max(i0, 0):i1]
                    t = np.arange(seg.size) / ev.fs_hz - TIME_PRE_S
                    time_traces[p][sec.section] = fg.Trace(t, seg)
        n = max(1, sum(1 for ra in sec.recordings if _first_onset(sec, ra.id) is not None))
        for p in positions:
            if p in sums:
                psd[p][sec.section] = (freq, sums[p] / n)
    r, t = ref.section, trt.section
    lab = {"reference_label": labels.get(r, r), "treated_label": labels.get(t, t)}
    figs = {
        "time.svg": fg.time_history_figure(
            [fg.TimePanel(p, time_traces[p].get(r), time_traces[p].get(t)) for p in positions],
            **lab),
    }
    psd_panels = [fg.PsdPanel(p, psd[p][r][0], psd[p][r][1], psd[p][t][1]) for p in positions
                  if r in psd[p] and t in psd[p]]
    if psd_panels:
        figs["psd.svg"] = fg.psd_figure(psd_panels, **lab)
    mask = rd.band_mask(il, fmax_hz=fmax_hz)
    bands = [b for b, keep in zip(il["bands"], mask, strict=True) if keep]
    fc = np.array([b["centre_hz"] for b in bands], dtype=float)

    def arr(v: Sequence[Any]) -> np.ndarray:
        return np.array([np.nan if x is None else x for x, keep in zip(v, mask, strict=True)
                         if keep], dtype=float)

    def ok(sec: Any, p: str) -> np.ndarray:
        return np.array([bool(x) for x, keep in zip(sec.positions[p].reliable, mask,
                                                     strict=True) if keep])

    figs["levels.svg"] = fg.levels_figure(
        [fg.LevelsPanel(p, fc, arr(il["positions"][p]["reference_level_db"]),
                        arr(il["positions"][p]["treated_level_db"]),
                        lower_hz=np.array([b["lower_hz"] for b in bands]),
                        upper_hz=np.array([b["upper_hz"] for b in bands]),
                        reliable=ok(ref, p) & ok(trt, p)) for p in positions], **lab)
    panels = []
    for p in positions:
        m = il["positions"][p]
        pr = None
        if p in pred.il["positions"]:
            pr = crit.align_bands(il, pred.il, p)[mask]
        panels.append(fg.IlPanel(
            p, fc, np.array([b["lower_hz"] for b in bands]),
            np.array([b["upper_hz"] for b in bands]),
            arr(m["il_db"]), arr(m["low_db"]), arr(m["high_db"]),
            np.array([x for x, keep in zip(m["reliable"], mask, strict=True) if keep]), pr))
    bands_mc = None
    if study_band is not None:
        nominal = np.array([b["nominal_hz"] for b in bands], dtype=float)
        bands_mc = {p: study_band.on_bands(p, nominal) for p in positions
                    if p in study_band.positions}
    figs["il.svg"] = fg.il_figure(panels, fmax_hz=fmax_hz, interval_label=interval_label,
                                  predicted_bands=bands_mc,
                                  band_label=study_band.label if study_band else "")
    entries = {
        "time": {"file": "figures/time.svg", "caption": (
            f"First impact of the first drop per position: {lab['reference_label']} "
            f"(reference, {r}) and {lab['treated_label']} (treated, {t}); "
            "acceleration in m/s², DC removed.")},
        "psd": {"file": "figures/psd.svg", "caption": (
            f"Power spectral density of the event window (Welch, {PSD_SEGMENT_S:g} s Hann "
            "segments, mean over drops), cf. Hou et al. Figures 13–15.")} if psd_panels else None,
        "levels": {"file": "figures/levels.svg", "caption": (
            "One-third-octave energy levels per position, dB re 1 µm/s² (section means). Grey "
            "bands: unreliable in either section (Section 5.2).")},
        "il": {"file": "figures/il.svg", "caption": (
            f"Insertion loss measured ({interval_label}, shaded) and predicted, 0–{fmax_hz:g} Hz. "
            "Grey bands: unreliable (Section 5.2). Pale background: 20–100 Hz, where DIN SPEC "
            "45673-3 treats a drop-test insertion loss (a relative comparison of the two "
            "sections) as reliable; dotted lines at 10 and 200 Hz bound the range it allows at "
            "most, over which the comparison with the model is judged; outside it the "
            "comparison is informative only (Section 7).")},
    }
    return figs, entries


def noise_durations(*sections: Any) -> dict[str, dict[str, float]]:
    """Per section, the noise record its drops had, s: ``pre_trigger_s``, the mean over drops of
    the record time before the onset (noise stretch plus the guard), the quantity
    ``required_pre_trigger_s`` of :func:`dropkit.dsp.quality.snr_bound` is stated in; and
    ``noise_s``, the shortest pre-trigger plus quiet tail of its drops and positions."""
    from dropkit.dsp.window import DEFAULT_NOISE_GUARD_S

    out = {}
    for sec in sections:
        pre = [min(lv.duration_s for lv in r.noise_levels.values()) for r in sec.recordings
               if r.noise_levels]
        ts = [b.noise_duration_s for r in sec.recordings for b in r.snr.values()]
        held = {}
        if pre:
            held["pre_trigger_s"] = float(np.mean(pre)) + DEFAULT_NOISE_GUARD_S
        if ts:
            held["noise_s"] = float(min(ts))
        if held:
            out[sec.section] = held
    return out


# -- the whole report ----------------------------------------------------------------------------
def _test_dates(infos: Sequence[Any], campaign: Mapping[str, Any] | None) -> tuple[str, ...]:
    c = rd.campaign_keys(campaign)
    given = c.get("test_dates") or c.get("date")
    if given:
        return tuple(str(x) for x in (given if isinstance(given, list) else [given]))
    return tuple(sorted({i.t0.date().isoformat() for i in infos if i.t0 is not None}))


@dataclass(frozen=True)
class AssembledReport:
    """Everything the renderer needs: template data, figures (SVG by name), the creation time
    and the template folder; plus the overall verdict and the step timings, s."""

    data: Mapping[str, Any]
    figures: Mapping[str, bytes]
    timestamp: Any
    template: Path
    overall: str | None
    simulated: bool
    timings_s: Mapping[str, float]


def assemble_report(req: ReportRequest, *, on_step: Progress | None = None) -> AssembledReport:
    """Check the inputs, run the DSP (and the simulator) and build the template data."""
    import time

    from dropkit import dsp
    from dropkit.report import render

    step = on_step or (lambda _msg: None)
    timings: dict[str, float] = {}
    t_all = time.perf_counter()
    ts = render.timestamp_from(req.date)
    issue_date = ts.date().isoformat()
    check_option("status", req.status, ReportStatus)
    template = render.default_template_dir() if req.template is None else Path(req.template)
    if not (template / render.TEMPLATE_MAIN).is_file():
        raise ReportError(f"template folder {template} has no {render.TEMPLATE_MAIN}")

    step("checking the store")
    store = open_store(req.store)
    campaign = store.campaign()
    ref_name, trt_name = resolve_sections(req, campaign)
    pairs = [("reference", ref_name), ("treated", trt_name)]
    if bool(req.predicted_reference) != bool(req.predicted_treated):
        raise ReportError("give both --predicted-reference and --predicted-treated, or neither "
                          "(then the prediction is simulated)")
    if req.params is not None and req.predicted_reference:
        raise ReportError("give --params (simulate the prediction with it) or predicted "
                          "sections, not both")
    if req.params is not None and not Path(req.params).is_file():
        raise ReportError(f"--params {req.params}: no such parameter file")
    if req.predicted_reference:
        pairs += [("predicted reference", req.predicted_reference),
                  ("predicted treated", str(req.predicted_treated))]
    infos = check_sections(store, pairs)
    excluded = set(req.exclude)
    for role, name in pairs[:2]:
        if all(i.id in excluded for i in infos[name]):
            raise ReportError(f"{role} section {name!r}: every drop is excluded (--exclude)")
    positions = check_positions(ref_name, trt_name, infos)
    if req.criteria is not None:
        cset = crit.load_criteria(req.criteria, fmax_hz=req.fmax_hz)
    else:
        cset = crit.criteria_from_campaign(campaign, fmax_hz=req.fmax_hz)

    t0 = time.perf_counter()
    window = None
    if req.pre_s is not None or req.length_s is not None:
        from dropkit.dsp.window import DEFAULT_LENGTH_S, DEFAULT_PRE_S

        window = dsp.WindowSpec(pre_s=DEFAULT_PRE_S if req.pre_s is None else req.pre_s,
                                length_s=DEFAULT_LENGTH_S if req.length_s is None
                                else req.length_s)
    step(f"analysing {ref_name}")
    ref = dsp.analyze_section(store, ref_name, exclude=req.exclude, window=window)
    step(f"analysing {trt_name}")
    # as dsp.campaign_insertion_loss (= `dropkit il`): the treated section on the reference bands
    trt = dsp.analyze_section(store, trt_name, exclude=req.exclude, bands=ref.bands,
                              window=ref.window)
    for s in (ref, trt):
        if s.n_drops == 0:
            raise ReportError(f"section {s.section!r} has no drops left after exclusions")
    il_obj = dsp.insertion_loss(ref, trt)
    il = il_obj.to_dict()
    if il.get("missing_positions"):
        raise ReportError(f"position(s) {', '.join(il['missing_positions'])} measured in one "
                          "section only")
    timings["analysis"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    if req.predicted_reference:
        pred = stored_prediction(store, req.predicted_reference, str(req.predicted_treated),
                                 infos=infos, bands=ref.bands, window=ref.window,
                                 on_step=step)
    else:
        pred = simulate_prediction(window=ref.window, bands=ref.bands, on_step=step,
                                   params_path=req.params)
    peaks_hz, validation = receptance_peaks(pred.track_params, step)
    timings["prediction"] = time.perf_counter() - t0

    step("assessing the acceptance criteria")
    assessment = crit.evaluate(cset, measured=il, predicted=pred.il)
    interval = il.get("interval") or {}
    conf = interval.get("confidence")
    interval_label = f"{100 * conf:g} % interval" if conf is not None else "interval"

    t0 = time.perf_counter()
    step("drawing the figures")
    study_band = None
    if req.study:
        from dropkit.studies.band import predicted_band

        study_band = predicted_band(req.store, req.study)
    labels = {n: str(rd.section_label(campaign, n) or n) for n in (ref_name, trt_name)}
    figs, fig_entries = measured_figures(store, ref, trt, il=il, pred=pred, positions=positions,
                                         fmax_hz=req.fmax_hz, interval_label=interval_label,
                                         labels=labels, study_band=study_band)
    timings["figures"] = time.perf_counter() - t0

    c = rd.campaign_keys(campaign)
    all_infos = [i for s in (ref_name, trt_name) for i in infos[s]]
    meta = rd.ReportMeta(
        title=req.title or str(c.get("title") or "Insertion loss of a ballast mat by wheelset "
                                                 "drop test"),
        subtitle=f"Measured and predicted insertion loss, 0–{req.fmax_hz:g} Hz",
        number=req.number or str(c.get("report_number") or f"DK-{c.get('id') or 'campaign'}"),
        revision=req.revision or str(c.get("revision") or "0"),
        status=req.status, issue_date=issue_date, site=str(c.get("site") or "not stated"),
        test_dates=_test_dates(all_infos, campaign), campaign_id=c.get("id"),
        laboratory=c.get("laboratory"), client=c.get("client"),
    )
    ilr = rd.il_results(il, pred.il, fmax_hz=req.fmax_hz, interval_label=interval_label)
    ref_d, trt_d = ref.to_dict(), trt.to_dict()
    notes = [ilr["valid_range"]["statement"]]
    if pred.simulated_here:
        notes.append(pred.source)
    data = {
        "schema_version": rd.SCHEMA_VERSION,
        "report": meta.to_dict(),
        "summary": rd.summary(assessment, notes=notes),
        "test_object": rd.test_object(campaign, reference=ref_d, treated=trt_d),
        "procedure": rd.procedure(campaign, il=il, sections=[ref_d, trt_d], positions=positions),
        "instrumentation": rd.instrumentation(all_infos, campaign),
        "quality": rq.quality(all_infos, [ref_d, trt_d], positions=positions,
                              fmax_hz=req.fmax_hz, noise_duration_s=noise_durations(ref, trt)),
        "results": {
            "figures": fig_entries,
            "peaks": rd.peaks(ref_d, trt_d, positions=positions),
            "levels": rd.levels(il, positions=positions, fmax_hz=req.fmax_hz,
                                reference=ref_name, treated=trt_name,
                                sections={ref_name: ref_d, trt_name: trt_d}),
            "predicted_source": pred.source,
            "il": ilr,
        },
        "agreement": rd.agreement(ilr, cset, predicted_available=True,
                                  assessment=assessment),
        "model": rd.clean({
            "simulated_here": pred.simulated_here, "source": pred.source,
            "sections": {"reference": pred.sections[0], "treated": pred.sections[1]},
            "params": pred.params, "params_sha256": pred.params_sha256,
            "n_modes": pred.n_modes, "dt_s": pred.dt_s,
            "receptance_peaks_hz": peaks_hz, "paper_peaks_hz": list(PAPER_RECEPTANCE_PEAKS_HZ),
            "validation": validation,
        }),
        "calibration": calibration_section(req.params),
        "provenance": provenance(
            inputs=list(dict.fromkeys(
                [InputFile(i.source, i.sha256, i.section, i.drop) for i in all_infos]
                + list(pred.inputs))),
            store=req.store, command=req.command, generated=issue_date),
        "signoff": rd.signoff(prepared=req.prepared, checked=req.checked,
                              approved=req.approved, campaign=campaign),
    }
    timings["assemble"] = time.perf_counter() - t_all
    return AssembledReport(data=data, figures=figs, timestamp=ts, template=template,
                           overall=assessment.overall, simulated=pred.simulated_here,
                           timings_s=timings)


def build_report(req: ReportRequest, *, on_step: Progress | None = None) -> ReportOutcome:
    """Produce the PDF at ``req.out``; every failure is a one-line :class:`DropkitError`."""
    import time

    from dropkit.report import render

    t_all = time.perf_counter()
    a = assemble_report(req, on_step=on_step)
    if req.export_data is not None:
        try:
            render.export_build(req.export_data, a.data, a.figures)
        except OSError as exc:
            raise ReportError(f"cannot write the template data to {req.export_data}: "
                              f"{exc.strerror or exc}") from None
    (on_step or (lambda _msg: None))("rendering the PDF")
    t0 = time.perf_counter()
    try:
        res = render.render_pdf(a.data, figures=a.figures, out=req.out, timestamp=a.timestamp,
                                template_dir=a.template)
    except DropkitError:
        raise
    except OSError as exc:
        full = render.no_space_message(exc, Path(req.out).parent, f"on the device of {req.out}")
        raise ReportError(f"cannot write {req.out}: {full or exc.strerror or exc}") from None
    except ValueError as exc:
        raise ReportError(f"cannot write {req.out}: {exc}") from None
    timings = {**a.timings_s, "render": time.perf_counter() - t0,
               "total": time.perf_counter() - t_all}
    return ReportOutcome(path=res.path, n_bytes=res.n_bytes, overall=a.overall,
                         simulated=a.simulated, timings_s=timings, warnings=res.warnings)
