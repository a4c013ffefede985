"""One BLAS thread guard (:mod:`dropkit.sim._blas`), and it is the only one.

Truth: threadpoolctl's own report of the loaded BLAS libraries inside the guard (one thread),
and the source tree, read as AST: no other module of dropkit imports threadpoolctl.
"""

from __future__ import annotations

import ast
from pathlib import Path

from threadpoolctl import threadpool_info

from dropkit.sim._blas import BLAS_THREADS, on_one_blas_thread, one_blas_thread

SRC = Path(__file__).resolve().parents[1] / "src" / "dropkit"


def _blas_threads() -> set[int]:
    return {lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"}


def test_the_guard_limits_blas_to_one_thread() -> None:
    assert BLAS_THREADS == 1
    with one_blas_thread():
        assert _blas_threads() <= {1}

    @on_one_blas_thread
    def threads_inside() -> set[int]:
        return _blas_threads()

    assert threads_inside() <= {1}
    assert threads_inside.__name__ == "threads_inside"


def test_only_the_guard_imports_threadpoolctl() -> None:
    importers = []
    for path in sorted(SRC.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            if any(n.split(".")[0] == "threadpoolctl" for n in names):
                importers.append(path.relative_to(SRC).as_posix())
    assert importers == ["sim/_blas.py"]
