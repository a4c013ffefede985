"""``dropkit report`` as a Python function: store → DSP (→ simulator) → template data → PDF.

The measured insertion loss is ``dsp.insertion_loss(...)`` of the store's reference and treated
sections, and its ``to_dict()`` (= ``dropkit il --json``) is what the report prints. The
prediction is the same DSP run on predicted sections: either sections already in the store
(``predicted_reference`` / ``predicted_treated``, e.g. written by ``dropkit simulate``) or, when
none are given, drops simulated here with the shipped parameter set (kept in memory, not added
to the store; the report says so).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dropkit.errors import DropkitError, ReportError
from dropkit.options import ReportStatus, check_option
from dropkit.report import _criteria as crit
from dropkit.report import _data as rd
from dropkit.report._prediction import (
    Progress,
    receptance_peaks,
    simulate_prediction,
    stored_prediction,
)
from dropkit.report._section import sections_of, with_needs
from dropkit.report.context import ReportContext
from dropkit.store._paramfiles import read_calibration_set

#: acceleration positions compared between sections
TRACK_POSITIONS: tuple[str, ...] = ("rail", "sleeper", "ballast")


@dataclass(frozen=True)
class ReportRequest:
    """What to report on: the options of ``dropkit report`` (see its ``--help``).

    Attributes
    ----------
    store : Path or str
        The store: a folder, or an ``s3://bucket/prefix`` URL (its catalog from
        :func:`~dropkit.store._campaigns.store_scope`).
    out : Path
        The PDF to write.
    reference, treated : str, optional
        Measured sections (default: the manifest's ``reference_section`` / ``treated_section``).
    predicted_reference, predicted_treated : str, optional
        Stored predicted sections (both or neither; neither: the prediction is simulated).
    criteria : Path, optional
        Acceptance criteria TOML (default: the manifest's criteria tables).
    template : Path, optional
        Template folder with ``report.typ`` (default: the bundled template).
    fmax_hz : float
        Upper end of the insertion-loss comparison, Hz.
    date : str, optional
        Issue date YYYY-MM-DD (default: ``SOURCE_DATE_EPOCH``, else today); fixes the PDF bytes.
    status : {"draft", "final"}
        Report status.
    prepared, checked, approved, number, revision, title : str, optional
        Sign-off names and the report's number, revision and title.
    command : str
        The command line recorded in the provenance.
    exclude : tuple of str
        Recording ids (or unique prefixes) left out of the analysis.
    pre_s, length_s : float, optional
        Event window before the impact and its length, s (None: the DSP defaults).
    export_data : Path, optional
        Also write ``data.json`` and ``figures/`` here (for template authors).
    study : str, optional
        Monte Carlo study id: its predicted 5–95 % band in the IL figure.
    params : Path, optional
        Calibrated parameter file (``dropkit calibrate --out``) to simulate the prediction with.

    Examples
    --------
    >>> from pathlib import Path
    >>> from dropkit.report import ReportRequest
    >>> req = ReportRequest(store=Path("dropkit-store"), out=Path("reports/report.pdf"),
    ...                     reference="nomat", treated="mat", fmax_hz=400.0)
    >>> req.fmax_hz, req.status, req.criteria is None
    (400.0, 'draft', True)
    """

    store: Path | str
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
    """What :func:`build_report` produced (``dropkit report --json``).

    Attributes
    ----------
    path : Path
        The PDF written.
    n_bytes : int
        Its size, bytes.
    overall, simulated
        As in :class:`AssembledReport`.
    timings_s : mapping of str to float
        The wall times of :class:`AssembledReport`, and ``render`` and ``total``, s.
    warnings : tuple of str
        Typst warnings (one line each).

    Examples
    --------
    >>> from pathlib import Path
    >>> from dropkit.report import ReportOutcome
    >>> out = ReportOutcome(path=Path("report.pdf"), n_bytes=51200, overall="PASS",
    ...                     simulated=True, timings_s={"render": 0.8})
    >>> out.to_dict()["overall"], out.to_dict()["path"]
    ('PASS', 'report.pdf')
    """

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
def open_store(path: Path | str):  # noqa: ANN201 - dropkit.store.Store
    from dropkit.store import Store
    from dropkit.store._objects import is_url

    if is_url(str(path)):  # an object store: kept as its URL (a Path would cut "s3://")
        return Store.existing(str(path))
    path = Path(path)
    if not path.is_dir():
        raise ReportError(f"store {path} not found (give the store option or set DROPKIT_STORE)")
    return Store(path)


def resolve_sections(req: ReportRequest, campaign: Mapping[str, Any] | None) -> tuple[str, str]:
    c = rd.campaign_keys(campaign)
    ref = req.reference or c.get("reference_section")
    trt = req.treated or c.get("treated_section")
    if not ref:
        raise ReportError("no reference section: give the reference option or set "
                          "reference_section in the campaign manifest")
    if not trt:
        raise ReportError("no treated section: give the treated option or set "
                          "treated_section in the campaign manifest")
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
                raise ReportError(f"{role} section {s!r} has no drops in the store {store.url}")
            have = ", ".join(known) or "none"
            raise ReportError(f"{role} section {s!r} is not in the store {store.url} "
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


# -- the whole report ----------------------------------------------------------------------------
def _test_dates(infos: Sequence[Any], campaign: Mapping[str, Any] | None) -> tuple[str, ...]:
    c = rd.campaign_keys(campaign)
    given = c.get("test_dates") or c.get("date")
    if given:
        return tuple(str(x) for x in (given if isinstance(given, list) else [given]))
    return tuple(sorted({i.t0.date().isoformat() for i in infos if i.t0 is not None}))


def _report_meta(ctx: ReportContext) -> rd.ReportMeta:
    """``report`` of the template data: title, number, status and dates."""
    req, campaign = ctx.request, ctx.campaign
    c = rd.campaign_keys(campaign)
    return rd.ReportMeta(
        title=req.title or str(c.get("title") or "Insertion loss of a ballast mat by wheelset "
                                                 "drop test"),
        subtitle=f"Measured and predicted insertion loss, 0–{req.fmax_hz:g} Hz",
        number=req.number or str(c.get("report_number") or f"DK-{c.get('id') or 'campaign'}"),
        revision=req.revision or str(c.get("revision") or "0"),
        status=req.status, issue_date=ctx.issue_date, site=str(c.get("site") or "not stated"),
        test_dates=_test_dates(ctx.measured_infos, campaign), campaign_id=c.get("id"),
        laboratory=c.get("laboratory"), client=c.get("client"),
    )


@dataclass(frozen=True)
class AssembledReport:
    """Everything the renderer needs, as :func:`assemble_report` returns it.

    Attributes
    ----------
    data : mapping
        The template data (``dropkit/report/schema.json``).
    figures : mapping of str to bytes
        SVG files by name.
    timestamp : datetime
        The creation time written into the PDF (UTC).
    template : Path
        The template folder.
    overall : str or None
        The overall verdict (PASS / FAIL / INCONCLUSIVE), None without criteria.
    simulated : bool
        True when the prediction was simulated for this report.
    timings_s : mapping of str to float
        Wall time per step, s.
    section_files : mapping of str to Path
        The Typst file of each report section by name.

    Examples
    --------
    >>> from datetime import UTC, datetime
    >>> from pathlib import Path
    >>> from dropkit.report import AssembledReport
    >>> a = AssembledReport(data={"schema_version": 1}, figures={}, simulated=False,
    ...                     timestamp=datetime(2026, 1, 5, tzinfo=UTC), template=Path("t"),
    ...                     overall=None, timings_s={"analysis": 0.4})
    >>> a.timestamp.date().isoformat(), a.section_files
    ('2026-01-05', {})
    """

    data: Mapping[str, Any]
    figures: Mapping[str, bytes]
    timestamp: Any
    template: Path
    overall: str | None
    simulated: bool
    timings_s: Mapping[str, float]
    section_files: Mapping[str, Path] = field(default_factory=dict)  # name -> its .typ


def _checked_inputs(req: ReportRequest, store: Any, campaign: Mapping[str, Any] | None
                    ) -> tuple[str, str, dict[str, list[Any]], list[str], crit.CriteriaSet]:
    """The measured sections, their catalog entries (predicted sections too), the positions
    compared and the criteria; every inconsistency of the request is a one-line error."""
    ref_name, trt_name = resolve_sections(req, campaign)
    pairs = [("reference", ref_name), ("treated", trt_name)]
    if bool(req.predicted_reference) != bool(req.predicted_treated):
        raise ReportError("give both the predicted_reference option and the predicted_treated "
                          "option, or neither (then the prediction is simulated)")
    if req.params is not None and req.predicted_reference:
        raise ReportError("give the params option (simulate the prediction with it) or predicted "
                          "sections, not both")
    if req.params is not None and not Path(req.params).is_file():
        raise ReportError(f"the params option {req.params}: no such parameter file")
    if req.predicted_reference:
        pairs += [("predicted reference", req.predicted_reference),
                  ("predicted treated", str(req.predicted_treated))]
    infos = check_sections(store, pairs)
    excluded = set(req.exclude)
    for role, name in pairs[:2]:
        if all(i.id in excluded for i in infos[name]):
            raise ReportError(f"{role} section {name!r}: every drop is excluded "
                              "(the exclude option)")
    positions = check_positions(ref_name, trt_name, infos)
    if req.criteria is not None:
        cset = crit.load_criteria(req.criteria, fmax_hz=req.fmax_hz)
    else:
        cset = crit.criteria_from_campaign(campaign, fmax_hz=req.fmax_hz)
    return ref_name, trt_name, infos, positions, cset


def _analyse(req: ReportRequest, store: Any, ref_name: str, trt_name: str, step: Progress
             ) -> tuple[Any, Any, dict[str, Any]]:
    """The DSP of both measured sections and their insertion loss (``dropkit il --json``)."""
    from dropkit import dsp

    settings = dsp.AnalysisSettings().replace(pre_s=req.pre_s, length_s=req.length_s)
    step(f"analysing {ref_name}")
    ref = dsp.analyze_section(store, ref_name, settings=settings, exclude=req.exclude)
    step(f"analysing {trt_name}")
    # as dsp.campaign_insertion_loss (= `dropkit il`): the treated section on the reference bands
    trt = dsp.analyze_section(store, trt_name, settings=settings, exclude=req.exclude,
                              bands=ref.bands)
    for s in (ref, trt):
        if s.n_drops == 0:
            raise ReportError(f"section {s.section!r} has no drops left after exclusions")
    il = dsp.insertion_loss(ref, trt).to_dict()
    if il.get("missing_positions"):
        raise ReportError(f"position(s) {', '.join(il['missing_positions'])} measured in one "
                          "section only")
    return ref, trt, il


def assemble_report(req: ReportRequest, *, on_step: Progress | None = None) -> AssembledReport:
    """Check the inputs, run the DSP (and the simulator), then build the data of each section
    the template lists (``report.toml``), in its order.

    Parameters
    ----------
    req : ReportRequest
        What to report on.
    on_step : callable, optional
        Called with a one-line progress message before each step.

    Returns
    -------
    AssembledReport
        The template data, figures and timings (s), ready for :func:`render_pdf`.

    Raises
    ------
    DropkitError
        A :class:`~dropkit.errors.ReportError` (missing store, section, position or template,
        inconsistent options) or the DSP's and simulator's errors, one line each.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from dropkit.report import ReportRequest, assemble_report
    >>> with tempfile.TemporaryDirectory() as d:
    ...     assemble_report(ReportRequest(store=Path(d) / "no-store", out=Path(d) / "report.pdf"))
    Traceback (most recent call last):
    ...
    dropkit.errors.ReportError: store .../no-store not found (give the store option or set ...)
    """
    import time

    from dropkit.report import render

    step = on_step or (lambda _msg: None)
    timings: dict[str, float] = {}
    t_all = time.perf_counter()
    ts = render.timestamp_from(req.date)
    check_option("status", req.status, ReportStatus)
    template = render.default_template_dir() if req.template is None else Path(req.template)
    if not (template / render.TEMPLATE_MAIN).is_file():
        raise ReportError(f"template folder {template} has no {render.TEMPLATE_MAIN}")
    sections = sections_of(template)

    step("checking the store")
    store = open_store(req.store)
    campaign = store.campaign()
    ref_name, trt_name, infos, positions, cset = _checked_inputs(req, store, campaign)
    # read once for the whole report: the prediction and the calibration section share it
    calibration = None if req.params is None else read_calibration_set(req.params)
    t0 = time.perf_counter()
    ref, trt, il = _analyse(req, store, ref_name, trt_name, step)
    timings["analysis"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    if req.predicted_reference:
        pred = stored_prediction(store, req.predicted_reference, str(req.predicted_treated),
                                 infos=infos, bands=ref.bands, window=ref.window,
                                 on_step=step)
    else:
        pred = simulate_prediction(window=ref.window, bands=ref.bands, on_step=step,
                                   params_path=calibration)
    peaks_hz, validation = receptance_peaks(pred.track_params, step)
    timings["prediction"] = time.perf_counter() - t0

    step("assessing the acceptance criteria")
    assessment = crit.evaluate(cset, measured=il, predicted=pred.il)
    ctx = ReportContext(
        request=req, store=store, campaign=campaign, reference=ref, treated=trt,
        positions=positions, infos=infos, il=il, prediction=pred,
        receptance_peaks_hz=peaks_hz, validation=validation, criteria=cset,
        assessment=assessment, issue_date=ts.date().isoformat(), on_step=step,
        timings_s=timings, calibration=calibration)
    data: dict[str, Any] = {"schema_version": rd.SCHEMA_VERSION,
                            "report": _report_meta(ctx).to_dict()}
    for section in with_needs(sections):
        if section.build is not None:
            data[section.name] = section.build(ctx)
    timings["assemble"] = time.perf_counter() - t_all
    return AssembledReport(data=data, figures=dict(ctx.figures), timestamp=ts,
                           template=template, overall=assessment.overall,
                           simulated=pred.simulated_here, timings_s=timings,
                           section_files={s.name: s.template_file(template) for s in sections})


def build_report(req: ReportRequest, *, on_step: Progress | None = None) -> ReportOutcome:
    """Produce the PDF at ``req.out``: :func:`assemble_report`, then :func:`render_pdf`.

    Parameters
    ----------
    req, on_step
        As in :func:`assemble_report`; ``req.export_data``: also write the template data there.

    Returns
    -------
    ReportOutcome
        The PDF's path and size, the overall verdict and the step timings, s.

    Raises
    ------
    DropkitError
        Every failure, one line: those of :func:`assemble_report`, and a
        :class:`~dropkit.errors.ReportError` when the PDF or the data cannot be written.

    Examples
    --------
    A template folder without ``report.typ`` is refused before anything is read:

    >>> import tempfile
    >>> from pathlib import Path
    >>> from dropkit.report import ReportRequest, build_report
    >>> with tempfile.TemporaryDirectory() as d:
    ...     build_report(ReportRequest(store=Path(d), out=Path(d) / "r.pdf", template=Path(d)))
    Traceback (most recent call last):
    ...
    dropkit.errors.ReportError: template folder ... has no report.typ
    """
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
                                template_dir=a.template, section_files=a.section_files)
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
