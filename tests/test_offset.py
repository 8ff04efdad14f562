"""Depth offset (GL 1.5 §3.5.5; DX7 ZBIAS), hand-computed: o = m factor + r units with
r = 1 / (2^24 - 1), per polygon mode, and ZBIAS as -1 r a step."""
from __future__ import annotations

import numpy as np
import pytest

import tracevm.api as tv
from tracevm.backends.numpy_backend import NumpyBackend
from tracevm.pipeline.offset import MRD

R = 1.0 / (2 ** 24 - 1)


def _depth(src):
    nb = NumpyBackend()
    res = tv.run(tv.loads(src, "<off>"), backend=nb)
    assert not res.warnings, res.warnings
    return nb._fb().depth


GL = """
tvRenderTarget(8, 8);
glMatrixMode(GL_PROJECTION); glLoadIdentity(); glOrtho(0, 8, 0, 8, 0, -1);
glMatrixMode(GL_MODELVIEW); glLoadIdentity();
glEnable(GL_DEPTH_TEST); glDepthFunc(GL_ALWAYS);
%s
glBegin(GL_QUADS); glVertex3f(0, 0, %s); glVertex3f(8, 0, %s); glVertex3f(8, 8, %s); glVertex3f(0, 8, %s); glEnd();
"""


def test_units_alone_on_a_flat_polygon():
    # glOrtho(.., 0, -1) maps object z to window z directly: z = 0.5 everywhere, m = 0
    d = _depth(GL % ("glEnable(GL_POLYGON_OFFSET_FILL); glPolygonOffset(3.0, -5.0);",
                     0.5, 0.5, 0.5, 0.5))
    assert MRD == R
    assert np.allclose(d, np.float32(0.5 - 5 * R), atol=0, rtol=0) or (d == np.float32(0.5 - 5 * R)).all()


def test_the_slope_term_on_a_tilted_polygon():
    # z from 0.25 at x = 0 to 0.75 at x = 8: dz/dx = 1/16 per pixel, dz/dy = 0 -> m = 1/16
    d = _depth(GL % ("glEnable(GL_POLYGON_OFFSET_FILL); glPolygonOffset(2.0, 1.0);",
                     0.25, 0.75, 0.75, 0.25))
    x = np.arange(8) + 0.5
    want = 0.25 + x / 16.0 + 2.0 / 16.0 + R
    np.testing.assert_allclose(d[4], want, atol=2e-7)


def test_the_offset_applies_per_polygon_mode_only():
    # FILL offset enabled but the polygon drawn as lines: no offset (GL 1.5 §3.5.5)
    src = GL % ("glEnable(GL_POLYGON_OFFSET_FILL); glPolygonOffset(0.0, -1000.0);"
                "glPolygonMode(GL_FRONT_AND_BACK, GL_LINE);", 0.5, 0.5, 0.5, 0.5)
    d = _depth(src)
    assert set(np.unique(d).tolist()) <= {1.0, np.float32(0.5)}
    d = _depth(src.replace("GL_POLYGON_OFFSET_FILL", "GL_POLYGON_OFFSET_LINE"))
    assert np.float32(0.5 - 1000 * R) in set(np.unique(d).tolist())
    # clamped to [0, 1]
    d = _depth(GL % ("glEnable(GL_POLYGON_OFFSET_FILL); glPolygonOffset(0.0, 1e9);",
                     0.5, 0.5, 0.5, 0.5))
    assert (d == 1.0).all()


@pytest.mark.parametrize("zbias", [0, 1, 16])
def test_d3d_zbias_is_one_resolvable_difference_a_step_toward_the_viewer(zbias):
    src = f"""
tvRenderTarget(8, 8);
pd3dDevice->SetRenderState(D3DRENDERSTATE_ZFUNC, D3DCMP_ALWAYS);
pd3dDevice->SetRenderState(D3DRENDERSTATE_ZBIAS, {zbias});
D3DTLVERTEX q[] = {{ {{0, 0, 0.5, 1, 0xFFFFFFFF, 0, 0, 0}}, {{8, 0, 0.5, 1, 0xFFFFFFFF, 0, 0, 0}},
                    {{0, 8, 0.5, 1, 0xFFFFFFFF, 0, 0, 0}}, {{8, 8, 0.5, 1, 0xFFFFFFFF, 0, 0, 0}} }};
pd3dDevice->DrawPrimitive(D3DPT_TRIANGLESTRIP, D3DFVF_XYZRHW | D3DFVF_DIFFUSE | D3DFVF_SPECULAR | D3DFVF_TEX1, q, 4, 0);
"""
    d = _depth(src)
    assert (d == np.float32(0.5 - zbias * R)).all()
