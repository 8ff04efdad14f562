"""GL's scissor test on draws (GL 1.5 §4.1.2): only fragments inside the box are kept,
for triangles, lines and points; the initial box is the whole window."""
from __future__ import annotations

import numpy as np

import tracevm.api as tv

QUAD = "glBegin(GL_QUADS); glVertex2f(-1, -1); glVertex2f(1, -1); glVertex2f(1, 1); glVertex2f(-1, 1); glEnd();\n"


def test_the_box_in_window_coordinates_clips_a_full_screen_quad():
    img = tv.run(tv.loads("tvRenderTarget(16, 16);\nglEnable(GL_SCISSOR_TEST);\n"
                          "glScissor(2, 3, 5, 7);\nglColor3f(1, 0, 0);\n" + QUAD, "<sc>")).image
    red = img[..., 0] == 255
    # window x 2..6, window y 3..9 = screen rows 16-3-7 = 6 .. 12
    want = np.zeros((16, 16), bool)
    want[6:13, 2:7] = True
    assert (red == want).all()


def test_lines_and_the_default_box():
    src = ("tvRenderTarget(16, 16);\nglEnable(GL_SCISSOR_TEST);\nglColor3f(0, 1, 0);\n"
           "glBegin(GL_LINES); glVertex2f(-1, 0.05); glVertex2f(1, 0.05); glEnd();\n")
    full = tv.run(tv.loads(src, "<l>")).image[..., 1] == 255
    assert full.sum() == 16                       # the initial box is the whole window
    cut = tv.run(tv.loads(src.replace("glColor3f", "glScissor(4, 0, 6, 16); glColor3f"), "<l2>")).image
    cols = np.nonzero((cut[..., 1] == 255).any(axis=0))[0]
    assert cols.tolist() == list(range(4, 10))


def test_disabled_scissor_leaves_draws_alone():
    img = tv.run(tv.loads("tvRenderTarget(8, 8);\nglScissor(0, 0, 1, 1);\nglColor3f(1, 1, 1);\n"
                          + QUAD, "<sc0>")).image
    assert (img[..., 0] == 255).all()
