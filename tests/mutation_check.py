"""Mutation check: apply one plausible bug at a time to a scratch copy of the committed tree
(``git archive HEAD``) and run the tests meant to catch it; each must fail ("KILLED").

    python tests/mutation_check.py            # every mutant
    python tests/mutation_check.py 0 5        # mutants 0 and 5
    python tests/mutation_check.py --old      # the same mutants against main's tests

Not collected by pytest (no ``test_`` prefix): it runs the suite itself, one copy per mutant.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: (name, file, original text, mutated text, tests that must fail)
IL_FILE, CRIT_FILE, SIM_FILE = ("src/dropkit/dsp/_il.py", "src/dropkit/report/_criteria.py",
                                 "src/dropkit/sim/drop.py")
IL_TESTS = ["tests/test_dsp_insertion_loss.py"]
CRIT_TESTS = ["tests/test_report_criteria.py"]
SIM_TESTS = ["tests/test_sim_physics.py"]
FIG_TESTS = ["tests/test_report_figures.py"]
IL_CALL = "combine_interval(il, a.se_db, a.dof, b.se_db, b.dof, confidence=c)"
ACC_ROWS = "        *(-on_record(a, 0.0) for a in acc),"
VISCO_FILE, LAYERS_FILE = "src/dropkit/viscoelastic.py", "src/dropkit/sim/layers/__init__.py"
VISCO_TESTS = ["tests/test_sim_viscoelastic.py"]

M: list[tuple[str, str, str, str, list[str]]] = [
    ("il: treated se := reference se", IL_FILE, IL_CALL,
     IL_CALL.replace("b.se_db", "a.se_db"), IL_TESTS),
    ("il: treated dof := reference dof", IL_FILE, IL_CALL,
     IL_CALL.replace("b.dof", "a.dof"), IL_TESTS),
    ("il: Welch-Satterthwaite dof from n (insertion_loss)", IL_FILE, IL_CALL,
     IL_CALL.replace("a.dof", "a.n_drops").replace("b.dof", "b.n_drops"), IL_TESTS),
    ("il: Welch-Satterthwaite dof from n (insertion_loss_from_levels)", IL_FILE,
     "ra.shape[0] - 1,\n", "ra.shape[0],\n", IL_TESTS),
    ("il: Welch-Satterthwaite dof from n (combine_interval)", IL_FILE,
     "va**2 / max(dof_a, 1) + vb**2 / max(dof_b, 1)",
     "va**2 / max(dof_a + 1, 1) + vb**2 / max(dof_b + 1, 1)", IL_TESTS),
    ("averaging: section dof n instead of n - 1", "src/dropkit/dsp/_averaging.py",
     "    dof = n - 1\n", "    dof = n\n", IL_TESTS),
    ("criteria: band-mean boundary >= -> >", CRIT_FILE,
     "if ml >= c.limit_db:", "if ml > c.limit_db:", CRIT_TESTS),
    ("criteria: each-band boundary < -> <=", CRIT_FILE,
     "straddle=~unrel & (lo < c.limit_db)", "straddle=~unrel & (lo <= c.limit_db)", CRIT_TESTS),
    ("criteria: band-mean FAIL judged on the lower bound", CRIT_FILE,
     "if mh < c.limit_db:", "if ml < c.limit_db:",
     [*CRIT_TESTS, "tests/test_report_pipeline.py::test_report_against_il_json_and_deterministic"]),
    ("sim: accelerations positive down", SIM_FILE, ACC_ROWS, ACC_ROWS.replace("-on_", "on_"),
     SIM_TESTS),
    ("sim: rail and sleeper channels swapped", SIM_FILE, ACC_ROWS,
     ACC_ROWS.replace("in acc", "in acc[[1, 0, *range(2, len(acc))]]"), SIM_TESTS),
    ("sim: accelerations in g, not m/s2", SIM_FILE, ACC_ROWS,
     ACC_ROWS.replace("-on_record(a, 0.0)", "-on_record(a, 0.0) / 9.80665"), SIM_TESTS),
    ("sim: wheel displacement positive down", SIM_FILE,
     "        -wheel_z,  # up positive", "        wheel_z,  # up positive", SIM_TESTS),
    ("figures: treated PSD drawn from the reference", "src/dropkit/plot/_figures.py",
     "ax.loglog(f[keep], np.asarray(panel.treated_psd)[keep]",
     "ax.loglog(f[keep], np.asarray(panel.reference_psd)[keep]", FIG_TESTS),
    ("figures: time axis in s, not ms", "src/dropkit/plot/_figures.py",
     "ax.plot(1e3 * np.asarray(tr.time_s)", "ax.plot(np.asarray(tr.time_s)", FIG_TESTS),
    ("impacts: per-impact clipping dropped", "src/dropkit/dsp/_impacts.py",
     "clipped=ch.clipped)", "clipped=False)",
     ["tests/test_cli_analyze.py::test_analyze_json_keeps_per_impact_clipping"]),
    ("visco: SLS relaxation time x·ω instead of x/ω", VISCO_FILE, "        tau = x / w\n",
     "        tau = x * w\n", VISCO_TESTS),
    ("visco: Maxwell dashpot k/τ instead of k τ", LAYERS_FILE,
     "links.append((Link(name, zero, ki * tau), len(nodes) - 1, lower))",
     "links.append((Link(name, zero, ki / tau), len(nodes) - 1, lower))", VISCO_TESTS),
    ("visco: the base force without the Maxwell dashpots", SIM_FILE,
     '[(0.0, -1.0, 0.0)] * len(extra))', '[(0.0, 0.0, 0.0)] * len(extra))', VISCO_TESTS),
    ("visco: the loss factor ignored in the receptance", "src/dropkit/sim/receptance.py",
     "ub += cond.kb[..., None] + 1j * cond.hb[..., None]", "ub += cond.kb[..., None]",
     VISCO_TESTS),
    ("visco: internal node mass 1e-2 k τ²", LAYERS_FILE, "INTERNAL_MASS_FRACTION = 1e-4",
     "INTERNAL_MASS_FRACTION = 1e-2", VISCO_TESTS),
]

def main(argv: list[str]) -> int:
    old = "--old" in argv
    only = [a for a in argv if a != "--old"]
    survived = 0
    with tempfile.TemporaryDirectory(prefix="dropkit-mutants-") as tmp:
        for k, (name, path, a, b, tests) in enumerate(M):
            if only and str(k) not in only:
                continue
            work = Path(tmp) / f"m{k}"
            work.mkdir()
            subprocess.run(f"git -C {ROOT} archive HEAD | tar -x -C {work}", shell=True,
                           check=True)
            if old:  # the tests as they are on main (files that main lacks stay as they are)
                for t in {t.split("::")[0] for t in tests}:
                    subprocess.run(f"git -C {ROOT} show main:{t} > {work / t} 2>/dev/null",
                                   shell=True, check=False)
                tests = [t.split("::")[0] for t in tests]
            f = work / path
            text = f.read_text(encoding="utf-8")
            if text.count(a) != 1:
                print(f"[{k}] {name}: the original text is not found once in {path}")
                survived += 1
                continue
            f.write_text(text.replace(a, b), encoding="utf-8")
            r = subprocess.run([sys.executable, "-m", "pytest", *tests, "-q", "-p", "no:xdist",
                                "-p", "no:cacheprovider"], cwd=work, capture_output=True,
                               text=True, env={**os.environ, "PYTHONPATH": str(work / "src")})
            lines = [ln for ln in r.stdout.splitlines() if ln.strip()]
            first = next((ln for ln in lines if ln.startswith("FAILED")), "")
            verdict = {0: "SURVIVED", 1: "KILLED"}.get(r.returncode, f"ERROR {r.returncode}")
            survived += verdict != "KILLED"
            print(f"[{k}] {name}: {verdict} | {lines[-1] if lines else ''} | {first}",
                  flush=True)
            shutil.rmtree(work)
    return 1 if survived else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
