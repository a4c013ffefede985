"""Report sections are a registry: one module per section (``SECTION``) with its schema fragment
and ``templates/sections/<name>.typ``; the set and the order are the template's ``report.toml``;
the schema is assembled from the fragments; a section's own Typst file is copied under the
template sandbox's rules."""

from __future__ import annotations

import ast
import os
import shutil
import tomllib
from pathlib import Path

import pytest

from dropkit.errors import ReportError
from dropkit.report import Section, pipeline, render, schema
from dropkit.report._section import registry, section_names, sections_of, with_needs
from test_report_schema import validate
from test_report_support import campaign_store, pdf_pages

ROOT = Path(__file__).resolve().parents[1]
TEMPLATES = ROOT / "templates"


def test_every_shipped_section_is_listed_and_drawn(monkeypatch: pytest.MonkeyPatch) -> None:
    """dropkit's section modules are exactly the shipped list, each with its Typst file, and no
    Typst file in templates/sections/ is left without a module."""
    monkeypatch.delenv("DROPKIT_PLUGINS", raising=False)
    listed = tomllib.loads((TEMPLATES / "report.toml").read_text())["sections"]
    assert set(registry()) == set(listed)
    assert listed[:2] == ["cover", "contents"] and listed[-1] == "signoff"
    assert sorted(p.stem for p in (TEMPLATES / "sections").glob("*.typ")) == sorted(listed)
    for s in sections_of():
        assert s.template_file(TEMPLATES) == TEMPLATES / "sections" / f"{s.name}.typ"


def test_schema_is_assembled_from_the_fragments() -> None:
    """The top level of the schema is the core, then each listed section's own fragment, in the
    list's order (the order of the template data, too)."""
    props = schema.SCHEMA["properties"]
    with_data = [s for s in sections_of() if s.schema is not None]
    assert list(props) == [*schema.CORE, *(s.name for s in with_data)]
    for s in with_data:
        assert props[s.name] == s.schema
    assert schema.SCHEMA["required"] == list(props)


def test_section_spec_refuses_bad_declarations() -> None:
    with pytest.raises(ReportError, match="not a lower-case identifier"):
        Section("../x")
    with pytest.raises(ReportError, match="give both build and schema"):
        Section("x", build=lambda ctx: {})


def test_section_list_errors_are_one_line(tmp_path: Path) -> None:
    (tmp_path / "report.toml").write_text('sections = ["cover", "cover"]\n')
    with pytest.raises(ReportError, match="listed twice"):
        section_names(tmp_path)
    (tmp_path / "report.toml").write_text("sections = 3\n")
    with pytest.raises(ReportError, match="must be a list"):
        section_names(tmp_path)
    (tmp_path / "report.toml").write_text('sections = ["cover", "nosuch"]\n')
    with pytest.raises(ReportError, match="lists section 'nosuch', which no module declares"):
        sections_of(tmp_path)
    (tmp_path / "report.toml").unlink()  # an older custom template: the shipped list
    assert section_names(tmp_path) == section_names()


def test_a_section_file_is_copied_as_a_plain_file_only(tmp_path: Path) -> None:
    """A plugin's Typst file reaches the build folder only as a plain file under its name; a
    link (which could pull any file into the PDF) or a path-like name is refused."""
    build = tmp_path / "build"
    (build / "sections").mkdir(parents=True)
    real = tmp_path / "toy.typ"
    real.write_text("#let section(data) = [toy]\n")
    render.copy_section_files({"toy": real}, build)
    assert (build / "sections" / "toy.typ").read_text() == real.read_text()
    link = tmp_path / "link.typ"
    os.symlink("/etc/passwd", link)
    with pytest.raises(ReportError, match="symbolic link"):
        render.copy_section_files({"other": link}, build)
    with pytest.raises(ReportError, match="not a lower-case identifier"):
        render.copy_section_files({"../../x": real}, build)
    with pytest.raises(ReportError, match="does not exist"):
        render.copy_section_files({"gone": tmp_path / "gone.typ"}, build)
    assert sorted(p.name for p in (build / "sections").iterdir()) == ["toy.typ"]


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("sections") / "store"
    campaign_store(root, n_drops=2, duration_s=0.5)
    return root


def test_a_template_chooses_its_sections_and_their_order(store: Path, tmp_path: Path) -> None:
    """A template folder listing three sections, results before summary, gets the data of those
    and of the sections the cover reads (fitting the schema assembled for them) and draws the
    three in that order."""
    tpl = tmp_path / "tpl"
    shutil.copytree(TEMPLATES, tpl)
    shutil.rmtree(tpl / "sections")  # the shipped section files are used for the listed ones
    (tpl / "report.toml").write_text('sections = ["cover", "results", "summary"]\n')
    req = pipeline.ReportRequest(store=store, out=tmp_path / "r.pdf", template=tpl,
                                 reference="nomat", treated="mat",
                                 predicted_reference="sim-nomat", predicted_treated="sim-mat",
                                 pre_s=0.05, length_s=0.3, date="2026-03-20")
    a = pipeline.assemble_report(req)
    assert list(a.data) == ["schema_version", "report", "results", "summary", "test_object"]
    assert validate(a.data, schema.schema_for(with_needs(sections_of(tpl)))) == []
    assert set(a.figures) == {"time.svg", "psd.svg", "levels.svg", "il.svg"}
    pipeline.build_report(req)
    text = "\n".join(pdf_pages(req.out))
    assert "Contents" not in text and "Provenance" not in text and "Sign-off" not in text
    assert "Test object and site" not in text  # its data is there for the cover only
    assert 0 < text.index("1 Results") < text.index("2 Summary")


def test_report_reads_calibration_file_names_from_below_studies() -> None:
    """The report imports no study module for the calibrated set's file names."""
    for path in (ROOT / "src" / "dropkit" / "report").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module:
                assert node.module != "dropkit.studies._calibrate", path
