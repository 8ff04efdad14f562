"""The stencil buffer, both APIs (GL 1.5 §4.1.5; DX7 stencil states): the vectorised stage
against the scalar model for every function x operation x mask, hand-computed traces,
the clear rules and the GL errors."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

import tracevm.api as tv
from tracevm.backends.numpy_backend import NumpyBackend
from tracevm.pipeline.drawcall import RasterState
from tracevm.pipeline.stencil import stencil_stage

import refmodel as ref

FUNCS = ("never", "less", "equal", "lequal", "greater", "notequal", "gequal", "always")
OPS = ("keep", "zero", "replace", "incr_sat", "decr_sat", "invert", "incr_wrap", "decr_wrap")


@pytest.mark.parametrize("func", FUNCS)
def test_every_function_and_operation_against_the_reference_model(func):
    stored = np.array([0, 1, 2, 127, 128, 200, 254, 255, 0x5A, 0xA5], np.uint8)
    dpass = np.array([True, False] * 5)
    for op, (ref_v, mask, wm) in itertools.product(OPS, ((0, 0xFF, 0xFF), (128, 0xF0, 0x0F),
                                                         (255, 0x3C, 0xFF), (7, 0x01, 0xC3))):
        rs = RasterState(stencil_test=True, stencil_func=func, stencil_ref=ref_v,
                         stencil_mask=mask, stencil_write_mask=wm, stencil_fail=op,
                         stencil_zfail=OPS[(OPS.index(op) + 2) % 8],
                         stencil_zpass=OPS[(OPS.index(op) + 5) % 8])
        new, ok = stencil_stage(rs, stored, None, dpass)
        for k in range(stored.size):
            want = ref.stencil_fragment(int(stored[k]), func, ref_v, mask, wm, rs.stencil_fail,
                                        rs.stencil_zfail, rs.stencil_zpass, bool(dpass[k]))
            assert (int(new[k]), bool(ok[k])) == want, (func, op, k)


def test_fragments_the_alpha_test_discarded_leave_the_stencil_alone():
    rs = RasterState(stencil_test=True, stencil_zpass="replace", stencil_ref=9)
    stored = np.array([1, 2, 3], np.uint8)
    new, ok = stencil_stage(rs, stored, np.array([True, False, True]), None)
    assert new.tolist() == [9, 2, 9] and ok.tolist() == [True, False, True]


def _d3d(states, draws=1, clear_stencil=None):
    cs = "" if clear_stencil is None else (
        f"pd3dDevice->Clear(0, NULL, D3DCLEAR_STENCIL, 0, 1.0, {clear_stencil});")
    quad = ("D3DTLVERTEX q[] = { {0, 0, 0.5, 1, 0xFFFF0000, 0, 0, 0}, {8, 0, 0.5, 1, 0xFFFF0000, 0, 0, 0},"
            " {0, 8, 0.5, 1, 0xFFFF0000, 0, 0, 0}, {8, 8, 0.5, 1, 0xFFFF0000, 0, 0, 0} };")
    draw = ("pd3dDevice->DrawPrimitive(D3DPT_TRIANGLESTRIP, D3DFVF_XYZRHW | D3DFVF_DIFFUSE | "
            "D3DFVF_SPECULAR | D3DFVF_TEX1, q, 4, 0);\n")
    return (f"tvRenderTarget(8, 8);\n{cs}\n{quad}\n"
            "pd3dDevice->SetRenderState(D3DRENDERSTATE_ZENABLE, FALSE);\n"
            "pd3dDevice->SetRenderState(D3DRENDERSTATE_STENCILENABLE, TRUE);\n"
            + states + "\n" + draw * draws)


@pytest.mark.parametrize("op, start, draws, want", [
    ("D3DSTENCILOP_INCR", 254, 3, 1),          # wraps: 255, 0, 1
    ("D3DSTENCILOP_INCRSAT", 254, 3, 255),     # saturates
    ("D3DSTENCILOP_DECR", 1, 3, 254),          # wraps: 0, 255, 254
    ("D3DSTENCILOP_DECRSAT", 1, 3, 0),
    ("D3DSTENCILOP_INVERT", 0x5A, 1, 0xA5),
    ("D3DSTENCILOP_REPLACE", 3, 1, 0x42),
    ("D3DSTENCILOP_ZERO", 77, 1, 0),
    ("D3DSTENCILOP_KEEP", 77, 2, 77),
])
def test_d3d_operations_hand_computed(op, start, draws, want):
    src = _d3d(f"pd3dDevice->SetRenderState(D3DRENDERSTATE_STENCILPASS, {op});\n"
               "pd3dDevice->SetRenderState(D3DRENDERSTATE_STENCILREF, 0x42);", draws, start)
    nb = NumpyBackend()
    res = tv.run(tv.loads(src, "<st>"), backend=nb)
    assert not res.warnings
    assert (nb.read_stencil() == want).all()


def test_d3d_clear_ignores_the_write_mask_and_the_test_masks():
    src = _d3d("pd3dDevice->SetRenderState(D3DRENDERSTATE_STENCILWRITEMASK, 0x0F);\n"
               "pd3dDevice->SetRenderState(D3DRENDERSTATE_STENCILMASK, 0xF0);\n"
               "pd3dDevice->SetRenderState(D3DRENDERSTATE_STENCILREF, 0x3F);\n"
               "pd3dDevice->SetRenderState(D3DRENDERSTATE_STENCILFUNC, D3DCMP_EQUAL);\n"
               "pd3dDevice->SetRenderState(D3DRENDERSTATE_STENCILPASS, D3DSTENCILOP_INVERT);\n"
               "pd3dDevice->Clear(0, NULL, D3DCLEAR_STENCIL, 0, 1.0, 0x36);", 1)
    nb = NumpyBackend()
    res = tv.run(tv.loads(src, "<st2>"), backend=nb)
    # the clear wrote 0x36 whole; (0x3F & 0xF0) == (0x36 & 0xF0): the test passes, INVERT
    # gives 0xC9, of which the write mask keeps the low nibble: 0x30 | 0x09 = 0x39
    assert (nb.read_stencil() == 0x39).all()
    assert tuple(res.image[4, 4]) == (255, 0, 0, 255)


def test_gl_stencil_clear_honours_the_write_mask_and_errors():
    src = """
tvRenderTarget(4, 4);
glClearStencil(0xFF); glClear(GL_STENCIL_BUFFER_BIT);
glStencilMask(0x0F); glClearStencil(0x00); glClear(GL_STENCIL_BUFFER_BIT);
glStencilFunc(GL_ONE, 0, 0xFF);
glStencilOp(GL_KEEP, GL_KEEP, GL_INCR_WRAP_EXT);
glStencilOp(GL_KEEP, GL_ALWAYS, GL_KEEP);
"""
    nb = NumpyBackend()
    res = tv.run(tv.loads(src, "<gst>"), backend=nb)
    assert (nb.read_stencil() == 0xF0).all()
    msgs = [w.message for w in res.warnings]
    assert len(msgs) == 2 and all("GL_INVALID_ENUM" in m for m in msgs)


def test_gl_stencil_reference_is_clamped():
    src = """
tvRenderTarget(4, 4);
glEnable(GL_STENCIL_TEST);
glStencilFunc(GL_ALWAYS, 1000, 0xFF); glStencilOp(GL_KEEP, GL_KEEP, GL_REPLACE);
glBegin(GL_QUADS); glVertex2f(-1, -1); glVertex2f(1, -1); glVertex2f(1, 1); glVertex2f(-1, 1); glEnd();
"""
    nb = NumpyBackend()
    tv.run(tv.loads(src, "<clamp>"), backend=nb)
    assert (nb.read_stencil() == 255).all()
