"""The gl backend whatever imported OpenGL first, with PyOpenGL 3.1 and 4.x.

PyOpenGL binds its platform when ``OpenGL.platform`` is first imported. PyOpenGL 4's
default ``LinuxPlatform`` carries GLX and EGL side by side, so an EGL surfaceless context
works even when a program imported ``OpenGL.GL`` before tracevm; PyOpenGL 3.1's default
``GLXPlatform`` has no headless context, and then the backend must say so clearly. Each
case runs in a fresh interpreter (the import order is a per-process fact), with warnings
turned into errors: our own configuration must not warn (PyOpenGL 4 warns about
``OpenGL.ERROR_CHECKING`` set after its configuration was read).
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

pytest.importorskip("OpenGL")
from tracevm.backends.gl_context import choose_platform  # noqa: E402

_NAME, _WHY = choose_platform()
pytestmark = pytest.mark.skipif(_NAME is None, reason=f"no headless OpenGL here: {_WHY}")

RENDER = r"""
import warnings, sys
warnings.simplefilter("error")
# PyOpenGL 3.1.7's EGL platform leaves /proc/cpuinfo open (its own ResourceWarning)
warnings.simplefilter("ignore", ResourceWarning)
{before}
import numpy as np
import tracevm.api as tv
from tracevm.backends.gl_backend import gl_available
ok, why = gl_available()
if not ok:
    print("UNAVAILABLE:", why)
    sys.exit(0)
trace = tv.loads('''
tvRenderTarget(8, 8);
glClearColor(0.0, 0.0, 0.25, 1.0);
glClear(GL_COLOR_BUFFER_BIT);
glColor3f(1.0, 0.5, 0.0);
glBegin(GL_TRIANGLES);
glVertex2f(-1, -1); glVertex2f(3, -1); glVertex2f(-1, 3);
glEnd();
''', name="t.trace")
a = tv.run(trace, backend="numpy").image
b = tv.run(trace, backend="gl").image
d = int(np.abs(a.astype(int) - b.astype(int)).max())
print("RENDERED", b[0, 0].tolist(), d)
"""


def _python(code: str, **env_over):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    for k in ("PYOPENGL_PLATFORM", "PYOPENGL_ERROR_CHECKING"):
        env.pop(k, None)
    env.update(env_over)
    return subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=120)


def _major():
    import OpenGL
    return int(OpenGL.__version__.split(".")[0])


def test_renders_when_opengl_was_imported_first():
    r = _python(RENDER.format(before="import OpenGL.GL  # a user's program, or a test module"))
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr and r.stderr == "", r.stderr
    if _major() >= 4:
        assert r.stdout.startswith("RENDERED"), r.stdout
        assert int(r.stdout.split()[-1]) <= 1, r.stdout      # the same picture as numpy
    else:
        # PyOpenGL 3.1: the process is bound to GLX, which has no headless context.
        assert "UNAVAILABLE:" in r.stdout and "imported with the GLXPlatform platform" in r.stdout, r.stdout
        assert "PYOPENGL_PLATFORM=egl" in r.stdout


def test_renders_when_opengl_was_imported_first_on_egl():
    # The environment that works with every PyOpenGL: the platform chosen before import.
    r = _python(RENDER.format(before="import OpenGL.GL"), PYOPENGL_PLATFORM="egl")
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert "RENDERED" in r.stdout, r.stdout


def test_no_warning_from_our_configuration():
    # tracevm imports OpenGL itself: it sets ERROR_CHECKING before PyOpenGL reads it.
    r = _python(RENDER.format(before=""))
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert "RENDERED" in r.stdout and r.stdout.split()[-1] in ("0", "1"), r.stdout


def test_cli_gl_run_prints_nothing_but_the_result(tmp_path):
    (tmp_path / "t.trace").write_text("tvRenderTarget(8, 8);\nglClearColor(1, 0, 0, 1);\n"
                                      "glClear(GL_COLOR_BUFFER_BIT);\n")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    env.pop("PYOPENGL_PLATFORM", None)
    r = subprocess.run([sys.executable, "-W", "error", "-W", "ignore::ResourceWarning", "-m", "tracevm", "run", "--backend", "gl",
                        str(tmp_path / "t.trace"), "-o", str(tmp_path / "t.png")],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stderr == "", r.stderr
