"""Inflating one MCAP chunk within a memory limit (MCAP spec, "Chunk"; zstd and lz4).

A chunk's records inflate to at most the limit of :func:`chunk_limit`: decompression stops
there, so a decompression bomb costs no more memory than a genuine chunk may; more than the
chunk header states, or than the limit, is an :class:`mcap.exceptions.McapError` (a damaged
chunk to :func:`dropkit.io._mcap_scan.scan`). The CRC of the inflated records is checked by
:func:`inflate_chunk`.
"""

from __future__ import annotations

import os
import struct
import threading
import zlib
from typing import Any

from mcap.exceptions import McapError

_CHUNK_HEAD = struct.Struct("<QQQII")  # start, end, uncompressed size, crc, compression length

#: default chunk limit (:func:`chunk_limit`): a chunk's records may always inflate to this many
#: bytes — dropkit choice: memory per chunk stays bounded against a decompression bomb (zstd
#: inflates zeros 32 000-fold, lz4 250-fold), while chunks as loggers write them (the mcap
#: writers' default is 1 MiB) stay far below it
MAX_CHUNK_FLOOR_BYTES = 256 << 20
#: ... or to this many times the chunk's compressed size when that is more (dropkit choice:
#: well above the 2–20-fold of sensor data and text, far below a bomb's)
MAX_CHUNK_RATIO = 64
#: environment variable that sets the chunk limit in bytes (the ``max_chunk_bytes`` keyword wins)
MAX_CHUNK_ENV = "DROPKIT_MCAP_MAX_CHUNK_BYTES"
#: output of one lz4 inflation step, bytes: an inflating chunk holds its records plus one step
INFLATE_STEP_BYTES = 16 << 20

_local = threading.local()


def _zstd() -> Any:
    """This thread's zstd decompressor (one per thread: creating one allocates its context)."""
    dctx = getattr(_local, "zstd", None)
    if dctx is None:
        import zstandard

        dctx = _local.zstd = zstandard.ZstdDecompressor()
    return dctx


def chunk_limit(compressed_bytes: int, max_chunk_bytes: int | None = None) -> int:
    """Most bytes a chunk's records may inflate to: ``max_chunk_bytes`` when given, else the
    larger of :data:`MAX_CHUNK_FLOOR_BYTES` and :data:`MAX_CHUNK_RATIO` × the chunk's
    compressed size (``compressed_bytes``)."""
    if max_chunk_bytes is not None:
        return max_chunk_bytes
    return max(MAX_CHUNK_FLOOR_BYTES, MAX_CHUNK_RATIO * compressed_bytes)


def max_chunk_bytes_from_env() -> int | None:
    """The chunk limit :data:`MAX_CHUNK_ENV` sets (bytes), None when it is not set.

    Raises
    ------
    ValueError
        Not a positive integer.
    """
    text = os.environ.get(MAX_CHUNK_ENV, "").strip()
    if not text:
        return None
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value <= 0:
        raise ValueError(f"{MAX_CHUNK_ENV}={text!r} is not a positive whole number of bytes")
    return value


def _too_large(subject: str, usize: int, limit: int) -> McapError:
    """The damage reason of a chunk whose data inflates to (``subject``) more than it may."""
    if usize <= limit:
        return McapError(f"{subject} more than the {usize} B its chunk header states (a "
                         "decompression bomb or a damaged chunk)")
    return McapError(f"{subject} more than the limit of {limit} B per chunk (its header "
                     f"states {usize} B; max_chunk_bytes or {MAX_CHUNK_ENV} raises the limit)")


def _decompress(compression: str, data: memoryview, usize: int, limit: int) -> bytes:
    """A chunk's records (a copy: the compressed buffer is reused), at most
    ``min(usize, limit)`` bytes: decompression stops there and more is a damaged chunk (a
    frame that states a larger size is refused before any is inflated). A header that states
    more than the data holds is not trusted either: the records are as long as they inflate,
    their CRC checks them."""
    if compression == "":
        return bytes(data)
    cap = min(usize, limit)
    try:
        if compression == "zstd":
            return _unzstd(data, cap, usize, limit)
        if compression == "lz4":
            return _unlz4(data, cap, usize, limit)
    except McapError:
        raise
    except ImportError as exc:
        raise McapError(f"chunk compression {compression!r} needs {exc.name}") from exc
    except Exception as exc:  # zstandard.ZstdError / lz4 RuntimeError: say which, keep the cause
        raise McapError(f"{compression} decompression failed: {str(exc) or type(exc).__name__}"
                        ) from exc
    raise McapError(f"unsupported chunk compression {compression!r}")


def _unzstd(data: memoryview, cap: int, usize: int, limit: int) -> bytes:
    """One zstd frame, at most ``cap`` bytes of it (see :func:`_decompress`)."""
    import zstandard

    stated = zstandard.frame_content_size(data)
    if stated > cap:
        raise _too_large(f"zstd frame states {stated} B,", usize, limit)
    dctx = _zstd()
    if stated >= 0:  # zstd checks that the frame inflates to exactly its stated size
        return dctx.decompress(data)
    try:  # no size in the frame: a buffer of one byte more than may come tells an overrun
        out = dctx.decompress(data, max_output_size=cap + 1)
    except zstandard.ZstdError:
        # a cut or damaged frame, or one that inflates past the buffer: tell which
        with dctx.stream_reader(data) as reader:
            if len(reader.read(cap + 1)) > cap:
                raise _too_large("zstd data inflates to", usize, limit) from None
        raise
    if len(out) > cap:
        raise _too_large("zstd data inflates to", usize, limit)
    return out


def _unlz4(data: memoryview, cap: int, usize: int, limit: int) -> bytes:
    """One lz4 frame, at most ``cap`` bytes of it, inflated in steps of
    :data:`INFLATE_STEP_BYTES` (see :func:`_decompress`)."""
    import lz4.frame

    stated = lz4.frame.get_frame_info(data)["content_size"]  # 0: not stated
    if stated > cap:
        raise _too_large(f"lz4 frame states {stated} B,", usize, limit)
    ctx = lz4.frame.create_decompression_context()
    pieces: list[bytes] = []
    got = pos = 0
    while got <= cap:
        piece, used, end = lz4.frame.decompress_chunk(
            ctx, data[pos:], max_length=min(cap + 1 - got, INFLATE_STEP_BYTES))
        pieces.append(piece)
        got += len(piece)
        pos += used
        if end:
            break
        if not piece and not used:
            raise McapError(f"lz4 frame cut short (after {got} B of records)")
    if got > cap:
        raise _too_large("lz4 data inflates to", usize, limit)
    return pieces[0] if len(pieces) == 1 else b"".join(pieces)


def inflate_chunk(body: memoryview, validate_crcs: bool,
                  max_chunk_bytes: int | None) -> tuple[bytes, str | None]:
    """(uncompressed records, CRC problem or None) of a Chunk record body (MCAP spec, "Chunk");
    the compressed records are a view of ``body``, not a copy. ``max_chunk_bytes``: see
    :func:`chunk_limit`."""
    _start, _end, usize, stored_crc, clen = _CHUNK_HEAD.unpack_from(body, 0)
    pos = _CHUNK_HEAD.size + clen
    compression = bytes(body[_CHUNK_HEAD.size : pos]).decode("utf-8")
    (rlen,) = struct.unpack_from("<Q", body, pos)
    if pos + 8 + rlen > len(body):
        raise ValueError("chunk records run past the end of the chunk record")
    records = _decompress(compression, body[pos + 8 : pos + 8 + rlen], usize,
                          chunk_limit(rlen, max_chunk_bytes))
    if validate_crcs and stored_crc != 0 and (crc := zlib.crc32(records)) != stored_crc:
        return records, f"chunk CRC mismatch (stored {stored_crc:#010x}, computed {crc:#010x})"
    return records, None
