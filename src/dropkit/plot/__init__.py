"""Plotting, a leaf package every layer may import (it imports no other part of dropkit).

:mod:`dropkit.plot._figures` draws the report's panels as deterministic SVG; the functions here
are the notebook plots behind the ``.plot(ax=None)`` methods of recordings and results, drawn with
the same panel code, as ObsPy's ``Stream.plot()`` and pyfar's plot functions do.

Each function draws on ``ax`` (a matplotlib Axes, or one per position) or, when ``ax`` is None,
on a new pyplot figure, and returns the Axes it drew on (a list when there are several).
Units: time in s, acceleration in m/s² (each channel's SI unit), levels and insertion loss in dB,
receptance in m/N.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from dropkit.plot import _figures as fg

#: figure size of a new notebook figure per panel row, inches (width, height)
PANEL_IN = (7.0, 2.4)


def _axes(ax: Any, n: int) -> list[Any]:
    """``n`` Axes: the given ones (one Axes, or a sequence of ``n``) or a new pyplot figure."""
    if ax is None:
        import matplotlib.pyplot as plt

        _fig, axs = plt.subplots(n, 1, squeeze=False,
                                 figsize=(PANEL_IN[0], PANEL_IN[1] * n + 0.4),
                                 layout="constrained")
        return list(axs[:, 0])
    axs = list(np.ravel(np.asarray(ax, dtype=object)))
    if len(axs) != n:
        raise ValueError(f"need {n} Axes (one per position), got {len(axs)}")
    return axs


def _one_or_list(axs: list[Any]) -> Any:
    return axs[0] if len(axs) == 1 else axs


def _positions(available: Sequence[str], position: str | Sequence[str] | None) -> list[str]:
    from dropkit.errors import DropkitError

    if position is None:
        return list(available)
    wanted = [position] if isinstance(position, str) else list(position)
    missing = [p for p in wanted if p not in available]
    if missing:
        raise DropkitError(f"no position {', '.join(missing)} (have: {', '.join(available)})")
    return wanted


def recording(rec: Any, ax: Any = None, *, channels: Sequence[str] | None = None) -> Any:
    """Time history of a :class:`~dropkit.recording.Recording`'s channels.

    Parameters
    ----------
    rec : Recording
        The signal; time in s from the first sample, values in each channel's SI unit
        (acceleration in m/s²).
    ax : matplotlib Axes, optional
        Where to draw; None: a new pyplot figure.
    channels : sequence of str, optional
        Channel names or positions to draw (default: all).

    Returns
    -------
    matplotlib Axes
        The Axes drawn on.

    Raises
    ------
    DropkitError
        A name in ``channels`` is neither a channel nor a position of ``rec``.

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> from dropkit.dsp import synthetic_drop
    >>> from dropkit.plot import recording
    >>> ax = recording(synthetic_drop(), Figure().add_subplot(), channels=["rail"])
    >>> ax.get_xlabel(), ax.get_ylabel()
    ('Time (s)', 'm/s^2')
    """
    (axis,) = _axes(ax, 1)
    rows = range(len(rec.channels)) if channels is None else [
        rec.index(k, quantity=None) for k in channels]
    t = rec.time_s
    units = set()
    for i in rows:
        ch = rec.channels[i]
        units.add(ch.unit)
        axis.plot(t, rec.data[i], lw=0.6, label=f"{ch.name} ({ch.position}, {ch.unit})")
    axis.set_xlabel("Time (s)")
    axis.set_ylabel(units.pop() if len(units) == 1 else "value (SI unit of each channel)")
    sec, drop = rec.meta.get("section"), rec.meta.get("drop")
    if sec is not None:
        axis.set_title(f"{sec}" + ("" if drop is None else f", drop {drop}"), loc="left")
    axis.legend(loc="best", frameon=False, fontsize="small")
    return axis


def band_levels(lv: Any, ax: Any = None) -> Any:
    """Energy levels of one :class:`~dropkit.dsp._levels.BandLevels` per band.

    Parameters
    ----------
    lv : BandLevels
        Band levels, dB re the reference of its quantity (acceleration: 1 µm/s², ISO 1683),
        on bands in Hz.
    ax : matplotlib Axes, optional
        Where to draw; None: a new pyplot figure.

    Returns
    -------
    matplotlib Axes
        The Axes drawn on (band centre frequency in Hz on a log axis).

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> from dropkit.dsp import band_levels as levels, synthetic_drop, third_octave_bands
    >>> from dropkit.plot import band_levels
    >>> rec = synthetic_drop()
    >>> lv = levels(rec.signal("rail"), fs_hz=rec.fs_hz, position="rail",
    ...             bands=third_octave_bands(20.0, 1000.0))
    >>> band_levels(lv, Figure().add_subplot()).get_xscale()
    'log'
    """
    (axis,) = _axes(ax, 1)
    b = lv.bands
    fg.draw_levels(axis, fg.LevelsPanel(lv.position or lv.channel or "signal", b.centre_hz,
                                        lv.level_db, np.full(len(b), np.nan),
                                        lower_hz=b.lower_hz, upper_hz=b.upper_hz,
                                        reliable=np.ones(len(b), dtype=bool)),
                   reference_label=lv.channel or lv.position or "levels", treated_label=None)
    return axis


def section_levels(section: Any, ax: Any = None, *,
                   position: str | Sequence[str] | None = None) -> Any:
    """Mean one-third-octave levels of a :class:`~dropkit.dsp._results.SectionAnalysis`.

    One Axes per position: the mean level (dB re 1 µm/s² for acceleration, ISO 1683) per
    one-third-octave band (IEC 61260-1, Hz), the drops' interval shaded and unreliable bands
    greyed.

    Parameters
    ----------
    section : SectionAnalysis
        The analysed drops of one section.
    ax : matplotlib Axes or sequence of Axes, optional
        One Axes per drawn position; None: a new pyplot figure.
    position : str or sequence of str, optional
        The positions to draw (default: all of ``section``).

    Returns
    -------
    matplotlib Axes or list of Axes
        One Axes per position (a single Axes for one position).

    Raises
    ------
    DropkitError
        A position that ``section`` does not have.
    ValueError
        ``ax`` is not one Axes per position.

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> from dropkit.dsp import analyze_recordings, synthetic_drop
    >>> from dropkit.plot import section_levels
    >>> drops = [synthetic_drop(seed=s, drop=s + 1, section="ref") for s in range(2)]
    >>> ref = analyze_recordings(drops, section="ref")
    >>> ax = section_levels(ref, Figure().add_subplot(), position="rail")
    >>> ax.get_title(loc="left"), ax.get_xscale()
    ('Rail', 'log')
    """
    pos = _positions(list(section.positions), position)
    axs = _axes(ax, len(pos))
    b = section.bands
    for axis, p in zip(axs, pos, strict=True):
        pa = section.positions[p]
        lv = pa.levels
        axis.fill_between(b.centre_hz, lv.low_db, lv.high_db, color=fg.INTERVAL_COLOUR,
                          alpha=0.4, lw=0, label=f"{100 * lv.confidence:g} % interval")
        fg.draw_levels(axis, fg.LevelsPanel(p, b.centre_hz, lv.level_db,
                                            np.full(len(b), np.nan), lower_hz=b.lower_hz,
                                            upper_hz=b.upper_hz, reliable=pa.reliable),
                       reference_label=f"{section.section} ({lv.mode} mean, {lv.n_drops} drops)",
                       treated_label=None)
    axs[0].legend(loc="lower right", frameon=False, fontsize="small")
    return _one_or_list(axs)


def insertion_loss(il: Any, ax: Any = None, *, position: str | Sequence[str] | None = None,
                   predicted: Any = None) -> Any:
    """Insertion loss of a :class:`~dropkit.dsp._il.InsertionLoss` with its interval.

    One Axes per position: the insertion loss IL = L_reference − L_treated, dB, per band
    (centre frequency in Hz), its interval, unreliable bands greyed.

    Parameters
    ----------
    il : InsertionLoss
        The measured (or simulated) insertion loss.
    ax, position
        As in :func:`section_levels` (the positions of ``il``).
    predicted : InsertionLoss, optional
        Another insertion loss on the same bands, drawn dashed.

    Returns
    -------
    matplotlib Axes or list of Axes
        As :func:`section_levels` returns, and raises on a position or ``ax`` that does not fit.

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> from dropkit.dsp import analyze_recordings, insertion_loss, synthetic_drop
    >>> from dropkit.plot import insertion_loss as draw_il
    >>> drops = [synthetic_drop(seed=s, drop=s + 1, section="ref") for s in range(2)]
    >>> ref = analyze_recordings(drops, section="ref")
    >>> mat = [synthetic_drop(seed=s + 5, drop=s + 1, section="mat", gains={"ballast": 0.5})
    ...        for s in range(2)]
    >>> il = insertion_loss(ref, analyze_recordings(mat, section="mat"))
    >>> draw_il(il, Figure().add_subplot(), position="ballast").get_xlabel()
    'Band centre (Hz)'
    """
    pos = _positions(list(il.positions), position)
    axs = _axes(ax, len(pos))
    b = il.bands
    label = f"{100 * il.confidence:g} % interval"
    for axis, p in zip(axs, pos, strict=True):
        v = il.positions[p]
        pred = None
        if predicted is not None and p in predicted.positions:
            pred = np.asarray(predicted.positions[p].il_db, dtype=float)
        fg.draw_il(axis, fg.IlPanel(p, b.centre_hz, b.lower_hz, b.upper_hz, v.il_db, v.low_db,
                                    v.high_db, v.reliable, pred),
                   fmax_hz=float(np.max(b.upper_hz)), interval_label=label)
        axis.set_xlabel("Band centre (Hz)")
    axs[0].legend(loc="upper right", frameon=False, fontsize="small")
    axs[0].figure.suptitle(f"insertion loss {il.reference} → {il.treated}", fontsize="medium")
    return _one_or_list(axs)


def receptance(r: Any, ax: Any = None, *, phase: bool = False) -> Any:
    """Magnitude of a receptance (:class:`dropkit.sim.receptance.Receptance`), log-log.

    Parameters
    ----------
    r : Receptance
        Receptance magnitude in m/N over frequency in Hz; its peaks (Hz) are marked.
    ax : matplotlib Axes or sequence of Axes, optional
        One Axes (two with ``phase``); None: a new pyplot figure.
    phase : bool
        Also draw the phase lag, deg, on a second Axes below.

    Returns
    -------
    matplotlib Axes or list of Axes
        The magnitude Axes, or [magnitude, phase] with ``phase``.

    Raises
    ------
    ValueError
        ``ax`` is not one Axes (two with ``phase``).

    Examples
    --------
    >>> import numpy as np
    >>> from matplotlib.figure import Figure
    >>> from dropkit.plot import receptance as draw
    >>> from dropkit.sim import load_params, receptance
    >>> r = receptance(load_params(), freq_hz=np.geomspace(20.0, 1000.0, 40))
    >>> mag, ph = draw(r, Figure().subplots(2, 1), phase=True)
    >>> mag.get_ylabel(), ph.get_ylabel()
    ('|H| (m/N)', 'Phase lag (deg)')
    """
    axs = _axes(ax, 2 if phase else 1)
    axis = axs[0]
    axis.loglog(r.freq_hz, r.magnitude_m_per_n, color=fg.REF_COLOUR)
    for f in getattr(r, "peaks_hz", ()):
        axis.axvline(f, color="0.7", lw=0.8, ls="--")
    axis.set_xlabel("Frequency (Hz)")
    axis.set_ylabel("|H| (m/N)")
    axis.set_title(f"receptance at {r.at}, {'mat' if r.mat else 'no mat'}, {r.method}",
                   loc="left")
    if phase:
        axs[1].semilogx(r.freq_hz, -r.phase_deg, color=fg.REF_COLOUR)
        axs[1].set_xlabel("Frequency (Hz)")
        axs[1].set_ylabel("Phase lag (deg)")
    return _one_or_list(axs)
