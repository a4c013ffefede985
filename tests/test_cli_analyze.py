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
    fast analytic stand-in source, the bounce trains have 4 touches without and 2 with the mat
    (Hou et al. §3.1); the stand-in's last bounce comes 29 ms after the third on a rail still
    ringing, a flight near the 0.5 mm impact threshold, so it may be grouped as chatter of the
    third impact (``n_contacts``)."""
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
    n_touch = {(x["section"], sum(i["n_contacts"] for i in x["impacts"]))
               for x in json.loads(r.stdout)["recordings"]}
    assert n_touch == {("nomat", 4), ("mat", 2)}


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
    assert r.exit_code == 2 and "filterbank" in r.output  # a usage error: choices are listed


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




def _ingest_csv_drops(tmp_path: Path, section: str, rail_names: list[str], *,
                      scale: float = 1.0) -> None:
    """One ingested CSV per drop (a synthetic drop in m/s², times ``scale``); ``rail_names[i]``
    is the column name of drop i's rail accelerometer — ``rial_acc`` (a typo) ingests as
    position ``other``."""
    import pandas as pd

    store = tmp_path / "store"
    for d, rail in enumerate(rail_names, start=1):
        rec = synthetic_drop(section=section, drop=d, seed=d, duration_s=1.2)
        cols = {"time": np.arange(rec.n_samples) / rec.fs_hz,
                f"{rail} [m/s^2]": scale * rec.signal("rail"),
                "sleeper_acc [m/s^2]": scale * rec.signal("sleeper")}
        path = tmp_path / f"{section}_drop{d}.csv"
        pd.DataFrame(cols).to_csv(path, index=False)
        r = runner.invoke(app, ["ingest", str(path), "--store", str(store), "--section", section,
                                "--drop", str(d)])
        assert r.exit_code == 0, r.output


@pytest.fixture(scope="module")
def typo_store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """nomat: 5 drops, only 2 with a rail channel (the other 3 named ``rial_acc``: ``other``);
    mat: 5 drops with a rail channel; every drop has a sleeper channel."""
    tmp = tmp_path_factory.mktemp("typo")
    _ingest_csv_drops(tmp, "nomat", ["rail_acc", "rail_acc", "rial_acc", "rial_acc",
                                     "rial_acc"])
    _ingest_csv_drops(tmp, "mat", ["rail_acc"] * 5, scale=0.5)
    return tmp / "store"


def test_il_counts_drops_per_position_and_has_no_other_column(typo_store: Path,
                                                              tmp_path: Path) -> None:
    """Per position the drops that have its channel: rail 2 / 5, sleeper 5 / 5 — in the JSON, the
    CSV and the printed title; ``other`` (the typo's channels) never gets an IL column."""
    args = ["il", "--store", str(typo_store), "--reference", "nomat", "--treated", "mat"]
    r = runner.invoke(app, [*args, "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert set(d["positions"]) == {"rail", "sleeper"}
    assert d["positions"]["rail"]["n_drops"] == {"nomat": 2, "mat": 5}
    assert d["positions"]["sleeper"]["n_drops"] == {"nomat": 5, "mat": 5}
    assert d["n_drops"] == {"nomat": 5, "mat": 5}  # recordings analysed per section
    # mat is nomat's drops scaled by 0.5: the sleeper (in all 5 drops of both) has IL 20·lg 2
    # (to the 6 significant digits of the CSV print)
    np.testing.assert_allclose(d["positions"]["sleeper"]["il_db"], 20 * np.log10(2.0),
                               atol=1e-4)
    assert any("rail" in w and "2 of 5" in w and "nomat" in w for w in d["warnings"])
    r = runner.invoke(app, args, terminal_width=200)
    assert r.exit_code == 0, r.output
    assert "5 / 5 drops" not in r.stdout
    assert "rail 2 / 5" in r.stdout and "sleeper 5 / 5" in r.stdout
    assert "other" not in r.stdout
    assert "rail" in r.stderr and "2 of 5" in r.stderr and "rial_acc" in r.stderr
    out = tmp_path / "il.csv"
    r = runner.invoke(app, [*args, "--csv", str(out)])
    rows = list(csv.DictReader(out.open(encoding="utf-8")))
    assert {row["position"] for row in rows} == {"rail", "sleeper"}
    assert {(row["position"], row["n_reference_drops"], row["n_treated_drops"])
            for row in rows} == {("rail", "2", "5"), ("sleeper", "5", "5")}


def test_il_warns_when_a_position_has_a_single_drop(tmp_path: Path) -> None:
    """One rail drop in the reference section: no interval (NaN → null), and a warning says so
    instead of averaging silently."""
    _ingest_csv_drops(tmp_path, "nomat", ["rail_acc", "rial_acc", "rial_acc"])
    _ingest_csv_drops(tmp_path, "mat", ["rail_acc"] * 3, scale=0.5)
    args = ["il", "--store", str(tmp_path / "store"), "--reference", "nomat", "--treated", "mat"]
    d = json.loads(runner.invoke(app, [*args, "--json"]).stdout)
    rail = d["positions"]["rail"]
    assert rail["n_drops"] == {"nomat": 1, "mat": 3}
    assert all(v is None for v in rail["low_db"])
    assert all(v is not None for v in d["positions"]["sleeper"]["low_db"])
    r = runner.invoke(app, args, terminal_width=200)
    assert r.exit_code == 0, r.output
    assert "nomat/rail: in 1 of 3 drops only; no interval" in r.stderr
    assert "sleeper" not in r.stderr


def test_analyze_counts_drops_per_position(typo_store: Path) -> None:
    """`analyze` says how many drops each position's mean is of (rail 2 of the 5 nomat drops)
    and never makes a level column of ``other``."""
    r = runner.invoke(app, ["analyze", "--store", str(typo_store), "--section", "nomat",
                            "--json"])
    assert r.exit_code == 0, r.output
    pos = json.loads(r.stdout)["sections"]["nomat"]["positions"]
    assert set(pos) == {"rail", "sleeper"}
    assert (pos["rail"]["n_drops"], pos["sleeper"]["n_drops"]) == (2, 5)
    r = runner.invoke(app, ["analyze", "--store", str(typo_store), "--section", "nomat"],
                      terminal_width=200)
    assert "drops: rail 2, sleeper 5" in r.stdout
    assert "other" not in r.stdout.split("Table 2")[-1]
    assert "2 of 5" in r.stderr and "rial_acc" in r.stderr


def test_analyze_prints_each_level_re_its_own_reference(tmp_path: Path) -> None:
    """A simulated drop (rail, sleeper, ballast accelerations; wheel and base forces; the wheel's
    displacement): `analyze` prints one level table per reference (ISO 1683: 1e-6 m/s², 1e-12 m,
    1e-6 N), each position under its own, and the JSON names each position's reference."""
    store = str(tmp_path / "st")
    r = runner.invoke(app, ["simulate", "--store", store, "--set", "rail.element_length_m=0.3",
                            "--duration", "0.18"])
    assert r.exit_code == 0, r.output
    args = ["analyze", "--store", store, "--length", "0.06"]
    r = runner.invoke(app, ["--plain", *args])
    assert r.exit_code == 0, r.output
    heads = {line.split("dB re ")[1].split(" (")[0]: next_line.split("\t")[1:]
             for line, next_line in zip(r.stdout.splitlines(), r.stdout.splitlines()[1:],
                                        strict=False) if "energy level L_E, dB re" in line}
    assert heads == {"1e-6 m/s²": ["rail [dB]", "sleeper [dB]", "ballast [dB]"],
                     "1e-12 m": ["wheel_displacement [dB]"],
                     "1e-6 N": ["wheel_force [dB]", "base_force [dB]"]}
    pos = json.loads(runner.invoke(app, [*args, "--json"]).stdout)["sections"]["sim-nomat"][
        "positions"]
    assert {p: v["level_reference"]["text"] for p, v in pos.items()} == {
        "rail": "1e-6 m/s²", "sleeper": "1e-6 m/s²", "ballast": "1e-6 m/s²",
        "wheel_displacement": "1e-12 m", "wheel_force": "1e-6 N", "base_force": "1e-6 N"}
