"""Cross-check of the numpy pipeline against Mesa through the gl backend.

* A glean-style sweep (tests/combine_sweep.py: every combine function, source, operand and
  scale, the legacy modes on every base format, combine4, random multi-unit chains with
  crossbar; > 500 setups) on both backends, as DrawCalls and as a trace.
* Every trace under traces/ on both backends (D3D traces the driver cannot express --
  bump mapping without ATI_envmap_bumpmap -- are skipped with the reason).

Driver and tolerance. The sweep runs on Mesa's softpipe (GALLIUM_DRIVER=softpipe): its
texture environment is a float32 fragment shader (Mesa's ff_fragment_shader keeps float
between units and saturates per unit), like the numpy float32 combiner. The only
difference left is the final float -> 8-bit conversion: Mesa rounds half to even
(util_format's float_to_ubyte), the numpy target rounds half up, and ADD_SIGNED's 0.5
bias on k/255 inputs lands exactly on halves; float32 round-off can also move a value
across a half. That is at most 1/255, so the sweep tolerance is 1 (measured: about 2% of
the setups differ by exactly 1, none by more). Whole traces add rasterization,
interpolation and texture filtering, where Mesa's fixed-point edge setup (8 sub-pixel bits)
and filter-weight precision can move a gradient by another unit: tolerance 2.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from tracevm.backends.gl_backend import GLBackend, GLBackendError, gl_available
from tracevm.tools.compare import compare_images, format_report, run_compare

import combine_sweep as cs

OK, WHY = gl_available()
pytestmark = pytest.mark.skipif(not OK, reason=f"no headless OpenGL: {WHY}")

ROOT = Path(__file__).resolve().parent.parent
DRIVER = "softpipe"
SWEEP_TOL = 1
TRACE_TOL = 2


@pytest.fixture(scope="module")
def gl():
    try:
        b = GLBackend(driver=DRIVER)
    except GLBackendError as exc:
        pytest.fail(f"cannot open a {DRIVER} context: {exc}")
    if DRIVER not in b.renderer:
        pytest.fail(f"asked for {DRIVER}, got {b.renderer}")
    yield b   # held open for the module so every gl run here shares the softpipe display
    b.close()


@pytest.fixture(scope="module")
def sweep():
    s = cs.setups()
    assert len(s) >= 500
    return s


def _cell_report(img_a, img_b, sweep, tol):
    """Setups whose cell differs by more than tol: list of (index, label, a, b)."""
    w, h = cs.grid_size(len(sweep))
    d = np.abs(img_a.astype(int) - img_b.astype(int)).max(axis=2)
    bad = sorted({(y // cs.CELL) * cs.COLS + x // cs.CELL for y, x in zip(*np.nonzero(d > tol))})
    out = []
    for i in bad:
        x, y = cs.cell_origin(i, h)
        out.append((i, sweep[i].label, tuple(img_a[y + 1, x + 1]), tuple(img_b[y + 1, x + 1])))
    return out


def _check_cells_drawn(img, sweep):
    # every cell is a uniform colour: the setups are solid, so a non-uniform cell would mean
    # the quad or its texturing went wrong rather than the combiner
    w, h = cs.grid_size(len(sweep))
    for i in range(len(sweep)):
        x, y = cs.cell_origin(i, h)
        cell = img[y:y + cs.CELL, x:x + cs.CELL].reshape(-1, 4)
        assert (cell == cell[0]).all(), (i, sweep[i].label)


def test_sweep_drawcalls_numpy_vs_mesa(gl, sweep):
    from tracevm.backends.numpy_backend import NumpyBackend
    w, h, calls = cs.drawcalls(sweep)
    images = []
    for be in (NumpyBackend(), gl):
        be.resize(w, h)
        be.clear((0, 0, 0, 0), 1.0)
        for c in calls:
            be.draw(c)
        images.append(be.read())
    _check_cells_drawn(images[1], sweep)
    bad = _cell_report(images[0], images[1], sweep, SWEEP_TOL)
    assert not bad, f"{len(bad)} setups disagree (numpy vs {gl.renderer}): {bad[:8]}"
    # the sweep is not vacuous: colours vary across setups
    assert len({tuple(images[1][y + 1, x + 1]) for x, y in
                (cs.cell_origin(i, h) for i in range(len(sweep)))}) > len(sweep) // 2


def test_sweep_trace_both_backends(gl, sweep):
    import tracevm.api as tv
    text = cs.trace_text(sweep)
    trace = tv.loads(text, name="combine_sweep.trace")
    a = tv.run(trace, backend="numpy")
    b = tv.run(trace, backend="gl", gl_driver=DRIVER)
    assert DRIVER in b.renderer
    assert not a.warnings and not b.warnings
    _check_cells_drawn(b.image, sweep)
    bad = _cell_report(a.image, b.image, sweep, SWEEP_TOL)
    assert not bad, f"{len(bad)} setups disagree (numpy vs {b.renderer}): {bad[:8]}"
    rep = compare_images(a.image, b.image, SWEEP_TOL)
    assert rep.passed and max(rep.max_diff) <= SWEEP_TOL


@pytest.mark.xfail(strict=True, reason=(
    "known disagreement: a crossbar source naming a *disabled* unit. ARB_texture_env_crossbar "
    "makes the referencing unit pass its input through (numpy, lower_gl); Mesa 22 reads the "
    "disabled unit's texel as (0,0,0,0) instead (GL 1.4+ core calls it undefined)"))
def test_crossbar_disabled_unit_disagreement(gl):
    import tracevm.api as tv
    text = """
tvRenderTarget(4, 4);
glColor4ub(200, 100, 50, 150);
glActiveTexture(GL_TEXTURE0);
glBindTexture(GL_TEXTURE_2D, 1);
glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, 1, 1, 0, GL_RGBA, GL_UNSIGNED_BYTE, {10, 20, 30, 40});
glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
glEnable(GL_TEXTURE_2D);
glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_COMBINE);
glTexEnvi(GL_TEXTURE_ENV, GL_COMBINE_RGB, GL_REPLACE);
glTexEnvi(GL_TEXTURE_ENV, GL_SOURCE0_RGB, GL_TEXTURE1);
glTexEnvi(GL_TEXTURE_ENV, GL_COMBINE_ALPHA, GL_REPLACE);
glTexEnvi(GL_TEXTURE_ENV, GL_SOURCE0_ALPHA, GL_TEXTURE1);
glBegin(GL_QUADS);
glVertex2f(-1, -1); glVertex2f(1, -1); glVertex2f(1, 1); glVertex2f(-1, 1);
glEnd();
"""
    trace = tv.loads(text, name="crossbar_disabled.trace")
    a = tv.run(trace, backend="numpy").image
    b = tv.run(trace, backend="gl", gl_driver=DRIVER).image
    assert tuple(a[1, 1]) == (200, 100, 50, 150)   # ARB_texture_env_crossbar pass-through
    assert np.abs(a.astype(int) - b.astype(int)).max() <= SWEEP_TOL


def _traces():
    d = ROOT / "traces"
    return sorted(p for p in d.rglob("*.trace")) if d.is_dir() else []


@pytest.mark.parametrize("path", _traces() or [None], ids=lambda p: str(p.relative_to(ROOT)) if p else "none")
def test_trace_directory_agrees(gl, path):
    if path is None:
        pytest.skip("traces/ holds no traces yet")
    import tracevm.api as tv
    from tracevm.errors import TraceError
    try:
        report, code = run_compare(path, ("numpy", "gl"), TRACE_TOL, gl_driver=DRIVER)
    except TraceError as e:
        msg = str(e)
        if "gl backend:" in msg:
            pytest.skip(f"the driver cannot express this trace: {msg.splitlines()[0]}")
        raise
    assert code == 0, format_report(report)


def test_compare_tool_on_a_trace(tmp_path, gl):
    trace = tmp_path / "tri.trace"
    trace.write_text("""
tvRenderTarget(16, 16);
glClearColor(0.25, 0.5, 0.75, 1.0);
glClear(GL_COLOR_BUFFER_BIT);
glBegin(GL_TRIANGLES);
glColor3f(1, 0, 0); glVertex2f(-1, -1);
glColor3f(0, 1, 0); glVertex2f(1, -1);
glColor3f(0, 0, 1); glVertex2f(0, 1);
glEnd();
""")
    diff = tmp_path / "diff.png"
    report, code = run_compare(trace, ("numpy", "gl"), TRACE_TOL, diff_path=str(diff), gl_driver=DRIVER)
    text = format_report(report)
    assert code == 0, text
    assert report.shape == (16, 16) and "softpipe" in report.renderers[1]
    assert "max |difference| per channel" in text and "PASS" in text
    assert diff.exists()
    # zero tolerance against a deliberately different backend pair: numpy vs numpy agrees
    report, code = run_compare(trace, ("numpy", "numpy"), 0)
    assert code == 0 and report.max_diff == (0, 0, 0, 0)
