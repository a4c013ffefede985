"""`dropkit montecarlo` / `dropkit sweep` bad input: one clear line, non-zero exit, before any
cluster starts (none of these tests starts one)."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from dropkit.cli import app


@pytest.mark.parametrize("args, msg", [
    (["montecarlo", "--n", "4", "--cov", "pad.stiffness_n_m=-0.1"], "must be >= 0"),
    (["montecarlo", "--n", "4", "--cov", "pad.stifness_n_m=0.1"], "unknown parameter"),
    (["montecarlo", "--n", "4", "--set", "pad.stifness_n_m=1e8"], "unknown parameter"),
    (["montecarlo", "--n", "0"], "at least one sample"),
    (["montecarlo", "--n", "4", "--workers", "0"], "at least one worker"),
    (["sweep", "--param", "mat.bedding_modulus_n_m3=1e8:1e7:4"], "inverted"),
    (["sweep", "--param", "mat.bedding_modulus_n_m3=1e7:1e8:0"], "empty range"),
    (["sweep", "--param", "mat.bedding_modulus=1e7:1e8:3"], "unknown parameter"),
    (["sweep", "--param", "mat.bedding_modulus_n_m3=1e7:1e8:3", "--metric", "il_max:40"],
     "--metric"),
    (["sweep", "--param", "mat.bedding_modulus_n_m3=1e7:1e8:3", "--target", "il_min:63:63=10"],
     "--target"),
])
def test_bad_input_is_one_line_and_a_nonzero_exit(args, msg, tmp_path):
    r = CliRunner().invoke(app, [*args, "--store", str(tmp_path / "s")])
    assert r.exit_code != 0
    assert msg in r.output
    assert r.output.strip().count("\n") == 0, r.output
    assert "Traceback" not in r.output


def test_a_scheduler_that_does_not_answer_is_a_study_error():
    """Nothing listens on port 1: the connection fails within the timeout (0.5 s here, 10 s in
    the CLI) with a StudyError naming the address."""
    from dropkit.studies.engine import dask_client
    from dropkit.studies.spec import StudyError

    with pytest.raises(StudyError, match="tcp://127.0.0.1:1 did not answer within 0.5 s"):
        with dask_client(scheduler="tcp://127.0.0.1:1", connect_timeout_s=0.5):
            pass
