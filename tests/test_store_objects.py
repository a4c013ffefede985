"""store/_objects.py: store locations, redaction, and one interface over a folder and S3.

Truths: the folder implementation is the reference the S3 one must match operation by
operation (against the real SeaweedFS server of conftest); botocore's own handling of
``AWS_CA_BUNDLE`` and of profiles in ``AWS_CONFIG_FILE`` (what reaches it is what the AWS CLI
would use).
"""

from __future__ import annotations

import hashlib
import socket
from pathlib import Path

import pytest

from dropkit.errors import StoreError
from dropkit.store import Store
from dropkit.store._objects import (
    LocalObjects,
    S3Objects,
    open_objects,
    s3_options,
)
from dropkit.store._redaction import redact
from servers import ACCESS_KEY, BUCKET, SECRET_KEY


@pytest.mark.parametrize("text, shown", [
    ("s3://AKID:abc/def+g@bucket/p", "s3://AKID:***@bucket/p"),
    ("see s3://k:s@b/p and https://u:pw@host/x", "see s3://k:***@b/p and https://u:***@host/x"),
    ("https://h/x?X-Amz-Signature=deadbeef&X-Amz-Credential=AKID%2F1&n=2",
     "https://h/x?X-Amz-Signature=***&X-Amz-Credential=***&n=2"),
    ("s3://bucket/prefix?verify=false", "s3://bucket/prefix?verify=false"),
    # the PostgreSQL catalog's secrets through the same function
    ("catalog postgresql://dk:s3cret@db:5432/lab?sslmode=require: cannot connect",
     "catalog postgresql://dk:***@db:5432/lab?sslmode=require: cannot connect"),
    ("postgresql://dk:p@ss/w@db/lab", "postgresql://dk:***@db/lab"),  # an unencoded "@"
    ("host=db password=s3cret user=dk", "host=db password=*** user=dk"),
    ("postgresql://db/lab?password=s3cret&sslpassword=k", "postgresql://db/lab?password=***&sslpassword=***"),
    ("/data/store", "/data/store"),
])
def test_redact_masks_secrets_only(text, shown):
    assert redact(text) == shown


@pytest.mark.parametrize("location", ["gs://b/x", "http://host/x", "HTTPS://host/x", "foo://x",
                                      "file:///tmp/x"])
def test_unknown_schemes_are_refused(location):
    with pytest.raises(StoreError, match="unsupported store URL scheme"):
        open_objects(location)


@pytest.mark.parametrize("location, problem", [
    ("s3://", "no bucket"), ("s3://:9000/x", "no bucket"), ("s3://b:9000/x", "no bucket"),
    ("s3://b/p?region=x", "unknown option 'region'"), ("s3://b/p?verify=no", "verify=true"),
])
def test_malformed_s3_urls_are_refused_in_one_line(location, problem):
    with pytest.raises(StoreError, match=problem) as exc:
        open_objects(location)
    assert "\n" not in str(exc.value)


def test_s3_url_parts_and_options():
    objs = open_objects("s3://AK:se%2Fcret@bucket/a/b/?verify=false&profile=lab")
    assert isinstance(objs, S3Objects)
    loc = objs.loc
    assert (loc.bucket, loc.prefix, loc.key, loc.secret, loc.verify, loc.profile) == (
        "bucket", "a/b", "AK", "se/cret", False, "lab")
    assert objs.url == "s3://bucket/a/b" and objs.url_of("raw/ab/x") == "s3://bucket/a/b/raw/ab/x"
    opts = s3_options(loc)
    assert (opts["key"], opts["secret"], opts["profile"]) == ("AK", "se/cret", "lab")
    assert opts["client_kwargs"] == {"verify": False}
    # without credentials in the URL none are given: botocore's chain finds them
    assert "key" not in s3_options(open_objects("s3://bucket").loc)
    assert "client_kwargs" not in s3_options(open_objects("s3://bucket").loc)


def test_paths_stay_folders(tmp_path):
    """Windows drive letters and colons inside names are paths, not URL schemes."""
    for text in ("C:\\stores\\x", "a:b", str(tmp_path / "st")):
        assert isinstance(open_objects(text), LocalObjects)


def test_catalog_location_is_a_parameter(tmp_path):
    """Default ``<folder>/catalog.sqlite``; ``catalog=`` elsewhere; an S3 store needs one."""
    st = Store(tmp_path / "a", catalog=tmp_path / "elsewhere.sqlite")
    st.close()
    assert (tmp_path / "elsewhere.sqlite").is_file()
    assert not (tmp_path / "a" / "catalog.sqlite").exists()
    with pytest.raises(StoreError, match="needs a separate catalog"):
        Store("s3://bucket/prefix")
    with pytest.raises(StoreError, match="a catalog is a SQLite file or a postgresql:// URL"):
        Store(tmp_path / "b", catalog="s3://k:secret@bucket/catalog.sqlite")
    assert not (tmp_path / "b").exists()


def _closed_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_tls_options_pass_through(monkeypatch, tmp_path):
    """``AWS_CA_BUNDLE`` reaches botocore (a missing bundle file is its error), and only
    ``?verify=false`` turns certificate checks off (then the request goes on and meets the
    closed port)."""
    from dropkit.store import _objects as objects

    monkeypatch.setattr(objects, "S3_ATTEMPTS", 1)  # no retry: the outcome is the same
    monkeypatch.setenv("AWS_ENDPOINT_URL", f"https://127.0.0.1:{_closed_port()}")
    monkeypatch.setenv("AWS_CA_BUNDLE", str(tmp_path / "missing-ca.pem"))
    monkeypatch.setenv("AWS_ACCESS_KEY_ID", "k")
    monkeypatch.setenv("AWS_SECRET_ACCESS_KEY", "s")
    with pytest.raises(StoreError, match="No such file") as checked:
        open_objects("s3://bucket/p").exists("x")
    with pytest.raises(StoreError, match="Could not connect") as unchecked:
        open_objects("s3://bucket/p?verify=false").exists("x")
    assert "\n" not in str(checked.value) + str(unchecked.value)


def _exercise(objs, tmp_dir: Path) -> list:
    """The same operations on any ObjectStore; what each returned."""
    out = []
    for key, data in (("raw/ab/abc", b"one"), ("data/section=x/r.parquet", b"two" * 1000),
                      ("raw/ab/abd", b"")):
        tmp = tmp_dir / f"t-{len(out)}"
        tmp.write_bytes(data)
        objs.put(key, tmp)
        out.append(objs.exists(key))
    out.append(objs.list("raw"))
    out.append(objs.list("data"))
    out.append(objs.list("nothing"))
    out.append(objs.get("data/section=x/r.parquet"))
    out.append(objs.sha256("raw/ab/abc") == hashlib.sha256(b"one").hexdigest())
    dst = tmp_dir / "copy"
    objs.get_file("raw/ab/abc", dst)
    out.append(dst.read_bytes())
    objs.delete(["raw/ab/abc", "raw/ab/missing"])
    out.append((objs.exists("raw/ab/abc"), objs.list("raw")))
    with pytest.raises(StoreError):
        objs.get("raw/ab/abc")
    return out


def test_s3_objects_behave_as_the_folder(tmp_path, s3_env):
    (tmp_path / "f" / "tmp").mkdir(parents=True)
    (tmp_path / "s").mkdir()
    folder = _exercise(LocalObjects(tmp_path / "f"), tmp_path / "f" / "tmp")
    s3 = _exercise(open_objects(s3_env), tmp_path / "s")
    assert s3 == folder
    assert folder[3] == ["raw/ab/abc", "raw/ab/abd"]


def test_a_profile_from_the_aws_config_file(tmp_path, s3_env, s3_server, monkeypatch):
    """Endpoint and credentials of a named profile in ``AWS_CONFIG_FILE`` (no AWS variables
    set), chosen by ``?profile=`` or by ``AWS_PROFILE``."""
    config = tmp_path / "config"
    config.write_text(f"[profile lab]\naws_access_key_id = {ACCESS_KEY}\n"
                      f"aws_secret_access_key = {SECRET_KEY}\nregion = us-east-1\n"
                      f"endpoint_url = {s3_server.endpoint}\n")
    for var in ("AWS_ENDPOINT_URL", "AWS_ACCESS_KEY_ID", "AWS_SECRET_ACCESS_KEY"):
        monkeypatch.delenv(var)
    monkeypatch.setenv("AWS_CONFIG_FILE", str(config))
    monkeypatch.setenv("AWS_SHARED_CREDENTIALS_FILE", str(tmp_path / "none"))
    src = tmp_path / "x"
    src.write_bytes(b"profile")
    open_objects(f"{s3_env}?profile=lab").put("raw/00/x", src)
    monkeypatch.setenv("AWS_PROFILE", "lab")
    assert open_objects(s3_env).get("raw/00/x") == b"profile"
    assert s3_env.startswith(f"s3://{BUCKET}/")


def test_report_provenance_masks_credentials_of_the_store_and_the_command():
    from dropkit.report._provenance import provenance

    url = f"s3://{ACCESS_KEY}:{SECRET_KEY}@bucket/p"
    prov = provenance(inputs=[], store=url, command=f"dropkit report --store {url}",
                      generated="2026-01-01")
    assert SECRET_KEY not in repr(prov)
    assert prov["store"] == f"s3://{ACCESS_KEY}:***@bucket/p"
