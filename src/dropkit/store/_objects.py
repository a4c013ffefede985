"""Where a store's files live: a local folder or an S3 bucket, behind one small interface.

A store location (``--store``, env ``DROPKIT_STORE``) is a folder path or an
``s3://bucket/prefix`` URL (:func:`open_objects`); any other URL scheme (``gs://``,
``http://``, ``foo://``) is refused, never taken as a folder name. Both implementations of
:class:`ObjectStore` hold the same keys (``raw/ab/abcdef…``,
``data/campaign=…/section=…/<id>.parquet``, ``results/…``) and offer the same five operations:
:meth:`~ObjectStore.put` (atomic: a reader sees the whole object or none),
:meth:`~ObjectStore.get`, :meth:`~ObjectStore.exists`, :meth:`~ObjectStore.list`,
:meth:`~ObjectStore.delete`.

- :class:`LocalObjects`: the folder store's files exactly as before — a temp file under
  ``<store>/tmp/`` renamed into place (:func:`dropkit.store._files.publish`).
- :class:`S3Objects`: through s3fs (fsspec), chosen over obstore by ``benchmarks/store.py``
  (``docs/shared-store.md``): botocore resolves the endpoint, credentials and TLS settings from
  the standard AWS environment and config (``AWS_ENDPOINT_URL``, ``AWS_ACCESS_KEY_ID``,
  ``AWS_SECRET_ACCESS_KEY``, ``AWS_PROFILE`` and ``~/.aws/config`` profiles, ``AWS_CA_BUNDLE``),
  and pandas, Dask and DuckDB read the same ``s3://`` URLs in place. A single PUT (or a completed
  multipart upload) makes an object visible whole, so :meth:`S3Objects.put` is atomic.
  Connect and read timeouts and a bounded retry count (:data:`S3_CONNECT_TIMEOUT_S`,
  :data:`S3_READ_TIMEOUT_S`, :data:`S3_ATTEMPTS`) make an unreachable server a one-line
  :class:`~dropkit.errors.StoreError` within seconds, not a hang.

Secrets never leave through text: every message and every shown location passes
:func:`dropkit.store._redaction.redact` (S3 and PostgreSQL secrets alike).
"""

from __future__ import annotations

import hashlib
import re
from abc import ABC, abstractmethod
from dataclasses import dataclass, replace
from pathlib import Path
from urllib.parse import parse_qsl, unquote, urlsplit

from dropkit.errors import StoreError
from dropkit.store._files import BLOCK_BYTES, fsync_dir, publish, remove, sha256_file
from dropkit.store._redaction import redact

#: URL schemes a store location may have (a path has none)
SCHEMES = ("s3",)
#: query options an ``s3://`` location accepts: ``verify=false`` (no TLS certificate check,
#: only when asked for), ``profile=NAME`` (an AWS config profile)
S3_OPTIONS = ("verify", "profile")
#: seconds to open a connection to the S3 server, and to wait for any answer on it
S3_CONNECT_TIMEOUT_S = 3.0
S3_READ_TIMEOUT_S = 10.0
#: attempts per request (botocore's "standard" retry mode: the first try + retries)
S3_ATTEMPTS = 2
#: s3fs's own retries of a request that failed with a timeout or a broken connection
S3FS_RETRIES = 1

_URL_START = re.compile(r"^([A-Za-z][A-Za-z0-9+.-]*)://")


def _one_line(exc: BaseException) -> str:
    """A library exception as one redacted line: its type and its first line of text."""
    first = (str(exc).strip().splitlines() or [""])[0]
    return redact(f"{type(exc).__name__}: {first}" if first else type(exc).__name__)


class ObjectStore(ABC):
    """The files of a store, by key (``raw/ab/…``, ``data/…``): put, get, exists, list, delete.

    Keys are ``/``-separated and relative to the store. ``tmp_dir`` is a local folder for the
    complete temp files :meth:`put` publishes; ``url`` the location as shown (redacted).
    """

    url: str
    tmp_dir: Path

    @abstractmethod
    def put(self, key: str, src: Path) -> None:
        """Publish the complete local file ``src`` (in :attr:`tmp_dir`) as ``key``, atomically
        (readers see all of it or nothing); an existing object is replaced."""

    @abstractmethod
    def get(self, key: str) -> bytes:
        """The bytes of ``key``; :class:`StoreError` when it is missing or unreadable."""

    @abstractmethod
    def exists(self, key: str) -> bool:
        """Whether ``key`` exists."""

    @abstractmethod
    def list(self, prefix: str) -> list[str]:
        """Every key under the folder ``prefix`` (recursively), sorted."""

    @abstractmethod
    def delete(self, keys: list[str]) -> None:
        """Remove ``keys`` (missing ones are ignored)."""

    @abstractmethod
    def sha256(self, key: str) -> str:
        """SHA-256 (hex) of the bytes of ``key``, read in blocks."""

    @abstractmethod
    def url_of(self, key: str) -> str:
        """Where a reader without dropkit finds ``key`` (a path, or an ``s3://`` URL)."""

    def local_path(self, key: str) -> Path | None:
        """The file of ``key`` on this machine's disk, if the store is a folder."""
        return None

    def get_file(self, key: str, dst: Path) -> None:
        """Copy ``key`` into the local file ``dst`` (e.g. a raw source for a reader)."""
        dst.write_bytes(self.get(key))


class LocalObjects(ObjectStore):
    """The objects of a folder store: plain files under ``root`` (the layout of store.py)."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        self.tmp_dir = self.root / "tmp"
        self.url = str(self.root)

    def put(self, key: str, src: Path) -> None:
        publish(src, self.root / key)

    def get(self, key: str) -> bytes:
        try:
            return (self.root / key).read_bytes()
        except OSError as exc:
            raise StoreError(f"{self.root / key}: cannot read: {exc.strerror or exc}") from None

    def exists(self, key: str) -> bool:
        return (self.root / key).is_file()

    def list(self, prefix: str) -> list[str]:
        base = self.root / prefix
        if not base.is_dir():
            return []
        return sorted(p.relative_to(self.root).as_posix() for p in base.rglob("*")
                      if p.is_file())

    def delete(self, keys: list[str]) -> None:
        dirs = set()
        for key in keys:
            remove(self.root / key)
            dirs.add((self.root / key).parent)
        for d in sorted(dirs):
            if d.is_dir():
                fsync_dir(d)

    def sha256(self, key: str) -> str:
        return sha256_file(self.root / key)

    def url_of(self, key: str) -> str:
        return str(self.root / key)

    def local_path(self, key: str) -> Path:
        return self.root / key


@dataclass(frozen=True)
class S3Location:
    """A parsed ``s3://[key:secret@]bucket[/prefix][?verify=false&profile=NAME]``."""

    bucket: str
    prefix: str
    key: str | None = None
    secret: str | None = None
    verify: bool = True
    profile: str | None = None

    @property
    def url(self) -> str:
        """The URL without credentials or options (safe to show and to hand to workers only
        together with their own environment)."""
        return f"s3://{self.bucket}/{self.prefix}".rstrip("/")


def _parse_s3(text: str) -> S3Location:
    parts = urlsplit(text)
    shown = redact(text)
    bucket = parts.hostname or ""
    if not bucket or parts.port is not None:
        raise StoreError(f"{shown}: an S3 store location is s3://bucket/prefix (no bucket "
                         "given)")
    opts: dict[str, str] = {}
    for name, value in parse_qsl(parts.query, keep_blank_values=True):
        if name not in S3_OPTIONS:
            raise StoreError(f"{shown}: unknown option {name!r} (known: "
                             f"{', '.join(S3_OPTIONS)})")
        opts[name] = value
    verify = opts.get("verify", "true").lower()
    if verify not in ("true", "false"):
        raise StoreError(f"{shown}: verify={verify!r}: give verify=true or verify=false")
    # userinfo as key:secret only when given; otherwise botocore's own chain finds them
    user = unquote(parts.username) if parts.username else None
    secret = unquote(parts.password) if parts.password is not None else None
    return S3Location(bucket=bucket, prefix=parts.path.strip("/"), key=user, secret=secret,
                      verify=verify == "true", profile=opts.get("profile") or None)


def is_url(location: str | Path) -> bool:
    """Whether ``location`` is written as a URL (``scheme://…``), not as a path."""
    return isinstance(location, str) and _URL_START.match(location) is not None


def open_objects(location: str | Path, *, tmp_dir: Path | None = None) -> ObjectStore:
    """The :class:`ObjectStore` of a store location: a folder path or an ``s3://`` URL.

    Parameters
    ----------
    location : str or path-like
        A folder (``dropkit-store``) or ``s3://bucket/prefix`` (query options
        :data:`S3_OPTIONS`).
    tmp_dir : Path, optional
        Local folder for temp files of an S3 store (a folder store uses ``<store>/tmp``).

    Raises
    ------
    StoreError
        A URL scheme other than :data:`SCHEMES`, or a malformed S3 URL (one line, redacted).

    Examples
    --------
    >>> from dropkit.store._objects import open_objects
    >>> open_objects("dropkit-store").url_of("raw/ab/abcd")
    'dropkit-store/raw/ab/abcd'
    >>> open_objects("gs://bucket/x")
    Traceback (most recent call last):
    ...
    dropkit.errors.StoreError: gs://bucket/x: unsupported store URL scheme 'gs' (a folder path or s3://bucket/prefix)
    """
    if isinstance(location, str) and (m := _URL_START.match(location)):
        scheme = m.group(1).lower()
        if scheme not in SCHEMES:
            raise StoreError(f"{redact(location)}: unsupported store URL scheme {scheme!r} "
                             "(a folder path or s3://bucket/prefix)")
        return S3Objects(_parse_s3(location), tmp_dir=tmp_dir)
    return LocalObjects(Path(location))


class S3Objects(ObjectStore):
    """The objects of an ``s3://bucket/prefix`` store, through s3fs.

    Parameters
    ----------
    loc : S3Location
        Bucket, prefix and options.
    tmp_dir : Path, optional
        Local folder for temp files before upload (default: the system's temp folder).
    """

    def __init__(self, loc: S3Location, *, tmp_dir: Path | None = None) -> None:
        import tempfile

        self.loc = loc
        self.url = loc.url
        self.tmp_dir = Path(tmp_dir) if tmp_dir is not None else Path(tempfile.gettempdir())
        self._fs = None

    @property
    def fs(self):  # noqa: ANN201 - s3fs.S3FileSystem, imported on first use
        if self._fs is None:
            self._fs = _filesystem(self.loc) if self._sent else s3_filesystem(self.loc)
        return self._fs

    _sent = False

    def __getstate__(self) -> dict:
        """Pickled (sent to a worker) without the client connection: the worker opens its
        own, once per process and location (:func:`_filesystem`), for all its tasks."""
        return {**self.__dict__, "_fs": None, "_sent": True}

    def _path(self, key: str) -> str:
        return "/".join(p for p in (self.loc.bucket, self.loc.prefix, key) if p)

    def _fail(self, what: str, exc: BaseException) -> StoreError:
        return StoreError(f"{self.url}: {what} failed: {_one_line(exc)}")

    def put(self, key: str, src: Path) -> None:
        try:
            self.fs.put_file(str(src), self._path(key))
        except Exception as exc:  # noqa: BLE001 - any client or network error: one line
            raise self._fail(f"upload of {key}", exc) from None

    def get(self, key: str) -> bytes:
        try:
            return self.fs.cat_file(self._path(key))
        except FileNotFoundError:
            raise StoreError(f"{self.url}/{key}: no such object") from None
        except Exception as exc:  # noqa: BLE001
            raise self._fail(f"download of {key}", exc) from None

    def get_file(self, key: str, dst: Path) -> None:
        try:
            self.fs.get_file(self._path(key), str(dst))
        except FileNotFoundError:
            raise StoreError(f"{self.url}/{key}: no such object") from None
        except Exception as exc:  # noqa: BLE001
            raise self._fail(f"download of {key}", exc) from None

    def exists(self, key: str) -> bool:
        # not fs.isfile, which answers False when the server cannot be reached
        try:
            return self.fs.info(self._path(key)).get("type") == "file"
        except FileNotFoundError:
            return False
        except Exception as exc:  # noqa: BLE001
            raise self._fail(f"lookup of {key}", exc) from None

    def list(self, prefix: str) -> list[str]:
        base = self._path("")
        try:
            found = self.fs.find(self._path(prefix.rstrip("/")) + "/")
        except FileNotFoundError:
            return []
        except Exception as exc:  # noqa: BLE001
            raise self._fail(f"listing of {prefix}", exc) from None
        start = len(base) + 1 if base else 0
        under = prefix.rstrip("/") + "/"  # not the prefix itself (a server's folder marker)
        return sorted(k for k in (p[start:] for p in found) if k.startswith(under))

    def delete(self, keys: list[str]) -> None:
        if not keys:
            return
        try:
            self.fs.rm([self._path(k) for k in keys])
        except FileNotFoundError:
            pass
        except Exception as exc:  # noqa: BLE001
            raise self._fail("delete", exc) from None

    def sha256(self, key: str) -> str:
        h = hashlib.sha256()
        try:
            with self.fs.open(self._path(key), "rb", block_size=BLOCK_BYTES) as f:
                while chunk := f.read(BLOCK_BYTES):
                    h.update(chunk)
        except FileNotFoundError:
            raise StoreError(f"{self.url}/{key}: no such object") from None
        except Exception as exc:  # noqa: BLE001
            raise self._fail(f"download of {key}", exc) from None
        return h.hexdigest()

    def url_of(self, key: str) -> str:
        return f"s3://{self._path(key)}"


def worker_objects(objects: ObjectStore) -> ObjectStore:
    """The same objects as a value to send to another process (a Dask worker): a folder by its
    absolute path, an S3 store by bucket, prefix and options only — without credentials given
    in its URL (the worker uses its own AWS environment) and without a client connection.

    Examples
    --------
    >>> from dropkit.store._objects import open_objects, worker_objects
    >>> w = worker_objects(open_objects("s3://k:s@bucket/p?verify=false"))
    >>> w.url, w.loc.secret, w.loc.verify
    ('s3://bucket/p', None, False)
    """
    if isinstance(objects, LocalObjects):
        return LocalObjects(objects.root.resolve())
    assert isinstance(objects, S3Objects)
    return S3Objects(replace(objects.loc, key=None, secret=None))


def s3_options(loc: S3Location) -> dict:
    """The s3fs ``storage_options`` of a location: credentials only when the URL gave them
    (else botocore's chain: environment, profile, config files), the profile, TLS
    verification off only when ``verify=false`` was given, and dropkit's timeouts and retry
    limits (dropkit choice: a server that does not answer is reported within seconds; s3fs's
    own retry loop is reduced to :data:`S3FS_RETRIES`, botocore's to :data:`S3_ATTEMPTS`
    attempts).

    Examples
    --------
    >>> from dropkit.store._objects import S3Location, s3_options
    >>> opts = s3_options(S3Location("b", "p", verify=False))
    >>> opts["client_kwargs"], opts["config_kwargs"]["connect_timeout"]
    ({'verify': False}, 3.0)
    """
    opts: dict = {
        "use_listings_cache": False,
        "config_kwargs": {"connect_timeout": S3_CONNECT_TIMEOUT_S,
                          "read_timeout": S3_READ_TIMEOUT_S,
                          "retries": {"max_attempts": S3_ATTEMPTS, "mode": "standard"}},
    }
    if loc.key is not None:
        opts["key"] = loc.key
        opts["secret"] = loc.secret or ""
    if loc.profile:
        opts["profile"] = loc.profile
    if not loc.verify:
        opts["client_kwargs"] = {"verify": False}
    return opts


#: one filesystem per location and process (a Dask worker analyses many recordings of one
#: store: its connection pool is reused, not rebuilt per task)
_FILESYSTEMS: dict[S3Location, object] = {}


def _filesystem(loc: S3Location):  # noqa: ANN202 - s3fs.S3FileSystem
    fs = _FILESYSTEMS.get(loc)
    if fs is None:
        fs = _FILESYSTEMS[loc] = s3_filesystem(loc)
    return fs


def s3_filesystem(loc: S3Location):  # noqa: ANN201 - s3fs.S3FileSystem
    """An ``s3fs.S3FileSystem`` for the location (:func:`s3_options`); a new instance, not
    fsspec's shared cache, so options of two stores never mix."""
    import s3fs

    fs = s3fs.S3FileSystem(skip_instance_cache=True, **s3_options(loc))
    fs.retries = S3FS_RETRIES  # s3fs's own loop around botocore's (a class attribute, 5)
    return fs
