"""The calibration set (params.toml, params.treated.toml, params.calibration.json) is one unit:
a kill between the writer's renames, or a file replaced or edited, is refused by every reader
in one line; no temporary file is left behind."""

from __future__ import annotations

import os

import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.sim import load_params
from dropkit.store._paramfiles import check_calibration_set
from dropkit.studies._calibrate import write_calibrated_params
from dropkit.studies._calresult import CalibrationResult
from dropkit.studies._fit import CalibrationError


def _result(pad_n_m: float) -> CalibrationResult:
    """A calibration result without fitted stages: the fixed pad stiffness marks the fit."""
    return CalibrationResult(stages=(), fixed={"pad.stiffness_n_m": pad_n_m},
                             rms_db={"before": {}, "after": {}}, runtime_s=0.0)


def _write(out, pad_n_m):
    return write_calibrated_params(_result(pad_n_m), out, params_path=None,
                                   header={"campaign": f"fit {pad_n_m:g}"})


def _readers(out, tmp_path):
    """Every reader of the set: the report's two, montecarlo and sweep (refused before any
    cluster starts)."""
    from dropkit.report._calibration import calibration_section
    from dropkit.report.pipeline import simulate_prediction

    yield lambda: calibration_section(out)
    yield lambda: simulate_prediction(window=None, bands=None, on_step=print, params_path=out)
    for args in (["montecarlo", "--n", "2"],
                 ["sweep", "--param", "pad.stiffness_n_m=5e7:8e7:2"]):
        yield lambda a=args: CliRunner().invoke(
            app, [*a, "--params", str(out), "--store", str(tmp_path / "s")],
            catch_exceptions=False)


def _kill_at_replace(monkeypatch, n_ok):
    """os.replace works ``n_ok`` times, then the process 'dies' (an exception the writer cannot
    tell from a kill: it is raised in the middle of its renames)."""
    real = os.replace
    calls = []

    def replace(src, dst):
        calls.append(dst)
        if len(calls) > n_ok:
            raise KeyboardInterrupt
        real(src, dst)

    monkeypatch.setattr(os, "replace", replace)
    return calls


@pytest.mark.parametrize("n_ok", [1, 2])
def test_a_kill_between_renames_leaves_a_set_every_reader_refuses(monkeypatch, tmp_path, n_ok):
    out = tmp_path / "p.toml"
    _write(out, 6.0e7)
    check_calibration_set(out)  # a whole set passes
    _kill_at_replace(monkeypatch, n_ok)
    with pytest.raises(KeyboardInterrupt):
        _write(out, 9.0e7)
    monkeypatch.undo()
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "p.calibration.json", "p.toml", "p.treated.toml"]  # no .tmp left
    assert load_params(out).pad.stiffness_n_m == pytest.approx(9.0e7)  # the new fit ...
    assert load_params(tmp_path / "p.treated.toml").pad.stiffness_n_m == pytest.approx(
        6.0e7 if n_ok == 1 else 9.0e7)  # ... beside old files
    for read in _readers(out, tmp_path):
        try:
            r = read()
        except CalibrationError as exc:
            msg = str(exc)
        else:  # the CLI: one line, non-zero exit
            assert hasattr(r, "exit_code"), f"a reader accepted the mixed set: {r!r:.100}"
            assert r.exit_code != 0 and "Traceback" not in r.output, r.output
            msg = r.output.strip()
        assert "not one calibration set" in msg and "p.treated.toml" in msg, msg
        assert "\n" not in msg


def test_a_new_file_without_its_sidecars_and_an_edited_file_are_refused(tmp_path):
    """A kill after the first rename in an empty folder leaves p.toml alone; an edited
    p.treated.toml no longer matches the set id."""
    out = tmp_path / "p.toml"
    _write(out, 6.0e7)
    treated = tmp_path / "p.treated.toml"
    text = treated.read_text(encoding="utf-8")
    treated.write_text(text.replace("[pad]", "[pad]\n# edited"), encoding="utf-8")
    with pytest.raises(CalibrationError, match="contents do not give the set id"):
        check_calibration_set(out)
    treated.unlink()
    with pytest.raises(CalibrationError, match="p.treated.toml is missing"):
        check_calibration_set(out)


def test_a_set_renamed_as_a_whole_and_a_plain_file_pass(tmp_path):
    out = tmp_path / "p.toml"
    _write(out, 6.0e7)
    for a, b in (("p.toml", "q.toml"), ("p.treated.toml", "q.treated.toml"),
                 ("p.calibration.json", "q.calibration.json")):
        (tmp_path / a).rename(tmp_path / b)
    check_calibration_set(tmp_path / "q.toml")
    plain = tmp_path / "plain.toml"
    plain.write_text((tmp_path / "q.toml").read_text(encoding="utf-8").replace(
        "# calibration set:", "# was:"), encoding="utf-8")
    check_calibration_set(plain)


def test_a_failed_write_removes_its_temporary_files(monkeypatch, tmp_path):
    """Every exit path: an error while the temporary files are written leaves nothing."""
    from dropkit.sim import params as sim_params

    out = tmp_path / "p.toml"
    real = sim_params.load_params
    n = []

    def failing(*a, **k):
        n.append(1)
        if len(n) > 3:
            raise OSError("disk full")
        return real(*a, **k)

    monkeypatch.setattr("dropkit.sim.load_params", failing)
    with pytest.raises(OSError, match="disk full"):
        _write(out, 6.0e7)
    assert list(tmp_path.iterdir()) == []


def _posterior(values):
    """A posterior of one key (pad stiffness) with the given draws."""
    import numpy as np

    from dropkit.studies._posterior import Posterior

    draws = np.log(np.asarray(values, dtype=float))[:, None]
    summary = {"pad.stiffness_n_m": {"value": float(np.exp(np.median(draws))),
                                     "verdict": "well determined"}}
    return Posterior(("pad.stiffness_n_m",), draws, -0.5 * draws[:, 0] ** 2, summary,
                     np.ones((1, 1)), 1.0, (), (), {})


def test_the_posterior_file_is_written_with_the_set_and_one_of_another_set_refused(tmp_path):
    import dataclasses
    import shutil

    import pyarrow.parquet as pq

    from dropkit.store._paramfiles import posterior_metadata, posterior_path_of

    res = dataclasses.replace(_result(7e7), posterior=_posterior([6e7, 7e7, 8e7]))
    a, b = tmp_path / "a" / "p.toml", tmp_path / "b" / "p.toml"
    paths = write_calibrated_params(res, a, params_path=None, header={"campaign": "camp-a"})
    assert paths[2] == posterior_path_of(a) == tmp_path / "a" / "p.posterior.parquet"
    table = pq.read_table(paths[2])
    assert table.column_names == ["pad.stiffness_n_m", "log_posterior"]
    assert table.schema.field("pad.stiffness_n_m").type == "double"
    assert table.column("pad.stiffness_n_m").to_pylist() == pytest.approx([6e7, 7e7, 8e7])
    meta = posterior_metadata(paths[2])
    set_id = a.read_text().split("# calibration set: ")[1].split("\n")[0]
    assert meta == {"dropkit.calibration_set": set_id, "dropkit.campaign": "camp-a"}
    check_calibration_set(a)  # whole
    # the posterior of another calibration (another campaign) copied in is refused
    res_b = dataclasses.replace(_result(7.5e7), posterior=_posterior([7e7, 7.5e7]))
    write_calibrated_params(res_b, b, params_path=None, header={"campaign": "camp-b"})
    shutil.copy(posterior_path_of(b), posterior_path_of(a))
    with pytest.raises(CalibrationError, match=r"p.posterior.parquet is of set .*, not ") as e:
        check_calibration_set(a)
    assert "\n" not in str(e.value)
    # and a missing one, when the summary names it
    posterior_path_of(a).unlink()
    with pytest.raises(CalibrationError, match="p.posterior.parquet is missing"):
        check_calibration_set(a)
