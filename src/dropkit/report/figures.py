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

#: band range outside which drop-test IL comparisons are informative only (the report's
#: DIN SPEC 45673-3 note: IL from artificial excitation is reliable around 20–100 Hz), Hz
INFORMATIVE_OUTSIDE_HZ = (10.0, 200.0)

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
    """One-third-octave levels at one position, dB re 1e-6 m/s², per section."""

    position: str
    centre_hz: np.ndarray
    reference_db: np.ndarray
    treated_db: np.ndarray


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


def time_history_figure(
    panels: Sequence[TimePanel], *, reference_label: str, treated_label: str
) -> bytes:
    """First impact per position (rows), reference and treated overlaid; time in ms."""
    with _rc():
        fig, axes = _new_figure(len(panels), 1, 1.45 * len(panels) + 0.4)
        for ax, p in zip(axes[:, 0], panels, strict=True):
            for tr, colour, label in (
                (p.reference, REF_COLOUR, reference_label),
                (p.treated, TREATED_COLOUR, treated_label),
            ):
                if tr is not None:
                    ax.plot(1e3 * np.asarray(tr.time_s), tr.accel_m_s2, color=colour, label=label)
            ax.set_title(_title(p.position), loc="left")
            ax.set_ylabel("Acceleration (m/s²)")
        axes[-1, 0].set_xlabel("Time from impact onset (ms)")
        axes[0, 0].legend(loc="upper right", frameon=False)
        return _svg(fig)


def psd_figure(panels: Sequence[PsdPanel], *, reference_label: str, treated_label: str) -> bytes:
    """Welch PSD per position (columns), log-log (Hou et al. Figures 13–15 style)."""
    with _rc():
        fig, axes = _new_figure(1, len(panels), 2.5)
        for ax, p in zip(axes[0], panels, strict=True):
            f = np.asarray(p.freq_hz)
            keep = f > 0
            ax.loglog(f[keep], np.asarray(p.reference_psd)[keep], color=REF_COLOUR,
                      label=reference_label, lw=0.6)
            ax.loglog(f[keep], np.asarray(p.treated_psd)[keep], color=TREATED_COLOUR,
                      label=treated_label, lw=0.6)
            _loglog_axes(ax)
            ax.set_title(_title(p.position), loc="left")
            ax.set_xlabel("Frequency (Hz)")
        axes[0, 0].set_ylabel("PSD ((m/s²)²/Hz)")
        axes[0, 0].legend(loc="lower left", frameon=False)
        return _svg(fig)


def levels_figure(
    panels: Sequence[LevelsPanel], *, reference_label: str, treated_label: str
) -> bytes:
    """One-third-octave levels per position (columns), both sections (Figures 16–18 style)."""
    with _rc():
        fig, axes = _new_figure(1, len(panels), 2.4)
        for ax, p in zip(axes[0], panels, strict=True):
            fc = np.asarray(p.centre_hz)
            ax.plot(fc, p.reference_db, "o-", ms=2.2, color=REF_COLOUR, label=reference_label)
            ax.plot(fc, p.treated_db, "s-", ms=2.2, color=TREATED_COLOUR, label=treated_label)
            _band_axis(ax, float(np.min(fc)) / 1.15, float(np.max(fc)) * 1.15,
                       dense=len(panels) == 1)
            ax.set_title(_title(p.position), loc="left")
            ax.set_xlabel("Band centre (Hz)")
        axes[0, 0].set_ylabel("Level (dB re 1 µm/s²)")
        axes[0, 0].legend(loc="lower center", frameon=False)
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
        fig, axes = _new_figure(len(panels), 1, 1.7 * len(panels) + 0.5, legend_in=0.25)
        for ax, p in zip(axes[:, 0], panels, strict=True):
            fc = np.asarray(p.centre_hz, dtype=float)
            for lo, hi, ok in zip(p.lower_hz, p.upper_hz, p.reliable, strict=True):
                if not ok:
                    ax.axvspan(lo, hi, color=UNRELIABLE_COLOUR, lw=0, zorder=0)
            ax.fill_between(fc, p.low_db, p.high_db, color=INTERVAL_COLOUR, alpha=0.45, lw=0,
                            label=f"measured, {interval_label}")
            ax.plot(fc, p.il_db, "o-", ms=2.4, color=REF_COLOUR, label="measured")
            if p.predicted_db is not None:
                ax.plot(fc, p.predicted_db, "--", color=PRED_COLOUR, label="predicted")
            if predicted_bands and p.position in predicted_bands:
                draw_predicted_band(ax, fc, predicted_bands[p.position], label=band_label)
            ax.axhline(0.0, color="black", lw=0.5)
            for f in INFORMATIVE_OUTSIDE_HZ:
                ax.axvline(f, color="#555555", lw=0.6, ls=":")
            _band_axis(ax, float(np.min(p.lower_hz)),
                       min(float(np.max(p.upper_hz)), fmax_hz * 1.12))
            ax.set_title(_title(p.position), loc="left")
            ax.set_ylabel("IL (dB)")
        axes[-1, 0].set_xlabel("Band centre (Hz)")
        from matplotlib.patches import Patch

        handles, labels = axes[0, 0].get_legend_handles_labels()
        handles.append(Patch(color=UNRELIABLE_COLOUR))
        labels.append("unreliable band")
        fig.legend(handles, labels, loc="upper center", frameon=False, ncols=len(labels),
                   bbox_to_anchor=(0.5, 1.0))
        return _svg(fig)
