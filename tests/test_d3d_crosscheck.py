"""Cross-check of Direct3D 6/7 texture stages: the numpy pipeline against Mesa through the gl
backend (whose ``gl_lower`` turns the canonical combiner program into GL combine state the
way Wine does, and whose ``gl_fragprog`` writes an ARB fragment program for what GL
combine state cannot express: specular arguments, PREMODULATE, a lone DOT3 alpha op, bump
stages), plus tests/refmodel.py's independent scalar model as a third opinion.

The sweep (tests/d3d_sweep.py, > 300 setups) renders as one D3D trace of 4x4 cells, each a
constant-colour XYZRHW quad with solid textures and point filtering, so only the stage
cascade decides a cell's colour.

A second run gives the pool's textures other D3D formats (X8R8G8B8, A4R4G4B4, L8, A8, A8L8).
One disagreement is pinned as a strict xfail: 5- and 6-bit texel channels, which the gl
backend uploads as bytes.

Why the reference model too: gl_lower starts from the program lower_d3d made, so an error
in lower_d3d reaches both backends alike and numpy-vs-gl cannot see it; refmodel.py
restates semantics.md §1.3/§3 with no shared code.

Driver and tolerance (as tests/test_gl_crosscheck.py explains): softpipe keeps the texture
environment in float32 between units and saturates per unit, like the numpy float32
combiner; only the final float -> 8-bit store differs (Mesa rounds half to even, the numpy
target half up), and ADDSIGNED's 0.5 bias on k/255 inputs lands on exact halves. So a cell
may differ by 1/255 and then only where the exact value sits on a half.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from tracevm.backends.gl_backend import GLBackend, GLBackendError, gl_available

import d3d_sweep as ds

OK, WHY = gl_available()
pytestmark = pytest.mark.skipif(not OK, reason=f"no headless OpenGL: {WHY}")

DRIVER = "softpipe"
TOL = 1


@pytest.fixture(scope="module")
def gl():
    """A softpipe context held open for the module, so that every gl run here shares the
    softpipe display (GL_BACKEND.md: the EGL driver is chosen when the display opens)."""
    try:
        b = GLBackend(driver=DRIVER)
    except GLBackendError as exc:
        pytest.fail(f"cannot open a {DRIVER} context: {exc}")
    if DRIVER not in b.renderer:
        pytest.fail(f"asked for {DRIVER}, got {b.renderer}")
    yield b
    b.close()


@pytest.fixture(scope="module")
def sweep():
    return ds.setups()


@pytest.fixture(scope="module")
def images(gl, sweep):
    import tracevm.api as tv
    trace = tv.loads(ds.trace_text(sweep), name="d3d_sweep.trace")
    a = tv.run(trace, backend="numpy")
    b = tv.run(trace, backend="gl", gl_driver=DRIVER)
    assert DRIVER in b.renderer
    assert not a.warnings and not b.warnings, (a.warnings, b.warnings)
    assert a.image.shape == b.image.shape == ds.grid_size(len(sweep))[::-1] + (4,)
    return a.image, b.image


def _cell(img, i):
    x, y = ds.cell_origin(i)
    return img[y:y + ds.CELL, x:x + ds.CELL].reshape(-1, 4)


def _describe(st):
    return "; ".join(f"{k}: tex{s.texture} {s.colorop}({ds.arg_text(s.colorarg1)}, "
                     f"{ds.arg_text(s.colorarg2)}) / {s.alphaop}({ds.arg_text(s.alphaarg1)}, "
                     f"{ds.arg_text(s.alphaarg2)})" for k, s in enumerate(st.stages))


def test_sweep_coverage(sweep):
    """>= 300 setups; every op as COLOROP and ALPHAOP, every selector x modifier in every
    argument slot, each on an enabled stage; 1, 2 and 3 enabled stages; the DISABLE
    cascade; stages without a texture."""
    assert len(sweep) >= 300
    cops, aops, args, depths = set(), set(), set(), set()
    for st in sweep:
        n = ds.enabled_stages(st)
        depths.add(n)
        for s in st.stages[:n]:
            cops.add(s.colorop)
            aops.add(s.alphaop)
            for slot in ds.SLOTS:
                args.add((slot, getattr(s, slot.lower())))
    assert set(ds.OPS) <= cops
    assert set(ds.ALPHA_OPS) | {"DOTPRODUCT3"} <= aops
    assert {(slot, (sel,) + mods) for slot in ds.SLOTS for sel in ds.SELECTORS
            for mods in ds.MODIFIERS} <= args
    assert {0, 1, 2, 3} <= depths   # 0: DISABLE on stage 0 (the diffuse colour)
    assert any(s.colorop == "DISABLE" and k + 1 < len(st.stages)
               for st in sweep for k, s in enumerate(st.stages))
    assert any(s.texture is None for st in sweep for s in st.stages[:ds.enabled_stages(st)])


def test_cells_are_solid(images, sweep):
    # Every setup is constant over its quad, so a non-uniform cell would mean the quad or
    # its texturing went wrong, not the combiner.
    for img, name in zip(images, ("numpy", "gl")):
        for i, st in enumerate(sweep):
            c = _cell(img, i)
            assert (c == c[0]).all(), (name, i, st.label)


def test_numpy_vs_gl(images, sweep):
    a, b = images
    bad = []
    for i, st in enumerate(sweep):
        ca, cb = _cell(a, i)[0].astype(int), _cell(b, i)[0].astype(int)
        if np.abs(ca - cb).max() > TOL:
            bad.append((i, st.label, tuple(ca), tuple(cb), _describe(st)))
    assert not bad, f"{len(bad)} of {len(sweep)} setups disagree (numpy vs Mesa {DRIVER}): {bad[:6]}"
    # not vacuous: the cells carry many different colours
    assert len({tuple(_cell(b, i)[0]) for i in range(len(sweep))}) > 0.8 * len(sweep)


def test_differences_are_halfway_rounding(images, sweep):
    """Where the backends differ (by 1), the exact result (refmodel, float64) is within
    float32 round-off of a half: the rounding rule, nothing else."""
    a, b = images
    pool = ds.texture_pool()
    off = 0
    for i, st in enumerate(sweep):
        ca, cb = _cell(a, i)[0].astype(int), _cell(b, i)[0].astype(int)
        exact = ds.reference(st, pool, rounded=False)
        for c in np.nonzero(ca != cb)[0]:
            off += 1
            frac = exact[c] * 255.0 - math.floor(exact[c] * 255.0)
            assert abs(frac - 0.5) < 1e-3, (i, st.label, "channel", int(c), exact[c] * 255.0,
                                            tuple(ca), tuple(cb))
    assert off <= 0.05 * len(sweep) * 4


def test_numpy_vs_reference_model(images, sweep):
    """lower_d3d + evaluate against the independent scalar model of semantics.md §1.3/§3."""
    a, _ = images
    pool = ds.texture_pool()
    bad = []
    for i, st in enumerate(sweep):
        ca = _cell(a, i)[0].astype(int)
        ref = np.array(ds.reference(st, pool))
        if np.abs(ca - ref).max() > TOL:
            bad.append((i, st.label, tuple(ca), tuple(ref), _describe(st)))
    assert not bad, f"{len(bad)} of {len(sweep)} setups differ from the reference model: {bad[:6]}"


def test_numpy_vs_gl_texel_formats(gl, sweep):
    """The same setups with the pool's textures in X8R8G8B8 (alpha reads 1), A4R4G4B4, L8,
    A8 and A8L8 besides A8R8G8B8: the formats whose channels bytes hold exactly."""
    import tracevm.api as tv
    pool = ds.texture_pool(formats=ds.EXACT_FORMATS)
    trace = tv.loads(ds.trace_text(sweep, pool), name="d3d_sweep_formats.trace")
    a = tv.run(trace, backend="numpy").image
    b = tv.run(trace, backend="gl", gl_driver=DRIVER).image
    bad = []
    for i, st in enumerate(sweep):
        ca, cb = _cell(a, i), _cell(b, i)
        assert (ca == ca[0]).all() and (cb == cb[0]).all(), (i, st.label)
        if np.abs(ca[0].astype(int) - cb[0].astype(int)).max() > TOL:
            fmts = [None if s.texture is None else pool[s.texture][3] for s in st.stages]
            bad.append((i, st.label, tuple(ca[0]), tuple(cb[0]), fmts, _describe(st)))
    assert not bad, f"{len(bad)} of {len(sweep)} setups disagree: {bad[:6]}"


_DOT3_A1R5G5B5 = """\
tvRenderTarget(4, 4);
LPDIRECT3DTEXTURE2 t = tvCreateTexture(1, 1, "A1R5G5B5", {0xF6B4});   // r 29, g 21, b 20 of 31
D3DTLVERTEX q[] = {
    { -0.5, -0.5, 0.5, 1, 0xFFFFFFFF, 0, 0, 0 },
    { 3.5, -0.5, 0.5, 1, 0xFFFFFFFF, 0, 1, 0 },
    { -0.5, 3.5, 0.5, 1, 0xFFFFFFFF, 0, 0, 1 },
    { 3.5, 3.5, 0.5, 1, 0xFFFFFFFF, 0, 1, 1 },
};
pd3dDevice->BeginScene();
pd3dDevice->SetTexture(0, t);
pd3dDevice->SetTextureStageState(0, D3DTSS_COLOROP, D3DTOP_DOTPRODUCT3);
pd3dDevice->SetTextureStageState(0, D3DTSS_COLORARG1, D3DTA_TEXTURE);
pd3dDevice->SetTextureStageState(0, D3DTSS_COLORARG2, D3DTA_TEXTURE);
pd3dDevice->DrawPrimitive(D3DPT_TRIANGLESTRIP, D3DFVF_XYZRHW | D3DFVF_DIFFUSE | D3DFVF_SPECULAR | D3DFVF_TEX1, q, 4, 0);
pd3dDevice->EndScene();
"""


# 16-bit D3D texels with 5- or 6-bit channels (A1R5G5B5, R5G6B5) are k/31 (k/63), which an
# 8-bit GL texture would round by up to 0.5/255 (DOTPRODUCT3 amplifies it to 3/255); the gl
# backend uploads such textures at 16 bits.
def test_16bit_texels_upload_precision(gl):
    """DOTPRODUCT3(TEXTURE, TEXTURE) of one A1R5G5B5 texel: exactly 4*sum((k/31 - 0.5)^2)
    = 0.9676 -> 247 on numpy; the byte-rounded texel gives 250 on Mesa."""
    import tracevm.api as tv
    trace = tv.loads(_DOT3_A1R5G5B5, name="dot3_a1r5g5b5.trace")
    ra = tv.run(trace, backend="numpy")
    rb = tv.run(trace, backend="gl", gl_driver=DRIVER)
    assert not ra.warnings and not rb.warnings
    a, b = ra.image, rb.image
    exact = min(1.0, 4 * sum((k / 31 - 0.5) ** 2 for k in (29, 21, 20)))
    assert tuple(a[1, 1]) == (math.floor(exact * 255 + 0.5),) * 4
    assert np.abs(a.astype(int) - b.astype(int)).max() <= TOL, (tuple(a[1, 1]), tuple(b[1, 1]))


# ------------------------------------------------------------ setups the driver cannot express

_BUMP = """\
tvRenderTarget(8, 8);
LPDIRECT3DTEXTURE2 base = tvCreateTexture(1, 1, "A8R8G8B8", {0xFF8040C0});
LPDIRECT3DTEXTURE2 dudv = tvCreateTexture(2, 2, "V8U8", {0x1020, 0xF0E0, 0x0000, 0x7F81});
LPDIRECT3DTEXTURE2 env = tvCreateTexture(2, 2, "A8R8G8B8", {0xFF000000, 0xFFFFFFFF, 0xFF00FF00, 0xFFFF0000});
D3DTLVERTEX q[] = {
    { -0.5, -0.5, 0.5, 1, 0xFFFFFFFF, 0, 0, 0 },
    { 7.5, -0.5, 0.5, 1, 0xFFFFFFFF, 0, 1, 0 },
    { -0.5, 7.5, 0.5, 1, 0xFFFFFFFF, 0, 0, 1 },
    { 7.5, 7.5, 0.5, 1, 0xFFFFFFFF, 0, 1, 1 },
};
pd3dDevice->BeginScene();
pd3dDevice->SetTexture(0, base);
pd3dDevice->SetTextureStageState(0, D3DTSS_COLOROP, D3DTOP_MODULATE);
pd3dDevice->SetTexture(1, dudv);
pd3dDevice->SetTextureStageState(1, D3DTSS_COLOROP, %(op)s);
pd3dDevice->SetTextureStageState(1, D3DTSS_BUMPENVMAT00, 0.5);
pd3dDevice->SetTextureStageState(1, D3DTSS_BUMPENVMAT11, 0.5);
pd3dDevice->SetTextureStageState(1, D3DTSS_BUMPENVLOFFSET, 1.0);
pd3dDevice->SetTextureStageState(1, D3DTSS_TEXCOORDINDEX, 0);
pd3dDevice->SetTexture(2, env);
pd3dDevice->SetTextureStageState(2, D3DTSS_COLOROP, D3DTOP_ADD);
pd3dDevice->SetTextureStageState(2, D3DTSS_TEXCOORDINDEX, 0);
pd3dDevice->DrawPrimitive(D3DPT_TRIANGLESTRIP, D3DFVF_XYZRHW | D3DFVF_DIFFUSE | D3DFVF_SPECULAR | D3DFVF_TEX1, q, 4, 0);
pd3dDevice->EndScene();
"""
_DRAW_LINE = 1 + _BUMP.splitlines().index(next(ln for ln in _BUMP.splitlines() if "DrawPrimitive" in ln))


@pytest.mark.parametrize("op", ["D3DTOP_BUMPENVMAP", "D3DTOP_BUMPENVMAPLUMINANCE"])
def test_bumpenvmap_runs_as_a_fragment_program_and_agrees(gl, op):
    """Mesa has no ATI_envmap_bumpmap; the gl backend runs a program with bump stages as
    an ARB fragment program (gl_fragprog.py) and the driver's picture matches the
    reference. Without ARB_fragment_program the run stops at the draw's line with an
    error naming the stage and the extension (GL_BACKEND.md)."""
    import tracevm.api as tv
    from tracevm.errors import TraceError
    from tracevm.backends.gl_backend import GLBackend
    trace = tv.loads(_BUMP % {"op": op}, name="bump.trace")
    ref = tv.run(trace, backend="numpy")   # the reference runs it
    assert ref.image.shape == (8, 8, 4) and not ref.warnings
    assert len({tuple(p) for p in ref.image.reshape(-1, 4)}) > 1   # the bump offsets show
    if "GL_ATI_envmap_bumpmap" not in gl.extensions:
        got = tv.run(trace, backend="gl", gl_driver=DRIVER)
        d = np.abs(ref.image.astype(int) - got.image.astype(int))
        assert d.max() <= TOL, d.max()
    old = GLBackend(driver=DRIVER)
    old.extensions = set(old.extensions) - {"GL_ARB_fragment_program", "GL_ATI_envmap_bumpmap"}
    try:
        with pytest.raises(TraceError) as exc:
            tv.run(trace, backend=old)
    finally:
        old.close()
    msg = str(exc.value)
    head = msg.splitlines()[0]
    assert head.startswith(f"bump.trace:{_DRAW_LINE}:"), msg
    assert "D3D stage 1: BUMPENVMAP needs GL_ATI_envmap_bumpmap, which this OpenGL driver lacks" in head, msg


def test_specular_argument_runs_as_a_fragment_program(gl):
    """D3DTA_SPECULAR as an argument has no texture-environment source (Wine state.c): the
    gl backend runs such a program as an ARB fragment program and agrees with the
    reference; without ARB_fragment_program it names the stage instead of drawing
    something else."""
    import tracevm.api as tv
    from tracevm.errors import TraceError
    text = (_BUMP % {"op": "D3DTOP_MODULATE"}).replace(
        "pd3dDevice->SetTexture(2, env);",
        "pd3dDevice->SetTexture(2, env);\n"
        "pd3dDevice->SetTextureStageState(2, D3DTSS_COLORARG1, D3DTA_SPECULAR | D3DTA_COMPLEMENT);")
    trace = tv.loads(text, name="spec.trace")
    ref = tv.run(trace, backend="numpy")
    if "GL_ARB_fragment_program" in gl.extensions:
        got = tv.run(trace, backend="gl", gl_driver=DRIVER)
        assert np.abs(ref.image.astype(int) - got.image.astype(int)).max() <= TOL
    old = GLBackend(driver=DRIVER)
    old.extensions = set(old.extensions) - {"GL_ARB_fragment_program"}
    try:
        with pytest.raises(TraceError) as exc:
            tv.run(trace, backend=old)
    finally:
        old.close()
    head = str(exc.value).splitlines()[0]
    assert head.startswith(f"spec.trace:{_DRAW_LINE + 1}:") and "D3D stage 2: D3DTA_SPECULAR" in head, head


class _FragmentProgramBackend(GLBackend):
    """The gl backend with every draw on its ARB fragment-program path (the one bump
    stages take), so the whole sweep checks that path's translation of every op."""

    def _needs_fragment_program(self, call):
        return True


def test_sweep_through_the_fragment_program_path(sweep):
    """gl_fragprog.py writes the *whole* combiner program when a draw has bump stages; run
    the > 300-setup sweep through it (not only the bump traces) and hold it to the same
    tolerance as the texture-environment path."""
    import tracevm.api as tv
    fp = _FragmentProgramBackend(driver=DRIVER)
    try:
        if "GL_ARB_fragment_program" not in fp.extensions:
            pytest.skip("this driver has no GL_ARB_fragment_program")
        trace = tv.loads(ds.trace_text(sweep), name="d3d_sweep.trace")
        a = tv.run(trace, backend="numpy")
        b = tv.run(trace, backend=fp)
    finally:
        fp.close()
    assert fp.fragment_program_draws > 0, "the fragment-program path did not run"
    bad = []
    for i, st in enumerate(sweep):
        ca, cb = _cell(a.image, i)[0].astype(int), _cell(b.image, i)[0].astype(int)
        if np.abs(ca - cb).max() > TOL:
            bad.append((i, st.label, tuple(ca), tuple(cb), _describe(st)))
    assert not bad, f"{len(bad)} of {len(sweep)} setups disagree on the fragment-program path: {bad[:6]}"
