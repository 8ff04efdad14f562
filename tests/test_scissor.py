"""The GL scissor test (GL 1.5 §4.1.2) applies to draws as well as to clears: fragments
outside the box (window coordinates, bottom-left origin) are discarded. Found by piglit's
gl-1.0-scissor-polygon capture (tests/captures/scissor-polygon.trace)."""
from __future__ import annotations

import numpy as np

import tracevm.api as tv

TRACE = """
tvRenderTarget(64, 32);
glClearColor(0.0, 0.0, 0.0, 1.0);
glClear(GL_COLOR_BUFFER_BIT);
glEnable(GL_SCISSOR_TEST);
glScissor(10, 4, 20, 8);
glColor3f(1.0, 1.0, 1.0);
glBegin(GL_QUADS);
glVertex2f(-1.0, -1.0); glVertex2f(1.0, -1.0); glVertex2f(1.0, 1.0); glVertex2f(-1.0, 1.0);
glEnd();
SwapBuffers();
glDisable(GL_SCISSOR_TEST);
glBegin(GL_QUADS);
glVertex2f(-1.0, -1.0); glVertex2f(1.0, -1.0); glVertex2f(1.0, 1.0); glVertex2f(-1.0, 1.0);
glEnd();
SwapBuffers();
"""


def test_scissor_box_limits_draws():
    res = tv.run(tv.loads(TRACE))
    img = res.frames[0][:, :, 0]
    want = np.zeros((32, 64), np.uint8)
    # window rows 4..11 are screen rows 32-12 .. 32-5 (top row first)
    want[32 - 12:32 - 4, 10:30] = 255
    assert (img == want).all()
    assert (res.frames[1][:, :, 0] == 255).all()   # disabled again: the whole target


def test_scissor_on_mesa_agrees():
    import pytest
    from tracevm.backends.gl_backend import gl_available
    ok, why = gl_available("auto")
    if not ok:
        pytest.skip(why)
    a = tv.run(tv.loads(TRACE)).frames
    b = tv.run(tv.loads(TRACE), backend="gl").frames
    assert all((x[:, :, :3] == y[:, :, :3]).all() for x, y in zip(a, b))
