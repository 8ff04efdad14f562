"""glMaterial between glBegin and glEnd changes the material of the vertices that follow
(GL 1.5 §2.7), as piglit's gl-1.0-dlist-materials checks (tests/captures/dlist-materials):
each vertex is lit with the material in force when it was sent."""
from __future__ import annotations

import numpy as np
import pytest

import tracevm.api as tv

TRACE = """
tvRenderTarget(40, 20);
glEnable(GL_LIGHTING);
glEnable(GL_LIGHT0);
glLightfv(GL_LIGHT0, GL_AMBIENT, {1.0, 1.0, 1.0, 1.0});
glLightfv(GL_LIGHT0, GL_DIFFUSE, {0.0, 0.0, 0.0, 1.0});
glLightfv(GL_LIGHT0, GL_SPECULAR, {0.0, 0.0, 0.0, 1.0});
glLightModelfv(GL_LIGHT_MODEL_AMBIENT, {0.0, 0.0, 0.0, 1.0});
glMaterialfv(GL_FRONT_AND_BACK, GL_AMBIENT, {0.0, 0.0, 0.0, 1.0});
glMaterialfv(GL_FRONT_AND_BACK, GL_DIFFUSE, {0.0, 0.0, 0.0, 1.0});
glShadeModel(GL_FLAT);
glBegin(GL_TRIANGLE_STRIP);
glNormal3f(0.0, 0.0, 1.0);
glVertex2f(-1.0, -1.0);
glVertex2f(-1.0, 1.0);
glMaterialfv(GL_FRONT_AND_BACK, GL_AMBIENT, {1.0, 0.0, 0.0, 1.0});
glVertex2f(0.0, -1.0);
glVertex2f(0.0, 1.0);
glMaterialfv(GL_FRONT_AND_BACK, GL_AMBIENT, {0.0, 1.0, 0.0, 1.0});
glVertex2f(1.0, -1.0);
glVertex2f(1.0, 1.0);
glEnd();
"""


def _expected():
    # flat shading takes the last vertex of each triangle (GL 1.5 table 2.8): triangles 0, 1
    # end at vertices 2, 3 (red material), 2, 3 at vertices 4, 5 (green); ambient 1 * a_cm
    want = np.zeros((20, 40, 3), np.uint8)
    want[:, :20] = (255, 0, 0)
    want[:, 20:] = (0, 255, 0)
    return want


def test_numpy():
    img = tv.run(tv.loads(TRACE)).image[:, :, :3]
    assert (img == _expected()).all()


def test_mesa():
    from tracevm.backends.gl_backend import gl_available
    ok, why = gl_available("auto")
    if not ok:
        pytest.skip(why)
    img = tv.run(tv.loads(TRACE), backend="gl").image[:, :, :3]
    assert (img == _expected()).all()
