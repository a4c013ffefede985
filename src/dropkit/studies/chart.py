"""The design chart of a sweep and the chart of a sensitivity study (matplotlib → SVG and
PNG).

One parameter: a line family — the IL spectrum at every grid value (left) and the metrics
against the parameter (right), the points that meet the target marked. Two parameters: a heat
map of the target's metric (else the first metric) over the grid with the target's contour and
the points that meet it marked. Drawn on a bare ``Figure`` (no pyplot state); the SVG carries no
date and fixed element ids, so the same sweep gives the same bytes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from dropkit.studies.sweep import SweepResult

#: rc settings of deterministic, self-contained SVG (as the report figures)
CHART_RC = {"svg.fonttype": "path", "svg.hashsalt": "dropkit-sweep", "font.size": 8.0,
            "axes.grid": True, "grid.linewidth": 0.3}


def _figure(result: SweepResult, position: str) -> Any:
    from matplotlib import colormaps
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    spec = result.spec
    nominal = np.array([b["nominal_hz"] for b in result.bands])
    if len(spec.params) == 1:
        fig = Figure(figsize=(9.0, 3.6), layout="constrained")
        ax_il, ax_m = fig.subplots(1, 2)
        p = spec.params[0]
        x = p.values()
        il = result.column(f"il_{position}_db")
        cmap = colormaps["viridis"]
        for i, v in enumerate(x):
            ax_il.semilogx(nominal, il[i], color=cmap(i / max(len(x) - 1, 1)), lw=1.0,
                           label=f"{v:.3g}")
        ax_il.axhline(0.0, color="k", lw=0.5)
        ax_il.set_xlabel("one-third-octave band [Hz]")
        ax_il.set_ylabel(f"insertion loss at {position} [dB]")
        ax_il.legend(title=p.key, fontsize=6, title_fontsize=6, ncols=2)
        for m in spec.metrics:
            y = result.metric(m.name, position)
            ax_m.plot(x, y, marker="o", ms=3, label=f"{m.name} [{m.unit}]")
        t = spec.target
        if t is not None:
            met = result.meets(position)
            y = result.metric(t.metric.name, position)
            ax_m.axhline(t.value, color="#c2571a", ls="--", lw=0.8, label=f"target {t.text}")
            ax_m.plot(x[met], y[met], "s", mfc="none", mec="#2e7d32", ms=8,
                      label="meets the target")
        if p.log:
            ax_m.set_xscale("log")
            ax_m.xaxis.set_minor_formatter(NullFormatter())
        ax_m.set_xlabel(p.key)
        ax_m.set_ylabel("metric")
        ax_m.legend(fontsize=6)
        fig.suptitle(f"sweep {result.run.study_id}: {p.label}")
        return fig
    p1, p2 = spec.params
    t = spec.target
    m = t.metric if t is not None else spec.metrics[0]
    z = result.metric(m.name, position)
    fig = Figure(figsize=(5.5, 4.2), layout="constrained")
    ax = fig.subplots()
    x, y = p2.values(), p1.values()
    mesh = ax.pcolormesh(x, y, z, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=f"{m.name} at {position} [{m.unit}]")
    if t is not None:
        if min(z.shape) >= 2 and np.nanmin(z) < t.value < np.nanmax(z):
            ax.contour(x, y, z, levels=[t.value], colors="#c2571a", linewidths=1.2)
        met = result.meets(position)
        yy, xx = np.meshgrid(y, x, indexing="ij")
        ax.plot(xx[met], yy[met], "s", mfc="none", mec="w", ms=7, label=f"meets {t.text}")
        ax.legend(fontsize=6, loc="upper right")
    if p2.log:
        ax.set_xscale("log")
    if p1.log:
        ax.set_yscale("log")
    ax.set_xlabel(p2.key)
    ax.set_ylabel(p1.key)
    ax.set_title(f"sweep {result.run.study_id}")
    return fig


def write_chart(result: SweepResult, out: str | Path, *, position: str | None = None
                ) -> list[Path]:
    """Write the design chart as ``out`` (SVG) and the same stem ``.png``; returns both paths."""
    import matplotlib

    out = Path(out)
    svg, png = out.with_suffix(".svg"), out.with_suffix(".png")
    pos = position or result.spec.position
    with matplotlib.rc_context(CHART_RC):
        fig = _figure(result, pos)
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(svg, format="svg", metadata={"Date": None})
        fig.savefig(png, format="png", dpi=150, metadata={"Software": None})
    return [svg, png]


def write_sensitivity_chart(result: Any, out: str | Path) -> list[Path]:
    """Write the chart of a sensitivity study (:func:`dropkit.plot._sensitivity.
    sensitivity_figure`: the IL's indices at the measured positions, rail, sleeper and ballast)
    as ``out`` (SVG) and the same stem ``.png``; returns both paths."""
    from dropkit.plot._sensitivity import save_figure, sensitivity_figure
    from dropkit.studies._sensitivity import PRINTED_POSITIONS

    out = Path(out)
    svg, png = out.with_suffix(".svg"), out.with_suffix(".png")
    il = result.indices["il"]
    fig = sensitivity_figure([b["centre_hz"] for b in result.bands],
                             {p: il[p] for p in PRINTED_POSITIONS if p in il} or il,
                             title=f"sensitivity {result.run.study_id}: Sobol indices, N = "
                                   f"{result.spec.base_n}")
    out.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, svg, "svg")
    save_figure(fig, png, "png")
    return [svg, png]
