"""Report timings on the sample campaign: the full ``dropkit report`` (store → DSP → simulation
→ figures → PDF) and the rendering step alone.

Targets: full report including the simulation < 15 s on a 2-core machine; rendering
alone < 2 s. Each figure is printed with a ratio to a baseline measured in the same run:
``json.dumps`` of the same template data (what merely serialising the report costs).

    python benchmarks/report.py      # sample_data/ (generated into a temp dir if absent)
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _best(fn, repeat: int = 3) -> float:  # noqa: ANN001
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def sample_manifest(work: Path) -> Path:
    """``sample_data/campaign.toml`` when its files are there, else a freshly generated copy."""
    manifest = ROOT / "sample_data" / "campaign.toml"
    if manifest.is_file():
        return manifest
    sys.path.insert(0, str(ROOT / "sample_data"))
    import generate  # sample_data/generate.py

    out = work / "sample_data"
    out.mkdir()
    generate.generate(out)
    return out / "campaign.toml"


def main() -> None:
    from dropkit.report import pipeline, render
    from dropkit.store import Store

    with tempfile.TemporaryDirectory(prefix="dropkit-bench-") as tmp:
        work = Path(tmp)
        manifest = sample_manifest(work)
        store_dir = work / "store"
        Store(store_dir).ingest_manifest(manifest)
        criteria = ROOT / "templates" / "criteria.toml"
        out = work / "report.pdf"
        dropkit = Path(sys.executable).with_name("dropkit")
        cmd = [str(dropkit), "report", "--store", str(store_dir), "--criteria", str(criteria),
               "--out", str(out), "--date", "2026-03-20"]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True,
                              env={**os.environ, "CI": "1"}, check=False)
        t_cli = time.perf_counter() - t0
        if proc.returncode != 0:
            print(f"dropkit report failed: {proc.stderr.strip()}")
            raise SystemExit(1)

        req = pipeline.ReportRequest(store=store_dir, out=out, criteria=criteria,
                                     date="2026-03-20")
        t0 = time.perf_counter()
        a = pipeline.assemble_report(req)
        t_assemble = time.perf_counter() - t0
        def once() -> None:
            render.render_pdf(a.data, figures=a.figures, out=out, timestamp=a.timestamp,
                              template_dir=a.template)

        t_first = _best(once, repeat=1)  # the first compile in this process (no Typst cache)
        t_render = _best(once)
        t_json = _best(lambda: json.dumps(a.data), repeat=20)

    print(f"sample campaign: {manifest}   (load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores)")
    print(f"full `dropkit report` (new process, incl. simulation)  {t_cli:7.2f} s   "
          f"target < 15 s  {'OK' if t_cli < 15 else 'SLOW'}")
    print("  in-process steps: " + ", ".join(f"{k} {v:.2f} s" for k, v in a.timings_s.items()))
    print(f"  assemble (warm, in-process)                            {t_assemble:7.2f} s")
    print(f"rendering alone, first compile in the process           {t_first:7.3f} s   "
          f"target < 2 s   {'OK' if t_first < 2 else 'SLOW'}")
    print(f"rendering alone, best of 3 (Typst's in-process cache)  {t_render:7.3f} s")
    print(f"baseline json.dumps of the template data               {t_json:7.4f} s   "
          f"render / baseline = {t_first / t_json:,.0f}x; full / baseline = "
          f"{t_cli / t_json:,.0f}x")


if __name__ == "__main__":
    main()
