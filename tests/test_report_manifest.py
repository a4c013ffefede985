"""A campaign ingested from a manifest (CSV files written by dropkit.io._csv_export): the report
takes sections, criteria and sign-off names from the manifest, and names a section that the
manifest declares but that holds no drops."""

from __future__ import annotations

import json
import re

import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.report import schema
from test_report_schema import validate
from test_report_support import pdf_pages

MANIFEST = """
[campaign]
id = "mini-2026"
site = "Mini site km 1.0"
reference_section = "nomat"
treated_section = "mat"
wheelset_mass_kg = 1200
drop_height_mm = 25
[signoff]
prepared_by = "P. Reparer"
checked_by = {{ name = "C. Hecker", role = "Lab manager" }}
[sections.nomat]
label = "without mat"
has_mat = false
[sections.mat]
label = "with mat"
has_mat = true
[sections.empty]
label = "declared, never measured"
[[criteria]]
id = "MID"
kind = "min_il"
position = "rail"
band_min_hz = 50
band_max_hz = 100
limit_db = 3
statistic = "mean"
{recordings}
"""


def write_campaign(folder):  # noqa: ANN001, ANN201
    from dropkit.dsp.synthetic import synthetic_drop
    from dropkit.io._csv_export import write_dewesoft_csv
    from test_report_support import TREATED_MODES

    entries = []
    for s in ("nomat", "mat"):
        for d in (1, 2):
            rec = synthetic_drop(duration_s=0.5, seed=10 * d + len(s), section=s, drop=d,
                                 gains={"rail": 1.0, "sleeper": 0.03},
                                 **({"modes": TREATED_MODES} if s == "mat" else {}))
            name = f"{s}_drop{d}.csv"
            write_dewesoft_csv(rec, folder / name, units="g")
            entries.append(f'[[recordings]]\nfile = "{name}"\nsection = "{s}"\ndrop = {d}\n'
                           'channels = { rail_acc = "rail", sleeper_acc = "sleeper" }\n')
    path = folder / "campaign.toml"
    path.write_text(MANIFEST.format(recordings="\n".join(entries)))
    return path


@pytest.fixture(scope="module")
def store(tmp_path_factory):  # noqa: ANN001, ANN201
    folder = tmp_path_factory.mktemp("manifest")
    manifest = write_campaign(folder)
    res = CliRunner().invoke(app, ["ingest", "--manifest", str(manifest), "--store",
                                   str(folder / "store")])
    assert res.exit_code == 0, res.output
    return folder / "store"


def test_manifest_drives_sections_criteria_and_signoff(store, tmp_path) -> None:  # noqa: ANN001
    out = tmp_path / "r.pdf"
    res = CliRunner().invoke(app, ["report", "--store", str(store), "--out", str(out),
                                   "--predicted-reference", "nomat", "--predicted-treated",
                                   "mat", "--date", "2026-03-20", "--length", "0.3",
                                   "--export-data", str(tmp_path / "build")])
    assert res.exit_code == 0, res.output
    # the pipeline's real data fits the documented schema exactly; its figures are there
    data = json.loads((tmp_path / "build" / "data.json").read_text(encoding="utf-8"))
    assert validate(data, schema.SCHEMA) == []
    for fig in data["results"]["figures"].values():
        assert (tmp_path / "build" / fig["file"]).is_file()
    flat = re.sub(r"\s+", " ", " ".join(pdf_pages(out)))
    assert "Acceptance criteria from the campaign manifest" in flat
    assert re.search(r"MID rail .*?(PASS|FAIL|INCONCLUSIVE)", flat)
    assert "Prepared P. Reparer" in flat and "Checked C. Hecker Lab manager" in flat
    assert "Mini site km 1.0" in flat and "1200 kg" in flat and "25.0 mm" in flat
    assert "nomat — without mat" in flat and "mat — with mat" in flat


def test_declared_section_without_drops(store, tmp_path) -> None:  # noqa: ANN001
    """'empty' is in the manifest's [sections] but no recording names it."""
    out = tmp_path / "r.pdf"
    res = CliRunner().invoke(app, ["report", "--store", str(store), "--out", str(out),
                                   "--treated", "empty", "--predicted-reference", "nomat",
                                   "--predicted-treated", "mat", "--length", "0.3"])
    assert res.exit_code == 1
    assert res.output.strip().splitlines() == [
        f"error: treated section 'empty' has no drops in the store {store}"]
    assert not out.exists()
