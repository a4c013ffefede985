"""The store on S3, against a real server (SeaweedFS on 127.0.0.1, ``s3_server`` in conftest).

Truths: the folder store run on the same files in the same test (the IL JSON byte for byte);
pandas reading the stored Parquet object by its ``s3://`` URL without dropkit; the failpoints
of ``store.py`` (a real ``dropkit ingest`` subprocess SIGKILLed at a named step, then
``dropkit verify`` / ``--repair`` and a re-ingest); a server killed mid-use.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from distributed.diagnostics.plugin import SchedulerPlugin
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.store import Store
from dropkit.store._store import FAILPOINT_ENV
from servers import SECRET_KEY, SeaweedServer
from test_store_util import child_env

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "sample_data"
runner = CliRunner()


def _cli(*args: str) -> tuple[int, str, str]:
    res = runner.invoke(app, list(args))
    return res.exit_code, res.stdout, res.stderr


def _dropkit(*args: str, env: dict[str, str] | None = None, timeout: float = 60
             ) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "dropkit", *args], capture_output=True,
                          text=True, env=child_env(env), timeout=timeout)


@pytest.fixture(scope="module")
def sample_stores(s3_server, tmp_path_factory) -> tuple[list[str], list[str]]:
    """The sample campaign ingested into a folder store and into an S3 store (local catalog):
    the ``--store``/``--catalog`` arguments of each."""
    from conftest import s3_url

    tmp_path = tmp_path_factory.mktemp("sample")
    folder = ["--store", str(tmp_path / "folder")]
    s3 = ["--store", s3_url(s3_server, "sample"), "--catalog", str(tmp_path / "s3.sqlite")]
    for args in (folder, s3):
        code, out, err = _cli("ingest", "--manifest", str(SAMPLE / "campaign.toml"), *args,
                              "--json")
        assert code == 0, err
        assert {r["status"] for r in json.loads(out)} == {"ingested"}
    return folder, s3


@pytest.fixture(scope="module")
def il_json(sample_stores) -> dict[str, str]:
    """``dropkit il --json`` of the sample campaign in each store (in this process)."""
    out = {}
    for kind, args in zip(("folder", "s3"), sample_stores, strict=True):
        code, text, err = _cli("il", *args, "--json")
        assert code == 0, err
        out[kind] = text
    return out


def test_sample_campaign_on_s3_gives_the_folder_store_il_byte_for_byte(il_json):
    assert il_json["s3"] == il_json["folder"]
    assert json.loads(il_json["s3"])["n_drops"] == {"nomat": 5, "mat": 5}


def test_pandas_reads_a_stored_recording_from_its_s3_url(sample_stores, tmp_path):
    """Parquet written where pandas (and pyarrow, through s3fs) read it in place: the samples
    equal what dropkit loads, the section comes from the hive key of the object's path."""
    import pandas as pd

    _, s3 = sample_stores
    st = Store(s3[1], catalog=s3[3])
    info = st.recordings(section="mat")[0]
    url = st.objects.url_of(info.parquet_path)
    assert url.startswith("s3://") and "/data/campaign=synthetic-2026-03/section=mat/" in url
    df = pd.read_parquet(url)  # endpoint and credentials: the AWS environment
    rec = st.load(info.id)
    np.testing.assert_array_equal(df["rail"].to_numpy(), rec.data[0])
    assert df.attrs["fs_hz"] == rec.fs_hz
    prefix = url.split("/data/")[0]
    whole = pd.read_parquet(f"{prefix}/data/", columns=["recording_id", "campaign", "section"])
    assert set(whole["section"].astype(str)) == {"nomat", "mat"}
    assert set(whole["campaign"].astype(str)) == {"synthetic-2026-03"}


def test_il_on_a_dask_cluster_reads_from_s3_on_the_workers(sample_stores, il_json):
    """``il --scheduler`` on a LocalCluster of 2 workers (threads of this process behind a TCP
    scheduler, so every task is serialised as for remote workers) equals the in-process run;
    the 10 tasks are :func:`analyze_stored` (store objects + catalog entry, see
    ``test_objects_sent_to_workers_have_no_local_path_and_no_secret``)."""
    from distributed import LocalCluster

    from dropkit.studies._stored import analyze_stored

    _, s3 = sample_stores
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp://",
                      dashboard_address="127.0.0.1:0") as cluster:
        seen: list[str] = []
        cluster.scheduler.add_plugin(_TaskArgs(seen), name="args")
        code, remote, err = _cli("il", *s3, "--json", "--scheduler", cluster.scheduler_address)
        assert code == 0, err
        assert len(seen) == 10 and set(seen) == {analyze_stored.__name__}
        code, analyzed, err = _cli("analyze", *s3, "--section", "mat", "--json", "--scheduler",
                                   cluster.scheduler_address)
        assert code == 0, err
    assert remote == il_json["s3"]
    code, local, _ = _cli("analyze", *s3, "--section", "mat", "--json")
    assert analyzed == local and len(seen) == 15


class _TaskArgs(SchedulerPlugin):
    """A scheduler plugin that records the function names of the tasks it is given."""

    def __init__(self, seen: list[str]) -> None:
        self.seen = seen

    def update_graph(self, scheduler, *, keys, **kwargs) -> None:  # noqa: ANN001, ANN003
        self.seen.extend(str(k).split("-")[0] for k in keys)


def test_objects_sent_to_workers_have_no_local_path_and_no_secret(s3_env):
    import pickle

    from dropkit.store._objects import open_objects, worker_objects

    url = s3_env.replace("s3://", f"s3://AKIDX:{SECRET_KEY}@")
    sent = pickle.dumps(worker_objects(open_objects(url)))
    assert SECRET_KEY.encode() not in sent
    assert worker_objects(open_objects(url)).url == s3_env


@pytest.mark.parametrize("location", ["gs://bucket/x", "http://host/x", "foo://x",
                                      "s3://bucket/x"])
def test_an_unknown_url_scheme_is_refused_never_a_folder(location, tmp_path, monkeypatch):
    """Before: ``--store s3://…`` made a folder ``s3:`` in the current directory (any scheme
    did). Now: one line, exit 1, nothing created (``s3://`` without a catalog: refused too)."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("DROPKIT_CATALOG", raising=False)
    code, _, err = _cli("ingest", str(SAMPLE / "nomat_drop1.csv"), "--store", location,
                        "--section", "nomat")
    assert code == 1
    assert len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


#: failpoint → orphan kinds left per store kind (tmp: a local temp file; raw/data: objects no
#: catalog row names). An upload copies its temp file, which therefore stays until the ingest
#: ends; a folder store renames it into place.
KILLS = {
    "parquet-written": {"folder": {"tmp"}, "s3": {"tmp"}},
    "raw-published": {"folder": {"tmp", "raw"}, "s3": {"tmp", "raw"}},
    "before-commit": {"folder": {"raw", "data"}, "s3": {"tmp", "raw", "data"}},
}


@pytest.mark.parametrize("kind", ["folder", "s3"])
@pytest.mark.parametrize("failpoint", list(KILLS))
def test_kill_9_during_an_ingest_then_verify_repair_and_reingest(failpoint, kind, request,
                                                                 tmp_path):
    """A real ``dropkit ingest`` subprocess SIGKILLed at a step of the publish order: the
    catalog has no row, ``verify`` lists exactly the orphans (exit 0: nothing is damaged),
    ``verify --repair`` removes them, and the same ingest then completes."""
    if kind == "s3":
        args = ["--store", request.getfixturevalue("s3_env"),
                "--catalog", str(tmp_path / "catalog.sqlite")]
    else:
        args = ["--store", str(tmp_path / "store")]
    src = str(SAMPLE / "nomat_drop1.csv")
    proc = _dropkit("ingest", src, *args, "--section", "nomat",
                    env={FAILPOINT_ENV: failpoint})
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    code, out, err = _cli("verify", *args, "--json")
    report = json.loads(out)
    assert code == 0 and report["n_recordings"] == 0, err
    assert {o.split("/")[0] for o in report["orphans"]} == KILLS[failpoint][kind]
    code, out, _ = _cli("verify", *args, "--repair", "--json")
    assert code == 0 and set(json.loads(out)["removed"]) == set(report["orphans"])
    code, out, _ = _cli("verify", *args, "--json")
    assert code == 0 and json.loads(out)["orphans"] == []
    code, out, err = _cli("ingest", src, *args, "--section", "nomat", "--json")
    assert code == 0 and json.loads(out)[0]["status"] == "ingested", err
    code, out, _ = _cli("verify", *args, "--json")
    report = json.loads(out)
    assert code == 0 and report["n_recordings"] == 1 and report["n_files_checked"] == 2


def test_missing_object_is_reported(sample_stores):
    """A row whose Parquet object was deleted behind dropkit's back: ``missing``."""
    _, s3 = sample_stores
    st = Store(s3[1], catalog=s3[3])
    info = st.recordings()[0]
    st.objects.delete([info.parquet_path])
    code, out, _ = _cli("verify", *s3, "--json")
    problems = json.loads(out)["problems"]
    assert code == 1
    assert [(p["kind"], p["path"]) for p in problems] == [("missing", info.parquet_path)]


def test_a_stopped_server_is_one_line_and_nothing_half_written(tmp_path, monkeypatch):
    """The S3 server killed between two ingests: the second one fails within 15 s with one
    line naming the store (credentials given in the URL redacted), the catalog keeps one
    recording and no temp file is left; reading (``analyze``) fails the same way."""
    with SeaweedServer(tmp_path / "weed") as server:
        monkeypatch.setenv("AWS_ENDPOINT_URL", server.endpoint)
        monkeypatch.delenv("AWS_SECRET_ACCESS_KEY", raising=False)
        url = f"s3://{server.env()['AWS_ACCESS_KEY_ID']}:{SECRET_KEY}@dropkit/stopped"
        catalog = tmp_path / "catalog.sqlite"
        args = ["--store", url, "--catalog", str(catalog)]
        code, _, err = _cli("ingest", str(SAMPLE / "nomat_drop1.csv"), *args, "--section",
                            "nomat")
        assert code == 0, err
    for cmd in (["ingest", str(SAMPLE / "nomat_drop2.csv"), "--section", "nomat"],
                ["analyze"]):
        t = time.monotonic()
        code, _, err = _cli(*cmd, *args)
        elapsed = time.monotonic() - t
        lines = err.strip().splitlines()
        assert code == 1 and len(lines) == 1, lines
        assert "s3://dropkit/stopped" in lines[0] and SECRET_KEY not in lines[0], lines
        assert elapsed < 15
    st = Store(url, catalog=catalog, read_only=True)
    assert len(st.recordings()) == 1
    assert list(Path(f"{catalog}.tmp").iterdir()) == []


def test_credentials_never_in_outputs_or_catalog(s3_env, tmp_path, monkeypatch, s3_server):
    """Credentials given in the URL (``s3://key:secret@bucket/prefix``) work, and the secret
    appears in no ``--json`` output, no message and not in the catalog file."""
    key = s3_server.env()["AWS_ACCESS_KEY_ID"]
    monkeypatch.delenv("AWS_ACCESS_KEY_ID")
    monkeypatch.delenv("AWS_SECRET_ACCESS_KEY")
    url = s3_env.replace("s3://", f"s3://{key}:{SECRET_KEY}@")
    catalog = tmp_path / "catalog.sqlite"
    args = ["--store", url, "--catalog", str(catalog)]
    texts = []
    for cmd in (["ingest", str(SAMPLE / "nomat_drop1.csv"), "--section", "nomat"],
                ["ls"], ["verify"], ["analyze"], ["ingest", str(tmp_path / "none.csv")]):
        for fmt in (["--json"], []):
            res = runner.invoke(app, [*cmd, *args, *fmt])
            texts += [res.stdout, res.stderr]
    assert "nomat" in "".join(texts)  # the commands did run
    assert all(SECRET_KEY not in t for t in texts)
    for f in tmp_path.rglob("*"):
        if f.is_file():
            assert SECRET_KEY.encode() not in f.read_bytes(), f
