"""The event-stream grammar of apitrace's docs/FORMAT.markdown, value type by value type
and version by version, on hand-encoded streams (the corpus covers what real GL captures
hold; wide strings and repr values, for instance, come from other APIs)."""
from __future__ import annotations

import struct

import numpy as np

import pytest

from tracevm.capture.container import CaptureError
from tracevm.capture.reader import (FLAG_FAKE, FLAG_INCOMPLETE, Bitmask, Blob, Enum, Float32,
                                    Pointer, Repr, Struct, WString, parse)


def u(v: int) -> bytes:
    out = bytearray()
    while True:
        b, v = v & 0x7F, v >> 7
        out.append(b | (0x80 if v else 0))
        if not v:
            return bytes(out)


def s(text: str) -> bytes:
    b = text.encode()
    return u(len(b)) + b


def header(version=6) -> bytes:
    if version >= 6:
        return u(6) + u(6) + s("process.name") + s("/usr/bin/app") + s("")
    return u(version)


def call(sig_id, name, argnames, args, ret=None, first=True, version=6, flags=None, no=0):
    """enter (thread 0, signature, args) + leave (return value)."""
    e = b"\x00" + (u(0) if version >= 4 else b"") + u(sig_id)
    if first:
        e += s(name) + u(len(argnames)) + b"".join(s(a) for a in argnames)
    if flags is not None:
        e += b"\x05" + u(flags)
    for i, a in enumerate(args):
        e += b"\x01" + u(i) + a
    e += b"\x00"
    leave = b"\x01" + u(no) + ((b"\x02" + ret) if ret is not None else b"") + b"\x00"
    return e + leave


ENUM_SIG = b"\x09" + u(0) + u(2) + s("GL_ZERO") + b"\x04" + u(0) + s("GL_TEXTURE_2D") + b"\x04" + u(0xDE1)


def test_every_value_type():
    vals = [
        b"\x00",                                   # null
        b"\x01", b"\x02",                          # false, true
        b"\x03" + u(5), b"\x04" + u(300),          # -5, 300
        b"\x05" + struct.pack("<f", 0.1),          # float
        b"\x06" + struct.pack("<d", 0.1),          # double
        b"\x07" + s("héllo"),                      # string
        b"\x08" + u(3) + b"\x01\x02\x03",          # blob
        ENUM_SIG + b"\x04" + u(0xDE1),             # enum (defined on first use)
        b"\x0a" + u(0) + u(2) + s("GL_COLOR_BUFFER_BIT") + u(0x4000) + s("GL_DEPTH_BUFFER_BIT")
        + u(0x100) + u(0x4100),                    # bitmask
        b"\x0b" + u(2) + b"\x04" + u(1) + b"\x04" + u(2),      # array
        b"\x0c" + u(0) + s("POINT") + u(2) + s("x") + s("y") + b"\x04" + u(3) + b"\x03" + u(4),
        b"\x0d" + u(0xDEADBEEF),                   # opaque pointer
        b"\x0e" + b"\x07" + s("GL_ONE") + b"\x04" + u(1),      # repr (human, machine)
        b"\x0f" + u(2) + u(0x263A) + u(0x41),      # wide string
    ]
    names = [f"a{i}" for i in range(len(vals))]
    p = parse(header() + call(0, "f", names, vals))
    (c,) = list(p)
    a = c.args
    assert a[0] is None and a[1] is False and a[2] is True
    assert a[3] == -5 and a[4] == 300
    assert isinstance(a[5], Float32) and a[5] == struct.unpack("<f", struct.pack("<f", 0.1))[0]
    assert a[6] == 0.1 and not isinstance(a[6], Float32)
    assert a[7] == "héllo"
    assert isinstance(a[8], Blob) and bytes(a[8]) == b"\x01\x02\x03"
    assert isinstance(a[9], Enum) and a[9].name == "GL_TEXTURE_2D" and a[9].value == 0xDE1
    assert isinstance(a[10], Bitmask) and a[10].names() == ["GL_COLOR_BUFFER_BIT", "GL_DEPTH_BUFFER_BIT"]
    assert a[11] == [1, 2]
    assert isinstance(a[12], Struct) and a[12].sig.name == "POINT" and a[12].members == [3, -4]
    assert isinstance(a[13], Pointer) and int(a[13]) == 0xDEADBEEF
    assert isinstance(a[14], Repr) and a[14].human == "GL_ONE" and a[14].machine == 1
    assert isinstance(a[15], WString) and a[15] == "\u263aA"
    assert p.properties == {"process.name": "/usr/bin/app"}


def test_signatures_are_defined_once_and_referred_to_by_id():
    body = (call(7, "glEnable", ["cap"], [ENUM_SIG + b"\x04" + u(0xDE1)], no=0)
            + call(7, "", [], [b"\x09" + u(0) + b"\x04" + u(0)], first=False, no=1))
    calls = list(parse(header() + body))
    assert [c.name for c in calls] == ["glEnable", "glEnable"]
    assert [c.args[0].name for c in calls] == ["GL_TEXTURE_2D", "GL_ZERO"]
    assert [c.no for c in calls] == [0, 1]


def test_fake_flag_and_return_value():
    (c,) = parse(header() + call(0, "glGenLists", ["range"], [b"\x04" + u(1)], ret=b"\x04" + u(5),
                                 flags=1))
    assert c.flags & FLAG_FAKE and c.ret == 5


@pytest.mark.parametrize("version", [0, 1, 2, 3, 4, 5])
def test_older_versions(version):
    """< 6: no semantic version or properties; < 4: no thread in the enter event; < 3: an
    enum signature holds one name and value and the value is not repeated."""
    if version >= 3:
        arg = ENUM_SIG + b"\x04" + u(0xDE1)
    else:
        arg = b"\x09" + u(0) + s("GL_TEXTURE_2D") + b"\x04" + u(0xDE1)
    (c,) = parse(header(version) + call(0, "glEnable", ["cap"], [arg], version=version))
    assert c.args[0].name == "GL_TEXTURE_2D" and c.args[0].value == 0xDE1


def test_backtrace_detail_is_skipped():
    frame = u(0) + b"\x01" + s("libapp.so") + b"\x02" + s("main") + b"\x04" + u(12) + b"\x00"
    e = (b"\x00" + u(0) + u(0) + s("glFlush") + u(0) + b"\x04" + u(2) + frame + u(0) + b"\x00"
         + b"\x01" + u(0) + b"\x00")
    (c,) = parse(header() + e)
    assert c.name == "glFlush"


def test_missing_leave_event_keeps_the_call_incomplete():
    e = b"\x00" + u(0) + u(0) + s("glXSwapBuffers") + u(0) + b"\x00"
    (c,) = parse(header() + e)
    assert c.flags & FLAG_INCOMPLETE


@pytest.mark.parametrize("stream, message", [
    (u(7) + u(7), "unknown apitrace format version 7"),
    (header() + b"\x02", "unknown event type 2"),
    (header() + b"\x00" + u(0) + u(0) + s("f") + u(1) + s("a") + b"\x01" + u(0) + b"\x10",
     "unknown value type 16"),
    (header() + b"\x00" + u(0) + u(0) + s("f") + u(1) + s("a") + b"\x01" + u(0) + b"\x08" + u(1 << 40),
     "runs past the end"),
    (header() + b"\x00" + u(0) + u(0) + s("f") + u(1) + s("a") + b"\x01" + u(5) + b"\x04" + u(1) + b"\x00",
     "argument 5 of f, which has 1"),
    (header() + b"\x00" + u(0) + u(0) + s("f") + u(0) + b"\x07",
     "unknown call detail 7 in f"),
    (header() + b"\x01" + u(3) + b"\x00", "leave event for call 3"),
    (header() + b"\x00" + u(0) + u(0) + s("f") + u(1) + s("a") + b"\x01" + u(0)
     + b"\x0b" + u(1) * 1 + (b"\x0b" + u(1)) * 80 + b"\x00", "nested more than 64 deep"),
    (header() + b"\x00" + u(0) + u(0) + s("f") + u(1) + s("a") + b"\x01" + u(0) + b"\x04" + b"\xff" * 12,
     "more than 64 bits"),
])
def test_malformed_streams(stream, message):
    with pytest.raises(CaptureError) as e:
        list(parse(stream))
    assert message in e.value.message
    assert e.value.offset is not None


def _gl_enum_sig() -> bytes:
    """One enum signature holding the names these hand-made captures use (as the GL tracer's
    first GLenum brings all of them)."""
    names = [("GL_TEXTURE_2D", 0x0DE1), ("GL_RGB", 0x1907), ("GL_UNSIGNED_BYTE", 0x1401),
             ("GL_TRIANGLES", 0x0004), ("GL_UNSIGNED_SHORT", 0x1403), ("GL_FLOAT", 0x1406),
             ("GL_VERTEX_ARRAY", 0x8074), ("GL_UNPACK_ALIGNMENT", 0x0CF5),
             ("GL_COLOR_BUFFER_BIT", 0x4000)]
    return u(len(names)) + b"".join(s(n) + b"\x04" + u(v) for n, v in names)


def _enum(value: int, first=False) -> bytes:
    return b"\x09" + u(0) + (_gl_enum_sig() if first else b"") + b"\x04" + u(value)


def test_import_strips_row_padding_and_keeps_indices():
    """glTexImage2D of a 2x2 GL_RGB GL_UNSIGNED_BYTE image under the default
    GL_UNPACK_ALIGNMENT of 4: each 6-byte row is padded to 8 in the recorded blob; the
    imported array is tight. glDrawElements' client-memory indices become an array too, and
    the imported trace draws from them."""
    from tracevm.capture.importer import import_payload
    import tracevm.api as tv
    rows = bytes([255, 0, 0, 0, 255, 0]) + b"\xee\xee" + bytes([0, 0, 255, 255, 255, 255]) + b"\xee\xee"
    verts = struct.pack("<6f", -1, -1, 1, -1, -1, 1)
    idx = struct.pack("<3H", 0, 1, 2)
    body = b"".join([
        call(0, "glViewport", ["x", "y", "width", "height"],
             [b"\x04" + u(0), b"\x04" + u(0), b"\x04" + u(8), b"\x04" + u(8)], flags=1, no=0),
        call(1, "glTexImage2D", ["target", "level", "internalformat", "width", "height",
                                 "border", "format", "type", "pixels"],
             [_enum(0x0DE1, first=True), b"\x04" + u(0), _enum(0x1907), b"\x04" + u(2),
              b"\x04" + u(2), b"\x04" + u(0), _enum(0x1907), _enum(0x1401),
              b"\x08" + u(len(rows)) + rows], no=1),
        call(2, "glEnableClientState", ["array"], [_enum(0x8074)], no=2),
        call(3, "glVertexPointer", ["size", "type", "stride", "pointer"],
             [b"\x04" + u(2), _enum(0x1406), b"\x04" + u(0), b"\x08" + u(len(verts)) + verts],
             flags=1, no=3),
        call(4, "glDrawElements", ["mode", "count", "type", "indices"],
             [_enum(0x0004), b"\x04" + u(3), _enum(0x1403), b"\x08" + u(len(idx)) + idx], no=4),
    ])
    res = import_payload(header() + body, "hand.npz")
    assert not res.warnings and res.size == (8, 8)
    tex = [a for a in res.arrays.values() if a.dtype == np.uint8]
    assert len(tex) == 1 and list(tex[0]) == [255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255]
    ind = [a for a in res.arrays.values() if a.dtype == np.uint16]
    assert len(ind) == 1 and list(ind[0]) == [0, 1, 2]
    trace = tv.loads(res.text, "hand.tvtrace")
    trace.arrays = {"hand.npz": res.arrays}
    img = tv.run(trace).image
    # the lower-left triangle of the viewport is drawn (white: no texturing enabled)
    assert img[7, 0, :3].tolist() == [255, 255, 255] and img[0, 7, :3].tolist() == [0, 0, 0]
