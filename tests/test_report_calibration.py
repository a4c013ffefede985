"""`dropkit report --params`: the prediction is simulated with the calibrated parameter files and
the report carries a "Model calibration" section from the summary beside them.

Truth: the summary is written here by hand (the values a calibration writes,
:func:`dropkit.studies._calibrate.write_calibrated_params`); the section must show those values,
validate against the template schema, and print in the PDF; the predicted treated section uses
the ``.treated`` twin (its distinct mat stiffness changes the predicted IL).
"""

from __future__ import annotations

import json
import tomllib
from importlib import resources

import pytest
import tomli_w

from dropkit.errors import DropkitError
from dropkit.report import pipeline
from dropkit.report._calibration import NOT_VALIDATION, calibration_section
from test_report_schema import validate
from test_report_support import CRITERIA_TOML, campaign_store, pdf_pages


def _params_files(folder, *, mat_modulus: float):  # noqa: ANN001, ANN202
    """A calibrated set (shipped values, pad stiffened), its treated twin and the summary."""
    raw = tomllib.loads(resources.files("dropkit.sim").joinpath(
        "data", "paper_table1.toml").read_text("utf-8"))
    raw["pad"]["stiffness_n_m"] = 8.0e7
    ref = folder / "cal.toml"
    ref.write_text(tomli_w.dumps(raw))
    raw["mat"]["bedding_modulus_n_m3"] = mat_modulus
    (folder / "cal.treated.toml").write_text(tomli_w.dumps(raw))
    summary = {
        "params": {"pad.stiffness_n_m": {"stage": "reference", "unit": "N/m", "initial": 6.5e7,
                                         "value": 8.0e7, "low_95": 7.2e7, "high_95": 8.9e7,
                                         "verdict": "well determined", "contraction": 0.97,
                                         "model_form": "compensating for model-form error"}},
        "rms_db": {"before": {"nomat": {"rail": 2.5}}, "after": {"nomat": {"rail": 0.8}}},
        "discrepancy": {"sections": {"nomat": {
            "sigma_db": 0.8, "sigma_low_db": 0.6, "sigma_high_db": 1.1,
            "correlation_octaves": 0.7, "position_correlation": 0.5}}},
        "adequacy": {"verdict": "adequate with model-form error", "sections": {"nomat": {
            "verdict": "adequate with model-form error", "p_value": 0.4,
            "discrepancy_bands": {"rail": [{"band_hz": 40.0, "discrepancy_db": 1.25,
                                            "sd_db": 0.3}], "sleeper": []}}}},
        "holdout": {"level": 0.9, "fitted": {"inside": 90, "n": 100, "share": 0.9},
                    "held_out": {"inside": 15, "n": 20, "share": 0.75}},
        "posterior": {"sampler": "emcee 3.1.6", "draws": 6400,
                      "emulator": {"max_error_db": 0.12}},
        "trade_offs": [{"keys": ["pad.stiffness_n_m", "pad.damping_n_s_m"],
                        "correlation": -0.93}],
        "leave_one_out": {"reference": {"stable": True, "max_shift_in_se": 0.4}},
    }
    (folder / "cal.calibration.json").write_text(json.dumps(summary))
    return ref


def test_calibration_section_reads_the_summary(tmp_path):
    ref = _params_files(tmp_path, mat_modulus=3e7)
    sec = calibration_section(ref)
    assert sec["summary_found"] and sec["treated_file"] == str(tmp_path / "cal.treated.toml")
    assert sec["params"] == [{"key": "pad.stiffness_n_m", "stage": "reference", "unit": "N/m",
                              "initial": 6.5e7, "value": 8.0e7, "low_95": 7.2e7,
                              "high_95": 8.9e7, "verdict": "well determined",
                              "contraction": 0.97,
                              "model_form": "compensating for model-form error"}]
    assert sec["discrepancy"] == [{"section": "nomat", "sigma_db": 0.8, "sigma_low_db": 0.6,
                                   "sigma_high_db": 1.1, "correlation_octaves": 0.7,
                                   "position_correlation": 0.5}]
    assert sec["adequacy"]["sections"][0]["not_followed"] == ["rail at 40 Hz (+1.2 dB)"]
    assert sec["validation"] == [
        "Agreement on the fitted drops (not validation): 90 % of 100 band levels inside the "
        "90 % predictive band.",
        "Prediction of held-out drops: 75 % of 20 band levels inside the 90 % predictive band."]
    assert sec["posterior"]["emulator_max_error_db"] == 0.12
    assert sec["rms_db"] == [{"section": "nomat", "position": "rail", "before_db": 2.5,
                              "after_db": 0.8}]
    assert sec["trade_offs"] == ["pad.stiffness_n_m and pad.damping_n_s_m (correlation -0.93)"]
    assert sec["leave_one_out_stable"] is True and sec["statement"] == NOT_VALIDATION
    assert calibration_section(None) is None
    (tmp_path / "cal.calibration.json").unlink()
    assert calibration_section(ref)["summary_found"] is False


@pytest.fixture(scope="module")
def store(tmp_path_factory):  # noqa: ANN001, ANN201
    root = tmp_path_factory.mktemp("calrep") / "store"
    campaign_store(root, n_drops=2, duration_s=0.5, sections=("nomat", "mat"))
    (root.parent / "criteria.toml").write_text(CRITERIA_TOML)
    return root


def _assemble(store, params):  # noqa: ANN001, ANN202
    return pipeline.assemble_report(pipeline.ReportRequest(
        store=store, out=store.parent / "r.pdf", criteria=store.parent / "criteria.toml",
        reference="nomat", treated="mat",
        pre_s=0.05, length_s=0.3, date="2026-03-20", params=params))


def test_report_with_params_simulates_with_them_and_shows_the_section(store, tmp_path):
    """The section validates against the schema and prints; the treated twin is used (a stiffer
    mat in it moves the predicted IL)."""
    from dropkit.report import render
    from dropkit.report.schema import SCHEMA

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    soft = _assemble(store, _params_files(tmp_path / "a", mat_modulus=2e7))
    stiff = _assemble(store, _params_files(tmp_path / "b", mat_modulus=8e7))
    for a in (soft, stiff):
        assert validate(a.data, SCHEMA) == []
        assert a.data["calibration"]["params"][0]["value"] == 8.0e7
        assert "calibrated parameter set" in a.data["model"]["source"]
    pa = soft.data["results"]["il"]["positions"][0]
    pb = stiff.data["results"]["il"]["positions"][0]
    assert pa["predicted_db"] != pb["predicted_db"]
    out = tmp_path / "r.pdf"
    render.render_pdf(soft.data, figures=soft.figures, out=out, timestamp=soft.timestamp,
                      template_dir=soft.template)
    text = " ".join(" ".join(pdf_pages(out)).split())
    assert "Model calibration" in text and "well determined" in text
    assert "is not validation" in text
    # the discrepancy, the adequacy check and, in the summary beside the verdict, the fitted
    # drops apart from the held-out ones
    assert "Model discrepancy per section" in text and "compensating for model-form error" in text
    assert "does not follow the site at rail at 40 Hz" in text
    notes = soft.data["summary"]["notes"]
    assert any(n.startswith("Agreement on the fitted drops (not validation): 90 %") for n in notes)
    assert any(n.startswith("Prediction of held-out drops: 75 %") for n in notes)
    # the summary (page 3) and §8 say which files simulated which section, not store sections
    twin = str(tmp_path / "a" / "cal.treated.toml")
    assert any(twin in n for n in soft.data["summary"]["notes"])
    assert twin in soft.data["model"]["source"]
    assert twin in soft.data["model"]["sections"]["treated"]
    assert "Predicted sections sim-nomat" not in text and "not added to the store" not in text
    model = text[text.index("Simulated drops"):][:600]
    assert "cal.treated.toml" in model.replace(" ", ""), model


def test_params_and_predicted_sections_are_exclusive(store, tmp_path):
    ref = _params_files(tmp_path, mat_modulus=3e7)
    with pytest.raises(DropkitError, match="not both"):
        pipeline.assemble_report(pipeline.ReportRequest(
            store=store, out=tmp_path / "r.pdf", params=ref, reference="nomat", treated="mat",
            predicted_reference="nomat",
            predicted_treated="mat"))
    with pytest.raises(DropkitError, match="no such parameter file"):
        _assemble(store, tmp_path / "missing.toml")


def test_a_report_reads_the_calibration_set_once(store, tmp_path, monkeypatch):
    """The prediction and the calibration section share one read (and check) of the set: each
    of its three files is read once per report."""
    from pathlib import Path

    ref = _params_files(tmp_path, mat_modulus=3e7)
    reads: list[str] = []
    real = Path.read_bytes

    def counting(self):  # noqa: ANN001, ANN202
        reads.append(self.name)
        return real(self)

    monkeypatch.setattr(Path, "read_bytes", counting)
    assert _assemble(store, ref).data["calibration"]["summary_found"]
    assert reads.count("cal.calibration.json") == 1
    assert reads.count("cal.treated.toml") == 1 and reads.count("cal.toml") == 1
