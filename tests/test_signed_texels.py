"""Signed (DUDV) texels read by an ordinary D3D colour argument, against Wine's Windows-run
``test_signed_formats`` expectations (tests/signed_texels.py): per format, per texel and
per channel, on the numpy pipeline -- and on wined3d where Wine is installed."""
from __future__ import annotations

import numpy as np
import pytest

import tracevm.api as tv
from tracevm.backends.wine_env import wine_available
from tracevm.texture.texture import decode_d3d

import signed_texels as stx

CASES = [(f, x, y) for f in stx.CONTENT for y in range(4) for x in range(4)]


@pytest.fixture(scope="module")
def numpy_images():
    return {f: tv.run(tv.loads(stx.trace_text(f), name=f"signed_{f}.trace")).image for f in stx.CONTENT}


@pytest.mark.parametrize("fmt,x,y", CASES, ids=[f"{f}-{x}{y}" for f, x, y in CASES])
@pytest.mark.parametrize("channel", (0, 1, 2), ids=("R=du", "G=dv", "B=L"))
def test_numpy_matches_windows(numpy_images, fmt, x, y, channel):
    got = stx.texel_color(numpy_images[fmt], x, y)[channel]
    want = stx.expected(fmt, x, y)[channel]
    assert abs(got - want) <= stx.SLOP[fmt], (fmt, x, y, channel, got, want)


def test_channel_layout():
    """R = du, G = dv, B = L (1 for V8U8), A = 1; negatives kept; -128 is -1."""
    lvl = decode_d3d("V8U8", np.array([0x8000 | 0x7f]), 1, 1)[:, 0, 0, 0]
    assert lvl[0] == pytest.approx(1.0) and lvl[1] == pytest.approx(-1.0)
    assert lvl[2] == 1.0 and lvl[3] == 1.0
    lvl = decode_d3d("X8L8V8U8", np.array([0x00408180]), 1, 1)[:, 0, 0, 0]
    assert lvl[0] == pytest.approx(-1.0) and lvl[1] == pytest.approx(-127 / 127)
    assert lvl[2] == pytest.approx(0x40 / 255) and lvl[3] == 1.0


@pytest.mark.parametrize("field,value", [(0x0f, 127), (0x11, -120), (0x10, -128), (0x01, 8),
                                         (0x1f, -8), (0x00, 0)])
def test_l6v5u5_widening(field, value):
    """5-bit du widened to 8 bits before the b / 127 rule (texture._widen5)."""
    lvl = decode_d3d("L6V5U5", np.array([field]), 1, 1)[:, 0, 0, 0]
    assert lvl[0] == pytest.approx(max(value / 127, -1.0))


@pytest.mark.skipif(not wine_available()[0], reason=f"wine: {wine_available()[1]}")
def test_wined3d_matches_windows():
    """wined3d draws the same test within its slop (X8L8V8U8 with its (2b+1)/255 decode,
    wine_defects.X8L8V8U8_DECODE, stays inside the slop of 1)."""
    bad = []
    for f in stx.CONTENT:
        img = tv.run(tv.loads(stx.trace_text(f), name=f"signed_{f}.trace"), backend="wine").image
        for y in range(4):
            for x in range(4):
                got, want = stx.texel_color(img, x, y), stx.expected(f, x, y)
                if max(abs(a - b) for a, b in zip(got, want)) > stx.SLOP[f]:
                    bad.append((f, x, y, got, want))
    assert not bad, bad
