"""Three `dropkit ingest` processes at once, two of them of the same campaign, on SQLite and on
PostgreSQL: every recording once per campaign (the catalog's unique constraint, no lock file),
and result saves of several writers all kept."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import pytest

from dropkit.io._csv_export import write_dewesoft_csv
from dropkit.store import Store
from dropkit.store.tables import INSERTION_LOSS
from test_store_util import child_env, files_under, make_recording, run_together

#: a `dropkit ingest` process that imports the CLI first, says so, and starts on the file `go`
INGEST = textwrap.dedent("""
    import pathlib, sys, time
    from dropkit.cli import main
    print("ready", flush=True)
    while not pathlib.Path(sys.argv[1]).exists():
        time.sleep(0.002)
    sys.argv = ["dropkit", *sys.argv[2:]]
    main()
""")


@pytest.fixture(params=["sqlite", "postgresql"])
def catalog(request) -> str | None:
    return request.getfixturevalue("pg_catalog") if request.param == "postgresql" else None


def _spawn(go: Path, *args: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-c", INGEST, str(go), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=child_env())


def small_campaign(folder: Path, campaign_id: str) -> Path:
    """2 + 2 short drops (2 000 samples of seeded noise, DEWESoft CSV) and their manifest."""
    folder.mkdir(parents=True, exist_ok=True)
    entries = []
    for k, (section, drop) in enumerate((s, d) for s in ("nomat", "mat") for d in (1, 2)):
        write_dewesoft_csv(make_recording(k), folder / f"{section}{drop}.csv", units="m/s^2")
        entries.append(f'[[recordings]]\nfile = "{section}{drop}.csv"\nsection = "{section}"\n'
                       f'drop = {drop}\nchannels = {{ ch1 = "rail", ch2 = "sleeper" }}\n')
    manifest = folder / f"{campaign_id}.toml"
    manifest.write_text(f'[campaign]\nid = "{campaign_id}"\n[sections.nomat]\n'
                        '[sections.mat]\n\n' + "\n".join(entries), encoding="utf-8")
    return manifest


def test_three_concurrent_ingests_give_each_recording_once(catalog, tmp_path):
    b = small_campaign(tmp_path / "b", "site-b")
    c = tmp_path / "b" / "site-c.toml"  # the same files, another campaign
    c.write_text(b.read_text(encoding="utf-8").replace('id = "site-b"', 'id = "site-c"'),
                 encoding="utf-8")
    root, go = tmp_path / "store", tmp_path / "go"
    extra = ["--catalog", catalog] if catalog else []
    procs = [_spawn(go, "ingest", "--manifest", str(m), "--store", str(root), "--json", *extra)
             for m in (b, b, c)]
    outs = run_together(procs, go)
    results = [json.loads(out) for out, _ in outs]
    same = [r["status"] for res in results[:2] for r in res]
    assert sorted(same) == ["duplicate"] * 4 + ["ingested"] * 4
    assert [r["status"] for r in results[2]] == ["ingested"] * 4

    for campaign in ("site-b", "site-c"):
        store = Store(root, catalog=catalog, campaign=campaign)
        infos = store.recordings()
        assert len(infos) == 4 and len({i.sha256 for i in infos}) == 4
        assert {(i.section, i.drop) for i in infos} == {(s, d) for s in ("nomat", "mat")
                                                         for d in (1, 2)}
        store.close()
    store = Store(root, catalog=catalog)
    assert store.catalog.count() == 8
    report = store.verify()
    assert report.ok and report.orphans == ()
    assert not files_under(root / "tmp")
    store.close()


def test_concurrent_result_saves_lose_nothing(catalog, tmp_path):
    """Two writers registering result tables at once: every registration is there."""
    root = tmp_path / "store"
    for i, campaign in enumerate(("a", "b")):
        store = Store(root, catalog=catalog, campaign=campaign)
        store.add(make_recording(i), section="s", drop=1, source_name="x",
                  source_bytes=f"{i}".encode())
        store.close()
    errors: list[BaseException] = []

    def save(campaign: str) -> None:
        try:
            store = Store(root, catalog=catalog, campaign=campaign)
            for i in range(15):
                path = root / "results" / INSERTION_LOSS / f"{campaign}{i:02d}.parquet"
                store.record_result(INSERTION_LOSS, path, recordings=[f"r{i}"])
            store.close()
        except BaseException as exc:  # noqa: BLE001 - re-raised in the main thread
            errors.append(exc)

    threads = [threading.Thread(target=save, args=(c,)) for c in ("a", "b")]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert not errors
    saved = Store(root, catalog=catalog, campaign="a").catalog.results()
    assert sorted((r["campaign"], r["analysis_id"]) for r in saved) == sorted(
        (c, f"{c}{i:02d}") for c in ("a", "b") for i in range(15))
