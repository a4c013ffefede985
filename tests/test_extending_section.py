"""docs/extending.md, "A report section": the worked example is a plugin module and its Typst
file, found through ``DROPKIT_PLUGINS``, named in a copied template folder's ``report.toml`` and
run through ``dropkit report``; its table in the PDF carries the store's numbers."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dropkit.store import Store
from test_report_support import pdf_pages

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"


def _blocks(lang: str) -> list[str]:
    """The ``lang`` code blocks of the docs' report-section chapter (the worked example)."""
    text = (ROOT / "docs" / "extending.md").read_text(encoding="utf-8")
    chapter = text.split("## A report section", 1)[1].split("\n## ", 1)[0]
    return re.findall(rf"```{lang}\n(.*?)```", chapter, flags=re.S)


def _cli(*args: str, env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "dropkit", *args], env=env, cwd=cwd,
                          capture_output=True, text=True, check=False, timeout=600)


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("sample") / "S"
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    res = _cli("ingest", "--manifest", str(ROOT / "sample_data" / "campaign.toml"), "--store",
               str(root), env=env, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    return root


def _toy(tmp_path: Path) -> tuple[dict[str, str], Path]:
    """The example's module and .typ in ``tmp_path/plug``, a template folder listing it."""
    (code,), (typ,), (toml,) = _blocks("python"), _blocks("typst"), _blocks("toml")
    plug = tmp_path / "plug"
    plug.mkdir()
    (plug / "drop_peaks.py").write_text(code, encoding="utf-8")
    (plug / "drop_peaks.typ").write_text(typ, encoding="utf-8")
    tpl = tmp_path / "my_template"
    shutil.copytree(ROOT / "templates", tpl)
    (tpl / "report.toml").write_text(toml, encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": f"{plug}{os.pathsep}{SRC}", "DROPKIT_PLUGINS": "drop_peaks"}
    return env, tpl


def test_toy_section_reaches_the_pdf_with_the_store_numbers(store: Path, tmp_path: Path) -> None:
    env, tpl = _toy(tmp_path)
    out = tmp_path / "r.pdf"
    res = _cli("report", "--store", str(store), "--template", str(tpl), "--out", str(out),
               "--date", "2026-03-20", "--export-data", str(tmp_path / "export"),
               env=env, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    text = "\n".join(pdf_pages(out))
    assert "Largest rail acceleration per drop" in text
    st = Store(store)
    n = 0
    for section in ("nomat", "mat"):
        for info in st.recordings(section=section):
            peak = float(np.max(np.abs(st.load(info.id).signal("rail"))))  # m/s²
            assert re.search(rf"^{section} {info.drop} {peak:.1f}$", text, flags=re.M), \
                (section, info.drop, peak)
            n += 1
    assert n == 10
    # the section sits where the list puts it: after the results, before the agreement
    body = text.split("Contents", 1)[1]
    assert body.rfind("Results") < body.rfind("Largest rail") < body.rfind("Agreement")


def test_unknown_section_in_the_list_is_one_line(store: Path, tmp_path: Path) -> None:
    env, tpl = _toy(tmp_path)
    env.pop("DROPKIT_PLUGINS")  # the list names drop_peaks, but no module declares it now
    out = tmp_path / "r.pdf"
    res = _cli("report", "--store", str(store), "--template", str(tpl), "--out", str(out),
               env=env, cwd=tmp_path)
    assert res.returncode != 0
    line = res.stderr.strip()
    assert "\n" not in line and "Traceback" not in line, res.stderr
    assert "lists section 'drop_peaks', which no module declares" in line
    assert not out.exists()
