"""MkDocs hook of the viscoelastic-layer page (``mkdocs.yml``: ``hooks:``): its figure and its
table are computed from the shipped parameter files at build time, so they never go stale.

- ``viscoelastic-fit.svg``: the stiffening ratio |k*|/k_static and the loss factor against
  frequency of the shipped data-sheet mat (``mat_datasheet.toml``: the sheet's points and the
  fitted generalised Maxwell series), of the standard-linear-solid mat (``mat_sls.toml``: the
  curve and its stated point) and of the shipped Kelvin–Voigt mat;
- the marker ``<!-- viscoelastic-fit-table -->`` of ``viscoelastic.md`` becomes the table of
  the sheet's points against the fit, and ``<!-- viscoelastic-branches-table -->`` the table
  of the fitted branches.

Run as a script (``python docs/hooks_viscoelastic.py OUT.svg``) it writes the figure alone.
"""

from __future__ import annotations

import io
import sys
from typing import Any

import numpy as np

PAGE = "viscoelastic.md"
FIGURE = "viscoelastic-fit.svg"
FIT_TABLE = "<!-- viscoelastic-fit-table -->"
BRANCH_TABLE = "<!-- viscoelastic-branches-table -->"


def _mats() -> dict[str, Any]:
    from dropkit.sim._track import build_track
    from dropkit.sim.params import load_params, shipped_path
    from dropkit.viscoelastic import prony_series

    kv = load_params()
    k_kv = float(build_track(kv, mat=True).supports.mat_k_n_m[0])
    sheet = load_params(shipped_path("mat_datasheet.toml")).mat
    sls = load_params(shipped_path("mat_sls.toml")).mat
    return {"sheet": sheet, "fit": prony_series(sheet, causal=True, section="mat"),
            "sls": sls, "sls_series": prony_series(sls, causal=True, section="mat"),
            "kv_eta_per_hz": 2 * np.pi * kv.mat.damping_n_s_m / k_kv}


def figure_svg() -> str:
    """The page's figure, SVG text (deterministic: no date, fixed hash salt)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    m = _mats()
    f = np.geomspace(1.0, 1000.0, 300)
    fig = Figure(figsize=(7.0, 5.2))
    ax_k, ax_e = fig.subplots(2, 1, sharex=True)
    for kappa, style, label in ((m["fit"].kappa(f), "-", "Maxwell fit (mat_datasheet.toml)"),
                                (m["sls_series"].kappa(f), "--", "SLS (mat_sls.toml)")):
        ax_k.semilogx(f, np.abs(kappa), style, label=label)
        ax_e.semilogx(f, kappa.imag / kappa.real, style, label=label)
    kv = 1 + 1j * m["kv_eta_per_hz"] * f
    ax_k.semilogx(f, np.abs(kv), ":", label="Kelvin–Voigt (shipped mat)")
    ax_e.semilogx(f, kv.imag, ":", label="Kelvin–Voigt (shipped mat)")
    s = m["sheet"]
    ax_k.plot(s.sheet_freq_hz, s.sheet_stiffening_ratio, "ko", label="data sheet")
    ax_e.plot(s.sheet_freq_hz, s.sheet_loss_factor, "ko", label="data sheet")
    sls = m["sls"]
    ax_k.plot([sls.at_hz], [sls.stiffening_ratio], "k*", ms=10, label="SLS stated point")
    ax_e.plot([sls.at_hz], [sls.loss_factor], "k*", ms=10, label="SLS stated point")
    ax_k.set_ylabel("|k*| / k_static")
    ax_e.set_ylabel("loss factor η")
    ax_k.set_ylim(0.9, 2.0)
    ax_e.set_ylim(0.0, 0.4)
    ax_e.set_xlabel("frequency [Hz]")
    for ax in (ax_k, ax_e):
        ax.grid(True, which="both", lw=0.3)
    ax_k.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    out = io.StringIO()
    with matplotlib.rc_context({"svg.hashsalt": "dropkit", "svg.fonttype": "none"}):
        fig.savefig(out, format="svg", metadata={"Date": None})
    return out.getvalue()


def fit_table() -> str:
    """Markdown: the data sheet's points against the fitted series."""
    m = _mats()
    s, fit = m["sheet"], m["fit"]
    k = fit.kappa(np.asarray(s.sheet_freq_hz))
    rows = ["| f [Hz] | sheet \\|k\\*\\|/k_s | fit | Δ | sheet η | fit | Δ |",
            "|---:|---:|---:|---:|---:|---:|---:|"]
    for f, r, e, kf in zip(s.sheet_freq_hz, s.sheet_stiffening_ratio, s.sheet_loss_factor, k,
                           strict=True):
        eta = kf.imag / kf.real
        rows.append(f"| {f:g} | {r:.2f} | {abs(kf):.4f} | {100 * (abs(kf) / r - 1):+.2f} % "
                    f"| {e:.2f} | {eta:.4f} | {eta - e:+.4f} |")
    return "\n".join(rows)


def branch_table() -> str:
    """Markdown: the fitted branches (relaxation frequency, time and strength)."""
    fit = _mats()["fit"]
    rows = ["| branch | 1/(2πτ) [Hz] | τ [s] | r_i = k_i / k_s |", "|---:|---:|---:|---:|"]
    for i, (r, tau) in enumerate(zip(fit.strength, fit.tau_s, strict=True)):
        rows.append(f"| {i} | {1 / (2 * np.pi * tau):.3g} | {tau:.3g} | {r:.4f} |")
    return "\n".join(rows)


def on_files(files: Any, config: Any) -> Any:
    from mkdocs.structure.files import File

    files.append(File.generated(config, FIGURE, content=figure_svg()))
    return files


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    if page.file.src_uri != PAGE:
        return markdown
    return markdown.replace(FIT_TABLE, fit_table()).replace(BRANCH_TABLE, branch_table())


if __name__ == "__main__":
    with open(sys.argv[1], "w", encoding="utf-8") as fh:
        fh.write(figure_svg())
