"""The D3D texture-stage sweep (tests/d3d_sweep.py, 525 setups) on a real Direct3D 7:
the numpy pipeline against Wine's wined3d (on Mesa softpipe), all setups drawn by one
replayer process as one trace of 4x4 cells.

Every cell must agree within 1/255 in R, G and B once the documented wined3d defects are
taken into account -- not by skipping the cells they touch, but by rendering those cells
again in numpy with the defect's model applied (wined3d's PREMODULATE passes CURRENT
through; see _emulate), so a cell that
differs for any other reason still fails. Only cells whose generated shader wined3d cannot
compile (the test checks that Wine's log reports those failures) and the two cells with
BUMPENVMAPLUMINANCE on a stage without a texture (an unexplained wined3d result) are left
out.
"""
from __future__ import annotations

import collections
import copy

import numpy as np
import pytest

import tracevm.api as tv
from tracevm.backends import wine_defects
from tracevm.backends.wine_backend import WineBackend
from tracevm.backends.wine_env import wine_available

import d3d_sweep as ds

OK, WHY = wine_available()
pytestmark = pytest.mark.skipif(not OK, reason=f"the wine backend is unavailable: {WHY}")

TOL = 1
# defects whose outcome has no model: the cells they touch are left out (and counted)
UNMODELLED = (wine_defects.SHADER_COMPILE, wine_defects.BUMP_LUMINANCE_NO_TEXTURE)


def _pool():
    return ds.texture_pool()


@pytest.fixture(scope="module")
def run():
    sweep = ds.setups()
    pool = _pool()
    trace = tv.loads(ds.trace_text(sweep, pool), name="d3d_sweep.trace")
    # softpipe: its shaders cost little to build, so a cold Mesa cache (a fresh CI machine)
    # draws the 525 setups in ~16 s where llvmpipe takes ~70 s (~9 s warm); docs/WINE_BACKEND.md
    be = WineBackend(driver="softpipe")
    try:
        wine = tv.run(trace, backend=be).image
    finally:
        be.close()
    found = collections.defaultdict(list)
    for call_no, stage, defect in be.frame_reports[0].limitations:
        found[call_no].append((stage, defect))
    per_cell = [found.get(c, []) for c in be.draw_calls]
    assert len(per_cell) == len(sweep)
    return sweep, pool, wine, per_cell, be.frame_reports[0]


def _emulate(st: ds.Setup, defects: list) -> ds.Setup:
    """``st`` with the models of the wined3d defects its draw hits applied."""
    st = copy.deepcopy(st)
    for stage, d in defects:
        s = st.stages[stage]
        if d is wine_defects.PREMODULATE:
            # the stage passes CURRENT through
            if s.colorop == "PREMODULATE":
                s.colorop, s.colorarg1 = "SELECTARG1", ("D3DTA_CURRENT",)
            if s.alphaop == "PREMODULATE":
                s.alphaop, s.alphaarg1 = "SELECTARG1", ("D3DTA_CURRENT",)
    return st


def _cell(img, i):
    x, y = ds.cell_origin(i)
    return img[y + 1, x + 1, :3].astype(int)


def test_sweep_size(run):
    sweep = run[0]
    assert len(sweep) >= 500


def test_numpy_vs_wine(run):
    sweep, pool, wine, per_cell, report = run
    numpy_img = tv.run(tv.loads(ds.trace_text(sweep, pool), name="sweep.trace")).image
    emulated = [_emulate(st, d) if d else st for st, d in zip(sweep, per_cell)]
    model_img = tv.run(tv.loads(ds.trace_text(emulated, pool), name="sweep_model.trace")).image
    compile_fail = {i for i, d in enumerate(per_cell) if any(x in UNMODELLED for _, x in d)}
    assert len(compile_fail) <= 60, len(compile_fail)
    bad, explained = [], 0
    for i, st in enumerate(sweep):
        if i in compile_fail:
            continue
        w = _cell(wine, i)
        ref = _cell(model_img, i) if per_cell[i] else _cell(numpy_img, i)
        if np.abs(w - ref).max() > TOL:
            bad.append(f"{i} {st.label}: wine {tuple(w)} vs numpy {tuple(ref)} "
                       f"(defects {[x.key for _, x in per_cell[i]]})")
        elif per_cell[i] and np.abs(w - _cell(numpy_img, i)).max() > TOL:
            explained += 1
    assert not bad, f"{len(bad)} cells disagree:\n" + "\n".join(bad[:30])
    # the defect models explain real differences (they are not vacuous)
    assert explained >= 20, explained
    # cells compared: all but the unmodelled ones
    assert len(sweep) - len(compile_fail) >= 460


def test_compile_failures_are_reported_by_wine(run):
    sweep, pool, wine, per_cell, report = run
    n = sum(1 for d in per_cell if any(x is wine_defects.SHADER_COMPILE for _, x in d))
    assert n > 0
    assert any("err:d3d" in e and "error" in e for e in report.errors)


def test_alpha_agrees(run):
    """The alpha channel, cell by cell, under the same defect models; cells whose ALPHAOP
    is DOTPRODUCT3 under another COLOROP (wine_defects.DOT3_ALPHA_ONLY: wined3d's alpha
    there is not explained) are left out of this check only."""
    sweep, pool, wine, per_cell, report = run
    emulated = [_emulate(st, d) if d else st for st, d in zip(sweep, per_cell)]
    model_img = tv.run(tv.loads(ds.trace_text(emulated, pool), name="sweep_model.trace")).image
    bad, skipped = [], 0
    for i, st in enumerate(sweep):
        kinds = [x for _, x in per_cell[i]]
        if any(x in UNMODELLED or x is wine_defects.DOT3_ALPHA_ONLY for x in kinds):
            skipped += 1
            continue
        x, y = ds.cell_origin(i)
        w, m = int(wine[y + 1, x + 1, 3]), int(model_img[y + 1, x + 1, 3])
        if abs(w - m) > TOL:
            bad.append(f"{i} {st.label}: wine alpha {w} vs numpy {m}")
    assert not bad, "\n".join(bad)
    assert skipped <= 120, skipped
