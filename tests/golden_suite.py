"""A generated golden suite with deliberate failures, for the tests of ``tracevm test -j``,
``--dask``, the result cache and the pytest plugin under pytest-xdist.

``make_suite(root)`` writes ``root/suite/``: small GL traces (16x16), one that includes a
file and loads a PNG from a subfolder, a nested folder with its own expectations; records
the goldens (``--update --add``), then breaks some on purpose:

* ``solid_1``: its exact golden PNG altered (fails: the PNG no longer matches the sha256);
* ``solid_2``: a max_abs entry whose golden is off by 9 on a block (fails);
* ``bad_syntax``: a syntax error (error, with a caret);
* ``short``: a ``call.N`` entry past its end (error);
* ``broken``: marked broken, with a wrong sha256 (xfail);
* ``textured`` (exact and rms, and a skip entry) and ``nested/deep_0`` pass.
"""
from __future__ import annotations

import io
import os

import numpy as np

SETUP = """\
glMatrixMode(GL_PROJECTION);
glLoadIdentity();
glOrtho(0, 1, 0, 1, -1, 1);
glMatrixMode(GL_MODELVIEW);
glLoadIdentity();
"""

SOLID = """\
tvRenderTarget(16, 16);
#include "common.inc"
glClearColor(0.0, 0.0, 0.25, 1.0);
glClear(GL_COLOR_BUFFER_BIT);
glBegin(GL_TRIANGLES);
glColor4f({r}, {g}, {b}, 1.0);
glVertex2f(0, 0); glVertex2f(1, 0); glVertex2f({x}, 1);
glEnd();
SwapBuffers();
"""

TEXTURED = """\
tvRenderTarget(16, 16);
#include "common.inc"
glBindTexture(GL_TEXTURE_2D, 1);
glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA, 4, 4, 0, GL_RGBA, GL_UNSIGNED_BYTE, tvImage("tex/checker.png"));
glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
glEnable(GL_TEXTURE_2D);
glBegin(GL_QUADS);
glTexCoord2f(0, 0); glVertex2f(0, 0);  glTexCoord2f(1, 0); glVertex2f(1, 0);
glTexCoord2f(1, 1); glVertex2f(1, 1);  glTexCoord2f(0, 1); glVertex2f(0, 1);
glEnd();
SwapBuffers();
"""


def checker_png(path: str, c0=(255, 0, 0, 255), c1=(255, 255, 255, 255)) -> None:
    from PIL import Image

    a = np.zeros((4, 4, 4), np.uint8)
    for y in range(4):
        for x in range(4):
            a[y, x] = c0 if (x + y) % 2 else c1
    os.makedirs(os.path.dirname(path), exist_ok=True)
    Image.fromarray(a, "RGBA").save(path)


def make_suite(root) -> str:
    """Write the suite under ``root/suite`` and record it; returns the folder (relative
    to ``root``, which must be the current directory)."""
    from tracevm.tools import imagecmp, testrun

    base = os.path.join(str(root), "suite")
    os.makedirs(os.path.join(base, "nested"), exist_ok=True)
    for folder in (base, os.path.join(base, "nested")):
        with open(os.path.join(folder, "common.inc"), "w") as f:
            f.write(SETUP)
    for k in range(4):
        with open(os.path.join(base, f"solid_{k}.trace"), "w") as f:
            f.write(SOLID.format(r=0.2 + 0.2 * k, g=0.5, b=1.0 - 0.2 * k, x=0.25 * k))
    with open(os.path.join(base, "nested", "deep_0.trace"), "w") as f:
        f.write(SOLID.format(r=1.0, g=1.0, b=0.0, x=0.5))
    with open(os.path.join(base, "textured.trace"), "w") as f:
        f.write(TEXTURED)
    checker_png(os.path.join(base, "tex", "checker.png"))
    with open(os.path.join(base, "expectations.toml"), "w") as f:
        f.write('# the generated suite\n'
                '["solid_2.trace"]\n'
                'frame.last = { mode = "max_abs", limit = 2, max_pixels = 3 }\n'
                '["textured.trace"]\n'
                'frame.last = { mode = "exact" }\n'
                'frame.0 = { mode = "rms", limit = 0.5 }\n')
    out = io.StringIO()
    run = testrun.run_tests(["suite"], update=True, add_missing=True, stream=out, tty=False)
    assert run.ok, out.getvalue()
    # the deliberate failures
    with open(os.path.join(base, "bad_syntax.trace"), "w") as f:
        f.write("tvRenderTarget(16, 16);\nglBegin(GL_TRIANGLES;\n")
    for name in ("short", "broken"):
        with open(os.path.join(base, f"{name}.trace"), "w") as f:
            f.write(SOLID.format(r=0.5, g=0.5, b=0.5, x=0.5))
    path = os.path.join(base, "expectations.toml")
    text = open(path).read()
    text = text.replace('frame.0 = { mode = "rms", limit = 0.5 }',
                        'frame.0 = { mode = "rms", limit = 0.5 }\n'
                        'frame.7 = { mode = "exact", skip = "not recorded on purpose" }')
    text += ('\n["bad_syntax.trace"]\n'
             '\n["short.trace"]\ncall.999 = { mode = "exact" }\n'
             '\n["broken.trace"]\nbroken = "a known difference"\n'
             'frame.0 = { mode = "exact", sha256 = "00" }\n')
    with open(path, "w") as f:
        f.write(text)
    g = os.path.join(base, "golden", "solid_1.frame.last.png")
    a = imagecmp.load_png(g)
    a[2:6, 2:6, 1] ^= 0x40
    imagecmp.save_png(g, a)
    g = os.path.join(base, "golden", "solid_2.frame.last.png")
    a = imagecmp.load_png(g)
    a[8:12, 4:12, 0] = np.clip(a[8:12, 4:12, 0].astype(int) + 9, 0, 255).astype(np.uint8)
    imagecmp.save_png(g, a)
    return "suite"


# the statuses the suite gives (entry name -> status), whoever runs it
EXPECTED = {
    "suite/solid_0.trace::frame.last": "pass",
    "suite/solid_1.trace::frame.last": "fail",
    "suite/solid_2.trace::frame.last": "fail",
    "suite/solid_3.trace::frame.last": "pass",
    "suite/broken.trace::frame.0": "xfail",
    "suite/textured.trace::frame.last": "pass",
    "suite/textured.trace::frame.0": "pass",
    "suite/textured.trace::frame.7": "skip",
    "suite/bad_syntax.trace::frame.last": "error",
    "suite/short.trace::call.999": "error",
    "suite/nested/deep_0.trace::frame.last": "pass",
}
