"""Secrets out of text: the one function every shown location and message goes through.

A store location (``s3://key:secret@bucket/prefix``), a catalog (``postgresql://user:password@
host/db``, a libpq ``host=… password=…`` string) and a presigned URL (``?X-Amz-Signature=…``)
can carry a secret; :func:`redact` masks them all, so no message, log line, ``--json`` output
or provenance record shows one.
"""

from __future__ import annotations

import re

#: what a secret is replaced with
MASK = "***"

# scheme://user:password@ — the password runs to the last "@" of the token (an unencoded "@"
# in it is masked whole, never shown in part)
_USERINFO = re.compile(r"([A-Za-z][A-Za-z0-9+.-]*://)([^/@\s:]*):(\S*)@")
# ?name=value / &name=value whose name mentions a secret
_SECRET_QUERY = re.compile(
    r"(?i)([?&](?:[a-z0-9_.-]*(?:secret|password|token|signature|credential|key))=)[^&\s#]*")
# a libpq key=value string's password=… (also sslpassword=…)
_PASSWORD = re.compile(r"(?i)(password=)[^\s&]*")


def redact(text: str) -> str:
    """``text`` with every secret in the URLs and connection strings it contains masked.

    Masks the password of ``scheme://user:password@host`` (S3, PostgreSQL, any scheme), the
    value of query options whose name mentions a secret, password, token, signature,
    credential or key (``X-Amz-Signature``, ``aws_secret_access_key``, …) and a libpq
    ``password=`` value.

    Examples
    --------
    >>> from dropkit.store._redaction import redact
    >>> redact("s3://AKIA1:wJalr/secret@bucket/campaigns")
    's3://AKIA1:***@bucket/campaigns'
    >>> redact("cannot reach https://host/x?X-Amz-Signature=abc&y=1")
    'cannot reach https://host/x?X-Amz-Signature=***&y=1'
    >>> redact("postgresql://dk:s3cret@db.example:5432/lab?sslmode=require")
    'postgresql://dk:***@db.example:5432/lab?sslmode=require'
    >>> redact("host=db password=s3cret user=dk")
    'host=db password=*** user=dk'
    """
    text = _USERINFO.sub(lambda m: f"{m.group(1)}{m.group(2)}:{MASK}@", str(text))
    text = _SECRET_QUERY.sub(lambda m: f"{m.group(1)}{MASK}", text)
    return _PASSWORD.sub(lambda m: f"{m.group(1)}{MASK}", text)
