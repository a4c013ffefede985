"""Benchmark: model classes of the sample campaign compared by their evidence.

    python benchmarks/compare.py [--workers 2] [--starts 6]

Ingests ``sample_data/`` into a temporary store and runs ``dropkit calibrate --compare``'s
library call (:func:`dropkit.studies._compare.compare_campaign`, the calibration's defaults) on
three candidates: the shipped set (its ballast pyramid ``auto``, overlapping at this height, and
a Kelvin–Voigt mat), the same set with the isolated pyramid (the sample site's,
``sample_data/generate.py``), and the shipped set with a standard-linear-solid mat
(``src/dropkit/sim/data/mat_sls.toml``). Prints per candidate the wall time of its calibration
and of its nested sampling, ln Z ± its error, the Laplace check, the emulator's ln L error, the
posterior model probability, the discrepancy and the adequacy verdict (the numbers of
``docs/calibrate.md``, "Model classes compared").
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ISOLATED = 'extends = "default"\n\n[ballast]\npyramid = "isolated"\n'


def main() -> None:
    from dropkit.store import Store
    from dropkit.studies._calibrate import CalibrationSpec
    from dropkit.studies._compare import compare_campaign, comparison_summary

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--starts", type=int, default=6)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "store"
        Store(root).ingest_manifest(ROOT / "sample_data" / "campaign.toml")
        iso = Path(tmp) / "isolated.toml"
        iso.write_text(ISOLATED, encoding="utf-8")
        sls = ROOT / "src" / "dropkit" / "sim" / "data" / "mat_sls.toml"
        marks: list[tuple[str, float]] = []
        t0 = time.perf_counter()
        cmp = compare_campaign(root, CalibrationSpec(starts=args.starts), [iso, sls],
                               Path(tmp) / "params.toml", workers=args.workers,
                               on_candidate=lambda i, c: marks.append((c.name,
                                                                       time.perf_counter())))
        wall = time.perf_counter() - t0
    ends = [t for _, t in marks[1:]] + [t0 + wall]
    print(json.dumps(cmp.to_dict(), indent=1), flush=True)
    print(f"compared {len(marks)} candidates in {wall:.1f} s on {args.workers} workers")
    for (name, start), end, res, row in zip(marks, ends, cmp.results, cmp.ranking, strict=True):
        ev = res.posterior.evidence
        print(f"  {name}: {end - start:.1f} s, {res.n_evaluations} section evaluations; ln Z "
              f"{ev['log_z']:.2f} ± {ev['log_z_err']:.2f} (Laplace {ev['laplace_log_z']:.2f}, "
              f"H {ev['information_nats']:.1f} nats, {ev['n_calls']} likelihood calls); "
              f"emulator ln L error {row['log_likelihood_error']:.2f}, max "
              f"{row['emulator_max_error_db']:.2f} dB; P {row['probability']:.3g}; "
              f"sigma_d {row['discrepancy_sigma_db']}; {row['adequacy']}; {row['verdict']}")
        for key, p in res.to_dict()["params"].items():
            print(f"      {key:32s} {p['value']:.4g} [{p['low_95']:.3g}, {p['high_95']:.3g}] "
                  f"{p['verdict']}")
    for line in comparison_summary(cmp)[1:]:
        print(line)


if __name__ == "__main__":
    main()
