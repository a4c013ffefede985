"""What a report section's ``build(ctx)`` receives: the checked request and everything the
pipeline has computed once for all sections (the store, both section analyses, the measured
and the predicted insertion loss, the acceptance assessment).

A section reads from the context and returns its data; a section that draws a figure puts the
SVG into :attr:`ReportContext.figures` (the template finds it as ``figures/<name>``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

from dropkit.report import _data as rd
from dropkit.report._criteria import Assessment, CriteriaSet
from dropkit.report._prediction import Prediction

if TYPE_CHECKING:
    from dropkit.dsp._results import SectionAnalysis
    from dropkit.report.pipeline import ReportRequest
    from dropkit.store import Store
    from dropkit.store._paramfiles import CalibrationSet


@dataclass(frozen=True)
class ReportContext:
    """The inputs of every report section.

    Attributes
    ----------
    request : ReportRequest
        The report's options (``dropkit report``'s flags).
    store : Store
        The store reported on.
    campaign : mapping or None
        The campaign manifest.
    reference, treated : SectionAnalysis
        The DSP of the two measured sections (the treated one on the reference's bands).
    positions : list of str
        Acceleration positions measured in both.
    infos : mapping of str to list
        Catalog entries per section name (measured and, when given, predicted sections).
    il : mapping
        ``InsertionLoss.to_dict()`` of the measured sections (``dropkit il --json``).
    prediction : Prediction
        The predicted insertion loss and the model behind it.
    receptance_peaks_hz : list of float
        The model's receptance peaks, Hz (empty when not evaluated); ``validation`` says why.
    validation : str
        How the model is validated (or why the check did not run).
    criteria : CriteriaSet
        The acceptance criteria (possibly none).
    assessment : Assessment
        Their verdicts on the measured and the predicted insertion loss.
    issue_date : str
        YYYY-MM-DD.
    on_step : callable
        Progress messages (one line each).
    figures : dict of str to bytes
        SVG files by name, filled by the sections that draw them.
    timings_s : dict of str to float
        Step timings, s; a section may add its own.
    calibration : CalibrationSet or None
        The calibrated parameter set of ``request.params`` as read (and checked) once for the
        whole report; None without it.

    Examples
    --------
    The pipeline builds the context once; a section's ``build(ctx)`` reads its fields:

    >>> import dataclasses
    >>> from dropkit.report import ReportContext
    >>> [f.name for f in dataclasses.fields(ReportContext)][:4]
    ['request', 'store', 'campaign', 'reference']
    """

    request: ReportRequest
    store: Store
    campaign: Mapping[str, Any] | None
    reference: SectionAnalysis
    treated: SectionAnalysis
    positions: list[str]
    infos: Mapping[str, Sequence[Any]]
    il: Mapping[str, Any]
    prediction: Prediction
    receptance_peaks_hz: list[float]
    validation: str
    criteria: CriteriaSet
    assessment: Assessment
    issue_date: str
    on_step: Callable[[str], None]
    figures: dict[str, bytes] = field(default_factory=dict)
    timings_s: dict[str, float] = field(default_factory=dict)
    calibration: CalibrationSet | None = None

    @cached_property
    def reference_dict(self) -> dict[str, Any]:
        """``reference.to_dict()`` (computed once)."""
        return self.reference.to_dict()

    @cached_property
    def treated_dict(self) -> dict[str, Any]:
        """``treated.to_dict()`` (computed once)."""
        return self.treated.to_dict()

    @cached_property
    def measured_infos(self) -> list[Any]:
        """Catalog entries of the reference then the treated section."""
        return [i for s in (self.reference.section, self.treated.section)
                for i in self.infos[s]]

    @cached_property
    def interval_label(self) -> str:
        """``"95 % interval"`` from the insertion loss's confidence (``"interval"`` without)."""
        conf = (self.il.get("interval") or {}).get("confidence")
        return f"{100 * conf:g} % interval" if conf is not None else "interval"

    @cached_property
    def il_results(self) -> dict[str, Any]:
        """``results.il`` of the template data (:func:`dropkit.report._data.il_results`)."""
        return rd.il_results(self.il, self.prediction.il, fmax_hz=self.request.fmax_hz,
                             interval_label=self.interval_label)

    def label(self, section: str) -> str:
        """The manifest's label of a section, else its name."""
        return str(rd.section_label(self.campaign, section) or section)
