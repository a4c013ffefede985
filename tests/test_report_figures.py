"""Figures: deterministic SVG bytes, text as paths (no font needed), unreliable bands greyed."""

from __future__ import annotations

import re

import numpy as np

from dropkit.report import figures as fg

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


def test_other_figures_render() -> None:
    t = np.arange(0, 0.01, 1e-4)
    tp = [fg.TimePanel("rail", fg.Trace(t, np.sin(t)), None)]
    assert fg.time_history_figure(tp, reference_label="a", treated_label="b").startswith(b"<?xml")
    f = np.linspace(0, 100, 11)
    assert b"<svg" in fg.psd_figure([fg.PsdPanel("rail", f, f + 1, f + 2)],
                                    reference_label="a", treated_label="b")
    assert b"<svg" in fg.levels_figure([fg.LevelsPanel("rail", f + 1, f, f)],
                                       reference_label="a", treated_label="b")
