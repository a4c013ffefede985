"""Rendering the hand-made data set with the default template, then reading the PDF back."""

from __future__ import annotations

import math
import re
import shutil
from datetime import UTC, datetime

import pytest

from dropkit.errors import ReportError
from dropkit.report import render
from test_report_support import (
    NOMINAL,
    POSITIONS,
    figures,
    font_report,
    il_dict,
    parse_il_tables,
    pdf_pages,
    template_data,
)

TS = datetime(2026, 3, 20, tzinfo=UTC)


@pytest.fixture(scope="module")
def figs() -> dict[str, bytes]:
    return figures()


@pytest.fixture(scope="module")
def pdf(tmp_path_factory, figs):  # noqa: ANN001, ANN201
    out = tmp_path_factory.mktemp("render") / "report.pdf"
    render.render_pdf(template_data(), figures=figs, out=out, timestamp=TS)
    return out


@pytest.fixture(scope="module")
def pages(pdf) -> list[str]:  # noqa: ANN001
    return pdf_pages(pdf)


def test_band_table_matches_the_il_dict(pages) -> None:  # noqa: ANN001
    """Every band ≤ 600 Hz of every position appears with the input's numbers rounded to the
    printed decimals (IL, interval: 0.1 dB → tolerance 0.05 dB + float slack; centre: 0.01 Hz);
    the 630 Hz band (centre 631 Hz > fmax) must not appear."""
    measured, predicted = il_dict(), il_dict(2.0, seed=2)
    tables = parse_il_tables(pages)
    assert sorted(tables) == sorted(POSITIONS)
    for pos in POSITIONS:
        rows = tables[pos]
        assert [r[0] for r in rows] == NOMINAL[:-1]
        m, p = measured["positions"][pos], predicted["positions"][pos]
        for i, r in enumerate(rows):
            assert math.isclose(r[1], measured["bands"][i]["centre_hz"], abs_tol=0.0051)
            for got, want in zip(r[2:5], (m["il_db"][i], m["low_db"][i], m["high_db"][i]),
                                 strict=True):
                assert abs(got - want) <= 0.0501
            assert abs(r[5] - p["il_db"][i]) <= 0.0501
            assert abs(r[6] - (m["il_db"][i] - p["il_db"][i])) <= 0.0501


def test_pages_count_and_running_header_footer(pdf, pages) -> None:  # noqa: ANN001
    import pypdf

    n = len(pypdf.PdfReader(pdf).pages)
    assert len(pages) == n
    assert n >= 5
    for i, text in enumerate(pages, start=1):
        assert f"Page {i} of {n}" in text
        assert "Report No. DK-2026-017" in text and "Rev. B" in text and "DRAFT" in text
        assert "Site: Test line km 12.4" in text and "Issued: 2026-03-20" in text
        assert "2026-03-11, 2026-03-12" in text


def test_verdicts_and_decision_rule_printed(pages) -> None:  # noqa: ANN001
    data = template_data()
    text = " ".join(pages)
    flat = re.sub(r"\s+", " ", text)
    for c in data["summary"]["criteria"]:
        assert re.search(rf"{re.escape(c['id'])} {c['position']} .*?{c['verdict']}", flat)
    assert f"Overall verdict: {data['summary']['overall']}" in flat
    assert "Decision rule." in flat and "ILAC-G8" in flat
    assert "DIN SPEC 45673-3" in flat


def test_provenance_hashes_printed(pages) -> None:  # noqa: ANN001
    text = "".join(pages).replace("\n", "")
    for x in template_data()["provenance"]["inputs"]:
        assert x["sha256"] in text


def test_all_fonts_embedded(pdf) -> None:  # noqa: ANN001
    fonts = font_report(pdf)
    assert fonts, "no fonts found"
    assert all(emb for _, emb in fonts), fonts


def test_deterministic_bytes(tmp_path, figs) -> None:  # noqa: ANN001
    """Same data and timestamp → identical bytes; another timestamp → different bytes (so the
    comparison can fail). Figure bytes are checked in test_report_figures."""
    a, b, c = (tmp_path / n for n in ("a.pdf", "b.pdf", "c.pdf"))
    render.render_pdf(template_data(), figures=figs, out=a, timestamp=TS)
    render.render_pdf(template_data(), figures=dict(figs), out=b, timestamp=TS)
    render.render_pdf(template_data(), figures=figs, out=c, timestamp=datetime(2027, 1, 1,
                                                                                tzinfo=UTC))
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() != c.read_bytes()


def test_no_criteria_says_so_and_final_has_no_draft_mark(tmp_path, figs) -> None:  # noqa: ANN001
    data = template_data(with_criteria=False)
    data["report"]["status"] = "final"
    out = tmp_path / "r.pdf"
    render.render_pdf(data, figures=figs, out=out, timestamp=TS)
    flat = re.sub(r"\s+", " ", " ".join(pdf_pages(out)))
    assert "No acceptance criteria supplied" in flat
    assert "PASS" not in flat and "FAIL" not in flat
    assert "DRAFT" not in flat and "FINAL" in flat


def test_broken_template_one_line_error_and_nothing_at_out(tmp_path, figs) -> None:  # noqa: ANN001
    tdir = tmp_path / "tpl"
    shutil.copytree(render.default_template_dir(), tdir)
    summary = tdir / "sections" / "summary.typ"
    summary.write_text(summary.read_text().replace("#let section(data) = {",
                                                   "#let section(data) = { let x = (", 1))
    out = tmp_path / "out" / "r.pdf"
    with pytest.raises(ReportError) as exc:
        render.render_pdf(template_data(), figures=figs, out=out, timestamp=TS,
                          template_dir=tdir)
    msg = str(exc.value)
    assert "\n" not in msg and "does not compile" in msg and "summary.typ:" in msg
    assert not out.exists()
    assert not list(out.parent.glob("*")) if out.parent.exists() else True


def test_failed_render_keeps_previous_file(tmp_path, figs) -> None:  # noqa: ANN001
    out = tmp_path / "r.pdf"
    out.write_bytes(b"previous")
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "report.typ").write_text('#let d = json("/data.json")\n#d.no_such_field\n')
    with pytest.raises(ReportError, match="does not compile"):
        render.render_pdf(template_data(), figures=figs, out=out, timestamp=TS, template_dir=bad)
    assert out.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad", "r.pdf"]


def test_template_without_main_file(tmp_path, figs) -> None:  # noqa: ANN001
    with pytest.raises(ReportError, match="has no report.typ"):
        render.render_pdf(template_data(), figures=figs, out=tmp_path / "r.pdf", timestamp=TS,
                          template_dir=tmp_path)


def test_custom_template_in_temp_folder(tmp_path, figs) -> None:  # noqa: ANN001
    """A company template needs only the documented data: number, status and the IL table."""
    tdir = tmp_path / "company"
    tdir.mkdir()
    (tdir / "report.typ").write_text(
        '#let d = json("/data.json")\n'
        "#set text(font: \"New Computer Modern\")\n"
        "= ACME test report #d.report.number (#d.report.status)\n"
        "#for p in d.results.il.positions [ #p.position: #p.il_db.len() bands. ]\n"
        '#image("/" + d.results.figures.il.file, width: 50%)\n'
    )
    out = tmp_path / "r.pdf"
    render.render_pdf(template_data(), figures=figs, out=out, timestamp=TS, template_dir=tdir)
    text = " ".join(pdf_pages(out))
    assert "ACME test report DK-2026-017 (draft)" in text
    assert f"rail: {len(NOMINAL) - 1} bands." in text


def test_timestamp_sources() -> None:
    assert render.timestamp_from("2026-03-20", env={}) == TS
    assert render.timestamp_from(None, env={"SOURCE_DATE_EPOCH": "1773964800"}) == TS
    with pytest.raises(ReportError):
        render.timestamp_from("20.03.2026", env={})
    with pytest.raises(ReportError):
        render.timestamp_from(None, env={"SOURCE_DATE_EPOCH": "soon"})


def test_written_with_ordinary_permissions(tmp_path) -> None:  # noqa: ANN001
    """The temp-then-rename write must not leave mkstemp's 0600 mode on the report."""
    import os

    out = tmp_path / "r.pdf"
    render.write_atomic(out, b"%PDF-1.7\n")
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask
    assert out.read_bytes() == b"%PDF-1.7\n"


def test_written_where_there_is_no_fchmod(tmp_path, monkeypatch) -> None:  # noqa: ANN001
    """The report's atomic write is the store's portable one: it needs no POSIX-only call
    (``os.fchmod`` is missing on Windows), still gives ordinary permissions and replaces a
    read-only file (which Windows refuses to overwrite)."""
    import os

    monkeypatch.delattr(os, "fchmod", raising=False)
    out = tmp_path / "r.pdf"
    out.write_bytes(b"old")
    out.chmod(0o444)
    render.write_atomic(out, b"%PDF-1.7\n")
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask
    assert out.read_bytes() == b"%PDF-1.7\n"
    assert [p.name for p in tmp_path.iterdir()] == ["r.pdf"]


def test_templates_ship_inside_the_package() -> None:
    """``dropkit/report/templates`` is the repository's ``templates/`` (a symlink that wheels
    resolve into package data), so an installed, non-editable dropkit finds its template."""
    from importlib.resources import files
    from pathlib import Path

    shipped = files("dropkit.report") / "templates"
    repo = Path(__file__).resolve().parents[1] / "templates"
    names = sorted(str(p.relative_to(repo)) for p in repo.rglob("*") if p.is_file())
    assert "report.typ" in names and "sections/summary.typ" in names
    for name in names:
        assert (shipped / name).read_bytes() == (repo / name).read_bytes(), name
