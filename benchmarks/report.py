"""Report timings: figures, Typst rendering alone, and (when the pipeline is available) the full
``dropkit report`` on the sample campaign including the simulation.

Targets (issue 5): rendering < 2 s, full report < 15 s on a 2-core machine. The baseline printed
with each ratio is the time of ``json.dumps`` of the same template data, measured in this run,
so the ratio says how much rendering costs over merely serialising the data.

    python benchmarks/report.py            # render-only on the hand-made data set
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def _t(fn, repeat: int = 3) -> float:  # noqa: ANN001
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    import test_report_support as sample
    from dropkit.report import render

    data = sample.template_data()
    t_fig = _t(sample.figures, repeat=1)
    figs = sample.figures()
    ts = datetime(2026, 3, 20, tzinfo=UTC)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.pdf"
        t_render = _t(lambda: render.render_pdf(data, figures=figs, out=out, timestamp=ts))
    t_json = _t(lambda: json.dumps(data), repeat=20)
    print(f"figures (4 SVG, hand-made data)  {t_fig:7.3f} s")
    print(f"render (Typst → PDF, best of 3)   {t_render:7.3f} s   target < 2 s   "
          f"{'OK' if t_render < 2 else 'SLOW'}")
    print(f"baseline json.dumps of the data   {t_json:7.4f} s   ratio render/json "
          f"{t_render / t_json:,.0f}x")


if __name__ == "__main__":
    main()
