"""Insertion loss per band and position, with its interval (Hou et al. §3.3, §4, Figs. 19, 21).

``IL = L_reference − L_treated`` (dB; positive = the treatment reduces vibration), from the two
sections' mean energy levels. Interval: t-based, combining both sections' standard errors,
``se = √(se_ref² + se_tr²)`` with Welch–Satterthwaite degrees of freedom
``ν = se⁴ / (se_ref⁴/ν_ref + se_tr⁴/ν_tr)``; ``IL ± t_{ν, 0.975}·se``
(see :mod:`dropkit.dsp._averaging` for the per-section standard errors). Its coverage is tested on
synthetic drops in ``tests/test_dsp_insertion_loss.py``.

A band is *reliable* when both sections' SNR is at least the threshold and neither section's
channel at that position was clipped; clipped positions are flagged.

Each position's IL averages the drops that have its channel (``n_drops`` per position and
section, which may be fewer than the section's recordings); a position in fewer than two drops
of a section has no interval, and :attr:`InsertionLoss.warnings` says so. Channels of position
``other`` have no level, hence no IL.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from scipy.special import stdtrit

from dropkit.dsp._averaging import INTERVAL_METHOD, nan_to_none
from dropkit.dsp._levels import (
    METHOD_DESCRIPTIONS,
    REFERENCE_ACCEL_M_S2,
    reference_dict,
    reference_text,
)
from dropkit.dsp._results import (
    LEVEL_TEXT,
    SectionAnalysis,
    band_frame,
    bands_text,
    concat_frames,
    drop_count_warnings,
    reliable_text,
)
from dropkit.dsp.iec61260 import Bands
from dropkit.errors import AnalysisError
from dropkit.options import Averaging, Method
from dropkit.tables import UNRELIABLE_NOTE, Col, Table, fmt, mark


@dataclass(frozen=True)
class PositionIL:
    """Insertion loss at one position.

    Attributes
    ----------
    il_db, low_db, high_db : ndarray
        IL and its interval per band, dB (NaN where a section has a single drop).
    reliable : ndarray of bool
    clipped : bool
        A drop of either section was clipped at this position.
    reference_level_db, treated_level_db : ndarray
        The two mean levels the IL is the difference of, dB re ``level_reference``.
    dof : ndarray
        Welch–Satterthwaite degrees of freedom per band.
    n_drops : mapping section → int
        Drops averaged per section: those with this position's channel.
    quantity, level_reference : str, float
        What the levels are of and their reference in its SI unit (ISO 1683).

    Examples
    --------
    Two synthetic drops per section; the treated section's impacts have half the amplitude,
    so the IL is ``20·lg 2 = 6.02 dB`` in every band where the noise does not matter:

    >>> from dropkit.dsp import analyze_recordings, insertion_loss, synthetic_drops
    >>> ref = analyze_recordings(synthetic_drops("nomat"), section="nomat")
    >>> mat = analyze_recordings(synthetic_drops("mat", scale=0.5), section="mat")
    >>> il = insertion_loss(ref, mat)
    >>> rail = il.positions["rail"]
    >>> rail
    <PositionIL rail: 36/36 reliable>
    >>> k = il.bands.labels().index("50")
    >>> round(float(rail.il_db[k]), 2), rail.n_drops, rail.reference_text
    (6.02, {'nomat': 2, 'mat': 2}, '1e-6 m/s²')
    """

    position: str
    il_db: np.ndarray
    low_db: np.ndarray
    high_db: np.ndarray
    reliable: np.ndarray
    clipped: bool
    clipped_drops: tuple[str, ...]
    reference_level_db: np.ndarray
    treated_level_db: np.ndarray
    dof: np.ndarray
    n_drops: Mapping[str, int]
    quantity: str = "acceleration"
    level_reference: float = REFERENCE_ACCEL_M_S2

    @property
    def reference_text(self) -> str:
        """``"1e-6 m/s²"``: what the two levels are re."""
        return reference_text(self.quantity, self.level_reference)

    def __repr__(self) -> str:
        return (f"<PositionIL {self.position}: {reliable_text(self.reliable)}"
                f"{', clipped' if self.clipped else ''}>")

    def to_dict(self) -> dict[str, Any]:
        return {
            "n_drops": dict(self.n_drops),
            "level_reference": reference_dict(self.quantity, self.level_reference),
            "il_db": nan_to_none(self.il_db),
            "low_db": nan_to_none(self.low_db),
            "high_db": nan_to_none(self.high_db),
            "reliable": [bool(v) for v in self.reliable],
            "clipped": self.clipped,
            "clipped_drops": list(self.clipped_drops),
            "reference_level_db": nan_to_none(self.reference_level_db),
            "treated_level_db": nan_to_none(self.treated_level_db),
            "dof": nan_to_none(self.dof),
        }


@dataclass(frozen=True)
class InsertionLoss:
    """Insertion loss of a treated section against a reference section.

    ``to_dict()`` is exactly what ``dropkit il --json`` prints (the report consumes it).
    ``n_drops`` counts the recordings analysed per section, ``positions[p].n_drops`` the drops
    each position's IL averages; ``warnings`` says where these differ.

    Attributes
    ----------
    reference, treated : str
        Section names; the IL is ``L_reference − L_treated``, dB.
    bands : Bands
    method : {"fft", "filterbank"}
        Band method of both sections.
    averaging : str
        Mean over drops (``"energy"`` or ``"arithmetic"``).
    window : mapping
        The event window both sections share (``pre_s``, ``length_s``, s).
    confidence : float
        Confidence of the intervals.
    positions : mapping position → PositionIL
    n_drops : mapping section → int
        Recordings analysed per section.
    drop_ids, excluded : mapping section → tuple of str
        Ids analysed and ids left out on request.
    missing_positions : tuple of str
        Positions present in one section only (no IL).
    warnings : tuple of str
        Where a position averages fewer drops than its section has.

    Examples
    --------
    The sections of :class:`PositionIL`'s example:

    >>> from dropkit.dsp import analyze_recordings, insertion_loss, synthetic_drops
    >>> ref = analyze_recordings(synthetic_drops("nomat"), section="nomat")
    >>> mat = analyze_recordings(synthetic_drops("mat", scale=0.5), section="mat")
    >>> il = insertion_loss(ref, mat)
    >>> list(il.positions), il.n_drops
    (['rail', 'sleeper', 'ballast'], {'nomat': 2, 'mat': 2})
    >>> il.to_dict()["reference"], il.to_dict()["treated"]
    ('nomat', 'mat')
    """

    reference: str
    treated: str
    bands: Bands
    method: Method
    averaging: str
    window: Mapping[str, float]
    confidence: float
    positions: Mapping[str, PositionIL]
    n_drops: Mapping[str, int]
    drop_ids: Mapping[str, tuple[str, ...]]
    excluded: Mapping[str, tuple[str, ...]]
    missing_positions: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "reference": self.reference,
            "treated": self.treated,
            "definition": "IL = L_reference - L_treated (dB, positive = reduction)",
            "level": LEVEL_TEXT,
            "method": self.method,
            "method_description": METHOD_DESCRIPTIONS[self.method],
            "averaging": self.averaging,
            "window": dict(self.window),
            "interval": {"method": INTERVAL_METHOD, "confidence": self.confidence},
            "bands": self.bands.records(),
            "n_drops": dict(self.n_drops),
            "drop_ids": {k: list(v) for k, v in self.drop_ids.items()},
            "excluded": {k: list(v) for k, v in self.excluded.items()},
            "missing_positions": list(self.missing_positions),
            "warnings": list(self.warnings),
            "positions": {p: v.to_dict() for p, v in self.positions.items()},
        }

    def tables(self) -> list[Table]:
        """What ``dropkit il`` prints: IL per band and position with its interval (unreliable
        bands marked)."""
        d = self.to_dict()
        pos = d["positions"]
        rows = []
        for i, b in enumerate(d["bands"]):
            cells: list[Any] = [f"{b['nominal_hz']:g}"]
            for v in pos.values():
                lo, hi = v["low_db"][i], v["high_db"][i]
                txt = fmt(v["il_db"][i]) + ("" if lo is None else f" [{lo:.1f}, {hi:.1f}]")
                cells.append(mark(txt, v["reliable"][i]))
            rows.append(cells)
        cols = [Col(p + (" (clipped)" if v["clipped"] else "") + " [dB]", True)
                for p, v in pos.items()]
        return [Table(f"insertion loss {self.reference} → {self.treated} (dB, positive = "
                      f"reduction; {self._drops_text()}; "
                      f"{100 * self.confidence:g} % interval)", ["band [Hz]", *cols], rows,
                      notes=[UNRELIABLE_NOTE])]

    def _drops_text(self) -> str:
        """``"5 / 5 drops"`` when every position has every drop of both sections, else the
        counts per position, ``"drops nomat / mat: rail 2 / 5, sleeper 5 / 5"``."""
        counts = {p: (v.n_drops[self.reference], v.n_drops[self.treated])
                  for p, v in self.positions.items()}
        n = (self.n_drops[self.reference], self.n_drops[self.treated])
        if set(counts.values()) == {n}:
            return f"{n[0]} / {n[1]} drops"
        return (f"drops {self.reference} / {self.treated}: "
                + ", ".join(f"{p} {a} / {b}" for p, (a, b) in counts.items()))

    def __repr__(self) -> str:
        parts = []
        for p, v in self.positions.items():
            ok = np.asarray(v.reliable, dtype=bool) & np.isfinite(v.il_db)
            rng = (f" {np.min(v.il_db[ok]):.1f}…{np.max(v.il_db[ok]):.1f} dB" if ok.any()
                   else "")
            parts.append(f"{p} ({reliable_text(v.reliable)}{rng})")
        n = self.n_drops
        return (f"<InsertionLoss {self.reference} → {self.treated}: {n.get(self.reference)} / "
                f"{n.get(self.treated)} drops, {bands_text(self.bands)}, "
                f"{100 * self.confidence:g} % interval; IL of reliable bands: "
                f"{', '.join(parts)}>")

    def to_pandas(self) -> Any:
        """One row per position and band: IL, its interval and the two levels (dB; NaN where
        undefined), reliability, with ``reference`` and ``treated`` section names."""
        return concat_frames([
            band_frame(self.bands, {"il_db": v.il_db, "low_db": v.low_db, "high_db": v.high_db,
                                    "dof": v.dof, "reliable": v.reliable,
                                    "reference_level_db": v.reference_level_db,
                                    "treated_level_db": v.treated_level_db},
                       reference=self.reference, treated=self.treated, position=p,
                       clipped=v.clipped, n_reference_drops=v.n_drops[self.reference],
                       n_treated_drops=v.n_drops[self.treated],
                       level_re=v.reference_text)
            for p, v in self.positions.items()])

    def plot(self, ax: Any = None, *, position: str | None = None,
             predicted: InsertionLoss | None = None) -> Any:
        """IL with its interval per position (matplotlib; unreliable bands greyed, ``predicted``
        dashed); returns the Axes."""
        from dropkit.plot import insertion_loss

        return insertion_loss(self, ax, position=position, predicted=predicted)

    def to_csv_rows(self) -> list[dict[str, Any]]:
        """One row per position and band (for ``dropkit il --csv``)."""
        rows = []
        for p, v in self.positions.items():
            for i in range(len(self.bands)):
                rows.append({
                    "position": p,
                    "nominal_hz": float(self.bands.nominal_hz[i]),
                    "centre_hz": float(self.bands.centre_hz[i]),
                    "lower_hz": float(self.bands.lower_hz[i]),
                    "upper_hz": float(self.bands.upper_hz[i]),
                    "il_db": _num(v.il_db[i]),
                    "low_db": _num(v.low_db[i]),
                    "high_db": _num(v.high_db[i]),
                    "reliable": bool(v.reliable[i]),
                    "clipped": v.clipped,
                    "n_reference_drops": v.n_drops[self.reference],
                    "n_treated_drops": v.n_drops[self.treated],
                    "reference_level_db": _num(v.reference_level_db[i]),
                    "treated_level_db": _num(v.treated_level_db[i]),
                    "level_re": v.reference_text,
                })
        return rows


    def to_csv(self, target: str | Path | TextIO) -> int:
        """Write :meth:`to_csv_rows` as CSV (UTF-8, a header row) to a path or an open text
        file; returns the number of rows."""
        import csv

        rows = self.to_csv_rows()
        if not isinstance(target, str | Path):
            w = csv.DictWriter(target, fieldnames=list(rows[0]), lineterminator="\n")
            w.writeheader()
            w.writerows(rows)
            return len(rows)
        try:
            with open(target, "w", newline="", encoding="utf-8") as fh:
                return self.to_csv(fh)
        except OSError as exc:
            raise AnalysisError(f"{target}: cannot write CSV: {exc.strerror or exc}") from None


def _num(v: float) -> float | str:
    return float(v) if np.isfinite(v) else ""


def combine_interval(
    diff_db: np.ndarray, se_a: np.ndarray, dof_a: int, se_b: np.ndarray, dof_b: int, *,
    confidence: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Welch–Satterthwaite t interval of a difference of two independent means.

    Returns ``(low, high, dof)``; NaN where either standard error is undefined.
    """
    se_a = np.asarray(se_a, dtype=float)
    se_b = np.asarray(se_b, dtype=float)
    va, vb = se_a**2, se_b**2
    se = np.sqrt(va + vb)
    with np.errstate(divide="ignore", invalid="ignore"):
        nu = (va + vb) ** 2 / (va**2 / max(dof_a, 1) + vb**2 / max(dof_b, 1))
    bad = ~np.isfinite(se) | (dof_a < 1) | (dof_b < 1)
    nu = np.where(bad | ~np.isfinite(nu), np.nan, nu)
    # identical sections (zero spread) → zero-width interval
    nu = np.where(se == 0, np.inf, nu)
    t = np.where(np.isnan(nu), np.nan,
                 stdtrit(np.where(np.isnan(nu), 1.0, nu), 0.5 + confidence / 2.0))
    low = np.where(bad, np.nan, diff_db - t * se)
    high = np.where(bad, np.nan, diff_db + t * se)
    return low, high, nu


def insertion_loss(
    reference: SectionAnalysis,
    treated: SectionAnalysis,
    *,
    positions: Sequence[str] | None = None,
    confidence: float | None = None,
) -> InsertionLoss:
    """Insertion loss ``L_reference − L_treated`` per band and position.

    Parameters
    ----------
    reference, treated : SectionAnalysis
        Sections analysed with the same bands, method, averaging, window and sample rate
        (anything else raises :class:`~dropkit.errors.AnalysisError`: unequal windows bias the IL).
    positions : sequence of str, optional
        Positions to report; default all positions present in both sections.
    confidence : float, optional
        Interval confidence; default the sections' own.

    Returns
    -------
    InsertionLoss
        IL, interval and reliability per band and position, dB.

    Examples
    --------
    Two synthetic drops per section, the treated one at half the impact amplitude
    (``20·lg 2 = 6.02 dB`` less wherever the noise does not matter):

    >>> from dropkit.dsp import analyze_recordings, insertion_loss, synthetic_drops
    >>> ref = analyze_recordings(synthetic_drops("nomat"), section="nomat")
    >>> mat = analyze_recordings(synthetic_drops("mat", scale=0.5), section="mat")
    >>> il = insertion_loss(ref, mat)
    >>> il.positions["rail"].il_db.round(1)[:6]
    array([6., 6., 6., 6., 6., 6.])
    >>> insertion_loss(ref, mat, positions=["sleeper"]).positions["sleeper"].n_drops
    {'nomat': 2, 'mat': 2}
    """
    if reference.bands != treated.bands:
        raise AnalysisError("reference and treated sections use different bands")
    if reference.method != treated.method:
        raise AnalysisError(
            f"band methods differ: {reference.method!r} vs {treated.method!r}")
    if reference.averaging != treated.averaging:
        raise AnalysisError(
            f"averaging differs: {reference.averaging!r} vs {treated.averaging!r}")
    if reference.window != treated.window:
        raise AnalysisError(
            f"event windows differ ({reference.window} vs {treated.window}): the insertion loss "
            "would be biased by 10·lg of the length ratio")
    common = [p for p in reference.positions if p in treated.positions]
    missing = tuple(sorted(set(reference.positions) ^ set(treated.positions)))
    if positions is not None:
        unknown = [p for p in positions if p not in common]
        if unknown:
            raise AnalysisError(f"position(s) {', '.join(unknown)} not in both sections")
        common = list(positions)
    if not common:
        raise AnalysisError(
            f"sections {reference.section!r} and {treated.section!r} share no position")
    out: dict[str, PositionIL] = {}
    conf = None
    for p in common:
        a, b = reference.positions[p].levels, treated.positions[p].levels
        c = a.confidence if confidence is None else confidence
        conf = c
        il = a.level_db - b.level_db
        low, high, nu = combine_interval(il, a.se_db, a.dof, b.se_db, b.dof, confidence=c)
        pa, pb = reference.positions[p], treated.positions[p]
        reliable = pa.reliable & pb.reliable
        clipped_drops = (*pa.clipped_drops, *pb.clipped_drops)
        out[p] = PositionIL(position=p, il_db=il, low_db=low, high_db=high, reliable=reliable,
                            clipped=bool(clipped_drops), clipped_drops=clipped_drops,
                            reference_level_db=a.level_db, treated_level_db=b.level_db, dof=nu,
                            n_drops={reference.section: a.n_drops, treated.section: b.n_drops},
                            quantity=pa.quantity, level_reference=pa.reference)
    return InsertionLoss(
        reference=reference.section,
        treated=treated.section,
        bands=reference.bands,
        method=reference.method,
        averaging=reference.averaging,
        window=reference.window.to_dict(),
        confidence=float(conf),
        positions=out,
        n_drops={reference.section: reference.n_drops, treated.section: treated.n_drops},
        drop_ids={reference.section: reference.drop_ids, treated.section: treated.drop_ids},
        excluded={reference.section: reference.excluded, treated.section: treated.excluded},
        missing_positions=missing,
        warnings=(*drop_count_warnings(reference, common),
                  *drop_count_warnings(treated, common)),
    )


@dataclass(frozen=True)
class ILEstimate:
    """IL and its interval from per-drop level arrays (see :func:`insertion_loss_from_levels`).

    Attributes
    ----------
    il_db, low_db, high_db : ndarray
        IL per band and its ``confidence`` interval, dB.
    mode : {"energy", "arithmetic"}
        Mean over drops.
    confidence : float
        Two-sided confidence of the interval.

    Examples
    --------
    >>> from dropkit.dsp import ILEstimate, insertion_loss_from_levels
    >>> est = insertion_loss_from_levels([[100.0], [102.0]], [[94.0], [96.0]],
    ...                                  mode="arithmetic", confidence=0.95)
    >>> isinstance(est, ILEstimate), est.to_dict()["il_db"]
    (True, [6.0])
    """

    il_db: np.ndarray
    low_db: np.ndarray
    high_db: np.ndarray
    mode: Averaging
    confidence: float

    def to_dict(self) -> dict[str, Any]:
        return {"il_db": nan_to_none(self.il_db), "low_db": nan_to_none(self.low_db),
                "high_db": nan_to_none(self.high_db), "mode": self.mode,
                "confidence": self.confidence, "interval_method": INTERVAL_METHOD}


def insertion_loss_from_levels(
    reference_db: np.ndarray, treated_db: np.ndarray, *, mode: Averaging, confidence: float,
) -> ILEstimate:
    """IL and interval from per-drop level arrays (n_drops × n_bands) of two sections.

    The array form of :func:`insertion_loss` (same estimator), for studies and coverage tests.

    Parameters
    ----------
    reference_db, treated_db : array_like, shape (n_drops, n_bands)
        Per-drop band levels of the two sections, dB (same bands and reference).
    mode : {"energy", "arithmetic"}
        Mean over drops (:mod:`dropkit.dsp._averaging`).
    confidence : float
        Two-sided confidence of the interval (Welch–Satterthwaite t interval).

    Returns
    -------
    ILEstimate
        ``mean(reference) − mean(treated)`` per band, dB, and its interval.

    Examples
    --------
    Two drops per section scattered by ±1 dB: each mean has a standard error of 1 dB, the
    difference √2 dB with 2 degrees of freedom, so the 95 % interval is
    ``6 ± t(2, 0.975)·√2 = 6 ± 6.08 dB``:

    >>> from dropkit.dsp import insertion_loss_from_levels
    >>> est = insertion_loss_from_levels([[100.0, 90.0], [102.0, 92.0]],
    ...                                  [[94.0, 85.0], [96.0, 87.0]],
    ...                                  mode="arithmetic", confidence=0.95)
    >>> est.il_db, est.low_db.round(2), est.high_db.round(2)
    (array([6., 5.]), array([-0.08, -1.08]), array([12.08, 11.08]))
    """
    from dropkit.dsp._averaging import mean_level_db, standard_error_db

    ra = np.atleast_2d(np.asarray(reference_db, dtype=float))
    tb = np.atleast_2d(np.asarray(treated_db, dtype=float))
    il = mean_level_db(ra, mode=mode) - mean_level_db(tb, mode=mode)
    low, high, _ = combine_interval(il, standard_error_db(ra, mode=mode), ra.shape[0] - 1,
                                    standard_error_db(tb, mode=mode), tb.shape[0] - 1,
                                    confidence=confidence)
    return ILEstimate(il_db=il, low_db=low, high_db=high, mode=mode, confidence=confidence)
