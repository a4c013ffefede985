"""No module of dropkit is longer than :data:`MAX_LINES` without a reason in its docstring.

Truth: the line count of every file under ``src/dropkit``; a longer module says why in a
docstring paragraph starting with :data:`REASON` (dropkit choice: one job per module, so a
reader finds it by its name and reads it whole).
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "dropkit"
#: the longest module without a stated reason, lines
MAX_LINES = 600
#: how a long module's docstring starts the paragraph that says why it is one module
REASON = "One module because"


def _too_long(src: Path) -> set[str]:
    long = set()
    for path in sorted(src.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        if len(text.splitlines()) <= MAX_LINES:
            continue
        doc = ast.get_docstring(ast.parse(text)) or ""
        if not any(p.lstrip().startswith(REASON) for p in doc.split("\n\n")):
            long.add(path.relative_to(src).as_posix())
    return long


def test_no_module_is_long_without_a_reason() -> None:
    assert _too_long(SRC) == set()


def test_the_check_sees_a_long_module_and_its_reason(tmp_path: Path) -> None:
    body = "x = 1\n" * (MAX_LINES + 1)
    (tmp_path / "long.py").write_text('"""A long one."""\n' + body, encoding="utf-8")
    (tmp_path / "said.py").write_text(f'"""Said.\n\n{REASON} it is one table."""\n' + body,
                                      encoding="utf-8")
    (tmp_path / "short.py").write_text("x = 1\n", encoding="utf-8")
    assert _too_long(tmp_path) == {"long.py"}
