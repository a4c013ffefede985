"""The report agrees with itself: one verdict vocabulary, unreliable bands explained and greyed
where the text says, legends that name the manifest's sections and cover no data, a bounded PSD
axis, the instrumentation of ISO/IEC 17025 7.8 and the assumed units from the catalog."""

from __future__ import annotations

import re
from datetime import UTC, datetime

import numpy as np
import pytest

from dropkit.dsp._quality import REASON_NOISE_SHORT
from dropkit.dsp.iec61260 import G, third_octave_bands
from dropkit.plot import _figures as fg
from dropkit.recording import Channel
from dropkit.report import _data as rd
from dropkit.report import _quality as rq
from dropkit.report import pipeline, render
from test_report_support import CRITERIA_TOML, campaign_store, figures, pdf_pages, template_data

MANIFEST = {
    "reference_section": "nomat", "treated_section": "mat",
    "sections": {"nomat": {"label": "track without mat"}, "mat": {"label": "track with mat"}},
    "instrumentation": {
        "daq": {"model": "Example DAQ 8", "serial": "D-77", "anti_alias_filter": "4 kHz"},
        "sensors": {"rail": {"model": "PCB 350D02", "serial": "LW101",
                             "sensitivity": "0.05 mV/g", "calibration_date": "2026-01-10"}},
    },
}


@pytest.fixture(scope="module")
def assembled(tmp_path_factory):  # noqa: ANN001, ANN201
    """assemble_report on a small synthetic campaign whose manifest names the sections and the
    equipment; every figure drawn is kept (``_svg`` is wrapped) to inspect its legends."""
    from dropkit.store import Store

    root = tmp_path_factory.mktemp("cons") / "store"
    campaign_store(root, n_drops=2, duration_s=0.5)
    crit = root.parent / "criteria.toml"
    crit.write_text(CRITERIA_TOML)
    drawn = []
    mp = pytest.MonkeyPatch()
    mp.setattr(Store, "campaign", lambda self: MANIFEST)
    real_svg = fg._svg
    mp.setattr(fg, "_svg", lambda fig: drawn.append(fig) or real_svg(fig))
    try:
        a = pipeline.assemble_report(pipeline.ReportRequest(
            store=root, out=root.parent / "r.pdf", predicted_reference="sim-nomat",
            predicted_treated="sim-mat", criteria=crit, pre_s=0.05, length_s=0.3,
            date="2026-03-20"))
    finally:
        mp.undo()
    return a, drawn


def test_agreement_speaks_the_summary_verdict(assembled) -> None:  # noqa: ANN001
    """§7 prints, per position, the verdict the summary gives the same max_abs_difference
    criterion — never a separate PASS/FAIL "holds"."""
    a, _ = assembled
    summary = {c["id"]: c["verdict"] for c in a.data["summary"]["criteria"]}
    rows = a.data["agreement"]["positions"]
    assert rows and all("holds" not in r for r in rows)
    for r in rows:
        assert r["criterion"] == f"AGR-{r['position']}"
        assert r["verdict"] == summary[r["criterion"]]


def test_snr_section_says_why_and_what_would_resolve(assembled) -> None:  # noqa: ANN001
    """Bands whose noise the pre-trigger cannot bound are named with the reason, and the
    pre-trigger that would resolve them is the longest the analysis states for those bands
    (``required_pre_trigger_s`` of :mod:`dropkit.dsp._quality`)."""
    a, _ = assembled
    q = a.data["quality"]
    rows = [r for r in q["snr"] if r["unresolved_nominal_hz"]]
    assert rows, "the 0.05 s pre-trigger cannot bound the noise of the low bands"
    for r in rows:
        assert set(r["unresolved_nominal_hz"]) <= set(r["unreliable_nominal_hz"])
        f_low = min(r["unresolved_nominal_hz"])
        assert r["pre_trigger_needed_s"] > 0.05
        assert "too short to bound the noise" in r["reason"] and "would resolve" in r["reason"]
        assert f"{f_low:g}" in r["reason"]


def test_snr_reason_compares_the_pre_trigger_had_with_the_one_needed(assembled) -> None:  # noqa: ANN001
    """"The pre-trigger (X s) is too short … (≥ Y s would resolve them)" must state two values
    of one quantity, the record time per drop before the onset (the DSP's noise stretch plus
    its guard, :func:`dropkit.dsp._window.noise_window`), so X < Y: the need is searched upwards
    from what the drops had (:func:`dropkit.dsp._quality.required_pretrigger_s`)."""
    a, _ = assembled
    rows = [r for r in a.data["quality"]["snr"] if r["unresolved_nominal_hz"]]
    assert rows
    for r in rows:
        m = re.search(r"pre-trigger \(([\d.]+) s[^)]*\) is too short.*≥ ([\d.]+) s", r["reason"])
        assert m, r["reason"]
        had, need = float(m.group(1)), float(m.group(2))
        assert had < need, r["reason"]
        assert need >= r["pre_trigger_needed_s"] - 1e-9  # rounded up, never below the need


def test_snr_reasons_take_the_longest_required_pre_trigger() -> None:
    bands = third_octave_bands(10.0, 40.0).records()
    n = len(bands)
    pa = {"reliable": [False, False] + [True] * (n - 2), "snr_threshold_db": 10.0,
          "reliability_reason": [REASON_NOISE_SHORT] * 2 + [None] * (n - 2),
          "required_pre_trigger_s": [2.5, 1.5] + [None] * (n - 2), "clipped": False}
    r = rq.snr_reasons(bands, pa, pre_trigger_s=0.4, noise_duration_s=0.9)
    assert r["pre_trigger_needed_s"] == 2.5
    assert r["unresolved_nominal_hz"] == [10.0, 12.5]
    assert "(0.40 s per drop; 0.90 s of noise with the quiet tail)" in r["reason"]
    assert "pre-trigger ≥ 2.50 s per drop would resolve them" in r["reason"]


def _exact_centre(nominal_hz: float) -> float:
    """Exact mid-band frequency f_m = 1000·G^(x/3) nearest the nominal (IEC 61260-1 eq. 2)."""
    x = round(3 * np.log10(nominal_hz / 1000.0) / np.log10(G))
    return 1000.0 * G ** (x / 3)


def test_snr_reasons_low_snr_and_clipped() -> None:
    bands = third_octave_bands(10.0, 40.0).records()
    n = len(bands)
    pa = {"snr_db": [5.0] + [30.0] * (n - 1), "reliable": [False] + [True] * (n - 1),
          "reliability_reason": ["snr_below_threshold"] + [None] * (n - 1),
          "snr_threshold_db": 10.0, "clipped": False}
    r = rq.snr_reasons(bands, pa, pre_trigger_s=0.4)
    assert r["reason"] == "10 Hz: SNR below 10 dB" and r["pre_trigger_needed_s"] is None
    clipped = rq.snr_reasons(bands, {**pa, "clipped": True, "reliable": [False] * n},
                             pre_trigger_s=0.4)
    assert clipped["reason"] == f"10–{bands[-1]['nominal_hz']:g} Hz: clipped channel"


def test_levels_table_and_figure_grey_the_unreliable_bands(assembled) -> None:  # noqa: ANN001
    a, drawn = assembled
    lv = a.data["results"]["levels"]
    assert all(len(r["reliable"]) == len(lv["nominal_hz"]) for r in lv["rows"])
    assert any(not ok for r in lv["rows"] for ok in r["reliable"])
    assert any(ok for r in lv["rows"] for ok in r["reliable"])
    levels_fig = next(f for f in drawn if f.axes[0].get_ylabel().startswith("Level"))
    grey = [p for p in levels_fig.axes[0].patches
            if np.allclose(p.get_facecolor()[:3], (217 / 255,) * 3)]
    rail = [r for r in lv["rows"] if r["position"] == "rail"]
    n_bad = sum(not (x and y) for x, y in zip(rail[0]["reliable"], rail[1]["reliable"],
                                              strict=True))
    assert len(grey) == n_bad > 0


def test_legends_use_manifest_labels_and_sit_outside_the_axes(assembled) -> None:  # noqa: ANN001
    _, drawn = assembled
    assert len(drawn) == 4
    for fig in drawn:
        assert all(ax.get_legend() is None for ax in fig.axes), "a legend inside an axes"
        assert len(fig.legends) == 1
        fig.canvas.draw()
        box = fig.legends[0].get_window_extent()
        top_axes = max(ax.get_position().y1 for ax in fig.axes) * fig.bbox.height
        assert box.y0 >= top_axes - 1.0
    labels = [t.get_text() for t in drawn[0].legends[0].get_texts()]
    assert labels == ["track without mat", "track with mat"]


def test_psd_axis_spans_80_db_below_the_peak() -> None:
    lo, hi = fg.psd_ylim(np.array([1e-15, 1e-3, 2.0]), np.array([0.0, np.nan, 0.5]))
    assert hi == pytest.approx(6.0) and lo == pytest.approx(2.0e-8)
    assert 10 * np.log10(2.0 / lo) == pytest.approx(80.0)
    assert fg.psd_ylim(np.zeros(3)) is None


def test_captions_and_sources(assembled) -> None:  # noqa: ANN001
    a, _ = assembled
    cap = a.data["results"]["figures"]["il"]["caption"]
    assert "informative only outside" not in cap and "bound the range" in cap
    assert "README" not in a.data["model"]["validation"]


def test_instrumentation_from_the_manifest(assembled) -> None:  # noqa: ANN001
    """ISO/IEC 17025:2017 7.8: equipment identification, sensitivity, calibration date and DAQ
    settings; what the manifest does not give is None (printed "not stated")."""
    a, _ = assembled
    inst = a.data["instrumentation"]
    rail = [c for c in inst["channels"] if c["position"] == "rail"]
    assert rail and all(c["model"] == "PCB 350D02" and c["serial"] == "LW101"
                        and c["sensitivity"] == "0.05 mV/g"
                        and c["calibration_date"] == "2026-01-10" for c in rail)
    other = [c for c in inst["channels"] if c["position"] != "rail"]
    assert other and all(c[k] is None for c in other
                         for k in ("model", "serial", "sensitivity", "calibration_date"))
    assert inst["daq"] == {"model": "Example DAQ 8", "serial": "D-77",
                           "settings": [{"key": "anti alias filter", "value": "4 kHz"}]}
    bare = rd.instrumentation([], None)
    assert bare["daq"] == {"model": None, "serial": None, "settings": []}


def test_unit_assumed_flag_is_listed() -> None:
    from dropkit.store._results import RecordingInfo

    info = RecordingInfo(
        id="abc", section="nomat", drop=3, source="x.csv", sha256="0" * 64, fs_hz=1e4,
        n_samples=10, t0=None, flags=(), salvaged=False, reader="csv", parquet_path="p",
        raw_path="r", parquet_sha256="0" * 64,
        channels=(Channel("ch1", "rail", unit_in="m/s^2", flags=("unit_assumed",)),
                  Channel("ch2", "sleeper", unit_in="g")))
    q = rq.quality([info], [], positions=["rail"], fmax_hz=600.0)
    assert q["unit_assumed"] == [{"section": "nomat", "drop": 3, "recording": "abc",
                                  "channel": "ch1", "position": "rail", "unit_in": "m/s^2"}]


def test_rendered_text_is_consistent(tmp_path) -> None:  # noqa: ANN001
    """The PDF of the hand-made data: one verdict word per criterion in §7 (the summary's),
    no "store..", no README pointer, instrumentation rows with "not stated", assumed units."""
    data = template_data()
    data["results"]["predicted_source"] = "Predicted sections 'a' and 'b' from the store."
    out = tmp_path / "r.pdf"
    render.render_pdf(data, figures=figures(), out=out,
                      timestamp=datetime(2026, 3, 20, tzinfo=UTC))
    text = re.sub(r"\s+", " ", " ".join(pdf_pages(out)))
    assert "from the store. " in text and "store.." not in text
    assert "README" not in text and "Holds" not in text
    for row in data["agreement"]["positions"]:
        assert f"{row['verdict']} ({row['criterion']})" in text
    assert "PCB 350D02" in text and "LW101" in text and "not stated" in text
    assert "Example DAQ 8" in text and "4 kHz" in text
    assert "Units assumed at ingest" in text and "mat-0002" in text
    assert "SNR unknown" in text


def test_first_page_summary_and_il_section_state_the_relative_nature_and_range(
        assembled, tmp_path) -> None:  # noqa: ANN001
    """DIN SPEC 45673-3: an IL from artificial excitation is a relative comparison, reliable
    about 20–100 Hz and at most 10–200 Hz. The first page, the summary and the IL section say
    so; Figure 4 shades 20–100 Hz on every panel while its axis still spans every band of the
    0–fmax comparison."""
    a, drawn = assembled
    vr = a.data["results"]["il"]["valid_range"]
    assert vr["reliable_hz"] == [20.0, 100.0] and vr["at_most_hz"] == [10.0, 200.0]
    assert vr["statement"] in a.data["summary"]["notes"]
    il_fig = drawn[3]
    for ax in il_fig.axes:
        spans = [p.get_path().get_extents().transformed(p.get_transform()
                                                        - ax.transData).intervalx
                 for p in ax.patches]
        assert any(np.allclose(x, (20.0, 100.0)) for x in spans), spans
        assert ax.get_xlim()[1] >= max(b["upper_hz"] for b in a.data["results"]["il"]["bands"])
    out = tmp_path / "r.pdf"
    render.render_pdf(a.data, figures=a.figures, out=out, timestamp=a.timestamp)
    pages = [" ".join(p.split()) for p in pdf_pages(out)]
    for page in (pages[0], " ".join(pages[1:])):
        assert "relative comparison" in page and "20–100 Hz" in page and "10–200 Hz" in page
    body = " ".join(pages[1:])
    il_section = body[body.rindex("Insertion loss, measured and predicted"):]
    assert "relative comparison" in il_section[:2500]
