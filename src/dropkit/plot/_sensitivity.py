"""The chart of a Sobol sensitivity study: per position, the total index (solid) and the
first-order index (dashed) of each parameter against the band (matplotlib, a bare ``Figure``,
deterministic SVG as the report figures)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

#: rc settings of deterministic, self-contained SVG
RC = {"svg.fonttype": "path", "svg.hashsalt": "dropkit-sensitivity", "font.size": 8.0,
      "axes.grid": True, "grid.linewidth": 0.3}


def sensitivity_figure(centre_hz: Sequence[float],
                       indices: Mapping[str, Mapping[str, Mapping[str, Sequence[Any]]]], *,
                       title: str, what: str = "insertion loss") -> Any:
    """A matplotlib ``Figure``: one panel per position of ``indices`` (``{position: {key:
    {"S1": [...], "ST": [...]}}}``, per band; ``None`` where not defined) against the band
    centres ``centre_hz`` (Hz, log axis).

    Examples
    --------
    >>> from dropkit.plot._sensitivity import sensitivity_figure
    >>> fig = sensitivity_figure([50.0, 63.0], {"rail": {"pad.stiffness_n_m": {
    ...     "S1": [0.7, None], "ST": [0.8, None]}}}, title="example")
    >>> len(fig.axes)
    1
    """
    import matplotlib

    with matplotlib.rc_context(RC):
        return _draw(np.asarray(centre_hz, dtype=float), indices, title, what)


def _draw(f: np.ndarray, indices: Mapping[str, Mapping[str, Mapping[str, Sequence[Any]]]],
          title: str, what: str) -> Any:
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    positions = list(indices)
    fig = Figure(figsize=(7.0, 1.9 * len(positions) + 0.6), layout="constrained")
    axes = fig.subplots(len(positions), 1, squeeze=False)[:, 0]
    cmap = colormaps["tab10"]
    for ax, p in zip(axes, positions, strict=True):
        for i, (key, v) in enumerate(indices[p].items()):
            st = np.array([np.nan if x is None else x for x in v["ST"]], dtype=float)
            s1 = np.array([np.nan if x is None else x for x in v["S1"]], dtype=float)
            ax.semilogx(f, st, color=cmap(i % 10), lw=1.2, label=f"{key} (total)")
            ax.semilogx(f, s1, color=cmap(i % 10), lw=0.8, ls="--")
        ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel(f"Sobol index\n{what} at {p}")
    axes[-1].set_xlabel("one-third-octave band [Hz] (dashed: first-order index)")
    axes[0].legend(fontsize=6, ncols=2, loc="upper right")
    fig.suptitle(title)
    return fig


def save_figure(fig: Any, target: Any, fmt: str = "svg") -> None:
    """Save as deterministic SVG (no date, fixed ids) or PNG (no software tag) to ``target``
    (a path or a binary file)."""
    import matplotlib

    with matplotlib.rc_context(RC):
        if fmt == "svg":
            fig.savefig(target, format="svg", metadata={"Date": None})
        else:
            fig.savefig(target, format="png", dpi=150, metadata={"Software": None})
