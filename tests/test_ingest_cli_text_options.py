"""``dropkit ingest`` exposes the CSV reader's overrides ("detected automatically,
overridable by flags"), and simulated recordings are never flagged as clipped."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from dropkit import Channel, Recording
from dropkit.cli import app
from dropkit.store import Store

RUN = CliRunner()


def test_delimiter_decimal_and_no_time_column(tmp_path: Path) -> None:
    """Three rows of ``a;b`` with decimal commas and no time column, fs from --fs: the values
    read back exactly as written (1,5 → 1.5 m/s²)."""
    src = tmp_path / "dc.csv"
    src.write_text("ch1;ch2\n1,5;2,5\n3,0;4,0\n5,0;6,0\n", encoding="utf-8")
    store = tmp_path / "s"
    r = RUN.invoke(app, ["ingest", str(src), "--store", str(store), "--section", "a", "--drop",
                         "1", "--fs", "1000", "--delimiter", ";", "--decimal", ",",
                         "--no-time-column", "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)[0]
    assert out["status"] == "ingested" and out["fs_hz"] == 1000.0 and out["n_samples"] == 3
    rec = Store(store).load(out["id"])
    np.testing.assert_array_equal(rec.data, [[1.5, 3.0, 5.0], [2.5, 4.0, 6.0]])


def test_encoding_option_reaches_the_reader(tmp_path: Path) -> None:
    """A GB18030 file read with the wrong forced encoding fails; with the right one, its Chinese
    channel names map to positions (钢轨 → rail, 轨枕 → sleeper)."""
    src = tmp_path / "cn.csv"
    src.write_text("时间,钢轨,轨枕\n0,1,2\n0.0001,3,4\n0.0002,5,6\n", encoding="gb18030")
    store = tmp_path / "s"
    args = ["ingest", str(src), "--store", str(store), "--section", "a", "--drop", "1", "--json"]
    bad = RUN.invoke(app, [*args, "--encoding", "utf-16"])
    assert bad.exit_code == 1 and json.loads(bad.stdout)[0]["status"] == "failed"
    good = RUN.invoke(app, [*args, "--encoding", "gb18030"])
    assert good.exit_code == 0, good.output
    chans = json.loads(good.stdout)[0]["channels"]
    assert [(c["name"], c["position"]) for c in chans] == [("钢轨", "rail"), ("轨枕", "sleeper")]


def test_manifest_ingest_refuses_file_level_text_options(tmp_path: Path) -> None:
    r = RUN.invoke(app, ["ingest", "--manifest", str(tmp_path / "m.toml"), "--store",
                         str(tmp_path / "s"), "--encoding", "gbk"])
    assert r.exit_code == 1 and "apply to FILE" in r.output


def test_simulated_recordings_are_not_flagged_clipped(tmp_path: Path) -> None:
    """A wheel held at the drop height before release is flat at the record's maximum — the
    flat-top rule would call that overload, but a model has no sensor to overload."""
    n = 2000
    held = np.r_[np.full(500, 0.025), np.linspace(0.025, 0.0, n - 500)]
    rec = Recording(data=held[None, :], fs_hz=10_000.0,
                    channels=(Channel("wheel_displacement", "wheel", quantity="displacement",
                                      unit_in="m"),), flags=("simulated",))
    res = Store(tmp_path / "s").add(rec, section="sim-x", drop=1, source_name="t",
                                    source_bytes=b"held wheel")
    assert res.status == "ingested"
    assert not res.channels[0].clipped and "clipped" not in res.to_dict()["flags"]
    measured = rec.replace(flags=())
    res2 = Store(tmp_path / "s").add(measured, section="x", drop=1, source_name="t",
                                     source_bytes=b"measured flat top")
    assert res2.channels[0].clipped  # the same samples from a sensor are flagged


def test_file_hints_are_checked_and_unset_values_left_out() -> None:
    """The reader hints of ``ingest FILE…`` from the library: empty when nothing is given, a
    'tab' delimiter is a tab, comma-separated channel names are split, bad values refused."""
    import pytest

    from dropkit.errors import DropkitError
    from dropkit.ingest import file_hints

    assert file_hints() == {}
    assert file_hints(delimiter="tab", channels=["a, b", "c"], time_column=False, fs_hz=1e3,
                      channel_map={"CH1": "rail"}) == {
        "delimiter": "\t", "channels": ["a", "b", "c"], "time_column": False, "fs_hz": 1e3,
        "channel_map": {"CH1": "rail"}}
    for kwargs, match in (({"channel_map": {"CH1": "head"}}, "position 'head' is not one of"),
                          ({"fs_hz": 0.0}, "must be positive"),
                          ({"channels": [" , "]}, "at least one channel")):
        with pytest.raises(DropkitError, match=match):
            file_hints(**kwargs)


def test_common_hints_are_checked_on_the_command_line_as_in_a_manifest(tmp_path: Path) -> None:
    """``--fs 0`` and ``--units furlong`` are refused before any file is read, each in one
    line naming the flag — the checks the manifest's ``fs_hz`` and ``units`` keys get."""
    src = tmp_path / "a.csv"
    src.write_text("time,rail\n0,1\n0.0001,2\n0.0002,3\n", encoding="utf-8")
    for args, message in ((["--units", "furlong"], "--units: unknown unit 'furlong'"),
                          (["--fs", "0"], "--fs: must be positive (Hz), got 0.0")):
        r = RUN.invoke(app, ["ingest", str(src), "--store", str(tmp_path / "s"), *args])
        assert r.exit_code == 1 and message in r.stderr, r.output
        assert r.stderr.strip().count("\n") == 0
    assert not (tmp_path / "s").exists()
