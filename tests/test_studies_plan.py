"""A study is planned before it starts: refused at once, with the numbers, when it cannot fit
in memory or would run longer than --max-hours; tasks are submitted a few at a time."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.studies._plan import MEMORY_FACTOR, StudyPlan
from dropkit.studies.spec import StudyError

SHORT = ["--duration", "0.3", "--length", "0.2"]


@pytest.fixture
def no_cluster(monkeypatch):
    """Starting a cluster fails the test: a refused study must not start one."""
    import dropkit.studies._run as run

    def refuse(**_kw):
        raise AssertionError("a cluster was started")

    monkeypatch.setattr(run, "dask_client", refuse)


def _refused(args, tmp_path, *match):
    r = CliRunner().invoke(app, [*args, *SHORT, "--workers", "1", "--store",
                                 str(tmp_path / "s")])
    assert r.exit_code != 0, r.output
    for m in match:
        assert m in r.output, r.output
    assert r.output.strip().count("\n") == 0, r.output
    assert "Traceback" not in r.output
    assert not list((tmp_path / "s").glob("studies/*.parts/*"))  # nothing half-written
    return r.output


def test_ten_million_samples_are_refused_at_once_with_the_memory_numbers(no_cluster, tmp_path):
    out = _refused(["montecarlo", "--n", "10000000", "--cov", "pad.stiffness_n_m=0.1"],
                   tmp_path, "GB of memory", "kB per sample", "samples fit")
    assert "--n 10000000" in out


def test_a_study_beyond_the_time_limit_is_refused_unless_raised(no_cluster, tmp_path):
    _refused(["montecarlo", "--n", "500", "--max-hours", "0.001"], tmp_path,
             "beyond the limit of 0.001 h", "--max-hours", "on 1 workers")
    _refused(["sweep", "--param", "pad.stiffness_n_m=5e7:8e7:500", "--max-hours", "0.001"],
             tmp_path, "beyond the limit of 0.001 h")
    _refused(["montecarlo", "--n", "5", "--max-hours", "0"], tmp_path, "must be > 0")


def test_the_plan_arithmetic():
    p = StudyPlan(n=1000, todo=800, bytes_per_sample=2000.0, sample_s=0.9,
                  available_bytes=10**9)
    assert p.memory_bytes == 1000 * 2000.0 * MEMORY_FACTOR
    assert p.hours(4) == pytest.approx(800 * 0.9 / 4 / 3600)
    p.check_memory()
    p.check_time(4, 0.06)
    with pytest.raises(StudyError, match=r"about 0\.1 h .* on 2 workers.*limit of 0\.06 h"):
        p.check_time(2, 0.06)
    small = StudyPlan(n=1000, todo=1000, bytes_per_sample=2000.0, sample_s=0.9,
                      available_bytes=3_000_000)
    need_gb = 1000 * 2000.0 * MEMORY_FACTOR / 1e9
    n_max = int(3_000_000 / (2000.0 * MEMORY_FACTOR))
    with pytest.raises(StudyError, match=rf"about {need_gb:.3g} GB of memory.*0\.003 GB is "
                                         rf"available: at most about {n_max} samples"):
        small.check_memory()


def test_the_planned_bytes_per_sample_are_the_stored_ones(tmp_path):
    """The pilot's Arrow bytes per sample against the finished study's table."""
    from dropkit.sim import load_params
    from dropkit.studies._plan import row_bytes
    from dropkit.studies._tasks import montecarlo_chunk
    from dropkit.studies.spec import MonteCarloSpec, SimSettings, parse_cov

    spec = MonteCarloSpec(n=3, covs=(parse_cov("pad.stiffness_n_m=0.2"),),
                          sim=SimSettings(duration_s=0.3, window_length_s=0.2))
    params = load_params(None)
    rows, _ = montecarlo_chunk([0, 1, 2], spec=spec, params=params)
    one, _ = montecarlo_chunk([0], spec=spec, params=params)
    import pyarrow as pa

    assert row_bytes(one) == pytest.approx(pa.Table.from_pylist(rows).nbytes / 3, rel=0.05)


def _rows(samples):
    return [{"sample": i, "x_db": [float(i), 2.0 * i], "bounce_mm": 0.1 * i} for i in samples]


def test_finalize_streams_the_parts_in_sample_order_whatever_the_chunks(monkeypatch, tmp_path):
    """Parts whose ranges interleave (a resumed run's chunk spans an earlier part) are merged in
    sample order, in fixed row groups: the same file bytes for two chunkings; a missing sample
    is refused and nothing is published."""
    import pyarrow.parquet as pq

    import dropkit.store._studies as st

    monkeypatch.setattr(st, "ROW_GROUP_ROWS", 3)
    files = []
    for name, chunks in (("a", [[0, 1, 2], [3, 4, 7, 8], [5, 6], [9]]),
                         ("b", [[9], [8, 7], [0], [1, 2, 3, 4, 5, 6]])):
        ss = st.StudyStore(tmp_path / name)
        for c in chunks:
            ss.write_part("s1", _rows(c))
        info = ss.finalize("s1", kind="montecarlo", spec={}, params_hash="h", seed=0, n=10,
                           meta={}, runtime_s=0.0, workers=1)
        path = tmp_path / name / info.parquet_path
        f = pq.ParquetFile(path)
        assert f.metadata.num_row_groups == 4
        assert f.read().column("sample").to_pylist() == list(range(10))
        files.append(path.read_bytes())
        ss.close()
    assert files[0] == files[1]
    ss = st.StudyStore(tmp_path / "c")
    ss.write_part("s2", _rows([0, 1, 2, 4]))
    with pytest.raises(Exception, match=r"1 of 5 samples missing \(\[3\]"):
        ss.finalize("s2", kind="montecarlo", spec={}, params_hash="h", seed=0, n=5, meta={},
                    runtime_s=0.0, workers=1)
    assert not list((tmp_path / "c" / "studies").glob("*.parquet"))
    ss.close()
