"""User strings → safe path components.

A section name (or any user string) becomes one directory name under ``data/``. It is
percent-encoded (RFC 3986, as pyarrow's hive partitioning decodes it) so that ``/``, ``\\``,
``..``, NUL and control characters can never leave the store or hide a file; a leading ``.`` is
encoded too (dot-names are hidden and ignored by pyarrow datasets).
"""

from __future__ import annotations

from urllib.parse import quote

from dropkit.errors import StoreError

#: longest user string accepted as a path component (file systems allow 255 bytes)
MAX_NAME_CHARS = 100

_SAFE = "-_.+@"


def path_component(name: str, *, what: str = "section") -> str:
    """One safe directory-name component for the user string ``name``.

    Characters other than ASCII letters, digits and ``-_.+@`` are percent-encoded, as is a
    leading dot, so the result never equals ``.`` or ``..``, never contains a separator and
    is reversible with :func:`urllib.parse.unquote`.

    >>> path_component("../../x")
    '%2E.%2F..%2Fx'
    """
    if not isinstance(name, str) or not name.strip():
        raise StoreError(f"{what} name must be a non-empty string, got {name!r}")
    if len(name) > MAX_NAME_CHARS:
        raise StoreError(f"{what} name longer than {MAX_NAME_CHARS} characters: {name[:20]!r}…")
    encoded = quote(name, safe=_SAFE)
    if encoded.startswith("."):
        encoded = "%2E" + encoded[1:]
    assert "/" not in encoded and encoded not in {".", ".."}
    return encoded

