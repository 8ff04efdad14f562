"""glCopyTexImage2D / glCopyTexSubImage2D (GL 1.5 §3.8.2): the colour buffer's window
rectangle, bottom row first, becomes the texture image; hand-computed."""
from __future__ import annotations

import tracevm.api as tv

HEAD = """
tvRenderTarget(8, 8);
glClearColor(0, 0, 0, 1); glClear(GL_COLOR_BUFFER_BIT);
glMatrixMode(GL_PROJECTION); glLoadIdentity(); glOrtho(0, 8, 0, 8, -1, 1);
glMatrixMode(GL_MODELVIEW); glLoadIdentity();
glColor3f(1, 0, 0); glBegin(GL_QUADS); glVertex2f(0, 0); glVertex2f(4, 0); glVertex2f(4, 4); glVertex2f(0, 4); glEnd();
glColor3f(0, 0, 1); glBegin(GL_QUADS); glVertex2f(4, 4); glVertex2f(8, 4); glVertex2f(8, 8); glVertex2f(4, 8); glEnd();
GLuint t; glGenTextures(1, &t); glBindTexture(GL_TEXTURE_2D, t);
"""
SHOW = """
glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
glClear(GL_COLOR_BUFFER_BIT);
glEnable(GL_TEXTURE_2D); glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_REPLACE);
glBegin(GL_QUADS); glTexCoord2f(1, 0); glVertex2f(0, 0); glTexCoord2f(0, 0); glVertex2f(8, 0);
glTexCoord2f(0, 1); glVertex2f(8, 8); glTexCoord2f(1, 1); glVertex2f(0, 8); glEnd();
"""


def test_copy_then_draw_mirrored():
    res = tv.run(tv.loads(HEAD + "glCopyTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, 0, 0, 8, 8, 0);" + SHOW, "<c>"))
    assert not res.warnings
    img = res.image
    # red was the bottom-left quarter, blue the top-right: mirrored in s they swap sides
    assert tuple(img[6, 6][:3]) == (255, 0, 0) and tuple(img[1, 1][:3]) == (0, 0, 255)
    assert tuple(img[1, 6][:3]) == (0, 0, 0) and tuple(img[6, 1][:3]) == (0, 0, 0)


def test_luminance_copy_takes_red_and_sub_copies_move_a_rectangle():
    src = HEAD + ("glCopyTexImage2D(GL_TEXTURE_2D, 0, GL_LUMINANCE8, 0, 0, 8, 8, 0);\n"
                  "glCopyTexSubImage2D(GL_TEXTURE_2D, 0, 4, 0, 0, 0, 4, 4);\n") + SHOW
    img = tv.run(tv.loads(src, "<c2>")).image
    # L = R: the red quarter is white, the blue one black. The sub-copy put the red
    # bottom-left quarter also at texels (4..7, 0..3) -- black before -- which the mirrored
    # quad draws at the bottom left
    assert tuple(img[6, 6][:3]) == (255, 255, 255)
    assert tuple(img[6, 1][:3]) == (255, 255, 255)
    assert tuple(img[1, 1][:3]) == (0, 0, 0) and tuple(img[1, 6][:3]) == (0, 0, 0)


def test_copy_errors():
    res = tv.run(tv.loads(HEAD + "glCopyTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, 0, 0, 6, 8, 0);\n"
                          "glCopyTexSubImage2D(GL_TEXTURE_2D, 2, 0, 0, 0, 0, 1, 1);\n", "<ce>"))
    msgs = [w.message for w in res.warnings]
    assert any("GL_INVALID_VALUE" in m for m in msgs) and any("GL_INVALID_OPERATION" in m for m in msgs)


class _Keep:
    """Observer keeping the interpreter-visible arrays a call wrote (the last call's args)."""

    def __init__(self):
        self.args = {}

    def on_call(self, call_no, name, args, span, device):
        if name == "glReadPixels":
            from tracevm.interp.values import deref
            self.args[call_no] = [list(deref(args[-1]).items)]


def test_read_pixels_into_an_array_and_back_as_a_texture():
    src = HEAD + """
GLubyte px[256];
glReadPixels(0, 0, 8, 8, GL_RGBA, GL_UNSIGNED_BYTE, px);
float lum[4];
glReadPixels(3, 3, 2, 2, GL_LUMINANCE, GL_FLOAT, lum);
glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, 8, 8, 0, GL_RGBA, GL_UNSIGNED_BYTE, px);
""" + SHOW
    obs = _Keep()
    res = tv.run(tv.loads(src, "<rp>"), observer=obs)
    assert not res.warnings
    rgba, lum = [v[0] for v in obs.args.values()]
    # bottom row first: pixel (0, 0) is red, pixel (7, 7) (the last) blue
    assert rgba[:4] == [255, 0, 0, 255] and rgba[-4:] == [0, 0, 255, 255]
    # window (3, 3) red, (4, 3) black, (3, 4) black, (4, 4) blue: L = R + G + B
    assert lum == [1.0, 0.0, 0.0, 1.0]
    # the readback uploaded as a texture draws like the copy does
    img = res.image
    assert tuple(img[6, 6][:3]) == (255, 0, 0) and tuple(img[1, 1][:3]) == (0, 0, 255)


def test_read_pixels_needs_room():
    src = HEAD + "GLubyte px[10];\nglReadPixels(0, 0, 8, 8, GL_RGBA, GL_UNSIGNED_BYTE, px);\n"
    import pytest
    with pytest.raises(tv.TraceError, match="writes 256 values; the array holds 10"):
        tv.run(tv.loads(src, "<rp2>"))
