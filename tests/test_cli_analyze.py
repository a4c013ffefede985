"""`dropkit analyze` and `dropkit il` end to end on temporary stores (Store.add and a manifest)."""

from __future__ import annotations

import csv
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.dsp.synthetic import synthetic_drop
from dropkit.store import Store

REPO = Path(__file__).resolve().parents[1]
runner = CliRunner()


def _fill(store_dir: Path, *, k: float = 0.5, n: int = 3) -> Store:
    """nomat: n synthetic drops; mat: the same drops scaled by k (so IL = −20·lg k exactly)."""
    st = Store(store_dir)
    for sec, scale in (("nomat", 1.0), ("mat", k)):
        for d in range(1, n + 1):
            rec = synthetic_drop(section=sec, drop=d, seed=d)
            rec = rec.replace(data=rec.data * scale, step=f"scale {scale}")
            st.add(rec, section=sec, drop=d, source_name=f"{sec}-{d}.json",
                   source_bytes=json.dumps({"section": sec, "drop": d}).encode())
    return st


@pytest.fixture(scope="module")
def store_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("cli") / "store"
    _fill(d)
    return d


def test_il_json_fields_and_value(store_dir: Path) -> None:
    """IL of a section against itself scaled by k = 0.5 is −20·lg(0.5) = +6.02 dB in every band
    and position (the same samples, scaled): exact to 1e-9 dB through the store's Parquet
    (float64) round trip."""
    r = runner.invoke(app, ["il", "--store", str(store_dir), "--reference", "nomat",
                            "--treated", "mat", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["n_drops"] == {"nomat": 3, "mat": 3}
    assert {"nominal_hz", "centre_hz", "lower_hz", "upper_hz"} == set(d["bands"][0])
    assert len(d["bands"]) == 36 and d["bands"][-1]["nominal_hz"] == 3150.0
    for pos in ("rail", "sleeper", "ballast"):
        p = d["positions"][pos]
        assert {"il_db", "low_db", "high_db", "reliable"} <= set(p)
        np.testing.assert_allclose(p["il_db"], 20 * np.log10(2.0), atol=1e-9)
        assert len(p["reliable"]) == 36 and all(isinstance(v, bool) for v in p["reliable"])


def test_il_json_equals_python_api(store_dir: Path) -> None:
    """`il --json` is exactly InsertionLoss.to_dict() (the report consumes the latter)."""
    from dropkit.dsp import campaign_insertion_loss

    r = runner.invoke(app, ["il", "--store", str(store_dir), "--reference", "nomat",
                            "--treated", "mat", "--json"])
    api = campaign_insertion_loss(Store.existing(store_dir), reference="nomat", treated="mat")
    assert json.loads(r.stdout) == json.loads(json.dumps(api.to_dict()))


def test_il_csv_and_exclude(store_dir: Path, tmp_path: Path) -> None:
    st = Store.existing(store_dir)
    drop_id = st.recordings(section="mat")[0].id
    out = tmp_path / "il.csv"
    r = runner.invoke(app, ["il", "--store", str(store_dir), "--reference", "nomat",
                            "--treated", "mat", "--csv", str(out), "--exclude", drop_id])
    assert r.exit_code == 0, r.output
    rows = list(csv.DictReader(out.open(encoding="utf-8")))
    assert len(rows) == 3 * 36
    assert rows[0]["position"] == "rail" and float(rows[0]["nominal_hz"]) == 1.0
    r = runner.invoke(app, ["il", "--store", str(store_dir), "--reference", "nomat",
                            "--treated", "mat", "--exclude", drop_id, "--json"])
    d = json.loads(r.stdout)
    assert d["n_drops"]["mat"] == 2 and d["excluded"]["mat"] == [drop_id]


def test_analyze_json_fields(store_dir: Path) -> None:
    """Per recording: id (the store's), section, drop, impacts with onset_s (4 impacts at the
    generator's onsets 0.2, 0.287, 0.345, 0.385 s within 1 ms) and peaks per position;
    per section and position the energy-mean level_db."""
    r = runner.invoke(app, ["analyze", "--store", str(store_dir), "--section", "nomat",
                            "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    st = Store.existing(store_dir)
    ids = {i.id for i in st.recordings(section="nomat")}
    assert {rec["id"] for rec in d["recordings"]} == ids
    rec = d["recordings"][0]
    assert rec["section"] == "nomat" and rec["drop"] == 1
    np.testing.assert_allclose([i["onset_s"] for i in rec["impacts"]],
                               [0.2, 0.287, 0.345, 0.385], atol=1e-3)
    assert set(rec["impacts"][0]["peaks"]) == {"rail", "sleeper", "ballast"}
    assert list(d["sections"]) == ["nomat"]
    lv = d["sections"]["nomat"]["positions"]["rail"]["level_db"]
    assert len(lv) == len(d["bands"]) == 36
    assert d["sections"]["nomat"]["averaging"] == "energy"


def test_analyze_table_and_arithmetic(store_dir: Path) -> None:
    r = runner.invoke(app, ["analyze", "--store", str(store_dir), "--averaging", "arithmetic",
                            "--method", "filterbank"], terminal_width=200)
    assert r.exit_code == 0, r.output
    assert "Table 2" in r.output and "arithmetic-mean" in r.output and "filterbank" in r.output


def test_defaults_from_the_campaign_manifest(tmp_path: Path) -> None:
    """The sample campaign (sample_data/generate.py, ingested through its manifest) names
    reference_section = nomat and treated_section = mat: `il` without options uses them. With its
    fast analytic stand-in source, the bounce trains have 4 impacts without and 2 with the mat
    (Hou et al. §3.1)."""
    spec = importlib.util.spec_from_file_location("gen", REPO / "sample_data" / "generate.py")
    assert spec and spec.loader
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    files = gen.generate(tmp_path / "data", source=gen.synthetic_drop)
    st = Store(tmp_path / "store")
    st.ingest_manifest(files[-1])
    r = runner.invoke(app, ["il", "--store", str(tmp_path / "store"), "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert (d["reference"], d["treated"]) == ("nomat", "mat")
    assert d["n_drops"] == {"nomat": 5, "mat": 5}
    r = runner.invoke(app, ["analyze", "--store", str(tmp_path / "store"), "--json"])
    n_imp = {(x["section"], len(x["impacts"])) for x in json.loads(r.stdout)["recordings"]}
    assert n_imp == {("nomat", 4), ("mat", 2)}


def test_errors_are_one_line_and_exit_1(tmp_path: Path, store_dir: Path) -> None:
    """Domain errors through the real entry point: exit code 1, one line on stderr."""
    cmd = [sys.executable, "-m", "dropkit"]
    p = subprocess.run([*cmd, "il", "--store", str(tmp_path / "nothing")], capture_output=True,
                       text=True)
    assert p.returncode == 1 and "no dropkit store" in p.stderr
    assert "Traceback" not in p.stderr
    r = runner.invoke(app, ["il", "--store", str(store_dir)])  # no manifest names the sections
    assert r.exit_code == 1 and "reference" in r.output
    r = runner.invoke(app, ["analyze", "--store", str(store_dir), "--section", "nope"])
    assert r.exit_code == 1
    r = runner.invoke(app, ["il", "--store", str(store_dir), "--reference", "nomat",
                            "--treated", "mat", "--method", "magic"])
    assert r.exit_code == 1


def test_exclude_unknown_id_is_an_error_and_prefixes_work(store_dir: Path) -> None:
    """`--exclude` names recordings by id or unique id prefix (as `dropkit show`); an id that
    matches nothing is an error naming it, never silently ignored."""
    st = Store.existing(store_dir)
    drop_id = st.recordings(section="mat")[0].id
    r = runner.invoke(app, ["il", "--store", str(store_dir), "--reference", "nomat",
                            "--treated", "mat", "--exclude", "no-such-id", "--json"])
    assert r.exit_code == 1 and "no-such-id" in r.output
    r = runner.invoke(app, ["analyze", "--store", str(store_dir), "--section", "nomat",
                            "--exclude", "no-such-id", "--json"])
    assert r.exit_code == 1 and "no-such-id" in r.output
    others = [str(i.id) for i in st.recordings() if str(i.id) != str(drop_id)]
    k = next(k for k in range(1, len(str(drop_id)) + 1)
             if not any(o.startswith(str(drop_id)[:k]) for o in others))
    r = runner.invoke(app, ["il", "--store", str(store_dir), "--reference", "nomat",
                            "--treated", "mat", "--exclude", str(drop_id)[:k], "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["n_drops"]["mat"] == 2 and d["excluded"]["mat"] == [drop_id]


def test_analyze_json_keeps_per_impact_clipping(tmp_path: Path) -> None:
    """Each impact of `analyze --json` is Impact.to_dict(): onset_s, peaks and the list of
    clipped positions. Truth by construction: drop 2's sleeper channel is cut flat at 60 % of
    its peak (what a saturated DAQ input records), drop 1 is left as it is — so the first impact
    of drop 2 lists the sleeper as clipped and drop 1 lists nothing."""
    from dropkit.dsp import detect_impacts

    st = Store(tmp_path / "store")
    for d in (1, 2):
        rec = synthetic_drop(section="c", drop=d, seed=d)
        if d == 2:
            data = rec.data.copy()
            i = rec.index("sleeper")
            cut = 0.6 * np.max(np.abs(data[i]))
            data[i] = np.clip(data[i], -cut, cut)
            rec = rec.replace(data=data, step="saturated sleeper input")
        st.add(rec, section="c", drop=d, source_name=f"c-{d}.json", source_bytes=bytes([d]))
    r = runner.invoke(app, ["analyze", "--store", str(tmp_path / "store"), "--section", "c",
                            "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    by_drop = {rec["drop"]: rec for rec in d["recordings"]}
    for rec in by_drop.values():
        imp = detect_impacts(st.load(rec["id"]))
        assert rec["impacts"] == json.loads(json.dumps([i.to_dict() for i in imp.impacts]))
    assert by_drop[1]["impacts"][0]["clipped"] == []
    assert by_drop[2]["impacts"][0]["clipped"] == ["sleeper"]


