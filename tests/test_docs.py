"""The documentation site builds with warnings as errors, and the README stays short.

Truth: ``mkdocs build --strict`` exits 0 (a broken link, a missing page, an unparsable
docstring section or a module that griffe cannot load are all warnings, hence errors), and the
built pages hold what the nav promises (the API reference has every module's objects). The
optional-page rule of ``docs/hooks.py`` is checked on a hand-made nav.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the README's length limit (a short README; everything else lives in docs/)
README_MAX_LINES = 150


def _hooks():
    spec = importlib.util.spec_from_file_location("dropkit_docs_hooks", ROOT / "docs/hooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_readme_is_short() -> None:
    n = len((ROOT / "README.md").read_text(encoding="utf-8").splitlines())
    assert n <= README_MAX_LINES, f"README.md has {n} lines (limit {README_MAX_LINES})"


def test_docs_build_strict(tmp_path: Path) -> None:
    site = tmp_path / "site"
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
        env={**_env(), "NO_MKDOCS_2_WARNING": "1"},
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "WARNING" not in proc.stderr, proc.stderr[-4000:]
    home = (site / "index.html").read_text(encoding="utf-8")
    assert "five-minute tour" in home  # the home page is the README
    for page in ("guide/formats", "guide/analysis", "guide/simulation", "guide/report",
                 "guide/report-data", "model", "verification", "benchmarks", "decisions"):
        assert (site / page / "index.html").is_file(), page
    # the API reference shows each package's public names (its exports), each once, where it
    # is defined; an implementation detail that is not exported is not on it
    from dropkit._api import exported, reference_path

    dsp = (site / "reference/dsp/index.html").read_text(encoding="utf-8")
    assert 'id="dropkit.dsp._il.insertion_loss"' in dsp
    assert 'id="dropkit.dsp._il.combine_interval"' not in dsp  # used inside dsp, not exported
    store = (site / "reference/store/index.html").read_text(encoding="utf-8")
    assert 'id="dropkit.store._store.Store"' in store
    pages = "".join(p.read_text(encoding="utf-8") for p in (site / "reference").rglob("*.html"))
    for package in ("dropkit", "dropkit.io", "dropkit.dsp", "dropkit.sim", "dropkit.studies",
                    "dropkit.report", "dropkit.plot", "dropkit.store"):
        for name, obj in exported(package).items():
            assert pages.count(f'id="{reference_path(obj)}"') == 1, (package, name)
    # sub-packages of registry entries have their own page, every entry module on it
    for package in ("dsp.metrics", "sim.layers", "report.sections"):
        page = (site / f"reference/{package}/index.html").read_text(encoding="utf-8")
        for module in _hooks()._modules(ROOT / "src/dropkit", package):
            assert f'id="{module}"' in page, (package, module)


def _env() -> dict[str, str]:
    import os

    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT / "src"), env.get("PYTHONPATH")]))
    return env


def test_optional_pages_are_dropped_only_when_absent(tmp_path: Path) -> None:
    (tmp_path / "present.md").write_text("# p\n", encoding="utf-8")
    nav = [
        {"Home": "index.md"},
        {"Guide": [{"Present": "present.md"}, {"Later": "later.md"}]},
        {"Only later": [{"Later": "later.md"}]},
        {"Typo": "typo.md"},
        "later.md",
    ]
    kept = _hooks()._filter_nav(nav, tmp_path, {"later.md", "present.md"})
    # absent optional pages vanish (and a section left empty with them); a missing page that is
    # not optional stays, so the strict build reports it
    assert kept == [{"Home": "index.md"}, {"Guide": [{"Present": "present.md"}]},
                    {"Typo": "typo.md"}]


def test_reference_covers_every_package_on_disk(tmp_path: Path) -> None:
    """A package added on another branch gets its reference page without editing the config."""
    hooks = _hooks()
    assert hooks._packages(ROOT / "src/dropkit")[:7] == ["", "io", "store", "dsp", "sim", "plot",
                                                       "report"]
    src = tmp_path / "dropkit"
    for pkg in ("io", "cli", "studies", "dsp"):
        (src / pkg).mkdir(parents=True)
        (src / pkg / "__init__.py").write_text("", encoding="utf-8")
    (src / "studies" / "sweep.py").write_text("", encoding="utf-8")
    (src / "studies" / "_private.py").write_text("", encoding="utf-8")
    assert hooks._packages(src) == ["", "io", "dsp", "studies"]  # the CLI is left out
    assert hooks._modules(src, "studies") == ["dropkit.studies", "dropkit.studies.sweep"]


def test_reference_covers_sub_packages(tmp_path: Path) -> None:
    """A sub-package (at any depth) gets a page of its own, listed under its parent; a private
    one (``_x``) does not."""
    hooks = _hooks()
    real = hooks._pages(ROOT / "src/dropkit")
    assert {"dsp.metrics", "sim.layers", "report.sections", "plot"} <= set(real)
    assert real.index("dsp") < real.index("dsp.metrics") < real.index("sim")
    src = tmp_path / "dropkit"
    for pkg in ("dsp", "dsp/metrics", "dsp/metrics/extra", "dsp/_hidden", "cli", "cli/sub"):
        (src / pkg).mkdir(parents=True)
        (src / pkg / "__init__.py").write_text("", encoding="utf-8")
    (src / "dsp/metrics/rms.py").write_text("", encoding="utf-8")
    assert hooks._pages(src) == ["", "dsp", "dsp.metrics", "dsp.metrics.extra"]
    assert hooks._modules(src, "dsp.metrics") == ["dropkit.dsp.metrics",
                                                  "dropkit.dsp.metrics.rms"]
