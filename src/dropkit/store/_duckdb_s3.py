"""DuckDB reading an S3 store in place: the httpfs extension from its PyPI package and an S3
secret from the same AWS environment and config the store itself uses.

- The extension: ``duckdb-extension-httpfs`` ships ``httpfs.duckdb_extension`` for exactly one
  DuckDB release (``extensions/v<version>/``); it is loaded from there, never downloaded
  (autoinstall and autoload are off, and the connection is locked afterwards).
- The secret (:func:`s3_access`): botocore resolves what s3fs resolves for the store
  (:mod:`dropkit.store._objects`) — the key and secret given in the store URL, else the
  credential chain (``AWS_ACCESS_KEY_ID``/``AWS_SECRET_ACCESS_KEY``, ``AWS_PROFILE`` or the
  URL's ``profile=``, ``~/.aws`` files), the endpoint (``AWS_ENDPOINT_URL``,
  ``AWS_ENDPOINT_URL_S3``, a profile's ``endpoint_url``), the region, and the CA bundle
  (``AWS_CA_BUNDLE``). DuckDB gets them as query parameters of ``CREATE SECRET`` (never SQL
  text), scoped to the store's ``s3://bucket/prefix/``.
- Addressing (dropkit choice): path style (``http://host/bucket/key``) for a custom endpoint
  (SeaweedFS, MinIO, Ceph serve it; virtual hosts need DNS per bucket), virtual-host style for
  AWS itself, unless the AWS config's ``s3.addressing_style`` says otherwise. TLS follows the
  endpoint's scheme (``https`` on, ``http`` off); certificates are verified unless the store URL
  says ``verify=false``, against ``AWS_CA_BUNDLE`` when set.
- Timeouts: DuckDB's HTTP timeout and retries are the store's own
  (:data:`~dropkit.store._objects.S3_READ_TIMEOUT_S`, :data:`~dropkit.store._objects.S3_ATTEMPTS`),
  so a stopped server is an error within seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from typing import Any
from urllib.parse import urlsplit

from dropkit.errors import QueryError
from dropkit.store._objects import S3_ATTEMPTS, S3_READ_TIMEOUT_S, S3Location
from dropkit.store._redaction import redact

#: the PyPI package (import name) that ships DuckDB's httpfs extension
HTTPFS_PACKAGE = "duckdb_extension_httpfs"
#: the name of the store's secret inside DuckDB
SECRET_NAME = "dropkit_store"
#: the host AWS's own endpoints end with (virtual-host addressing there)
AWS_HOST = ".amazonaws.com"


@dataclass(frozen=True, repr=False)
class S3Access:
    """How DuckDB reaches an S3 store (``repr`` shows no credential).

    Attributes
    ----------
    scope : str
        ``s3://bucket/prefix/``: the secret applies to the store's objects only.
    key_id, secret, session_token : str or None
        The credentials (None: anonymous access).
    region : str
        The AWS region (``us-east-1`` when none is configured).
    endpoint : str or None
        ``host[:port]`` of a custom endpoint; None for AWS itself.
    use_ssl : bool
        HTTPS (the endpoint's scheme).
    url_style : str
        ``path`` or ``vhost``.
    verify : bool
        Check the server's TLS certificate.
    ca_bundle : str or None
        The CA certificates file to check it against.
    """

    scope: str
    key_id: str | None
    secret: str | None
    session_token: str | None
    region: str
    endpoint: str | None
    use_ssl: bool
    url_style: str
    verify: bool
    ca_bundle: str | None

    def __repr__(self) -> str:
        return (f"S3Access(scope={self.scope!r}, endpoint={self.endpoint!r}, "
                f"url_style={self.url_style!r}, use_ssl={self.use_ssl})")

    @property
    def secrets(self) -> tuple[str, ...]:
        """The secret values (never to appear in any output)."""
        return tuple(s for s in (self.secret, self.session_token) if s)


def _addressing(config_s3: Any, custom: bool) -> str:
    style = (config_s3 or {}).get("addressing_style")
    if style == "path":
        return "path"
    if style == "virtual":
        return "vhost"
    return "path" if custom else "vhost"


def s3_access(loc: S3Location, scope: str) -> S3Access:
    """The endpoint, credentials and TLS settings of ``loc`` as botocore resolves them from
    the AWS environment and config (what the store's s3fs client uses).

    Parameters
    ----------
    loc : S3Location
        The store's location (key and secret given in its URL win over the chain).
    scope : str
        The ``s3://bucket/prefix/`` the secret is for.

    Returns
    -------
    S3Access

    Raises
    ------
    QueryError
        botocore cannot resolve them (a profile that does not exist, a malformed config).

    Examples
    --------
    >>> import os
    >>> from unittest import mock
    >>> from dropkit.store._duckdb_s3 import s3_access
    >>> from dropkit.store._objects import S3Location
    >>> env = {"AWS_ENDPOINT_URL": "http://127.0.0.1:8333", "AWS_ACCESS_KEY_ID": "AK",
    ...        "AWS_SECRET_ACCESS_KEY": "SK", "AWS_DEFAULT_REGION": "eu-west-1",
    ...        "AWS_CONFIG_FILE": os.devnull, "AWS_SHARED_CREDENTIALS_FILE": os.devnull}
    >>> with mock.patch.dict(os.environ, env):
    ...     a = s3_access(S3Location("bucket", "campaigns"), "s3://bucket/campaigns/")
    >>> a.endpoint, a.url_style, a.use_ssl, a.region, a.key_id
    ('127.0.0.1:8333', 'path', False, 'eu-west-1', 'AK')
    >>> "SK" in repr(a), a.secrets
    (False, ('SK',))
    """
    import botocore.exceptions

    try:
        return _resolve(loc, scope)
    except botocore.exceptions.BotoCoreError as exc:  # e.g. a profile that does not exist
        raise QueryError(f"{loc.url}: {redact(str(exc).splitlines()[0])}") from None


def _resolve(loc: S3Location, scope: str) -> S3Access:
    import botocore.session

    session = botocore.session.Session(profile=loc.profile)
    if loc.key is not None:
        key_id, secret, token = loc.key, loc.secret or "", None
    else:
        creds = session.get_credentials()
        frozen = creds.get_frozen_credentials() if creds is not None else None
        key_id, secret, token = ((frozen.access_key, frozen.secret_key, frozen.token)
                                 if frozen is not None else (None, None, None))
    # the client resolves the endpoint (AWS_ENDPOINT_URL[_S3], a profile's endpoint_url) and
    # the region as the store's own client does; it makes no request
    client = session.create_client("s3", aws_access_key_id=key_id or "none",
                                   aws_secret_access_key=secret or "none")
    url = urlsplit(client.meta.endpoint_url)
    custom = not (url.hostname or "").endswith(AWS_HOST)
    ca_bundle = session.get_config_variable("ca_bundle")
    return S3Access(scope=scope, key_id=key_id, secret=secret, session_token=token,
                    region=client.meta.region_name or "us-east-1",
                    endpoint=url.netloc if custom else None, use_ssl=url.scheme == "https",
                    url_style=_addressing(client.meta.config.s3, custom), verify=loc.verify,
                    ca_bundle=str(ca_bundle) if ca_bundle and loc.verify else None)


def load_httpfs(con: Any) -> None:
    """Load DuckDB's httpfs extension into ``con`` from its package
    (:data:`HTTPFS_PACKAGE`); :class:`QueryError` when it is missing or built for another
    DuckDB."""
    import duckdb

    want = f"duckdb-extension-httpfs=={duckdb.__version__}"
    try:
        path = resources.files(HTTPFS_PACKAGE) / "extensions" / f"v{duckdb.__version__}"
    except ModuleNotFoundError:
        raise QueryError(f"reading an S3 store needs DuckDB's httpfs extension "
                         f"(pip install {want})") from None
    ext = path / "httpfs.duckdb_extension"
    if not ext.is_file():
        raise QueryError(f"the installed DuckDB httpfs extension is not built for DuckDB "
                         f"{duckdb.__version__} (pip install {want})")
    con.load_extension(str(ext))


def attach_s3(con: Any, access: S3Access) -> None:
    """Give ``con`` the store's S3 secret and HTTP settings (every value a parameter)."""
    options: dict[str, Any] = {"REGION": access.region, "URL_STYLE": access.url_style,
                               "USE_SSL": access.use_ssl, "SCOPE": access.scope}
    if access.key_id is not None:
        options |= {"KEY_ID": access.key_id, "SECRET": access.secret or ""}
    if access.session_token:
        options["SESSION_TOKEN"] = access.session_token
    if access.endpoint is not None:
        options["ENDPOINT"] = access.endpoint
    fields = ", ".join(f"{name} ?" for name in options)  # names: the fixed set above
    con.execute(f"CREATE SECRET {SECRET_NAME} (TYPE s3, {fields})", list(options.values()))
    con.execute("SET http_timeout = ?", [int(S3_READ_TIMEOUT_S)])
    con.execute("SET http_retries = ?", [S3_ATTEMPTS - 1])
    # both HTTP clients of httpfs (httplib, and curl, the one 1.5 uses for S3)
    con.execute("SET enable_server_cert_verification = ?", [access.verify])
    con.execute("SET enable_curl_server_cert_verification = ?", [access.verify])
    if access.ca_bundle:
        con.execute("SET ca_cert_file = ?", [access.ca_bundle])
