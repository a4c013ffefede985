"""Figures: deterministic SVG bytes, text as paths (no font needed), unreliable bands greyed."""

from __future__ import annotations

import re

import numpy as np

from dropkit.plot import _figures as fg

G = 10 ** (3 / 10)


def panel(reliable: list[bool]) -> fg.IlPanel:
    fc = 1000.0 * G ** (np.arange(-10, -10 + len(reliable)) / 3)  # IEC 61260-1 centres, Hz
    il = np.linspace(-5, 15, fc.size)
    return fg.IlPanel("rail", fc, fc * G ** (-1 / 6), fc * G ** (1 / 6), il, il - 2, il + 2,
                      np.array(reliable), il + 1)


def test_il_figure_deterministic_text_as_paths_and_greyed_bands() -> None:
    rel = [False, False, True, True, False, True]
    a = fg.il_figure([panel(rel)], fmax_hz=600.0, interval_label="95 % interval")
    b = fg.il_figure([panel(rel)], fmax_hz=600.0, interval_label="95 % interval")
    assert a == b
    svg = a.decode()
    assert "<text" not in svg  # svg.fonttype = 'path'
    assert "dc:date" not in svg  # no creation date in the metadata
    # one grey patch per unreliable band plus the legend's swatch
    grey = re.findall(r"fill:\s*#d9d9d9", svg)
    assert len(grey) == rel.count(False) + 1


def _captured(monkeypatch):  # noqa: ANN001, ANN202
    """Keep every matplotlib Figure a figure function renders (then render it as usual)."""
    figs = []
    real = fg._svg

    def keep(fig):  # noqa: ANN001, ANN202
        figs.append(fig)
        return real(fig)

    monkeypatch.setattr(fg, "_svg", keep)
    return figs


def _svg_root(data: bytes):  # noqa: ANN202
    import xml.etree.ElementTree as ET

    root = ET.fromstring(data)  # well-formed XML, whole document
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    return root


def test_time_history_figure_plots_the_traces_in_ms(monkeypatch) -> None:  # noqa: ANN001
    """One row per position; each trace plotted as given, time converted s → ms; a missing
    treated trace is simply absent."""
    figs = _captured(monkeypatch)
    t = np.arange(0, 0.01, 1e-4)
    ref, trt = np.sin(2 * np.pi * 500 * t), 0.5 * np.cos(2 * np.pi * 500 * t)
    panels = [fg.TimePanel("rail", fg.Trace(t, ref), fg.Trace(t, trt)),
              fg.TimePanel("sleeper", fg.Trace(t, 0.1 * ref), None)]
    _svg_root(fg.time_history_figure(panels, reference_label="a", treated_label="b"))
    (fig,) = figs
    axes = fig.get_axes()
    assert [ax.get_title(loc="left") for ax in axes] == ["Rail", "Sleeper"]
    rail = axes[0].get_lines()
    assert [ln.get_label() for ln in rail] == ["a", "b"]
    np.testing.assert_allclose(rail[0].get_xdata(), 1e3 * t)
    np.testing.assert_array_equal(rail[0].get_ydata(), ref)
    np.testing.assert_array_equal(rail[1].get_ydata(), trt)
    (sleeper,) = axes[1].get_lines()
    np.testing.assert_array_equal(sleeper.get_ydata(), 0.1 * ref)


def test_psd_figure_is_log_log_without_the_zero_frequency(monkeypatch) -> None:  # noqa: ANN001
    figs = _captured(monkeypatch)
    f = np.linspace(0, 100, 11)
    _svg_root(fg.psd_figure([fg.PsdPanel("rail", f, f + 1, f + 2),
                             fg.PsdPanel("ballast", f, 2 * f + 1, f + 3)],
                            reference_label="a", treated_label="b"))
    (fig,) = figs
    axes = fig.get_axes()
    assert [ax.get_title(loc="left") for ax in axes] == ["Rail", "Ballast"]
    for ax, (r, tr) in zip(axes, ((f + 1, f + 2), (2 * f + 1, f + 3)), strict=True):
        assert ax.get_xscale() == ax.get_yscale() == "log"
        a, b = ax.get_lines()
        np.testing.assert_array_equal(a.get_xdata(), f[1:])  # f = 0 cannot be on a log axis
        np.testing.assert_array_equal(a.get_ydata(), r[1:])
        np.testing.assert_array_equal(b.get_ydata(), tr[1:])


def test_levels_figure_plots_both_sections_at_the_band_centres(monkeypatch) -> None:  # noqa: ANN001
    figs = _captured(monkeypatch)
    fc = 1000.0 * G ** (np.arange(-10, 0) / 3)
    ref, trt = np.linspace(80, 100, fc.size), np.linspace(70, 95, fc.size)
    _svg_root(fg.levels_figure([fg.LevelsPanel("sleeper", fc, ref, trt)],
                               reference_label="nomat", treated_label="mat"))
    (ax,) = figs[0].get_axes()
    assert ax.get_xscale() == "log" and ax.get_title(loc="left") == "Sleeper"
    a, b = ax.get_lines()
    assert (a.get_label(), b.get_label()) == ("nomat", "mat")
    np.testing.assert_array_equal(a.get_xdata(), fc)
    np.testing.assert_array_equal(a.get_ydata(), ref)
    np.testing.assert_array_equal(b.get_ydata(), trt)
    lo, hi = ax.get_xlim()
    assert lo < fc.min() and hi > fc.max()  # every band visible


def test_il_figure_plots_measured_interval_and_prediction(monkeypatch) -> None:  # noqa: ANN001
    figs = _captured(monkeypatch)
    p = panel([True] * 6)
    _svg_root(fg.il_figure([p], fmax_hz=600.0, interval_label="95 % interval"))
    (ax,) = figs[0].get_axes()
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    np.testing.assert_array_equal(lines["measured"].get_ydata(), p.il_db)
    np.testing.assert_array_equal(lines["predicted"].get_ydata(), p.predicted_db)
    np.testing.assert_array_equal(lines["measured"].get_xdata(), p.centre_hz)
    (band,) = ax.collections  # the interval, between low and high
    vertices = band.get_paths()[0].vertices
    assert np.isclose(vertices[:, 1].min(), p.low_db.min())
    assert np.isclose(vertices[:, 1].max(), p.high_db.max())


def test_il_legend_with_a_study_band_fits_the_figure(monkeypatch) -> None:  # noqa: ANN001
    """With a Monte Carlo band (``--study``) the IL legend has six entries, one long: every
    entry lies inside the figure's width (it was one row wider than the 6.5 in page figure,
    cut at both ends: "ured, 95 % interval … unre") and above the panels."""
    figs = _captured(monkeypatch)
    p = panel([True, False, True, True, True, True])
    band = {"p5_db": p.il_db - 3, "p50_db": p.il_db, "p95_db": p.il_db + 3}
    fg.il_figure([p, p], fmax_hz=600.0, interval_label="95 % interval",
                 predicted_bands={"rail": band},
                 band_label="predicted 5–95 % (study mc-0123abcd, n = 200)")
    fig = figs[-1]
    fig.canvas.draw()
    leg = fig.legends[0]
    assert len(leg.get_texts()) == 6
    top_axes = max(ax.get_position().y1 for ax in fig.axes) * fig.bbox.height
    for t in leg.get_texts():
        box = t.get_window_extent()
        assert box.x0 >= 0 and box.x1 <= fig.bbox.width, t.get_text()
        assert box.y0 >= top_axes - 1.0 and box.y1 <= fig.bbox.height, t.get_text()
