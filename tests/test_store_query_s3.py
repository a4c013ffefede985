"""`dropkit query` over an S3 store, against the real servers the fixtures start: SeaweedFS for
the objects (read in place through DuckDB's httpfs), the catalog a local SQLite file or
PostgreSQL 15.

Truth: the folder store built in the same test from the same two campaigns — the 63 Hz
cross-campaign IL rows, the band levels and the recordings are equal value for value. Every
writing statement is refused with the server's listing unchanged; no credential (S3 secret,
PostgreSQL password) appears in any output.
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from pathlib import Path
from urllib.parse import urlsplit

import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.store import Store
from servers import ACCESS_KEY, BUCKET, SECRET_KEY, SeaweedServer, free_ports
from test_store_campaigns import SAMPLE_ID
from test_store_query import SITE_B, two_campaigns
from test_store_util import make_recording

runner = CliRunner()

IL_63 = ("select campaign, section, reference, position, nominal_hz, value, low_db, high_db, "
         "dof, reliable, analysis_id from insertion_loss where nominal_hz = 63 order by all")
BANDS = ("select campaign, recording_id, section, drop, position, nominal_hz, value "
         "from band_levels order by all")
RECORDINGS = ("select campaign, id, section, drop, sha256, fs_hz, n_samples, positions, "
              "has_mat, mat_bedding_modulus_n_m3, site from recordings order by id")


def _cli(*args: str):  # noqa: ANN202 - click's Result
    return runner.invoke(app, list(args))


def _rows(store: list[str], sql: str) -> list[dict]:
    res = _cli("query", sql, *store, "--json")
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


@pytest.fixture(scope="module")
def stores(s3_server, postgres, tmp_path_factory) -> dict[str, list[str]]:
    """The same two campaigns (IL saved in each, band levels in the second) in a folder store,
    an S3 store with a local SQLite catalog and an S3 store with a PostgreSQL catalog: the
    ``--store``/``--catalog`` arguments of each."""
    from conftest import s3_url

    work = tmp_path_factory.mktemp("query-s3")
    out = {"folder": ["--store", str(work / "folder")],
           "sqlite": ["--store", s3_url(s3_server, "query-sqlite"),
                      "--catalog", str(work / "catalog.sqlite")],
           "postgresql": ["--store", s3_url(s3_server, "query-pg"),
                          "--catalog", postgres.new_catalog()]}
    for kind, args in out.items():
        two_campaigns(work / kind, *args, analyze=(SITE_B,))
    return out


@pytest.mark.parametrize("catalog", ["sqlite", "postgresql"])
def test_the_s3_copy_gives_the_folder_stores_rows(stores, catalog):
    folder, s3 = stores["folder"], stores[catalog]
    il = _rows(s3, IL_63)
    assert {r["campaign"] for r in il} == {SAMPLE_ID, SITE_B} and len(il) == 6
    assert il == _rows(folder, IL_63)
    bands = _rows(s3, BANDS)
    assert len(bands) > 0 and {r["campaign"] for r in bands} == {SITE_B}
    assert bands == _rows(folder, BANDS)
    assert _rows(s3, RECORDINGS) == _rows(folder, RECORDINGS)
    # the result files are read from the server, in place (their s3:// URLs)
    saved = _rows(s3, "select kind, path from results order by all")
    assert [r["kind"] for r in saved] == ["band_levels", "band_levels", "insertion_loss",
                                          "insertion_loss"]
    st = Store(s3[1], catalog=s3[3], read_only=True)
    assert {r["path"] for r in saved} <= set(st.objects.list("results"))
    st.close()


def _listing(store: list[str]) -> list[str]:
    st = Store(store[1], catalog=store[3], read_only=True)
    try:
        return st.objects.list("")
    finally:
        st.close()


@pytest.mark.parametrize("sql", [
    "COPY (SELECT * FROM insertion_loss) TO '{url}/results/x.parquet'",
    "CREATE TABLE t AS SELECT 1",
    "DELETE FROM insertion_loss",
    "SELECT count(*) FROM read_parquet('{url}/data/**/*.parquet')",
    "SELECT * FROM glob('s3://{bucket}/**')",
    "CREATE SECRET s (TYPE s3, KEY_ID 'x', SECRET 'y')",
    "SET s3_endpoint = 'example.invalid'",
    "INSTALL httpfs",
    "ATTACH '{url}/x.duckdb' AS x",
])
def test_writes_and_other_objects_are_refused_on_s3(stores, sql):
    store = stores["sqlite"]
    before = (_listing(store), Path(store[3]).read_bytes())
    res = _cli("query", sql.format(url=store[1], bucket=BUCKET), *store)
    assert res.exit_code == 1 and res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert (_listing(store), Path(store[3]).read_bytes()) == before


def test_no_credential_reaches_any_output(stores, postgres):
    """DuckDB holds the S3 secret (shown redacted); a result that would show it is refused;
    the PostgreSQL catalog's password never reaches DuckDB."""
    store = stores["postgresql"]
    password = urlsplit(store[3]).password
    outputs = []
    for sql in ("select * from duckdb_secrets()", "select * from duckdb_settings()",
                "select * from duckdb_secrets(redact = false)",
                f"select * from read_parquet('s3://{BUCKET}/elsewhere.parquet')",
                f"select '{SECRET_KEY}' as typed", "select * from recordings, results"):
        res = _cli("query", sql, *store, "--json")
        outputs.append((sql, res.exit_code, res.stdout + res.stderr))
    for sql, _, text in outputs:
        assert SECRET_KEY not in text and password not in text, sql
    codes = {sql: code for sql, code, _ in outputs}
    assert codes[f"select '{SECRET_KEY}' as typed"] == 1
    assert "would show a credential" in outputs[4][2]
    (secret,) = json.loads(outputs[0][2])
    # the secret is the store's only, scoped to its prefix; path-style, plain HTTP (the
    # fixture's endpoint), the key id as configured
    assert secret["scope"] == [f"{store[1]}/"]
    assert {"url_style=path", "use_ssl=false", f"key_id={ACCESS_KEY}",
            "secret=redacted"} <= set(secret["secret_string"].split(";"))


def test_tls_verification_follows_the_store_url(stores, tmp_path):
    """Certificates are checked unless the store URL says ``verify=false``."""
    store = stores["sqlite"]
    sql = "select current_setting('enable_server_cert_verification') as v"
    assert _rows(store, sql) == [{"v": True}]
    off = [store[0], f"{store[1]}?verify=false", *store[2:]]
    assert _rows(off, sql) == [{"v": False}]


def test_a_stopped_server_is_one_line_within_seconds(stores, monkeypatch):
    """The endpoint answers nothing (a closed port): one line naming the store, exit 1."""
    store = stores["sqlite"]
    monkeypatch.setenv("AWS_ENDPOINT_URL", f"http://127.0.0.1:{free_ports(1)[0]}")
    t0 = time.monotonic()
    res = _cli("query", "select count(*) from insertion_loss", *store)
    assert time.monotonic() - t0 < 15
    assert res.exit_code == 1 and res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {store[1]}: "), res.stderr
    assert SECRET_KEY not in res.stderr


def test_an_s3_store_without_a_catalog_names_the_flag(s3_env):
    res = _cli("query", "select 1", "--store", s3_env)
    assert res.exit_code == 1 and "needs --catalog" in res.stderr


def test_a_profile_gives_keys_and_endpoint(tmp_path, monkeypatch, s3_server):
    """``?profile=NAME``: the keys and the endpoint of an AWS config profile, as the store's
    own client reads them (no AWS variable set)."""
    from dropkit.store._duckdb_s3 import s3_access
    from dropkit.store._objects import open_objects

    config = tmp_path / "config"
    config.write_text(f"[profile lab]\naws_access_key_id = {ACCESS_KEY}\n"
                      f"aws_secret_access_key = {SECRET_KEY}\nregion = eu-central-1\n"
                      "endpoint_url = https://s3.lab.example:9443\n"
                      "s3 =\n  addressing_style = virtual\n", encoding="utf-8")
    for key in ("AWS_ENDPOINT_URL", "AWS_ACCESS_KEY_ID", "AWS_SECRET_ACCESS_KEY",
                "AWS_DEFAULT_REGION"):
        monkeypatch.delenv(key, raising=False)
    monkeypatch.setenv("AWS_CONFIG_FILE", str(config))
    monkeypatch.setenv("AWS_SHARED_CREDENTIALS_FILE", os.devnull)
    loc = open_objects("s3://bucket/p?profile=lab").loc
    a = s3_access(loc, "s3://bucket/p/")
    assert (a.key_id, a.secret, a.region) == (ACCESS_KEY, SECRET_KEY, "eu-central-1")
    assert (a.endpoint, a.use_ssl, a.url_style) == ("s3.lab.example:9443", True, "vhost")
    # credentials in the URL win over the chain
    b = s3_access(open_objects("s3://AK:SK@bucket/p?profile=lab").loc, "s3://bucket/p/")
    assert (b.key_id, b.secret) == ("AK", "SK")
    # a profile that does not exist: one line naming the store
    Store("s3://bucket/p", catalog=tmp_path / "catalog.sqlite").close()
    res = _cli("query", "select 1", "--store", "s3://bucket/p?profile=nosuch", "--catalog",
               str(tmp_path / "catalog.sqlite"))
    assert res.exit_code == 1, res.output
    assert res.stderr.startswith("error: s3://bucket/p: ") and "nosuch" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def _saved_il(store: Store, recording_id: str) -> None:
    """One insertion-loss table (two rows) saved into ``store`` as `il --save` registers it."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from dropkit.store.tables import INSERTION_LOSS, result_key

    local = store.tmp_dir / "il.parquet"
    store.tmp_dir.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.table({"campaign": ["c1", "c1"], "treated": ["mat", "mat"],
                             "reference": ["nomat", "nomat"], "position": ["rail", "sleeper"],
                             "nominal_hz": [63.0, 63.0], "il_db": [4.5, 2.25]}), local)
    store.objects.put(result_key(INSERTION_LOSS, "0123456789abcdef"), local)
    local.unlink(missing_ok=True)
    store.record_result(INSERTION_LOSS, "0123456789abcdef.parquet", recordings=[recording_id])


def test_https_endpoint_with_a_ca_bundle_and_verify_false(tmp_path, monkeypatch):
    """An HTTPS endpoint (SeaweedFS with a self-signed certificate, made by openssl): TLS on
    by the scheme, the certificate checked against ``AWS_CA_BUNDLE``; refused against the
    system's CAs; accepted unchecked with ``?verify=false``."""
    cert, key = tmp_path / "tls.crt", tmp_path / "tls.key"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout",
                    str(key), "-out", str(cert), "-days", "2", "-subj", "/CN=127.0.0.1",
                    "-addext", "subjectAltName=IP:127.0.0.1"], check=True, capture_output=True)
    port = free_ports(1)[0]
    tls = (f"-s3.port.https={port}", f"-s3.cert.file={cert}", f"-s3.key.file={key}")
    with SeaweedServer(tmp_path / "weed", extra_args=tls) as server:
        for name, value in server.env().items():
            monkeypatch.setenv(name, value)
        monkeypatch.setenv("AWS_ENDPOINT_URL", f"https://127.0.0.1:{port}")
        monkeypatch.setenv("AWS_CA_BUNDLE", str(cert))
        url, catalog = f"s3://{BUCKET}/tls", str(tmp_path / "catalog.sqlite")
        store = Store(url, catalog=catalog, campaign="c1")
        added = store.add(make_recording(1), section="nomat", drop=1, source_name="a",
                          source_bytes=b"a")
        _saved_il(store, added.id)
        store.close()
        sql = "select position, value from insertion_loss order by position"
        rows = [{"position": "rail", "value": 4.5}, {"position": "sleeper", "value": 2.25}]
        assert _rows(["--store", url, "--catalog", catalog], sql) == rows
        secret = _rows(["--store", url, "--catalog", catalog],
                       "select secret_string from duckdb_secrets()")[0]["secret_string"]
        assert "use_ssl=true" in secret.split(";")
        monkeypatch.delenv("AWS_CA_BUNDLE")
        refused = _cli("query", sql, "--store", url, "--catalog", catalog)
        assert refused.exit_code == 1 and "SSL" in refused.stderr, refused.output
        assert _rows(["--store", f"{url}?verify=false", "--catalog", catalog], sql) == rows
