"""The file container of an apitrace capture: the compression around the event stream.

apitrace writes Snappy by default (``docs/FORMAT.markdown``: the bytes ``'a' 't'``, then
chunks of a 4-byte little-endian compressed length and a raw Snappy block); ``apitrace
repack`` also writes gzip, zstd and Brotli (``lib/trace/trace_file_read.cpp`` tells them by
their first bytes; Brotli has no magic and is what is left). Every container holds the same
payload, which :mod:`tracevm.capture.reader` parses; the chunk boundaries mean nothing to it
(they cut through events), so the payload is decoded as one byte string.
"""
from __future__ import annotations

import struct
import zlib
from pathlib import Path
from typing import Optional, Union

SNAPPY_MAGIC = b"at"
GZIP_MAGIC = b"\x1f\x8b"
ZSTD_MAGIC = b"\x28\xb5\x2f\xfd"


class CaptureError(Exception):
    """A capture that cannot be read: ``offset`` is the byte offset (in the file for the
    container, in the decompressed event stream for events), ``call_no`` the number of the
    call being read (or None)."""

    def __init__(self, message: str, offset: Optional[int] = None, call_no: Optional[int] = None,
                 where: str = "payload"):
        self.message = message
        self.offset = offset
        self.call_no = call_no
        self.where = where
        super().__init__(self.format())

    def format(self, path: str = "") -> str:
        parts = []
        if self.offset is not None:
            parts.append(("file offset " if self.where == "file" else "stream offset ")
                         + str(self.offset))
        if self.call_no is not None:
            parts.append(f"call {self.call_no}")
        loc = f" ({', '.join(parts)})" if parts else ""
        return f"{path + ': ' if path else ''}error: {self.message}{loc}"


def container_of(head: bytes) -> Optional[str]:
    """The container a file's first bytes announce: "snappy", "gzip", "zstd" or None."""
    if head[:2] == SNAPPY_MAGIC:
        return "snappy"
    if head[:2] == GZIP_MAGIC:
        return "gzip"
    if head[:4] == ZSTD_MAGIC:
        return "zstd"
    return None


def is_capture(path: Union[str, Path]) -> bool:
    """Whether a file is an apitrace capture: by its magic bytes (a text trace never starts
    with them: they are not valid leading text of the trace language), or, for Brotli,
    which has none, by not being UTF-8 text (trace files must be UTF-8)."""
    try:
        with open(path, "rb") as f:
            head = f.read(4096)
    except OSError:
        return False
    if container_of(head) is not None:
        return True
    try:
        head.decode("utf-8")
    except UnicodeDecodeError as e:
        # a multi-byte character cut by the 4 KB window is still text
        return not (e.start >= len(head) - 3 and e.reason == "unexpected end of data")
    return False


def _cramjam():
    try:
        import cramjam
    except ImportError:
        raise CaptureError("reading this capture needs the cramjam package "
                           "(pip install 'tracevm[capture]')") from None
    return cramjam


def _snappy_payload(data: bytes) -> bytes:
    """Concatenate the decompressed Snappy chunks. A chunk that does not decompress, or a
    length that runs past the end of the file, is an error naming the chunk's offset."""
    cramjam = _cramjam()
    out = []
    pos = 2
    n = len(data)
    decompress = cramjam.snappy.decompress_raw
    while pos < n:
        if pos + 4 > n:
            raise CaptureError(f"truncated chunk header ({n - pos} of 4 bytes)", pos, where="file")
        (length,) = struct.unpack_from("<I", data, pos)
        if pos + 4 + length > n:
            raise CaptureError(f"truncated chunk: its header says {length} bytes, the file "
                               f"holds {n - pos - 4}", pos, where="file")
        try:
            out.append(bytes(decompress(data[pos + 4:pos + 4 + length])))
        except Exception as e:  # cramjam raises its own DecompressionError
            raise CaptureError(f"corrupt Snappy chunk ({e})", pos, where="file") from None
        pos += 4 + length
    return b"".join(out)


def read_payload(path: Union[str, Path]) -> bytes:
    """The decompressed event stream of a capture file."""
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise CaptureError(f"cannot read the capture: {e.strerror or e}") from None
    return payload_of(data)


def payload_of(data: bytes) -> bytes:
    """The decompressed event stream of a capture held in memory."""
    kind = container_of(data[:4])
    if kind == "snappy":
        return _snappy_payload(data)
    if kind == "gzip":
        d = zlib.decompressobj(16 + zlib.MAX_WBITS)
        try:
            out = d.decompress(data) + d.flush()
        except zlib.error as e:
            raise CaptureError(f"corrupt gzip stream ({e})", None, where="file") from None
        if not d.eof:
            raise CaptureError("truncated gzip stream", len(data), where="file")
        return out
    if kind == "zstd":
        try:
            return bytes(_cramjam().zstd.decompress(data))
        except CaptureError:
            raise
        except Exception as e:
            raise CaptureError(f"corrupt zstd stream ({e})", None, where="file") from None
    # Brotli has no magic; apitrace tries it on whatever is not one of the others.
    try:
        return bytes(_cramjam().brotli.decompress(data))
    except CaptureError:
        raise
    except Exception:
        raise CaptureError("not an apitrace capture (no Snappy, gzip or zstd magic, and not "
                           "a Brotli stream)", 0, where="file") from None
