"""Every ```python block of README.md and docs/*.md runs, in file order, on the sample campaign.

Blocks of one file share a namespace (a later block may use an earlier block's names) and run
in a temporary folder holding a copy of ``sample_data/`` and ``templates/``, so relative paths in
the examples resolve as they do from a fresh clone."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FENCE = re.compile(r"^```python[ \t]*\n(.*?)^```[ \t]*$", re.M | re.S)


def doc_files() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def snippets(path: Path) -> list[str]:
    return FENCE.findall(path.read_text(encoding="utf-8"))


def test_fence_pattern_finds_blocks() -> None:
    text = "x\n```python\na = 1\n```\n```sh\nls\n```\n```python\nb = a\n```\n"
    assert FENCE.findall(text) == ["a = 1\n", "b = a\n"]
    assert snippets(ROOT / "README.md"), "the README has a Python example"


@pytest.mark.parametrize("path", [p for p in doc_files() if snippets(p)],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_python_snippets_run(path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                             request: pytest.FixtureRequest) -> None:
    if any("s3://" in code for code in snippets(path)):  # an S3 store: the real test server
        request.getfixturevalue("s3_server")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shutil.copytree(ROOT / "sample_data", tmp_path / "sample_data")
    shutil.copytree(ROOT / "templates", tmp_path / "templates")
    (tmp_path / "reports").mkdir()
    monkeypatch.chdir(tmp_path)
    ns: dict = {"__name__": "__snippet__"}
    try:
        for i, code in enumerate(snippets(path), start=1):
            try:
                exec(compile(code, f"{path.name}[python block {i}]", "exec"), ns)  # noqa: S102
            except Exception as exc:  # noqa: BLE001 - name the block that failed
                pytest.fail(f"{path.name}, python block {i} raised {exc!r}:\n{code}")
    finally:
        plt.close("all")
