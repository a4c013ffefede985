"""Report figures: matplotlib → SVG with text as paths, byte-deterministic.

Each function takes typed panels (one per position) and returns SVG bytes. Figures are drawn on a
bare :class:`matplotlib.figure.Figure` (no pyplot state, no GUI backend) inside an ``rc_context``
that fixes ``svg.fonttype = 'path'`` (the PDF needs no font for figure text), ``svg.hashsalt``
(stable element ids) and drops the ``Date`` metadata, so the same inputs give the same bytes.
Units: time in s (plotted in ms), acceleration in m/s², PSD in (m/s²)²/Hz, levels and insertion
loss in dB (levels re 1e-6 m/s²).
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

#: rc settings that make the SVG deterministic and self-contained
SVG_RC = {
    "svg.fonttype": "path",
    "svg.hashsalt": "dropkit-report",
    "font.family": "DejaVu Sans",
    "font.size": 7.5,
    "axes.titlesize": 8.0,
    "axes.labelsize": 7.5,
    "legend.fontsize": 7.0,
    "xtick.labelsize": 7.0,
    "ytick.labelsize": 7.0,
    "axes.linewidth": 0.6,
    "lines.linewidth": 0.9,
    "axes.grid": True,
    "grid.linewidth": 0.3,
    "grid.color": "#c8c8c8",
    "path.simplify": True,
}

#: colours: reference (no treatment), treated, prediction
REF_COLOUR = "#1f3a5f"
TREATED_COLOUR = "#c2571a"
PRED_COLOUR = "#2e7d32"
UNRELIABLE_COLOUR = "#d9d9d9"
INTERVAL_COLOUR = "#6baed6"

#: DIN SPEC 45673-3: an insertion loss from artificial excitation (a wheelset drop) is a
#: relative comparison, reliable in about 20–100 Hz (shaded in the IL figure) and at most in
#: 10–200 Hz (dotted lines; outside, comparisons are informative only), Hz
RELIABLE_RANGE_HZ = (20.0, 100.0)
INFORMATIVE_OUTSIDE_HZ = (10.0, 200.0)
RANGE_COLOUR = "#f2e8c9"

#: figure width, inches (A4 text width 16.8 cm)
WIDTH_IN = 6.5


@dataclass(frozen=True)
class Trace:
    """One time history: ``time_s`` (s, from the impact onset) and ``accel_m_s2`` (m/s²)."""

    time_s: np.ndarray
    accel_m_s2: np.ndarray


@dataclass(frozen=True)
class TimePanel:
    """First-impact time histories at one position, both sections (either may be missing)."""

    position: str
    reference: Trace | None
    treated: Trace | None


@dataclass(frozen=True)
class PsdPanel:
    """Welch PSDs at one position: ``freq_hz`` (Hz) and PSDs in (m/s²)²/Hz per section."""

    position: str
    freq_hz: np.ndarray
    reference_psd: np.ndarray
    treated_psd: np.ndarray


@dataclass(frozen=True)
class LevelsPanel:
    """One-third-octave levels at one position, dB re 1e-6 m/s², per section; bands whose
    ``reliable`` is False (either section) are greyed over their edges ``lower_hz``–``upper_hz``
    (Hz)."""

    position: str
    centre_hz: np.ndarray
    reference_db: np.ndarray
    treated_db: np.ndarray
    lower_hz: np.ndarray | None = None
    upper_hz: np.ndarray | None = None
    reliable: np.ndarray | None = None


@dataclass(frozen=True)
class IlPanel:
    """Measured insertion loss with its interval, reliability and the prediction at one position.

    All arrays are per band (dB, Hz); ``predicted_db`` may be ``None``. NaN = no value.
    """

    position: str
    centre_hz: np.ndarray
    lower_hz: np.ndarray
    upper_hz: np.ndarray
    il_db: np.ndarray
    low_db: np.ndarray
    high_db: np.ndarray
    reliable: np.ndarray
    predicted_db: np.ndarray | None


#: fixed margins, inches (left, right, bottom, top) and gaps between panels (fraction of the
#: panel size). Fixed rather than constrained layout: identical look, a third of the drawing time.
MARGINS_IN = (0.62, 0.12, 0.42, 0.22)
GAPS = (0.55, 0.32)  # (hspace, wspace)


def _new_figure(n_rows: int, n_cols: int, height_in: float, *, legend_in: float = 0.0):  # noqa: ANN202
    """A figure with fixed margins; ``legend_in`` reserves a strip on top for a figure legend."""
    from matplotlib.figure import Figure

    height_in += legend_in
    fig = Figure(figsize=(WIDTH_IN, height_in))
    left, right, bottom, top = MARGINS_IN
    top += legend_in
    fig.subplots_adjust(left=left / WIDTH_IN, right=1 - right / WIDTH_IN,
                        bottom=bottom / height_in, top=1 - top / height_in,
                        hspace=GAPS[0], wspace=GAPS[1])
    axes = fig.subplots(n_rows, n_cols, squeeze=False)
    return fig, axes


def _loglog_axes(ax) -> None:  # noqa: ANN001
    """Few, unlabelled minor ticks on log-log axes: cleaner, and much faster to draw."""
    from matplotlib.ticker import LogLocator, NullFormatter, NullLocator

    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(LogLocator(base=10.0, numticks=6))
        axis.set_minor_formatter(NullFormatter())
        axis.set_minor_locator(LogLocator(base=10.0, subs=(2.0, 5.0), numticks=6)
                               if axis is ax.xaxis else NullLocator())


def _svg(fig) -> bytes:  # noqa: ANN001
    buf = io.BytesIO()
    fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": "dropkit"})
    return buf.getvalue()


def _rc():  # noqa: ANN202
    import matplotlib

    return matplotlib.rc_context(SVG_RC)


#: tick positions of band-centre axes, Hz (1-2-5 series, labelled as plain numbers)
BAND_TICKS_HZ = (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000)


def _band_axis(ax, lo_hz: float, hi_hz: float, *, dense: bool = True) -> None:  # noqa: ANN001
    """Log frequency axis labelled in Hz (no powers of ten): 1-2-5 ticks on wide panels,
    decades (with unlabelled 2 and 5) on narrow ones."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    ax.set_xscale("log")
    ax.set_xlim(lo_hz, hi_hz)
    inside = [t for t in BAND_TICKS_HZ if lo_hz <= t <= hi_hz]
    major = inside if dense else [t for t in inside if str(t).startswith("1")]
    ax.xaxis.set_major_locator(FixedLocator(major))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
    ax.xaxis.set_minor_locator(FixedLocator([t for t in inside if t not in major]))
    ax.xaxis.set_minor_formatter(NullFormatter())


def _title(position: str) -> str:
    return position[:1].upper() + position[1:]


#: height of the legend strip above the panels, inches (legends never cover data)
LEGEND_IN = 0.25
#: margin kept free on each side of a figure legend, inches
LEGEND_SIDE_IN = 0.05
#: PSD axes show this many decades below the largest PSD value (80 dB): the noise floor of a
#: float32 recording or a noiseless simulation would otherwise stretch the axis over 15 decades
PSD_RANGE_DECADES = 8.0


def psd_ylim(*psds: np.ndarray) -> tuple[float, float] | None:
    """PSD axis limits, (m/s²)²/Hz: from :data:`PSD_RANGE_DECADES` below the largest positive
    value to 3× above it (None when there is no positive value)."""
    vals = np.concatenate([np.ravel(np.asarray(x, dtype=float)) for x in psds])
    vals = vals[np.isfinite(vals) & (vals > 0)]
    if not vals.size:
        return None
    top = float(np.max(vals))
    return top * 10.0 ** -PSD_RANGE_DECADES, top * 3.0


def _legend(fig, ax, *, extra=()) -> None:  # noqa: ANN001
    """One legend for the whole figure, in the strip above the panels: as many columns as fit
    the figure's width; when it needs more rows than the strip holds, the figure grows on top
    by those rows (the panels keep their size), so no entry is cut at the page edge."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    handles, labels = ax.get_legend_handles_labels()
    for h, lab in extra:
        handles.append(h)
        labels.append(lab)
    renderer = FigureCanvasAgg(fig).get_renderer()
    width_px = fig.bbox.width - 2 * LEGEND_SIDE_IN * fig.dpi
    for ncols in range(len(labels), 0, -1):
        leg = fig.legend(handles, labels, loc="upper center", frameon=False, ncols=ncols,
                         bbox_to_anchor=(0.5, 1.0))
        box = leg.get_window_extent(renderer)
        if box.width <= width_px or ncols == 1:
            break
        leg.remove()
    rows = -(-len(labels) // ncols)
    if rows > 1:
        w_in, h_in = fig.get_size_inches()
        top_in = (1 - fig.subplotpars.top) * h_in
        bottom_in = fig.subplotpars.bottom * h_in
        grow_in = box.height / fig.dpi * (rows - 1) / rows
        fig.set_size_inches(w_in, h_in + grow_in)
        fig.subplots_adjust(top=1 - (top_in + grow_in) / (h_in + grow_in),
                            bottom=bottom_in / (h_in + grow_in))


def _grey_bands(ax, lower_hz, upper_hz, reliable) -> bool:  # noqa: ANN001
    """Grey the unreliable bands over their edges; True when any was greyed."""
    if reliable is None or lower_hz is None or upper_hz is None:
        return False
    any_grey = False
    for lo, hi, ok in zip(lower_hz, upper_hz, reliable, strict=True):
        if not ok:
            ax.axvspan(lo, hi, color=UNRELIABLE_COLOUR, lw=0, zorder=0)
            any_grey = True
    return any_grey


# -- one panel each (the report's figures and the notebook ``.plot()`` methods draw with these) --
def draw_time(ax, panel: TimePanel, *, reference_label: str, treated_label: str) -> None:  # noqa: ANN001
    """First-impact time histories of one position on ``ax``; time in ms."""
    for tr, colour, label in (
        (panel.reference, REF_COLOUR, reference_label),
        (panel.treated, TREATED_COLOUR, treated_label),
    ):
        if tr is not None:
            ax.plot(1e3 * np.asarray(tr.time_s), tr.accel_m_s2, color=colour, label=label)
    ax.set_title(_title(panel.position), loc="left")
    ax.set_ylabel("Acceleration (m/s²)")


def draw_psd(ax, panel: PsdPanel, *, reference_label: str, treated_label: str) -> None:  # noqa: ANN001
    """Welch PSDs of one position on ``ax``, log-log, the axis bounded by :func:`psd_ylim`."""
    f = np.asarray(panel.freq_hz)
    keep = f > 0
    ax.loglog(f[keep], np.asarray(panel.reference_psd)[keep], color=REF_COLOUR,
              label=reference_label, lw=0.6)
    ax.loglog(f[keep], np.asarray(panel.treated_psd)[keep], color=TREATED_COLOUR,
              label=treated_label, lw=0.6)
    lim = psd_ylim(np.asarray(panel.reference_psd)[keep], np.asarray(panel.treated_psd)[keep])
    if lim is not None:
        ax.set_ylim(*lim)
    _loglog_axes(ax)
    ax.set_title(_title(panel.position), loc="left")
    ax.set_xlabel("Frequency (Hz)")


def draw_levels(ax, panel: LevelsPanel, *, reference_label: str | None,  # noqa: ANN001
                treated_label: str | None, dense: bool = True) -> bool:
    """One-third-octave levels of one position on ``ax`` (either section may be all-NaN),
    unreliable bands greyed; True when any band was greyed."""
    fc = np.asarray(panel.centre_hz)
    greyed = _grey_bands(ax, panel.lower_hz, panel.upper_hz, panel.reliable)
    ax.plot(fc, panel.reference_db, "o-", ms=2.2, color=REF_COLOUR, label=reference_label)
    if treated_label is not None:
        ax.plot(fc, panel.treated_db, "s-", ms=2.2, color=TREATED_COLOUR, label=treated_label)
    _band_axis(ax, float(np.min(fc)) / 1.15, float(np.max(fc)) * 1.15, dense=dense)
    ax.set_title(_title(panel.position), loc="left")
    ax.set_xlabel("Band centre (Hz)")
    ax.set_ylabel("Level (dB re 1 µm/s²)")
    return greyed


def draw_il(ax, panel: IlPanel, *, fmax_hz: float, interval_label: str) -> None:  # noqa: ANN001
    """Measured IL with its interval and the prediction of one position on ``ax``."""
    fc = np.asarray(panel.centre_hz, dtype=float)
    ax.axvspan(*RELIABLE_RANGE_HZ, color=RANGE_COLOUR, lw=0, zorder=0,
               label=f"DIN SPEC 45673-3 range {RELIABLE_RANGE_HZ[0]:g}–"
                     f"{RELIABLE_RANGE_HZ[1]:g} Hz")
    _grey_bands(ax, panel.lower_hz, panel.upper_hz, panel.reliable)
    ax.fill_between(fc, panel.low_db, panel.high_db, color=INTERVAL_COLOUR, alpha=0.45, lw=0,
                    label=f"measured, {interval_label}")
    ax.plot(fc, panel.il_db, "o-", ms=2.4, color=REF_COLOUR, label="measured")
    if panel.predicted_db is not None:
        ax.plot(fc, panel.predicted_db, "--", color=PRED_COLOUR, label="predicted")
    ax.axhline(0.0, color="black", lw=0.5)
    for f in INFORMATIVE_OUTSIDE_HZ:
        ax.axvline(f, color="#555555", lw=0.6, ls=":")
    _band_axis(ax, float(np.min(panel.lower_hz)),
               min(float(np.max(panel.upper_hz)), fmax_hz * 1.12))
    ax.set_title(_title(panel.position), loc="left")
    ax.set_ylabel("IL (dB)")


def _unreliable_patch():  # noqa: ANN202
    from matplotlib.patches import Patch

    return Patch(color=UNRELIABLE_COLOUR)


# -- the report's figures -------------------------------------------------------------------------
def time_history_figure(
    panels: Sequence[TimePanel], *, reference_label: str, treated_label: str
) -> bytes:
    """First impact per position (rows), reference and treated overlaid; time in ms."""
    with _rc():
        fig, axes = _new_figure(len(panels), 1, 1.25 * len(panels) + 0.4, legend_in=LEGEND_IN)
        for ax, p in zip(axes[:, 0], panels, strict=True):
            draw_time(ax, p, reference_label=reference_label, treated_label=treated_label)
        axes[-1, 0].set_xlabel("Time from impact onset (ms)")
        _legend(fig, axes[0, 0])
        return _svg(fig)


def psd_figure(panels: Sequence[PsdPanel], *, reference_label: str, treated_label: str) -> bytes:
    """Welch PSD per position (columns), log-log (Hou et al. Figures 13–15 style)."""
    with _rc():
        fig, axes = _new_figure(1, len(panels), 2.5, legend_in=LEGEND_IN)
        for ax, p in zip(axes[0], panels, strict=True):
            draw_psd(ax, p, reference_label=reference_label, treated_label=treated_label)
        axes[0, 0].set_ylabel("PSD ((m/s²)²/Hz)")
        _legend(fig, axes[0, 0])
        return _svg(fig)


def levels_figure(
    panels: Sequence[LevelsPanel], *, reference_label: str, treated_label: str
) -> bytes:
    """One-third-octave levels per position (columns), both sections (Figures 16–18 style)."""
    with _rc():
        fig, axes = _new_figure(1, len(panels), 2.4, legend_in=LEGEND_IN)
        greyed = False
        for ax, p in zip(axes[0], panels, strict=True):
            greyed |= draw_levels(ax, p, reference_label=reference_label,
                                  treated_label=treated_label, dense=len(panels) == 1)
            if ax is not axes[0, 0]:
                ax.set_ylabel("")
        _legend(fig, axes[0, 0], extra=[(_unreliable_patch(), "unreliable band")]
                if greyed else ())
        return _svg(fig)


def draw_predicted_band(ax, centre_hz: np.ndarray, band: Mapping[str, np.ndarray], *,  # noqa: ANN001
                        label: str) -> None:
    """Overlay a Monte Carlo study's predicted IL band on an IL axes: p5–p95 shaded, p50 dotted
    (``band`` as :meth:`dropkit.studies.band.PredictedBand.on_bands`, dB per band centre, Hz)."""
    fc = np.asarray(centre_hz, dtype=float)
    ax.fill_between(fc, band["p5_db"], band["p95_db"], color=PRED_COLOUR, alpha=0.18, lw=0,
                    label=label, zorder=1)
    ax.plot(fc, band["p50_db"], ":", color=PRED_COLOUR, lw=0.8, zorder=1)


def il_figure(panels: Sequence[IlPanel], *, fmax_hz: float, interval_label: str,
              predicted_bands: Mapping[str, Mapping[str, np.ndarray]] | None = None,
              band_label: str = "predicted 5–95 %") -> bytes:
    """Measured IL with its interval and the prediction, per position (rows); bands whose
    measurement is unreliable are greyed over their band edges. ``predicted_bands``: per
    position a Monte Carlo band (:func:`draw_predicted_band`)."""
    with _rc():
        fig, axes = _new_figure(len(panels), 1, 1.45 * len(panels) + 0.5, legend_in=LEGEND_IN)
        for ax, p in zip(axes[:, 0], panels, strict=True):
            draw_il(ax, p, fmax_hz=fmax_hz, interval_label=interval_label)
            if predicted_bands and p.position in predicted_bands:
                draw_predicted_band(ax, np.asarray(p.centre_hz, dtype=float),
                                    predicted_bands[p.position], label=band_label)
        axes[-1, 0].set_xlabel("Band centre (Hz)")
        _legend(fig, axes[0, 0], extra=[(_unreliable_patch(), "unreliable band")])
        return _svg(fig)
