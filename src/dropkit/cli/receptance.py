"""`dropkit receptance`: track receptance (Hou et al. eq. 19) — a thin layer over
:func:`dropkit.sim.receptance.receptance`."""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from dropkit.cli.app import JsonOpt, MatOpt, SetOpt, app, console, print_json, show_progress
from dropkit.cli.output import say
from dropkit.errors import ModelError
from dropkit.tables import Col, Table

if TYPE_CHECKING:
    from dropkit.sim.receptance import Receptance

#: default sweep of the command (the paper's Figures 5–7 span 1–3000 Hz), log-spaced
DEFAULT_FMIN_HZ = 1.0
DEFAULT_FMAX_HZ = 3000.0
DEFAULT_N_FREQ = 2000


@app.command()
def receptance(
    params: Annotated[
        Path | None, typer.Option("--params", help="Parameter file (TOML); default: Table 1.")
    ] = None,
    mat: MatOpt = None,
    at: Annotated[
        str, typer.Option("--at", help="Driving point: midspan | sleeper | a position in m.")
    ] = "midspan",
    modes: Annotated[
        int | None,
        typer.Option("--modes", help="Modal superposition with N modes (default: direct FE)."),
    ] = None,
    residual: Annotated[
        bool, typer.Option("--residual", help="Add the truncated modes' static flexibility.")
    ] = False,
    sets: SetOpt = None,
    fmin: Annotated[float, typer.Option("--fmin", help="Lowest frequency, Hz.")] = DEFAULT_FMIN_HZ,
    fmax: Annotated[float, typer.Option("--fmax", help="Highest frequency, Hz.")] = DEFAULT_FMAX_HZ,
    n: Annotated[int, typer.Option("--n", help="Number of log-spaced frequencies.")] = (
        DEFAULT_N_FREQ),
    plot: Annotated[
        Path | None, typer.Option("--plot", help="Write magnitude and phase to FILE.png.")
    ] = None,
    json_out: JsonOpt = False,
) -> None:
    """Driving-point receptance of the rail, magnitude and phase (e^{iωt}: Im H ≤ 0).

    The track is the stack of ``stack.layers`` (e.g. ``--set stack.layers=pad,sleeper,ballast,
    deck``); ``--mat/--no-mat`` insert or remove the mat.
    """
    import numpy as np

    from dropkit.options import parse_pairs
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
    p = load_params(params, overrides=parse_pairs(sets, option="--set",
                                                      what="section.key=value"))
    freq = np.geomspace(fmin, fmax, n)
    t0 = time.perf_counter()
    if show_progress() and not json_out:
        with console.status("solving the track model…"):
            r = compute(p, mat=mat, at=where, freq_hz=freq, modes=modes, residual=residual)
    else:
        r = compute(p, mat=mat, at=where, freq_hz=freq, modes=modes, residual=residual)
    runtime = time.perf_counter() - t0
    if plot is not None:
        _plot(r, plot)
    if json_out:
        print_json({**r.to_dict(), "runtime_s": round(runtime, 4)})
        return
    _table(r, runtime)


def _table(r: Receptance, runtime_s: float) -> None:
    import numpy as np

    how = "direct FE" if r.method == "direct" else f"modal, {r.n_modes} modes"
    if r.residual:
        how += " + residual"
    title = (f"receptance at {r.at} (x = {r.x_m:g} m), {' / '.join(r.layers)}, {how}, "
             f"{len(r.freq_hz)} frequencies in {runtime_s:.2f} s")
    rows = []
    for i, fp in enumerate(r.peaks_hz, start=1):
        k = int(np.argmin(np.abs(r.freq_hz - fp)))
        rows.append([str(i), f"{fp:.1f}", f"{r.magnitude_m_per_n[k]:.3e}",
                     f"{r.phase_deg[k]:.1f}"])
    say(Table(title, [Col(c, True) for c in ("peak", "f [Hz]", "|H| [m/N]", "phase [deg]")],
              rows))
    say(f"static-end |H({r.freq_hz[0]:g} Hz)| = {r.magnitude_m_per_n[0]:.3e} m/N")


def _plot(r: Receptance, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    ax1.loglog(r.freq_hz, r.magnitude_m_per_n)
    for fp in r.peaks_hz:
        ax1.axvline(fp, color="0.7", lw=0.8, ls="--")
    ax1.set_ylabel("|H| [m/N]")
    ax1.set_title(f"receptance at {r.at}, {' / '.join(r.layers)}, {r.method}")
    ax2.semilogx(r.freq_hz, -r.phase_deg)
    ax2.set_ylabel("phase lag [deg]")
    ax2.set_xlabel("frequency [Hz]")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=120)
    except OSError as exc:
        raise ModelError(f"{path}: cannot write the plot ({exc.strerror})") from None
    finally:
        plt.close(fig)
