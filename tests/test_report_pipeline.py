"""`dropkit report` end to end on a small synthetic campaign in a real store: the PDF is read
back and compared with the insertion loss the DSP gives for the same sections (what
``dropkit il --json`` prints), plus the missing-input matrix and byte determinism."""

from __future__ import annotations

import hashlib
import re

import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from test_report_support import (
    CRITERIA_TOML,
    campaign_store,
    font_report,
    parse_il_tables,
    pdf_pages,
)

RUN = CliRunner()
#: short records and a short event window (the same for `il` and `report`) keep this fast
DURATION_S = 0.5
WINDOW = ["--pre", "0.05", "--length", "0.3"]


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):  # noqa: ANN001, ANN201
    root = tmp_path_factory.mktemp("store") / "store"
    store, sources = campaign_store(root, n_drops=2, duration_s=DURATION_S)
    crit_file = root.parent / "criteria.toml"
    crit_file.write_text(CRITERIA_TOML)
    return root, sources, crit_file


def il_json(root, ref: str, trt: str) -> dict:  # noqa: ANN001
    """`dropkit il --json` for the two sections."""
    import json

    res = RUN.invoke(app, ["il", "--store", str(root), "--reference", ref, "--treated", trt,
                           "--json", *WINDOW])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def run_report(root, out, *extra: str, env=None):  # noqa: ANN001, ANN201
    args = ["report", "--store", str(root), "--reference", "nomat", "--treated", "mat",
            "--predicted-reference", "sim-nomat", "--predicted-treated", "sim-mat",
            "--out", str(out), *WINDOW, *extra]
    return RUN.invoke(app, args, env=env)


EPOCH = {"SOURCE_DATE_EPOCH": "1773964800"}  # 2026-03-20T00:00:00Z


def check_band_table(m, p, pages) -> None:  # noqa: ANN001
    """PDF band table = il --json (``m``) rounded to the printed 0.1 dB (tolerance 0.05 dB +
    slack); predicted column = the predicted sections' il --json (``p``); bands ≤ 600 Hz."""
    keep = [i for i, b in enumerate(m["bands"]) if b["centre_hz"] <= 600.0]
    tables = parse_il_tables(pages)
    assert sorted(tables) == sorted(m["positions"])
    for pos, rows in tables.items():
        assert [r[0] for r in rows] == [round(m["bands"][i]["nominal_hz"], 2) for i in keep]
        mp, pp = m["positions"][pos], p["positions"][pos]
        for r, i in zip(rows, keep, strict=True):
            for got, want in zip(r[2:6], (mp["il_db"][i], mp["low_db"][i], mp["high_db"][i],
                                          pp["il_db"][i]), strict=True):
                assert abs(got - want) <= 0.0501, (pos, i, got, want)


#: order of severity of the decision rule (ILAC-G8:09/2019, 4.2): the worst verdict wins
SEVERITY = {"PASS": 0, "INCONCLUSIVE": 1, "FAIL": 2}


def _band_rows(m, pos, lo_hz, hi_hz, p=None):  # noqa: ANN001, ANN202
    """(il, low, high, reliable, predicted) per band of ``pos`` with nominal in [lo, hi]."""
    pm = m["positions"][pos]
    pred = {}
    if p is not None:
        pp = p["positions"][pos]
        pred = {b["nominal_hz"]: v for b, v in zip(p["bands"], pp["il_db"], strict=True)}
    return [(pm["il_db"][i], pm["low_db"][i], pm["high_db"][i], pm["reliable"][i],
             pred.get(b["nominal_hz"]))
            for i, b in enumerate(m["bands"]) if lo_hz <= b["nominal_hz"] <= hi_hz]


def expected_verdicts(m, p) -> dict[str, str]:  # noqa: ANN001
    """The decision rule applied by hand to the criteria of ``CRITERIA_TOML`` and the
    ``il --json`` numbers (written here, independent of ``dropkit.report._criteria``):

    - IL-mid (band-mean IL ≥ 10 dB in 50–100 Hz): PASS when the mean of the lower bounds is
      ≥ 10, FAIL when the mean of the upper bounds is < 10, else INCONCLUSIVE; an unreliable
      band or a missing interval makes it INCONCLUSIVE;
    - AGR (|measured − predicted| ≤ 6 dB in 10–200 Hz): per reliable band the distance of the
      prediction to the measured interval, nearest (0 inside) and farthest end; FAIL when a
      nearest distance exceeds 6, INCONCLUSIVE when a farthest one does or a band is
      unreliable, else PASS.
    """
    out = {}
    for pos in m["positions"]:
        rows = _band_rows(m, pos, 50, 100)
        if any(not ok or il is None or lo is None or hi is None for il, lo, hi, ok, _ in rows):
            v = "INCONCLUSIVE"
        else:
            low_mean = sum(r[1] for r in rows) / len(rows)
            high_mean = sum(r[2] for r in rows) / len(rows)
            v = "PASS" if low_mean >= 10 else "FAIL" if high_mean < 10 else "INCONCLUSIVE"
        out[f"IL-mid-{pos}"] = v
        rows = _band_rows(m, pos, 10, 200, p)
        good = [r for r in rows if r[3] and r[0] is not None and r[4] is not None]
        if not good or any(r[1] is None or r[2] is None for r in good):
            v = "INCONCLUSIVE"
        else:
            near = [0.0 if lo <= pr <= hi else min(abs(lo - pr), abs(hi - pr))
                    for _, lo, hi, _, pr in good]
            far = [max(abs(lo - pr), abs(hi - pr)) for _, lo, hi, _, pr in good]
            if max(near) > 6:
                v = "FAIL"
            elif max(far) > 6 or len(good) < len(rows):
                v = "INCONCLUSIVE"
            else:
                v = "PASS"
        out[f"AGR-{pos}"] = v
    return out


def check_verdicts(m, p, pages) -> None:  # noqa: ANN001
    """The printed verdicts are the decision rule applied by hand to the il --json numbers."""
    want = expected_verdicts(m, p)
    assert len(set(want.values())) >= 2  # the campaign exercises more than one outcome
    flat = re.sub(r"\s+", " ", " ".join(pages))
    for cid, verdict in want.items():
        position = cid.rsplit("-", 1)[1]
        assert re.search(rf"{re.escape(cid)} {position} .*?{verdict}", flat), (cid, verdict)
    overall = max(want.values(), key=SEVERITY.__getitem__)
    assert f"Overall verdict: {overall}" in flat


def check_provenance_pages_fonts(sources, report, pages) -> None:  # noqa: ANN001
    """Every input's SHA-256 (computed here from its bytes), "Page i of N", all fonts embedded."""
    text = "".join(pages).replace("\n", "")
    for raw in sources.values():
        assert hashlib.sha256(raw).hexdigest() in text
    for i, page in enumerate(pages, start=1):
        assert f"Page {i} of {len(pages)}" in page
    assert "A. Engineer" in text
    assert all(emb for _, emb in font_report(report))


def test_report_against_il_json_and_deterministic(campaign, tmp_path) -> None:  # noqa: ANN001
    """One report (a full run is the expensive part), every check on it; then a second run
    with the same command and SOURCE_DATE_EPOCH must give the same bytes (same --out too: the
    command line is part of the provenance)."""
    root, sources, crit_file = campaign
    out = tmp_path / "r.pdf"
    args = ["--criteria", str(crit_file), "--prepared", "A. Engineer"]
    res = run_report(root, out, *args, env=EPOCH)
    assert res.exit_code == 0, res.output
    pages = pdf_pages(out)
    m, p = il_json(root, "nomat", "mat"), il_json(root, "sim-nomat", "sim-mat")
    check_band_table(m, p, pages)
    check_verdicts(m, p, pages)
    check_provenance_pages_fonts(sources, out, pages)
    first = out.read_bytes()
    assert b"D:20260320000000" in first  # the epoch 1773964800 is 2026-03-20T00:00:00Z
    assert run_report(root, out, *args, env=EPOCH).exit_code == 0
    assert out.read_bytes() == first


@pytest.fixture(scope="module")
def small_store(tmp_path_factory):  # noqa: ANN001, ANN201
    root = tmp_path_factory.mktemp("small") / "store"
    campaign_store(root, n_drops=2, sections=("nomat", "mat"), duration_s=DURATION_S)
    return root


@pytest.fixture(scope="module")
def one_sided_store(tmp_path_factory):  # noqa: ANN001, ANN201
    root = tmp_path_factory.mktemp("onesided") / "store"
    campaign_store(root, n_drops=2, sections=("nomat", "mat"),
                   treated_positions=("rail", "sleeper"), duration_s=DURATION_S)
    return root


@pytest.mark.parametrize(
    ("case", "message"),
    [
        ("no-store", "store .* not found"),
        ("missing-section", "treated section 'gone' is not in the store"),
        ("no-reference", "no reference section"),
        ("one-predicted", "give both --predicted-reference and --predicted-treated"),
        ("one-sided-position", "position 'ballast' is measured in section 'nomat' only"),
        ("all-excluded", "excluded"),
        ("broken-template", "does not compile"),
        ("no-template-main", "has no report.typ"),
        ("bad-criteria", "kind 'max_il'"),
    ],
)
def test_missing_input_matrix(case, message, campaign, one_sided_store, small_store,  # noqa: ANN001
                              tmp_path) -> None:
    """Each bad input: exit code 1, a one-line error naming what is wrong, nothing at --out."""
    root, sources, _ = campaign
    out = tmp_path / "out" / "r.pdf"
    base = ["report", "--store", str(root), "--out", str(out), *WINDOW, "--reference", "nomat",
            "--treated", "mat", "--predicted-reference", "sim-nomat", "--predicted-treated",
            "sim-mat"]
    args = list(base)
    if case == "no-store":
        args[2] = str(tmp_path / "nowhere")
    elif case == "missing-section":
        args[args.index("mat")] = "gone"
    elif case == "no-reference":
        args = [a for a in args if a not in ("--reference", "nomat")]
    elif case == "one-predicted":
        args = args[:-2]
    elif case == "one-sided-position":
        args[2] = str(one_sided_store)
        args = args[:-4]
    elif case == "all-excluded":
        from dropkit.store import Store

        ids = [i.id for i in Store(root).recordings(section="mat")]
        args += [x for i in ids for x in ("--exclude", i)]
    elif case == "broken-template":  # on the small store: the whole pipeline runs first
        args = [*args[:-4], "--predicted-reference", "nomat", "--predicted-treated", "mat"]
        args[2] = str(small_store)
        import shutil

        from dropkit.report.render import default_template_dir

        tdir = tmp_path / "tpl"
        shutil.copytree(default_template_dir(), tdir)
        (tdir / "report.typ").write_text((tdir / "report.typ").read_text() + "\n#summary(\n")
        args += ["--template", str(tdir)]
    elif case == "no-template-main":
        args += ["--template", str(tmp_path)]
    elif case == "bad-criteria":
        bad = tmp_path / "c.toml"
        bad.write_text("[[criteria]]\nkind='max_il'\nposition='rail'\nlimit_db=1\n")
        args += ["--criteria", str(bad)]
    res = RUN.invoke(app, args)
    assert res.exit_code == 1, res.output
    lines = [x for x in res.output.strip().splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), res.output
    assert re.search(message, lines[0]), lines[0]
    assert not out.exists()
    assert not out.parent.exists() or not list(out.parent.iterdir())


def test_full_disk_at_out_names_the_free_bytes(small_store, tmp_path, monkeypatch) -> None:  # noqa: ANN001
    """No room where the PDF goes: the one-line error says so with the device's free bytes
    (not a bare "cannot write"), and no temporary file is left beside ``out``."""
    import errno
    import os

    from dropkit.report import render

    def full(path, payload):  # noqa: ANN001, ANN202
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(render, "write_atomic", full)
    out = tmp_path / "out" / "r.pdf"
    out.parent.mkdir()
    res = RUN.invoke(app, ["report", "--store", str(small_store), "--out", str(out), *WINDOW,
                           "--reference", "nomat", "--treated", "mat"])
    assert res.exit_code == 1
    line = res.output.strip()
    assert "\n" not in line and f"cannot write {out}: no space left on the device of" in line
    assert "bytes free" in line
    assert list(out.parent.iterdir()) == []


def test_two_reports_of_one_process_agree_when_git_is_slow(monkeypatch) -> None:  # noqa: ANN001
    """The one input of the report that depends on the machine's load: the git commit, asked
    from ``git`` with a timeout. Here ``git`` answers for the first report and times out for
    the second (as on a loaded machine); the provenance (printed in the PDF, so its bytes) must
    not change between them."""
    import subprocess
    from pathlib import Path

    from dropkit.report import _provenance as pv

    cached = getattr(pv, "_git_commit", None)  # the per-process answer, asked afresh here
    clear = cached.cache_clear if cached is not None else (lambda: None)
    clear()
    real, calls = subprocess.run, []

    def slow_later(cmd, **kw):  # noqa: ANN001, ANN003, ANN202
        calls.append(cmd)
        if len(calls) > 2:
            raise subprocess.TimeoutExpired(cmd, kw.get("timeout"))
        return real(cmd, **kw)

    monkeypatch.setattr(pv.subprocess, "run", slow_later)
    try:
        first, second = (pv.provenance(inputs=[], store=Path("s"), command="dropkit report",
                                       generated="2026-03-20") for _ in range(2))
    finally:
        clear()
    assert first == second
    assert len(calls) == 2  # asked once
