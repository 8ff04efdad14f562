"""GL points (GL 1.5 §3.3, non-antialiased): the size rounds to an integer; an odd-sized
point is centred on the pixel centre floor(x) + 1/2, an even-sized one on the pixel corner
floor(x + 1/2); the square covers size x size pixels. piglit's gl-1.0-spot-light draws
3-pixel points at integer positions (tests/captures/spot-light), where a square centred on
the vertex would tie."""
from __future__ import annotations

import numpy as np
import pytest

import tracevm.api as tv


def _points(size: float, pts) -> np.ndarray:
    verts = "\n".join(f"glVertex2f({x}, {y});" for x, y in pts)
    text = f"""
tvRenderTarget(16, 16);
glMatrixMode(GL_PROJECTION);
glOrtho(0.0, 16.0, 0.0, 16.0, -1.0, 1.0);
glPointSize({size});
glBegin(GL_POINTS);
{verts}
glEnd();
"""
    img = tv.run(tv.loads(text)).image[:, :, 0]
    return np.argwhere(img[::-1] > 0)        # (y, x) in window coordinates, bottom row 0


@pytest.mark.parametrize("size, x, expect", [
    (3.0, 5.0, [4, 5, 6]),        # odd: centre 5.5 -> pixels 4, 5, 6
    (3.0, 5.9, [4, 5, 6]),
    (1.0, 5.0, [5]),              # the pixel floor(x)
    (2.0, 5.0, [4, 5]),           # even: centre floor(5.5) = 5 -> pixels 4, 5
    (2.0, 5.6, [5, 6]),           # centre floor(6.1) = 6
    (2.6, 5.0, [4, 5, 6]),        # rounds to 3
])
def test_point_pixels(size, x, expect):
    got = _points(size, [(x, 8.0)])
    assert sorted(set(got[:, 1])) == expect


def test_point_rows_follow_the_same_rule():
    got = _points(3.0, [(8.0, 0.0)])
    assert sorted(set(got[:, 0])) == [0, 1]      # rows -1, 0, 1: -1 is off the target
