"""Data flows one way: no module imports a higher layer (DESIGN.md, "Flow").

The ranks: the shared leaves (errors, units, the signal type, tables, plotting, the registries'
discovery) < the edges that make or read signals (io, dsp, sim, ingest, manifest) < store (and
export, which reads the store) < studies < report < cli. Every ``import dropkit.X`` and
``from dropkit.X import …`` in ``src/dropkit`` is read from the source with :mod:`ast` — inside
functions too, so a deferred import cannot hide an upward edge.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "dropkit"

#: rank of each top-level module or package of dropkit; a module may import equal or lower ranks
RANKS: dict[str, int] = {
    "errors": 0, "units": 0, "options": 0, "plugins": 0, "_lazy": 0, "_api": 0, "tables": 0,
    "plot": 0, "recording": 0, "layer_spec": 0, "viscoelastic": 0, "_progress": 0, "_heap": 0,
    "io": 1, "dsp": 1, "sim": 1, "ingest": 1, "manifest": 1,
    "store": 2, "export": 2,
    "studies": 3,
    "report": 4,
    "cli": 5, "__main__": 5, "": 5,
}


def _top(path: Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts
    return "" if parts == ("__init__",) else parts[0]


def _imported_tops(tree: ast.AST) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
            if node.module == "dropkit":  # a submodule, not a name such as __version__
                names.update(f"dropkit.{a.name}" for a in node.names
                             if (SRC / a.name).is_dir() or (SRC / f"{a.name}.py").is_file())
    return {n.split(".")[1] for n in names if n.startswith("dropkit.")}


def _edges() -> list[tuple[str, str, str]]:
    found = []
    for path in sorted(SRC.rglob("*.py")):
        here = _top(path)
        for there in sorted(_imported_tops(ast.parse(path.read_text(encoding="utf-8")))):
            found.append((str(path.relative_to(SRC)), here, there))
    return found


def test_every_top_level_module_has_a_rank() -> None:
    tops = {_top(p) for p in SRC.rglob("*.py")} | {t for _, _, t in _edges()}
    assert tops - set(RANKS) == set(), "give the new module a rank in RANKS"


def test_no_module_imports_a_higher_layer() -> None:
    upward = [f"{file}: {here} imports {there}" for file, here, there in _edges()
              if here != there and RANKS.get(there, 99) > RANKS.get(here, 99)]
    assert upward == []


def test_the_check_sees_an_upward_import_inside_a_function(tmp_path: Path) -> None:
    """The AST reader finds an import deferred into a function (a mutant of the rule)."""
    tree = ast.parse("def f():\n    from dropkit.report.plots import x\n    import dropkit.cli\n")
    assert _imported_tops(tree) == {"report", "cli"}


@pytest.mark.parametrize("line, expected", [("from dropkit import store", {"store"}),
                                            ("import numpy", set())])
def test_the_check_reads_package_imports(line: str, expected: set[str]) -> None:
    assert _imported_tops(ast.parse(line)) == expected
