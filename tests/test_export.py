"""`dropkit export`: MATLAB .mat (read back with scipy.io.loadmat), UFF 58 (read back with
pyuff, the library that wrote it, and checked against the dataset 58 field meanings) and
decimal-comma CSV (read back by dropkit's CSV reader)."""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from dropkit import export as ex
from dropkit.cli import app
from dropkit.errors import DropkitError
from dropkit.recording import Channel, Recording
from dropkit.store import Store

RUN = CliRunner()


@pytest.fixture(scope="module")
def stored(tmp_path_factory):  # noqa: ANN001, ANN201
    """One recording through the store: rail and sleeper acceleration, wheel force."""
    rng = np.random.default_rng(7)
    data = rng.normal(scale=(300.0, 30.0, 5e4), size=(500, 3)).T.copy()
    rec = Recording(data=data, fs_hz=2048.0, t0=datetime(2026, 3, 1, 9, 0, tzinfo=UTC),
                    channels=(Channel("CH 1", "rail"), Channel("CH2", "sleeper"),
                              Channel("F", "wheel", quantity="force", unit_in="kN")))
    root = tmp_path_factory.mktemp("exp") / "store"
    st = Store(root)
    res = st.add(rec, section="nomat", drop=4, source_name="x", source_bytes=b"x")
    return root, st.load(res.id), res.id


def test_mat_round_trip(stored, tmp_path: Path) -> None:  # noqa: ANN001
    from scipy.io import loadmat

    _, rec, rid = stored
    m = loadmat(ex.to_mat(rec, tmp_path / "r.mat"))
    np.testing.assert_array_equal(m["rail"][:, 0], rec.signal("rail"))
    np.testing.assert_array_equal(m["wheel_force"][:, 0], rec.signal("F", quantity=None))
    np.testing.assert_array_equal(m["data"], rec.data.T)
    np.testing.assert_array_equal(m["time_s"][:, 0], np.arange(500) / 2048.0)
    assert float(m["fs_hz"][0, 0]) == 2048.0 and float(m["drop"][0, 0]) == 4.0
    assert str(m["recording_id"][0]) == rid and str(m["section"][0]) == "nomat"
    assert str(m["t0"][0]) == "2026-03-01T09:00:00+00:00"
    assert [str(u[0]) for u in m["units"].ravel()] == ["m/s^2", "m/s^2", "N"]
    assert [str(c[0]) for c in m["channels"].ravel()] == ["CH 1", "CH2", "F"]


def test_uff58_round_trip(stored, tmp_path: Path) -> None:  # noqa: ANN001
    """Dataset 58, one record per channel: time response (function type 1), even abscissa
    step 1/fs from 0, ordinate data type 12 (acceleration) / 13 (force); ASCII double precision
    data keep 13 significant digits (rel. 1e-11 allowed); the abscissa increment is written in
    record 7's E13.5 field, 6 significant digits (rel. 1e-5)."""
    import pyuff

    _, rec, _ = stored
    sets = pyuff.UFF(str(ex.to_uff58(rec, tmp_path / "r.uff"))).read_sets()
    assert [s["type"] for s in sets] == [58, 58, 58]
    for i, (s, ch) in enumerate(zip(sets, rec.channels, strict=True)):
        assert s["func_type"] == 1 and s["rsp_node"] == i + 1 and s["rsp_dir"] == 3
        assert s["id1"].strip() == ch.name
        assert s["abscissa_spec_data_type"] == 17
        assert s["ordinate_spec_data_type"] == (12 if ch.quantity == "acceleration" else 13)
        assert s["abscissa_inc"] == pytest.approx(1 / 2048.0, rel=1e-5)
        np.testing.assert_allclose(s["data"], rec.data[i], rtol=1e-11, atol=0)
        np.testing.assert_allclose(s["x"], np.arange(500) / 2048.0, rtol=1e-5, atol=0)


def test_decimal_comma_csv_round_trip(stored, tmp_path: Path) -> None:  # noqa: ANN001
    from dropkit.io import csv

    _, rec, rid = stored
    path = ex.to_csv_decimal_comma(rec, tmp_path / "r.csv")
    text = path.read_text(encoding="utf-8")
    assert f"Recording;{rid}" in text and "Time;CH 1;CH2;F" in text and "s;m/s^2;m/s^2;N" in text
    first = text.splitlines()[-500].split(";")
    assert "," in first[1] and "." not in first[1]
    back = csv.read(path)
    assert back.fs_hz == pytest.approx(2048.0) and back.names == rec.names
    # 15 significant digits (ex.CSV_SIGNIFICANT): within half a unit in the 15th digit
    np.testing.assert_allclose(back.data, rec.data, rtol=0.5e-14, atol=0)


def test_export_cli_writes_one_file_per_recording(stored, tmp_path: Path) -> None:  # noqa: ANN001
    root, _, rid = stored
    for fmt in ("mat", "uff", "csv"):
        res = RUN.invoke(app, ["export", "--store", str(root), "--to", fmt, "--out",
                               str(tmp_path / fmt)])
        assert res.exit_code == 0, res.output
        (f,) = (tmp_path / fmt).iterdir()
        assert f.name == f"nomat_drop4_{rid}{ex.EXTENSIONS[fmt]}" and f.stat().st_size > 0
    bad = RUN.invoke(app, ["export", "--store", str(root), "--to", "xlsx"])
    assert bad.exit_code == 2 and "mat" in bad.output
    none = RUN.invoke(app, ["export", "--store", str(root), "--section", "nope"])
    assert none.exit_code == 1 and "nothing to export" in none.output


def test_export_store_by_id_prefix_and_section(stored, tmp_path: Path) -> None:  # noqa: ANN001
    """The library call behind `dropkit export`: an id prefix selects, a section filters, and
    the returned table names the file written."""
    root, rec, rid = stored
    st = Store.existing(root)
    table = ex.export_store(st, tmp_path / "a", fmt="mat", ids=[rid[:6]])
    (row,) = table.rows
    assert row[:3] == [rid, "nomat", "4"] and Path(row[3]).is_file()
    with pytest.raises(DropkitError, match="nothing to export"):
        ex.export_store(st, tmp_path / "b", fmt="mat", ids=[rid], section="mat")
    assert not (tmp_path / "b").exists()


def test_decimal_comma_csv_writes_stated_significant_digits(tmp_path: Path) -> None:
    """A value read in g and stored in m/s² (−0.046574 g · 9.80665 = −0.45673491709999997, the
    float64 product's shortest repr has 17 digits) is written with :data:`ex.CSV_SIGNIFICANT`
    = 15 significant digits: ``-0,4567349171``. Every written sample has ≤ 15 significant digits
    and reads back within 0.5·10⁻¹⁴ relative (half a unit in the 15th digit), over magnitudes
    from 1e-12 to 1e40 (the path through Python formatting included)."""
    from dropkit.io import csv

    rng = np.random.default_rng(3)
    mags = 10.0 ** rng.uniform(-12, 40, 400)
    values = np.concatenate([[-0.046574 * 9.80665, 0.0, 1.0], rng.normal(size=400) * mags])
    rec = Recording(data=values[None, :], fs_hz=1000.0, channels=(Channel("a", "rail"),))
    path = ex.to_csv_decimal_comma(rec, tmp_path / "r.csv")
    rows = path.read_text(encoding="utf-8").splitlines()[-len(values):]
    cells = [r.split(";")[1] for r in rows]
    assert cells[0] == "-0,4567349171"
    digits = [len(c.lstrip("-").split("e")[0].replace(",", "").lstrip("0")) for c in cells]
    assert max(digits) <= ex.CSV_SIGNIFICANT
    back = csv.read(path).data[0]
    np.testing.assert_allclose(back, values, rtol=0.5e-14, atol=0)


@pytest.mark.parametrize("section", ["../../escape/pwned", "/abs/pwned", "..\\\\x"])
def test_export_never_writes_outside_its_folder(tmp_path: Path, section: str) -> None:
    """A section name that looks like a path (stored through the API, which encodes it in the
    store) is a plain, percent-encoded file name in ``--out`` in every format."""
    from dropkit.store._sanitize import path_component

    st = Store(tmp_path / "store")
    rec = Recording(data=np.zeros((1, 64)), fs_hz=1000.0, channels=(Channel("a", "rail"),))
    rid = st.add(rec, section=section, drop=1, source_name="x", source_bytes=b"y").id
    out = tmp_path / "exp" / "sub"
    before = set(tmp_path.iterdir())
    for fmt in ("mat", "uff", "csv"):
        res = RUN.invoke(app, ["export", "--store", str(tmp_path / "store"), "--to", fmt,
                               "--out", str(out)])
        assert res.exit_code == 0, res.output
    assert set(tmp_path.iterdir()) == before | {tmp_path / "exp"}
    assert list((tmp_path / "exp").iterdir()) == [out]
    assert sorted(p.name for p in out.iterdir()) == sorted(
        f"{path_component(section)}_drop1_{rid}{ext}" for ext in ex.EXTENSIONS.values())
    assert not Path("/abs").exists()
