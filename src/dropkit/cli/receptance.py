"""`dropkit receptance`: track receptance (Hou et al. eq. 19) — a thin layer over
:func:`dropkit.sim.receptance.receptance`."""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from dropkit.cli import opts
from dropkit.cli.app import app, emit, overrides, progress
from dropkit.cli.output import say, warn
from dropkit.errors import ModelError
from dropkit.tables import receptance_summary

if TYPE_CHECKING:
    from dropkit.sim.receptance import Receptance

#: default sweep of the command (the paper's Figures 5–7 span 1–3000 Hz), log-spaced
DEFAULT_FMIN_HZ = 1.0
DEFAULT_FMAX_HZ = 3000.0
DEFAULT_N_FREQ = 2000


@app.command()
def receptance(
    params: opts.ParamsOpt = None,
    mat: opts.MatOpt = None,
    at: Annotated[str, typer.Option(
        help="Driving point: midspan | sleeper | a position in m.")] = "midspan",
    modes: Annotated[int | None, typer.Option(
        help="Modal superposition with N modes (default: direct FE).")] = None,
    residual: Annotated[bool, typer.Option(
        "--residual", help="Add the truncated modes' static flexibility.")] = False,
    sets: opts.SetOpt = None,
    fmin: Annotated[float, typer.Option(help="Lowest frequency, Hz.")] = DEFAULT_FMIN_HZ,
    fmax: Annotated[float, typer.Option(help="Highest frequency, Hz.")] = DEFAULT_FMAX_HZ,
    n: Annotated[int, typer.Option(help="Number of log-spaced frequencies.")] = DEFAULT_N_FREQ,
    plot: Annotated[Path | None, typer.Option(
        help="Write magnitude and phase to FILE.png.")] = None,
    json_out: opts.JsonOpt = False,
) -> None:
    """Driving-point receptance of the rail, magnitude and phase (e^{iωt}: Im H ≤ 0).

    The track is the stack of ``stack.layers`` (e.g. ``--set stack.layers=pad,sleeper,ballast,
    deck``); ``--mat/--no-mat`` insert or remove the mat.
    """
    import numpy as np

    from dropkit.sim.params import load_params
    from dropkit.sim.receptance import receptance as compute

    if not (0 < fmin < fmax) or n < 2:
        raise ModelError("need 0 < --fmin < --fmax and --n >= 2")
    where: str | float = at
    if at not in ("midspan", "sleeper"):
        try:
            where = float(at)
        except ValueError:
            raise ModelError(f"--at {at!r}: expected midspan, sleeper or a position in m") from None
    freq = np.geomspace(fmin, fmax, n)
    t0 = time.perf_counter()
    with progress(json_out, "solving the track model…"):
        r = compute(load_params(params, overrides=overrides(sets)), mat=mat, at=where,
                    freq_hz=freq, modes=modes, residual=residual)
    runtime = time.perf_counter() - t0
    valid = r.valid_below_hz
    if valid is not None and fmax > valid:
        warn(f"{r.n_modes} modes reach {r.modal_f_max_hz:.0f} Hz: the modal receptance is valid "
             f"below {valid:.0f} Hz (a quarter of that), --fmax is {fmax:g} Hz; above, the "
             "truncated modes matter (tens of dB near and above the highest mode): use more "
             "--modes or the direct method (no --modes)")
    if plot is not None:
        _plot(r, plot)
    emit({**r.to_dict(), "runtime_s": round(runtime, 4)}, json_out,
         lambda _d: say(*receptance_summary(r, runtime)))


def _plot(r: Receptance, path: Path) -> None:
    """Magnitude and phase (:func:`dropkit.plot.receptance`) to the image ``path``."""
    import matplotlib.pyplot as plt

    from dropkit.plot import receptance as draw

    fig = draw(r, phase=True)[0].figure
    try:
        fig.savefig(path, dpi=120)
    except OSError as exc:
        raise ModelError(f"{path}: cannot write the plot ({exc.strerror})") from None
    finally:
        plt.close(fig)
