"""The gl backend on hand-built DrawCalls: geometry, orientation, texturing, texenv, the
D3D lowering (pixel centres, combine3/combine4/dot3, errors), raster state, lighting.

Expected values are computed here from the formulas (GL 1.5 §3.8.13, semantics.md); the
driver rounds the final colour to 8 bits, so comparisons allow 1/255.
"""
from __future__ import annotations

import numpy as np
import pytest

from tracevm.backends.gl_backend import GLBackend, GLBackendError, gl_available
from tracevm.backends.gl_lower import GL as E, GLLowerError, lower_program
from tracevm.combiner.program import (Bump, Channel, CombinerProgram, Op, Operand, Source,
                                      Stage)
from tracevm.errors import Span, TraceError
from tracevm.pipeline.drawcall import (DrawCall, GLLight, GLMaterial, Lighting, RasterState,
                                       TextureUnit, Vertices, VertexState)
from tracevm.texture.texture import Texture

OK, WHY = gl_available()

ALL_EXT = {"GL_ARB_texture_env_combine", "GL_ARB_texture_env_dot3", "GL_ARB_texture_env_crossbar",
           "GL_ATI_texture_env_combine3", "GL_NV_texture_env_combine4"}

W = H = 8


@pytest.fixture(scope="module")
def gl():
    if not OK:
        pytest.skip(f"no headless OpenGL: {WHY}")
    # llvmpipe, Mesa's default: its fill rule is top-left in memory order, which the
    # backend's y-flipped D3D target turns into D3D's rule (softpipe breaks exact ties on
    # vertical edges differently, see docs/GL_BACKEND.md)
    b = GLBackend(driver="llvmpipe")
    yield b
    b.close()


# ------------------------------------------------------------------ builders
def verts(pos, color=None, tex=None, spec=None, normal=None, pretransformed=False):
    pos = np.asarray(pos, np.float64)
    n = len(pos)
    if pos.shape[1] == 3:
        pos = np.concatenate([pos, np.ones((n, 1))], axis=1)
    col = np.ones((n, 4), np.float32) if color is None else np.asarray(color, np.float32)
    if col.ndim == 1:
        col = np.tile(col, (n, 1))
    tcs = [np.tile(np.float32([0, 0, 0, 1]), (n, 1)) for _ in range(8)]
    for i, t in (tex or {}).items():
        t = np.asarray(t, np.float32)
        if t.shape[1] < 4:   # (s, t) -> (s, t, 0, 1)
            pad = np.zeros((n, 4 - t.shape[1]), np.float32)
            pad[:, -1] = 1.0
            t = np.concatenate([t, pad], axis=1)
        tcs[i] = t
    sp = np.zeros((n, 4), np.float32) if spec is None else np.tile(np.asarray(spec, np.float32), (n, 1))
    return Vertices(position=pos, color=col, specular=sp, texcoords=tcs,
                    normal=None if normal is None else np.asarray(normal, np.float64),
                    pretransformed=pretransformed, has_normal=normal is not None)


def tex2d(rgba_rows, base="rgba"):
    """rgba_rows: (h, w, 4) floats, row 0 = t 0."""
    a = np.asarray(rgba_rows, np.float32)
    return Texture(levels=[np.moveaxis(a, -1, 0)[:, None]], base_format=base, format="test")


def units(textures=None, **kw):
    out = []
    for i in range(8):
        t = (textures or {}).get(i)
        out.append(TextureUnit(texture=t, coord_set=i, **kw))
    return out


def gl_call(v, prim="triangles", textures=None, texenv=None, raster=None, lighting=None,
            mv=None, proj=None):
    texenv = texenv or {}
    raw = {"units": [{"target": "2d" if (textures or {}).get(i) is not None else None,
                      "texture": (textures or {}).get(i), "texenv": texenv.get(i, {"GL_TEXTURE_ENV_MODE": E["GL_MODULATE"]})}
                     for i in range(8)], "color_sum": False}
    vs = VertexState(np.eye(4) if mv is None else mv, np.eye(4) if proj is None else proj,
                     (0, 0, W, H, 0.0, 1.0), "gl", texture_projected=[True] * 8, lighting=lighting)
    return DrawCall(prim, v, None, vs, raster or RasterState(flat_vertex="last"), units(textures),
                    CombinerProgram(()), "gl", raw_state=raw)


def d3d_call(v, program, prim="triangles", textures=None, raster=None, proj=None, viewport=None):
    vs = VertexState(np.eye(4), np.eye(4) if proj is None else proj,
                     viewport or (0, 0, W, H, 0.0, 1.0), "d3d", lighting=Lighting(api="d3d"))
    return DrawCall(prim, v, None, vs, raster or RasterState(), units(textures), program, "d3d",
                    span=Span("t.trace", 3, 1))


def op(o, *args, scale=1.0):
    return Channel(o, tuple(args), scale)


P = Operand(Source.PRIMARY)
PA = Operand(Source.PRIMARY, alpha=True)
T = Operand(Source.TEXTURE)
TA = Operand(Source.TEXTURE, alpha=True)
C = Operand(Source.CONSTANT)
CA = Operand(Source.CONSTANT, alpha=True)
PREV = Operand(Source.PREVIOUS)
PREVA = Operand(Source.PREVIOUS, alpha=True)

QUAD = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, -1, 0), (1, 1, 0), (-1, 1, 0)]
QUAD_UV = [(0, 0), (1, 0), (1, 1), (0, 0), (1, 1), (0, 1)]


def render(gl, *calls, clear=(0, 0, 0, 0)):
    gl.resize(W, H)
    gl.clear(clear, 1.0)
    for c in calls:
        gl.draw(c)
    return gl.read().astype(np.int32)


def near(img, expected, tol=1):
    exp = np.rint(np.clip(np.asarray(expected, np.float64), 0, 1) * 255)
    assert np.abs(img - exp).max() <= tol, (img, exp)


# ------------------------------------------------------------------ tests
def test_available_and_renderer(gl):
    assert gl.renderer and isinstance(gl.renderer, str)
    assert gl.platform in ("egl", "osmesa")
    assert "GL_ARB_texture_env_combine" in gl.extensions


def test_coloured_triangle_orientation_and_interpolation(gl):
    # GL window y is up: the triangle's right angle at window (-1, -1) is the bottom-left of
    # the frame, which the backend returns top row first.
    v = verts([(-1, -1, 0), (1, -1, 0), (-1, 1, 0)],
              color=[(1, 0, 0, 1), (0, 1, 0, 1), (0, 0, 1, 1)])
    img = render(gl, gl_call(v))
    assert img.shape == (H, W, 4)
    assert img[H - 1, 0, 3] == 255 and img[0, W - 1, 3] == 0
    # pixel (x=1, row from top 6) -> window centre (1.5, 1.5) -> NDC (-0.625, -0.625)
    xs, ys = 1.5 / W * 2 - 1, 1.5 / H * 2 - 1
    b1, b2 = (xs + 1) / 2, (ys + 1) / 2
    near(img[H - 2, 1], (1 - b1 - b2, b1, b2, 1))
    # coverage: pixels whose window centre satisfies x + y < 0 in NDC
    cx = (np.arange(W) + 0.5) / W * 2 - 1
    cy = ((H - 1 - np.arange(H)) + 0.5) / H * 2 - 1
    inside = (cx[None, :] + cy[:, None]) < 0
    assert ((img[..., 3] == 255) == inside).sum() >= W * H - W  # the diagonal is the tie line


def test_textured_quad_modulate(gl):
    texels = np.array([[(1, 0, 0, 1), (0, 1, 0, 0.5)],
                       [(0, 0, 1, 1), (1, 1, 1, 0.25)]], np.float32)  # row 0 = t 0 (bottom)
    t = tex2d(texels)
    col = (0.5, 1.0, 0.8, 1.0)
    v = verts(QUAD, color=col, tex={0: QUAD_UV})
    img = render(gl, gl_call(v, textures={0: t}, texenv={0: {"GL_TEXTURE_ENV_MODE": E["GL_MODULATE"]}}))
    c = np.asarray(col)
    near(img[H - 1, 0], texels[0, 0] * c)      # bottom-left: t = 0, s = 0
    near(img[H - 1, W - 1], texels[0, 1] * c)
    near(img[0, 0], texels[1, 0] * c)          # top-left: t = 1
    near(img[0, W - 1], texels[1, 1] * c)


def test_base_formats_expand_like_table_3_21(gl):
    # GL 1.5 table 3.21: ALPHA -> (0,0,0,A), LUMINANCE -> (L,L,L,1), INTENSITY -> (I,I,I,I);
    # REPLACE shows the expanded texel (for ALPHA the colour stays Cf).
    lvl = np.full((1, 1, 4), 0.6, np.float32)
    col = (0.2, 0.4, 0.8, 0.5)
    for base, exp in (("luminance", (0.6, 0.6, 0.6, 0.5)), ("intensity", (0.6,) * 4),
                      ("alpha", (0.2, 0.4, 0.8, 0.6)), ("luminance_alpha", (0.6,) * 4),
                      ("rgb", (0.6, 0.6, 0.6, 0.5))):
        t = tex2d(lvl, base)
        v = verts(QUAD, color=col, tex={0: QUAD_UV})
        img = render(gl, gl_call(v, textures={0: t}, texenv={0: {"GL_TEXTURE_ENV_MODE": E["GL_REPLACE"]}}))
        near(img[3, 3], exp)


def test_two_unit_combine(gl):
    t0 = tex2d(np.array([[(0.8, 0.4, 0.2, 0.6)]]))
    t1 = tex2d(np.array([[(0.3, 0.9, 0.5, 1.0)]]))
    prim = np.array((0.1, 0.5, 0.9, 0.4))
    k = np.array((0.25, 0.5, 0.75, 0.2))
    env0 = {"GL_TEXTURE_ENV_MODE": E["GL_COMBINE"], "GL_COMBINE_RGB": E["GL_INTERPOLATE"],
            "GL_SOURCE0_RGB": E["GL_TEXTURE"], "GL_OPERAND0_RGB": E["GL_SRC_COLOR"],
            "GL_SOURCE1_RGB": E["GL_PRIMARY_COLOR"], "GL_OPERAND1_RGB": E["GL_SRC_COLOR"],
            "GL_SOURCE2_RGB": E["GL_CONSTANT"], "GL_OPERAND2_RGB": E["GL_SRC_ALPHA"],
            "GL_COMBINE_ALPHA": E["GL_MODULATE"],
            "GL_SOURCE0_ALPHA": E["GL_TEXTURE"], "GL_OPERAND0_ALPHA": E["GL_SRC_ALPHA"],
            "GL_SOURCE1_ALPHA": E["GL_PRIMARY_COLOR"], "GL_OPERAND1_ALPHA": E["GL_ONE_MINUS_SRC_ALPHA"],
            "GL_TEXTURE_ENV_COLOR": tuple(k), "GL_RGB_SCALE": 1.0, "GL_ALPHA_SCALE": 1.0}
    env1 = {"GL_TEXTURE_ENV_MODE": E["GL_COMBINE"], "GL_COMBINE_RGB": E["GL_ADD_SIGNED"],
            "GL_SOURCE0_RGB": E["GL_PREVIOUS"], "GL_OPERAND0_RGB": E["GL_SRC_COLOR"],
            "GL_SOURCE1_RGB": E["GL_TEXTURE"], "GL_OPERAND1_RGB": E["GL_ONE_MINUS_SRC_COLOR"],
            "GL_RGB_SCALE": 2.0,
            "GL_COMBINE_ALPHA": E["GL_REPLACE"],
            "GL_SOURCE0_ALPHA": E["GL_PREVIOUS"], "GL_OPERAND0_ALPHA": E["GL_SRC_ALPHA"],
            "GL_ALPHA_SCALE": 4.0}
    v = verts(QUAD, color=prim, tex={0: QUAD_UV, 1: QUAD_UV})
    img = render(gl, gl_call(v, textures={0: t0, 1: t1}, texenv={0: env0, 1: env1}))
    tx0, tx1 = np.array((0.8, 0.4, 0.2, 0.6)), np.array((0.3, 0.9, 0.5, 1.0))
    rgb0 = tx0[:3] * k[3] + prim[:3] * (1 - k[3])
    a0 = tx0[3] * (1 - prim[3])
    rgb1 = np.clip(2 * (rgb0 + (1 - tx1[:3]) - 0.5), 0, 1)
    a1 = min(4 * a0, 1)
    near(img[4, 4], (*rgb1, a1))


def test_d3d_pretransformed_pixel_centres(gl):
    # XYZRHW x in [2.3, 5.3): D3D pixel centres are integers -> pixels 3, 4, 5 (GL's
    # half-integer centres without the correction would give 2, 3, 4).
    x0, x1, y0, y1 = 2.3, 5.3, 1.3, 3.3
    pos = [(x0, y0, 0.5, 1), (x1, y0, 0.5, 1), (x1, y1, 0.5, 1), (x0, y0, 0.5, 1), (x1, y1, 0.5, 1), (x0, y1, 0.5, 1)]
    prog = CombinerProgram((Stage(None, op(Op.REPLACE, P), op(Op.REPLACE, PA)),))
    img = render(gl, d3d_call(verts(pos, color=(1, 1, 1, 1), pretransformed=True), prog))
    cov = img[..., 3] == 255
    assert set(np.nonzero(cov.any(axis=0))[0]) == {3, 4, 5}
    assert set(np.nonzero(cov.any(axis=1))[0]) == {2, 3}   # screen y down, centres 2 and 3


def test_d3d_transformed_pixel_centres_and_depth(gl):
    # The same rectangle through a D3D viewport (NDC y up, screen y down), clip z in [0, w].
    def ndc_x(xs):
        return xs / W * 2 - 1

    def ndc_y(ys):
        return 1 - ys / H * 2
    x0, x1, y0, y1 = ndc_x(2.3), ndc_x(5.3), ndc_y(1.3), ndc_y(3.3)
    pos = [(x0, y0, 0.25), (x1, y0, 0.25), (x1, y1, 0.25), (x0, y0, 0.25), (x1, y1, 0.25), (x0, y1, 0.25)]
    prog = CombinerProgram((Stage(None, op(Op.REPLACE, P), op(Op.REPLACE, PA)),))
    r = RasterState(depth_test=True, depth_func="less")
    near_ = d3d_call(verts(pos, color=(1, 0, 0, 1)), prog, raster=r)
    # a second, farther, full-screen quad must lose where the first is (D3D z 0.25 < 0.5)
    full = [(-1, -1, 0.5), (1, -1, 0.5), (1, 1, 0.5), (-1, -1, 0.5), (1, 1, 0.5), (-1, 1, 0.5)]
    far_ = d3d_call(verts(full, color=(0, 1, 0, 1)), prog, raster=r)
    img = render(gl, near_, far_)
    red = img[..., 0] == 255
    assert set(np.nonzero(red.any(axis=0))[0]) == {3, 4, 5}
    assert set(np.nonzero(red.any(axis=1))[0]) == {2, 3}
    assert (img[..., 1][~red] == 255).all()


def test_d3d_texcoords_follow_coord_set_and_pixel_centre(gl):
    # D3D pixel i has its centre at x = i: u = (i + 0.25) / 8 on an 8-texel ramp gives texel i.
    ramp = np.zeros((1, 8, 4), np.float32)
    ramp[0, :, 0] = np.arange(8) / 7.0
    ramp[..., 3] = 1
    t = tex2d(ramp)
    pos = [(0, 0, 0, 1), (8, 0, 0, 1), (8, 8, 0, 1), (0, 0, 0, 1), (8, 8, 0, 1), (0, 8, 0, 1)]
    uv = np.array([(0, 0), (1, 0), (1, 1), (0, 0), (1, 1), (0, 1)], np.float32)
    uv[:, 0] += 0.25 / 8
    v = verts(pos, pretransformed=True, tex={3: uv})   # the coordinates live in set 3
    prog = CombinerProgram((Stage(0, op(Op.REPLACE, T), op(Op.REPLACE, TA)),))
    call = d3d_call(v, prog, textures={0: t})
    call.units[0].coord_set = 3
    img = render(gl, call)
    assert list(img[4, :, 0]) == [round(i / 7 * 255) for i in range(8)]


def test_d3d_lowering_combine3_combine4_dot3(gl):
    tx = (0.7, 0.2, 0.9, 0.3)
    t = tex2d(np.array([[tx]]))
    prim = (0.4, 0.6, 0.1, 0.8)
    k = (0.9, 0.5, 0.25, 0.6)
    v = verts(QUAD, color=prim, tex={0: QUAD_UV, 1: QUAD_UV})
    T_, P_, K_ = np.array(tx), np.array(prim), np.array(k)
    cases = [
        # MODULATE_ADD (ATI combine3): a0*a2 + a1 -> D3D MODULATEALPHA_ADDCOLOR shape
        (Stage(0, op(Op.MODULATE_ADD, T, P, TA), op(Op.REPLACE, PA), constant=k),
         np.r_[np.clip(T_[:3] * T_[3] + P_[:3], 0, 1), P_[3]]),
        # ADD4 (NV combine4) with an INTERPOLATE alpha rewritten into combine4 form
        (Stage(0, op(Op.ADD4, T, C, P, Operand(Source.CONSTANT, invert=True)),
               op(Op.INTERPOLATE, TA, PA, CA), constant=k),
         np.r_[np.clip(T_[:3] * K_[:3] + P_[:3] * (1 - K_[:3]), 0, 1), T_[3] * K_[3] + P_[3] * (1 - K_[3])]),
        # DOT3 replicated into alpha (D3DTOP_DOTPRODUCT3 -> DOT3_RGBA) at scale 1
        (Stage(0, op(Op.DOT3, T, P), op(Op.DOT3, T, P)),
         np.full(4, np.clip(4 * np.sum((T_[:3] - 0.5) * (P_[:3] - 0.5)), 0, 1))),
        # SUBTRACT x2 and a ONE_MINUS constant alpha
        (Stage(0, op(Op.SUBTRACT, P, T, scale=2.0), op(Op.REPLACE, Operand(Source.CONSTANT, True, True)), constant=k),
         np.r_[np.clip(2 * (P_[:3] - T_[:3]), 0, 1), 1 - K_[3]]),
    ]
    for stage, expected in cases:
        img = render(gl, d3d_call(v, CombinerProgram((stage,)), textures={0: t}))
        near(img[4, 4], expected)


def test_d3d_two_stages_and_untextured_stage(gl):
    # stage 0 has no texture (a dummy is bound so GL evaluates it), stage 1 modulates
    t1 = tex2d(np.array([[(0.5, 1.0, 0.25, 1.0)]]))
    k = (0.2, 0.4, 0.6, 0.8)
    prog = CombinerProgram((
        Stage(None, op(Op.ADD, P, C), op(Op.MODULATE, PA, CA), constant=k),
        Stage(1, op(Op.MODULATE, T, PREV), op(Op.REPLACE, PREVA)),
    ))
    prim = (0.3, 0.3, 0.3, 0.5)
    v = verts(QUAD, color=prim, tex={1: QUAD_UV})
    img = render(gl, d3d_call(v, prog, textures={1: t1}))
    s0 = np.clip(np.array(prim[:3]) + np.array(k[:3]), 0, 1)
    near(img[4, 4], (*(s0 * np.array((0.5, 1.0, 0.25))), prim[3] * k[3]))


def _unsupported_setups():
    """D3D programs GL's texture environment cannot express (gl_lower raises)."""
    bump = Stage(0, op(Op.REPLACE, PREV), op(Op.REPLACE, PREVA), kind="bump", bump=Bump(1))
    spec = Stage(None, op(Op.MODULATE, P, Operand(Source.SECONDARY)), op(Op.REPLACE, PA))
    pre = Stage(None, op(Op.REPLACE, P), op(Op.REPLACE, PA))
    dot_alpha = Stage(0, op(Op.REPLACE, P), op(Op.DOT3, T, P))
    # D3DTOP_PREMODULATE on stage 0: stage 1's texel is scaled by unit 0's
    premod0 = Stage(0, op(Op.REPLACE, T), op(Op.REPLACE, TA), premodulate=True)
    premod1 = Stage(1, op(Op.MODULATE, T, P), op(Op.MODULATE, TA, PA), texture_scale_unit=0)
    white = {0: tex2d(np.ones((1, 1, 4)))}
    grey = {0: tex2d(np.array([[(0.25, 0.75, 0.5, 0.6)]]))}
    two = {0: tex2d(np.array([[(0.25, 0.75, 0.5, 0.6)]])), 1: tex2d(np.array([[(0.8, 0.4, 1.0, 0.5)]]))}
    return [("bump", CombinerProgram((bump,)), white, r"D3D stage 0: BUMPENVMAP needs GL_ATI_envmap_bumpmap"),
            ("specular", CombinerProgram((pre, spec)), None, r"D3D stage 1: D3DTA_SPECULAR"),
            ("dot3 alpha", CombinerProgram((dot_alpha,)), grey, r"D3D stage 0: DOTPRODUCT3 as the alpha"),
            ("premodulate", CombinerProgram((premod0, premod1)), two, r"D3D stage 1: PREMODULATE")]


def test_d3d_unsupported_setups_fail_with_stage_and_feature(gl):
    # on a driver without ARB_fragment_program (and ATI_envmap_bumpmap) these stop with the
    # stage and the missing feature
    v = verts(QUAD, color=(0.3, 0.6, 0.9, 0.5), tex={0: QUAD_UV})
    saved = gl.extensions
    gl.extensions = set(saved) - {"GL_ARB_fragment_program", "GL_ATI_envmap_bumpmap"}
    try:
        for name, prog, textures, message in _unsupported_setups():
            with pytest.raises(TraceError, match=message) as ei:
                gl.draw(d3d_call(v, prog, textures=textures))
            assert "t.trace:3:1" in str(ei.value), name
    finally:
        gl.extensions = saved
    # a DUDV texture read by the texture environment (no bump stage) needs
    # ATI_envmap_bumpmap for its (0, 0, 0, 1) colour
    dudv = Texture(levels=[np.zeros((4, 1, 1, 1), np.float32)], base_format="dudv", format="V8U8")
    with pytest.raises(TraceError, match="GL_ATI_envmap_bumpmap"):
        gl.draw(d3d_call(v, CombinerProgram((Stage(0, op(Op.REPLACE, T), op(Op.REPLACE, TA)),)),
                         textures={0: dudv}))


def test_d3d_setups_without_a_texenv_form_run_as_fragment_programs(gl):
    # with ARB_fragment_program the same setups render, and as the reference does
    from tracevm.backends.numpy_backend import NumpyBackend
    if "GL_ARB_fragment_program" not in gl.extensions:
        pytest.skip("this driver has no GL_ARB_fragment_program")
    v = verts(QUAD, color=(0.3, 0.6, 0.9, 0.5), tex={0: QUAD_UV}, spec=(0.5, 0.25, 0.125, 0.0))
    for name, prog, textures, _ in _unsupported_setups():
        call = d3d_call(v, prog, textures=textures)
        before = gl.fragment_program_draws
        got = render(gl, call)
        assert gl.fragment_program_draws == before + 1, name
        ref = NumpyBackend()
        want = render(ref, call)
        assert np.abs(got - want).max() <= 1, (name, got[4, 4], want[4, 4])


def test_fragment_program_covers_every_op():
    from tracevm.backends.gl_fragprog import _OP_CODE
    assert set(_OP_CODE) == set(Op)


def test_lowering_without_extensions():
    st = Stage(0, op(Op.MODULATE_ADD, T, P, TA), op(Op.REPLACE, PA))
    # no combine3 but combine4 present: rewritten as a0*a2 + a1*1 under COMBINE4_NV
    envs = lower_program(CombinerProgram((st,)), ALL_EXT - {"GL_ATI_texture_env_combine3"})
    params = dict(envs[0].params)
    assert params[E["GL_TEXTURE_ENV_MODE"]] == E["GL_COMBINE4_NV"]
    assert params[E["GL_SOURCE3_RGB_NV"]] == E["GL_ZERO"]
    assert params[E["GL_OPERAND3_RGB_NV"]] == E["GL_ONE_MINUS_SRC_COLOR"]
    with pytest.raises(GLLowerError, match="D3D stage 0: .*GL_ATI_texture_env_combine3"):
        lower_program(CombinerProgram((st,)), {"GL_ARB_texture_env_combine"})
    dot = Stage(0, op(Op.REPLACE, P), op(Op.DOT3, T, P))
    with pytest.raises(GLLowerError, match="alpha operation alone"):
        lower_program(CombinerProgram((dot,)), ALL_EXT)
    sub4 = Stage(0, op(Op.ADD4, T, P, T, P), op(Op.SUBTRACT, TA, PA))
    with pytest.raises(GLLowerError, match="COMBINE4_NV"):
        lower_program(CombinerProgram((sub4,)), ALL_EXT)
    # crossbar: stage 0 reading unit 2's texel enables unit 2 as a pass-through source
    xb = Stage(0, op(Op.MODULATE, T, Operand(Source.TEXTURE_N, unit=2)), op(Op.REPLACE, TA))
    envs = lower_program(CombinerProgram((xb,)), ALL_EXT)
    assert [e.unit for e in envs] == [0, 1, 2] and envs[2].texture_unit == 2
    with pytest.raises(GLLowerError, match="GL_ARB_texture_env_crossbar"):
        lower_program(CombinerProgram((xb,)), ALL_EXT - {"GL_ARB_texture_env_crossbar"})


def test_crossbar_reads_another_unit(gl):
    t0 = tex2d(np.array([[(1.0, 0.5, 0.25, 1.0)]]))
    t2 = tex2d(np.array([[(0.5, 0.5, 1.0, 0.5)]]))
    xb = Stage(0, op(Op.MODULATE, T, Operand(Source.TEXTURE_N, unit=2)),
               op(Op.MODULATE, TA, Operand(Source.TEXTURE_N, alpha=True, unit=2)))
    v = verts(QUAD, tex={0: QUAD_UV, 2: QUAD_UV})
    img = render(gl, d3d_call(v, CombinerProgram((xb,)), textures={0: t0, 2: t2}))
    near(img[4, 4], (0.5, 0.25, 0.25, 0.5))


def test_blend_alpha_test_cull_and_rect_clear(gl):
    prog = CombinerProgram((Stage(None, op(Op.REPLACE, P), op(Op.REPLACE, PA)),))
    base = d3d_call(verts(QUAD, color=(0.2, 0.4, 0.6, 1.0)), prog)
    over = d3d_call(verts(QUAD, color=(1.0, 0.0, 0.0, 0.25)), prog,
                    raster=RasterState(blend=True, src_blend="src_alpha", dst_blend="one_minus_src_alpha"))
    img = render(gl, base, over)
    near(img[2, 2], (0.25 + 0.2 * 0.75, 0.4 * 0.75, 0.6 * 0.75, 0.25 * 0.25 + 0.75))  # alpha blends too
    killed = d3d_call(verts(QUAD, color=(0, 1, 0, 0.4)), prog,
                      raster=RasterState(alpha_test=True, alpha_func="greater", alpha_ref=0.5))
    img = render(gl, base, killed)
    near(img[2, 2], (0.2, 0.4, 0.6, 1.0))
    # QUAD is counter-clockwise in NDC (y up), so its signed area on screen (y down) is
    # negative: screen winding "ccw" (pipeline.raster.signed_area)
    for api_call in (lambda r: d3d_call(verts(QUAD, color=(1, 1, 1, 1)), prog, raster=r),
                     lambda r: gl_call(verts(QUAD, color=(1, 1, 1, 1)), raster=r)):
        img = render(gl, api_call(RasterState(cull="ccw", flat_vertex="last")))
        assert img[..., 3].max() == 0
        img = render(gl, api_call(RasterState(cull="cw", flat_vertex="last")))
        assert img[..., 3].min() == 255
    gl.resize(W, H)
    gl.clear((0, 0, 0, 1), 1.0)
    gl.clear((1, 0, 0, 1), None, rect=(1, 2, 4, 3))   # top-left origin, exclusive end
    img = gl.read()
    assert img[2, 1:4, 0].tolist() == [255] * 3 and img[..., 0].sum() == 3 * 255


def test_gl_lighting_directional(gl):
    # one directional light along +z (eye space), normal +z: colour = emission + ambient
    # terms + diffuse * N.L (GL 1.5 §2.14.1)
    light = GLLight(ambient=(0.1, 0.1, 0.1, 1), diffuse=(0.8, 0.6, 0.4, 1), specular=(0, 0, 0, 1),
                    position=(0.0, 0.6, 0.8, 0.0))
    mat = GLMaterial(ambient=(0.5, 0.5, 0.5, 1), diffuse=(1.0, 0.5, 0.25, 0.75))
    lt = Lighting(api="gl", enabled=True, lights=[light], material=mat, ambient=(0.2, 0.2, 0.2, 1))
    v = verts(QUAD, normal=np.tile((0.0, 0.0, 1.0), (6, 1)))
    img = render(gl, gl_call(v, lighting=lt))
    amb = 0.2 * 0.5 + 0.1 * 0.5
    dif = np.array((0.8, 0.6, 0.4)) * np.array((1.0, 0.5, 0.25)) * 0.8
    near(img[4, 4], (*(amb + dif), 0.75))


def test_texture_cache_and_reupload(gl):
    t = tex2d(np.array([[(1.0, 0.0, 0.0, 1.0)]]))
    v = verts(QUAD, tex={0: QUAD_UV})
    env = {0: {"GL_TEXTURE_ENV_MODE": E["GL_REPLACE"]}}
    img = render(gl, gl_call(v, textures={0: t}, texenv=env))
    near(img[0, 0], (1, 0, 0, 1))
    n = len(gl._textures)
    img = render(gl, gl_call(v, textures={0: t}, texenv=env))
    assert len(gl._textures) == n   # cached
    t.levels = [np.moveaxis(np.array([[(0.0, 0.0, 1.0, 1.0)]], np.float32), -1, 0)[:, None]]
    img = render(gl, gl_call(v, textures={0: t}, texenv=env))
    near(img[0, 0], (0, 0, 1, 1))   # new level data -> re-uploaded


def test_gl_rejected_texenv_is_an_error(gl):
    t = tex2d(np.ones((1, 1, 4)))
    v = verts(QUAD, tex={0: QUAD_UV})
    call = gl_call(v, textures={0: t}, texenv={0: {"GL_TEXTURE_ENV_MODE": E["GL_COMBINE"],
                                                   "GL_COMBINE_RGB": E["GL_BUMP_ENVMAP_ATI"]}})
    with pytest.raises((GLBackendError, TraceError), match="GL unit 0: GL_BUMP_ENVMAP_ATI"):
        gl.draw(call)


_WIDE = """tvRenderTarget(64, 64);
glClearColor(0, 0, 0, 1);
glClear(GL_COLOR_BUFFER_BIT);
glMatrixMode(GL_PROJECTION);
glLoadIdentity();
glOrtho(0, 64, 0, 64, -1, 1);
glLineWidth(%(w)s);
glBegin(GL_LINES);
%(lines)s
glEnd();
tvPresent();
"""


@pytest.mark.parametrize("width", [1.0, 3.0, 5.0])
def test_wide_lines_agree_with_mesa(gl, width):
    """GL 1.5 §3.4.2 wide lines, against llvmpipe (softpipe's one-pixel lines already
    differ at a third of their pixels, test_gl_crosscheck's line rule). Axis-aligned lines
    have one reading and must match exactly; sloped ones may differ at ends and exact
    ties (GL 1.5 §3.4.1's latitude), measured at ~1 % of their pixels."""
    import tracevm.api as tv
    straight = ("glColor3f(1, 0, 0); glVertex2f(4.5, 10.5); glVertex2f(60.5, 10.5);\n"
                "glColor3f(0, 1, 0); glVertex2f(10.5, 4.5); glVertex2f(10.5, 60.5);\n"
                "glColor3f(0, 0, 1); glVertex2f(60.5, 40.5); glVertex2f(20.5, 40.5);")
    sloped = ("glColor3f(0, 0, 1); glVertex2f(14.3, 20.2); glVertex2f(58.7, 41.9);\n"
              "glColor3f(1, 1, 0); glVertex2f(20.2, 14.3); glVertex2f(41.1, 58.6);")
    for lines, exact in ((straight, True), (sloped, False)):
        trace = tv.loads(_WIDE % {"w": width, "lines": lines}, name="wide.trace")
        a = tv.run(trace, backend="numpy").image.astype(int)
        b = tv.run(trace, backend=gl).image.astype(int)
        lit = (a[..., :3].max(axis=2) > 0) | (b[..., :3].max(axis=2) > 0)
        same = (np.abs(a - b).max(axis=2) <= 2)
        if exact:
            assert same.all(), np.argwhere(~same)[:8]
        else:
            assert same[lit].mean() > 0.97, same[lit].mean()
        # both are really wide: about `width` pixels per column or row
        assert lit.sum() > 2 * width * 30
