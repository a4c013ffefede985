"""Without predicted sections the report runs the simulator (shipped parameters) and says so."""

from __future__ import annotations

import re

from typer.testing import CliRunner

from dropkit.cli import app
from test_report_support import campaign_store, pdf_pages


def test_report_simulates_and_says_so(tmp_path) -> None:  # noqa: ANN001
    from dropkit import sim

    root = tmp_path / "store"
    campaign_store(root, n_drops=2, sections=("nomat", "mat"), duration_s=0.5)
    out = tmp_path / "r.pdf"
    res = CliRunner().invoke(app, ["report", "--store", str(root), "--reference", "nomat",
                                   "--treated", "mat", "--out", str(out), "--date",
                                   "2026-03-20", "--length", "0.3"])
    assert res.exit_code == 0, res.output
    flat = re.sub(r"\s+", " ", " ".join(pdf_pages(out)))
    assert ("the prediction was simulated for this report, one drop per section, both with the "
            "shipped parameter set") in flat
    assert "Simulated drops" in flat and "sim-nomat (reference)" not in flat
    assert "treated: simulated with the shipped parameter set" in flat
    digest = sim.load_params().params_hash()
    assert digest in flat.replace(" ", "")
