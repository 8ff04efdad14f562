"""Rasterizer: fill rule, pixel centres, perspective, clipping, culling, depth, assembly,
flat shading, lines and points."""
import numpy as np
import pytest

from tracevm.combiner.program import CombinerProgram
from tracevm.pipeline import assemble, render
from tracevm.pipeline.drawcall import (DrawCall, Lighting, RasterState, TextureUnit,
                                       VertexState, Vertices)
from tracevm.pipeline.framebuffer import Framebuffer
from tracevm.pipeline.render import draw


def make_call(pos, color=None, prim="triangles", api="d3d", pre=True, size=(16, 16),
              rs=None, mv=None, proj=None, tex0=None, indices=None, projected=False):
    pos = np.asarray(pos, np.float64)
    n = len(pos)
    if pos.shape[1] == 3:
        pos = np.c_[pos, np.ones(n)]
    if color is None:
        color = np.ones((n, 4))
    color = np.asarray(color, np.float32)
    tcs = [np.tile(np.array([0, 0, 0, 1], np.float32), (n, 1)) for _ in range(8)]
    if tex0 is not None:
        tcs[0] = np.asarray(tex0, np.float32)
    V = Vertices(position=pos, color=color, specular=np.zeros((n, 4), np.float32),
                 texcoords=tcs, pretransformed=pre)
    W, H = size
    vs = VertexState(modelview=np.eye(4) if mv is None else mv,
                     projection=np.eye(4) if proj is None else proj,
                     viewport=(0, 0, W, H, 0.0, 1.0), api=api, lighting=Lighting(api=api),
                     texture_projected=[projected] * 8)
    return DrawCall(primitive=prim, vertices=V, indices=indices, vertex_state=vs,
                    raster=rs or RasterState(), units=[TextureUnit() for _ in range(8)],
                    program=CombinerProgram(stages=()), api=api)


ADD = dict(blend=True, src_blend="one", dst_blend="one")


def counts(fb):
    """Per-pixel number of additive 1/255 hits."""
    return fb.to_rgba8()[..., 0].astype(int)


def tick():
    return np.float32(1.0 / 255.0)


def add_draw(fb, pos, prim="triangles", api="d3d", pre=True, **kw):
    n = len(pos)
    col = np.full((n, 4), 1.0 / 255.0)
    draw(fb, make_call(pos, col, prim=prim, api=api, pre=pre, size=(fb.width, fb.height),
                       rs=RasterState(**ADD), **kw))


# -- fill rule -----------------------------------------------------------------------------
@pytest.mark.parametrize("api", ["d3d", "gl"])
def test_shared_edge_covers_each_pixel_once(api):
    rng = np.random.default_rng(1)
    for _ in range(20):
        fb = Framebuffer(24, 24)
        a, b, c, d = (rng.uniform(0, 24, 2) for _ in range(4))
        side = lambda p: np.sign((c[0] - a[0]) * (p[1] - a[1]) - (c[1] - a[1]) * (p[0] - a[0]))
        if side(b) == side(d):
            d = a + c - d          # put d on the other side of the diagonal a-c
        # a quad split along the diagonal a-c, in both windings
        pos = [[*a, .5, 1], [*b, .5, 1], [*c, .5, 1], [*a, .5, 1], [*c, .5, 1], [*d, .5, 1]]
        add_draw(fb, pos, api=api)
        assert counts(fb).max() <= 1


@pytest.mark.parametrize("api", ["d3d", "gl"])
def test_fan_around_point_covers_each_pixel_once(api):
    for centre in ([8.0, 8.0], [8.5, 8.5], [8.25, 7.75]):
        fb = Framebuffer(17, 17)
        ang = np.linspace(0, 2 * np.pi, 13)
        ring = np.c_[centre[0] + 7 * np.cos(ang), centre[1] + 7 * np.sin(ang)]
        # exact rim points on pixel centres where possible (hits ties on purpose)
        ring = np.round(ring * 2) / 2
        pos = [[*centre, .5, 1]] + [[x, y, .5, 1] for x, y in ring]
        add_draw(fb, pos, prim="triangle_fan", api=api)
        cnt = counts(fb)
        assert cnt.max() == 1
        # everything strictly inside the ring polygon is covered
        c = 0.5 if api == "gl" else 0.0
        assert cnt[int(centre[1] - c + 0.5), int(centre[0] - c + 0.5)] == 1
        assert cnt.sum() > 100


def test_grid_of_triangles_is_watertight():
    fb = Framebuffer(32, 32)
    rng = np.random.default_rng(5)
    g = np.stack(np.meshgrid(np.arange(5) * 8.0, np.arange(5) * 8.0), -1)
    g[1:-1, 1:-1] += rng.uniform(-3, 3, (3, 3, 2))
    pos = []
    for y in range(4):
        for x in range(4):
            p = [g[y, x], g[y, x + 1], g[y + 1, x], g[y + 1, x + 1]]
            pos += [p[0], p[1], p[2], p[1], p[3], p[2]]
    pos = [[*p, .5, 1] for p in pos]
    add_draw(fb, pos)
    cnt = counts(fb)
    assert (cnt[:32, :32] == 1).all()   # the grid spans [0, 32]: every pixel exactly once


# -- pixel centres ---------------------------------------------------------------------------
def test_d3d_and_gl_pixel_centres():
    # D3D: centres at integers; a square from -0.5 to 3.5 covers pixels 0..3
    fb = Framebuffer(8, 8)
    add_draw(fb, [[-.5, -.5, .5, 1], [3.5, -.5, .5, 1], [-.5, 3.5, .5, 1], [3.5, 3.5, .5, 1]],
             prim="triangle_strip")
    cnt = counts(fb)
    assert cnt[:4, :4].min() == 1 and cnt.sum() == 16
    # D3D square 0..4 also covers exactly 4x4 (pixels 0..3: left/top edges included)
    fb = Framebuffer(8, 8)
    add_draw(fb, [[0, 0, .5, 1], [4, 0, .5, 1], [0, 4, .5, 1], [4, 4, .5, 1]], prim="triangle_strip")
    cnt = counts(fb)
    assert cnt[:4, :4].min() == 1 and cnt.sum() == 16
    # GL: window square 0..4 (ndc of an 8x8 viewport) covers the bottom-left 4x4 pixels
    fb = Framebuffer(8, 8)
    pos = [[-1, -1, 0], [0, -1, 0], [-1, 0, 0], [0, 0, 0]]
    add_draw(fb, pos, prim="triangle_strip", api="gl", pre=False)
    cnt = counts(fb)
    assert cnt[4:, :4].min() == 1 and cnt.sum() == 16


# -- perspective -------------------------------------------------------------------------------
def test_perspective_correct_colour_and_texcoords(monkeypatch):
    # a pretransformed triangle with different rhw per vertex
    P = np.array([[1.0, 1.0], [30.0, 2.0], [4.0, 29.0]])
    rhw = np.array([1.0, 0.2, 0.5])
    col = np.array([[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1]], np.float64)
    tc = np.array([[0, 0, 0, 1], [1, 0, 0, 1], [0, 1, 0, 1]], np.float32)
    seen = {}

    def fake(program, units, frags, api, precision, probe):
        seen.setdefault("c", []).append((frags.x.copy(), frags.y.copy(), frags.coords[0].copy(),
                                         frags.primary.copy()))
        return frags.primary

    monkeypatch.setattr(render, "_evaluate", fake)
    call = make_call(np.c_[P, np.full(3, .5), rhw], col, size=(32, 32), tex0=tc)
    call.program = CombinerProgram(stages=(_tex_stage(),))
    draw(Framebuffer(32, 32), call)
    x = np.concatenate([s[0] for s in seen["c"]])
    y = np.concatenate([s[1] for s in seen["c"]])
    st = np.concatenate([s[2] for s in seen["c"]], axis=1)
    pr = np.concatenate([s[3] for s in seen["c"]], axis=1)
    # analytic: screen barycentrics l, perspective weights l*rhw / sum(l*rhw)
    d = (P[1, 0] - P[0, 0]) * (P[2, 1] - P[0, 1]) - (P[2, 0] - P[0, 0]) * (P[1, 1] - P[0, 1])
    l1 = ((x - P[0, 0]) * (P[2, 1] - P[0, 1]) - (P[2, 0] - P[0, 0]) * (y - P[0, 1])) / d
    l2 = ((P[1, 0] - P[0, 0]) * (y - P[0, 1]) - (x - P[0, 0]) * (P[1, 1] - P[0, 1])) / d
    lam = np.stack([1 - l1 - l2, l1, l2])
    wgt = lam * rhw[:, None]
    wgt /= wgt.sum(0)
    assert np.allclose(st[0], wgt[1], atol=2e-4)
    assert np.allclose(st[1], wgt[2], atol=2e-4)
    assert np.allclose(pr[:3], wgt, atol=2e-4)


def _tex_stage():
    from tracevm.combiner.program import Channel, Op, Operand, Source, Stage
    return Stage(unit=0, rgb=Channel(Op.MODULATE, (Operand(Source.TEXTURE), Operand(Source.PRIMARY))),
                 alpha=Channel(Op.REPLACE, (Operand(Source.PRIMARY, alpha=True),)))


def test_projected_texcoords_and_analytic_derivatives(monkeypatch):
    from tracevm.texture.texture import Texture
    got = {}

    def fake(program, units, frags, api, precision, probe):
        got["f"] = frags
        return frags.primary

    monkeypatch.setattr(render, "_evaluate", fake)
    # affine screen quad with q varying: s/q must be the projective quotient
    tc = np.array([[0, 0, 0, 1], [8, 0, 0, 2], [0, 8, 0, 1], [8, 8, 0, 2]], np.float32)
    pos = [[0, 0, .5, 1], [16, 0, .5, 1], [0, 16, .5, 1], [16, 16, .5, 1]]
    call = make_call(pos, prim="triangle_strip", tex0=tc, projected=True)
    call.program = CombinerProgram(stages=(_tex_stage(),))
    lvl = np.ones((4, 1, 4, 4), np.float32)
    call.units[0] = TextureUnit(texture=Texture(levels=[lvl, lvl[:, :, :2, :2]], base_format="rgba"),
                                mip_filter="nearest")
    draw(Framebuffer(16, 16), call)
    f = got["f"]
    x = f.x.astype(float)
    y = f.y.astype(float)
    q = 1 + x / 16
    s = (8 * x / 16) / q
    assert np.allclose(f.coords[0][0], s, atol=1e-5)
    assert np.allclose(f.coords[0][1], (8 * y / 16) / q, atol=1e-5)
    ds_dx = (0.5 * q - (x / 2) / 16) / q ** 2
    assert np.allclose(f.derivs[0][0], ds_dx, atol=1e-5)
    assert np.allclose(f.derivs[0][3], 0.0, atol=1e-6)
    assert np.allclose(f.derivs[0][4], 0.5 / q, atol=1e-5)


# -- clipping ----------------------------------------------------------------------------------
def _frustum(l, r, b, t, n, f):
    m = np.zeros((4, 4))
    m[0, 0] = 2 * n / (r - l)
    m[1, 1] = 2 * n / (t - b)
    m[0, 2] = (r + l) / (r - l)
    m[1, 2] = (t + b) / (t - b)
    m[2, 2] = -(f + n) / (f - n)
    m[2, 3] = -2 * f * n / (f - n)
    m[3, 2] = -1
    return m


@pytest.mark.parametrize("api", ["gl", "d3d"])
def test_near_plane_clipping_no_wraparound(api):
    # a floor triangle at y = -1 reaching from in front of the camera to behind it
    proj = _frustum(-1, 1, -1, 1, 1, 100)
    if api == "d3d":
        # D3D's z range [0, w]: z_d3d = (z_gl + w) / 2
        proj = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, .5, .5], [0, 0, 0, 1]]) @ proj
    pos = [[-3, -1, -50], [3, -1, -50], [0, -1, 10]]
    fb = Framebuffer(32, 32)
    add_draw(fb, pos, api=api, pre=False, proj=proj)
    cnt = counts(fb)
    assert cnt.max() == 1
    assert cnt[:16].sum() == 0          # nothing above the horizon (rows 0..15)
    assert cnt[16:].sum() > 100         # the visible part of the floor is drawn
    # a triangle entirely behind the camera draws nothing
    fb = Framebuffer(32, 32)
    add_draw(fb, [[-3, -1, 5], [3, -1, 5], [0, -1, 10]], api=api, pre=False, proj=proj)
    assert counts(fb).sum() == 0


def test_clipped_shared_edge_stays_watertight():
    proj = _frustum(-1, 1, -1, 1, 1, 100)
    fb = Framebuffer(32, 32)
    a, b, c, d = [-3, -1, -40], [3, -1, -40], [3, -1, 8], [-3, -1, 8]
    add_draw(fb, [a, b, c, a, c, d], api="gl", pre=False, proj=proj)
    cnt = counts(fb)
    assert cnt.max() == 1 and cnt.sum() > 200


# -- culling -----------------------------------------------------------------------------------
def test_culling():
    cw = [[0, 0, .5, 1], [8, 0, .5, 1], [0, 8, .5, 1]]      # clockwise on screen (y down)
    ccw = [cw[0], cw[2], cw[1]]
    for cull, exp_cw, exp_ccw in (("none", True, True), ("cw", False, True), ("ccw", True, False)):
        for pos, exp in ((cw, exp_cw), (ccw, exp_ccw)):
            fb = Framebuffer(8, 8)
            draw(fb, make_call(pos, size=(8, 8), rs=RasterState(cull=cull)))
            assert (fb.to_rgba8()[..., 0].sum() > 0) == exp, (cull, pos)
    # degenerate triangles draw nothing
    fb = Framebuffer(8, 8)
    draw(fb, make_call([[0, 0, .5, 1], [4, 4, .5, 1], [8, 8, .5, 1]], size=(8, 8)))
    assert fb.to_rgba8().sum() == 0


# -- depth ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("func,expect", [("never", 0), ("less", 1), ("equal", 2), ("lequal", 3),
                                         ("greater", 4), ("notequal", 5), ("gequal", 6),
                                         ("always", 7)])
def test_depth_funcs(func, expect):
    # three columns with stored depth 0.25 / 0.5 / 0.75; draw z = 0.5 everywhere
    fb = Framebuffer(3, 1)
    fb.depth[:] = [0.25, 0.5, 0.75]
    quad = [[-.5, -.5, .5, 1], [2.5, -.5, .5, 1], [-.5, .5, .5, 1], [2.5, .5, .5, 1]]
    draw(fb, make_call(quad, prim="triangle_strip", size=(3, 1),
                       rs=RasterState(depth_test=True, depth_func=func)))
    written = fb.to_rgba8()[0, :, 0] > 0
    truth = {"never": [0, 0, 0], "less": [0, 0, 1], "equal": [0, 1, 0], "lequal": [0, 1, 1],
             "greater": [1, 0, 0], "notequal": [1, 0, 1], "gequal": [1, 1, 0],
             "always": [1, 1, 1]}[func]
    assert written.tolist() == [bool(v) for v in truth]
    assert np.allclose(fb.depth[0], np.where(truth, 0.5, [0.25, 0.5, 0.75]))


def test_depth_write_disabled_and_order_within_a_draw():
    fb = Framebuffer(4, 4)
    quad = lambda z: [[-.5, -.5, z, 1], [3.5, -.5, z, 1], [-.5, 3.5, z, 1], [3.5, 3.5, z, 1]]
    draw(fb, make_call(quad(0.3), prim="triangle_strip", size=(4, 4),
                       rs=RasterState(depth_test=True, depth_write=False)))
    assert (fb.depth == 1.0).all() and fb.to_rgba8()[..., 0].min() == 255
    # two overlapping quads in one draw: the far one drawn second must be rejected (less)
    fb = Framebuffer(4, 4)
    pos = quad(0.3) + quad(0.6)
    col = [[1, 0, 0, 1]] * 4 + [[0, 1, 0, 1]] * 4
    draw(fb, make_call(pos, col, prim="triangles", indices=np.array([0, 1, 2, 1, 3, 2, 4, 5, 6, 5, 7, 6]),
                       size=(4, 4), rs=RasterState(depth_test=True, depth_func="less")))
    img = fb.to_rgba8()
    assert (img[..., 0] == 255).all() and (img[..., 1] == 0).all()
    assert np.allclose(fb.depth, 0.3)
    # without depth test the later primitive wins at every pixel
    fb = Framebuffer(4, 4)
    draw(fb, make_call(pos, col, prim="triangles", indices=np.array([0, 1, 2, 1, 3, 2, 4, 5, 6, 5, 7, 6]),
                       size=(4, 4)))
    assert (fb.to_rgba8()[..., 1] == 255).all()


# -- assembly ----------------------------------------------------------------------------------
def test_assembly_orders():
    t, p, f = assemble.triangles("triangle_strip", 5, "first")
    assert t.tolist() == [[0, 1, 2], [2, 1, 3], [2, 3, 4]]
    assert p.tolist() == [0, 1, 2]
    t, p, f = assemble.triangles("triangle_strip", 5, "last")
    assert p.tolist() == [2, 3, 4]
    t, p, f = assemble.triangles("triangle_fan", 5, "first")
    assert t.tolist() == [[0, 1, 2], [0, 2, 3], [0, 3, 4]] and p.tolist() == [1, 2, 3]
    t, p, f = assemble.triangles("quads", 8, "last")
    assert t.tolist() == [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]]
    assert p.tolist() == [3, 3, 7, 7]
    assert f.tolist()[:2] == [[True, True, False], [False, True, True]]
    t, p, f = assemble.triangles("quad_strip", 6, "last")
    assert t.tolist() == [[0, 1, 3], [0, 3, 2], [2, 3, 5], [2, 5, 4]]
    assert p.tolist() == [3, 3, 5, 5]
    t, p, f = assemble.triangles("polygon", 5, "last")
    assert p.tolist() == [0, 0, 0]
    assert f.tolist() == [[True, True, False], [False, True, False], [False, True, True]]
    s, p = assemble.lines("line_loop", 3, "first")
    assert s.tolist() == [[0, 1], [1, 2], [2, 0]]
    s, p = assemble.lines("line_strip", 3, "last")
    assert s.tolist() == [[0, 1], [1, 2]] and p.tolist() == [1, 2]
    assert assemble.triangles("triangles", 5)[0].shape == (1, 3)   # incomplete ones dropped


@pytest.mark.parametrize("prim", ["triangle_strip", "triangle_fan", "quad_strip", "polygon", "quads"])
def test_strip_winding_is_consistent(prim):
    # a row of vertices whose first triangle is clockwise: culling ccw keeps all of them
    if prim == "triangle_fan" or prim == "polygon":
        ang = np.linspace(0, np.pi * 1.5, 6)
        pos = [[8, 8, .5, 1]] + [[8 + 7 * np.cos(a), 8 + 7 * np.sin(a), .5, 1] for a in ang]
    elif prim == "quads":
        pos = [[0, 0, .5, 1], [8, 0, .5, 1], [8, 8, .5, 1], [0, 8, .5, 1],
               [8, 0, .5, 1], [16, 0, .5, 1], [16, 8, .5, 1], [8, 8, .5, 1]]
    else:
        pos = [[0, 0, .5, 1], [0, 8, .5, 1], [4, 0, .5, 1], [4, 8, .5, 1], [8, 0, .5, 1],
               [8, 8, .5, 1], [12, 0, .5, 1], [12, 8, .5, 1]]
        if prim == "triangle_strip":
            pos = [pos[1], pos[0]] + pos[2:]
            pos = [pos[0], pos[1], pos[3], pos[2], pos[5], pos[4], pos[7], pos[6]]
    a = assemble.triangles(prim, len(pos))[0]
    P = np.asarray(pos)[:, :2]
    X, Y = P[a, 0], P[a, 1]
    area = (X[:, 1] - X[:, 0]) * (Y[:, 2] - Y[:, 0]) - (X[:, 2] - X[:, 0]) * (Y[:, 1] - Y[:, 0])
    assert (np.sign(area) == np.sign(area[0])).all()
    full = Framebuffer(16, 16)
    draw(full, make_call(pos, prim=prim, size=(16, 16)))
    culled = Framebuffer(16, 16)
    keep = "ccw" if area[0] > 0 else "cw"
    draw(culled, make_call(pos, prim=prim, size=(16, 16), rs=RasterState(cull=keep)))
    assert np.array_equal(full.to_rgba8(), culled.to_rgba8())
    assert full.to_rgba8()[..., 0].sum() > 0


# -- flat shading --------------------------------------------------------------------------------
@pytest.mark.parametrize("prim,flat_vertex,expect", [
    ("triangles", "first", (0, None)), ("triangles", "last", (2, None)),
    ("triangle_fan", "first", (1, 2)), ("triangle_fan", "last", (2, 3)),
    ("triangle_strip", "first", (0, 1)), ("triangle_strip", "last", (2, 3)),
    ("quads", "last", (3, 3)), ("quads", "first", (0, 0)),
    ("polygon", "last", (0, 0)), ("polygon", "first", (0, 0))])
def test_flat_shading_provoking_vertex(prim, flat_vertex, expect):
    pos = [[0, 0, .5, 1], [8, 0, .5, 1], [8, 8, .5, 1], [0, 8, .5, 1]]
    if prim == "triangles":
        pos = pos[:3]
    if prim == "triangle_strip":
        pos = [pos[0], pos[1], pos[3], pos[2]]
    cols = [[.2, 0, 0, 1], [.4, 0, 0, 1], [.6, 0, 0, 1], [.8, 0, 0, 1]][:len(pos)]
    fb = Framebuffer(8, 8)
    draw(fb, make_call(pos, cols, prim=prim, size=(8, 8),
                       rs=RasterState(shade="flat", flat_vertex=flat_vertex)))
    r = fb.to_rgba8()[..., 0]
    # first triangle: the upper-right half (pixel row 1, column 6); second: lower-left
    if prim == "triangle_strip":
        assert r[1, 1] == round(cols[expect[0]][0] * 255)
        assert r[6, 6] == round(cols[expect[1]][0] * 255)
        return
    assert r[1, 6] == round(cols[expect[0]][0] * 255)
    if expect[1] is not None:
        assert r[6, 1] == round(cols[expect[1]][0] * 255)


def test_gouraud_interpolates():
    fb = Framebuffer(8, 1)
    pos = [[-.5, -.5, .5, 1], [7.5, -.5, .5, 1], [-.5, .5, .5, 1], [7.5, .5, .5, 1]]
    cols = [[0, 0, 0, 1], [1, 0, 0, 1], [0, 0, 0, 1], [1, 0, 0, 1]]
    draw(fb, make_call(pos, cols, prim="triangle_strip", size=(8, 1)))
    r = fb.to_rgba8()[0, :, 0].astype(float)
    expect = np.floor((np.arange(8) + 0.5) / 8 * 255 + 0.5)
    assert np.abs(r - expect).max() <= 1


# -- lines and points ----------------------------------------------------------------------------
def test_lines_touch_expected_pixels():
    fb = Framebuffer(8, 8)
    add_draw(fb, [[1, 2, .5, 1], [6, 2, .5, 1]], prim="lines")
    cnt = counts(fb)
    assert np.flatnonzero(cnt[2]).tolist() == [1, 2, 3, 4, 5] and cnt.sum() == 5  # end excluded
    fb = Framebuffer(8, 8)
    add_draw(fb, [[0, 0, .5, 1], [5, 5, .5, 1]], prim="lines")
    cnt = counts(fb)
    assert [tuple(p) for p in np.argwhere(cnt)] == [(k, k) for k in range(5)]
    # a strip hits its shared vertex once, a loop closes
    fb = Framebuffer(8, 8)
    add_draw(fb, [[1, 1, .5, 1], [6, 1, .5, 1], [6, 6, .5, 1], [1, 6, .5, 1]], prim="line_loop")
    cnt = counts(fb)
    assert cnt.max() == 1 and cnt.sum() == 20
    # GL: window line from (0.5, 0.5) to (4.5, 0.5) covers the 4 pixels of the bottom row
    fb = Framebuffer(8, 8)
    add_draw(fb, [[-7 / 8, -7 / 8, 0], [1 / 8, -7 / 8, 0]], prim="lines", api="gl", pre=False)
    cnt = counts(fb)
    assert np.flatnonzero(cnt[7]).tolist() == [0, 1, 2, 3] and cnt.sum() == 4


def test_lines_follow_the_diamond_exit_rule():
    # the start lies inside pixel 0's diamond and the segment exits it: pixel 0 is drawn;
    # the end lies inside pixel 3's diamond: not drawn (GL 1.5 §3.4.1)
    fb = Framebuffer(8, 8)
    add_draw(fb, [[0.4, 2, .5, 1], [2.7, 2, .5, 1]], prim="lines")
    assert np.flatnonzero(counts(fb)[2]).tolist() == [0, 1, 2]
    # reversed direction: pixel 3 (start side) now exits, pixel 0 holds the end
    fb = Framebuffer(8, 8)
    add_draw(fb, [[2.7, 2, .5, 1], [0.4, 2, .5, 1]], prim="lines")
    assert np.flatnonzero(counts(fb)[2]).tolist() == [1, 2, 3]
    # a y-major line: one fragment per row, the nearest column
    fb = Framebuffer(8, 8)
    add_draw(fb, [[1, 0, .5, 1], [3, 6, .5, 1]], prim="lines")
    cnt = counts(fb)
    assert (cnt.sum(axis=1)[:6] == 1).all() and cnt.sum() == 6
    assert [int(np.flatnonzero(r)[0]) for r in cnt[:6]] == [1, 1, 2, 2, 2, 3]


@pytest.mark.parametrize("width,rows", [(1, [3]), (3, [2, 3, 4]), (4.6, [1, 2, 3, 4, 5]),
                                         (0.2, [3])])
def test_gl_wide_lines_are_columns_of_fragments(width, rows):
    # GL 1.5 §3.4.2: the width rounds to an integer w (0 -> 1); the segment moves by
    # -(w-1)/2 in window y and every fragment becomes a column of w growing in +y.
    # x-major, window (0.5, 3.5) -> (6.5, 3.5) in an 8x8 GL target: columns 0..5 (the end
    # pixel's diamond holds the end point), window rows `rows` (screen row = 7 - row).
    def ndc(x, y):
        return [x / 4 - 1, y / 4 - 1, 0]

    fb = Framebuffer(8, 8)
    col = np.full((2, 4), 1.0 / 255.0)
    draw(fb, make_call([ndc(0.5, 3.5), ndc(6.5, 3.5)], col, prim="lines", api="gl", pre=False,
                       size=(8, 8), rs=RasterState(line_width=width, **ADD)))
    cnt = counts(fb)
    assert cnt.max() == 1
    assert sorted(7 - r for r in set(np.argwhere(cnt)[:, 0].tolist())) == rows
    assert set(np.argwhere(cnt)[:, 1].tolist()) == set(range(6))
    assert cnt.sum() == 6 * len(rows)
    # y-major, window (3.5, 0.5) -> (3.5, 6.5): rows 0..5, columns 3 -/+ (w-1)/2 growing in +x
    fb = Framebuffer(8, 8)
    draw(fb, make_call([ndc(3.5, 0.5), ndc(3.5, 6.5)], col, prim="lines", api="gl", pre=False,
                       size=(8, 8), rs=RasterState(line_width=width, **ADD)))
    cnt = counts(fb)
    assert sorted(set(np.argwhere(cnt)[:, 1].tolist())) == rows
    assert cnt.sum() == 6 * len(rows) and cnt.max() == 1


@pytest.mark.parametrize("width", [3, 5])
def test_gl_wide_sloped_lines_cover_the_parallelogram(width):
    # An independent reading of GL 1.5 §3.4.2 for odd widths: in every column the line
    # crosses (its first and last columns aside, where the diamond-exit rule decides), the
    # fragments are the rows whose centre lies within w/2 of the line, measured vertically
    # at the column centre -- the parallelogram the spec's figure 3.5 shows.
    rng = np.random.default_rng(width)
    N = 64
    for _ in range(12):
        x0, x1 = sorted(rng.uniform(2, N - 2, 2))
        if x1 - x0 < 10:
            continue
        y0, y1 = rng.uniform(10, N - 10, 2)
        if abs(y1 - y0) > 0.9 * (x1 - x0):
            continue                       # keep it x-major
        fb = Framebuffer(N, N)
        pos = [[x / (N / 2) - 1, y / (N / 2) - 1, 0] for x, y in ((x0, y0), (x1, y1))]
        draw(fb, make_call(pos, np.full((2, 4), 1.0 / 255.0), prim="lines", api="gl",
                           pre=False, size=(N, N), rs=RasterState(line_width=width, **ADD)))
        cnt = counts(fb)
        assert cnt.max() == 1
        cols = np.unique(np.argwhere(cnt)[:, 1])
        for i in cols[1:-1]:
            yc = y0 + (i + 0.5 - x0) * (y1 - y0) / (x1 - x0)
            d = np.abs(np.arange(N) + 0.5 - yc)
            if np.any(np.abs(d - width / 2) < 1e-6):
                continue                   # an exact tie: either row may be chosen
            want = sorted(np.flatnonzero(d < width / 2).tolist())
            got = sorted((N - 1 - np.flatnonzero(cnt[:, i])).tolist())
            assert got == want, (i, yc, got, want)


def test_line_colour_interpolation_and_points():
    fb = Framebuffer(8, 1)
    draw(fb, make_call([[0, 0, .5, 1], [8, 0, .5, 1]], [[0, 0, 0, 1], [1, 0, 0, 1]], prim="lines",
                       size=(8, 1)))
    r = fb.to_rgba8()[0, :, 0]
    assert np.abs(r.astype(int) - np.floor(np.arange(8) / 8 * 255 + .5)).max() <= 1
    fb = Framebuffer(8, 8)
    add_draw(fb, [[2, 3, .5, 1], [5.4, 6.6, .5, 1]], prim="points")
    assert [tuple(p) for p in np.argwhere(counts(fb))] == [(3, 2), (7, 5)]


def test_wireframe_and_point_fill():
    quad = [[1, 1, .5, 1], [6, 1, .5, 1], [6, 6, .5, 1], [1, 6, .5, 1]]
    fb = Framebuffer(8, 8)
    n = 4
    draw(fb, make_call(quad, np.full((n, 4), 1 / 255), prim="quads", size=(8, 8),
                       rs=RasterState(fill="wireframe", **ADD)))
    cnt = counts(fb)
    assert cnt[3, 3] == 0 and cnt[1, 1:6].all()          # outline only, no diagonal
    fb = Framebuffer(8, 8)
    draw(fb, make_call(quad, prim="quads", size=(8, 8), rs=RasterState(fill="point")))
    assert [tuple(p) for p in np.argwhere(fb.to_rgba8()[..., 0])] == [(1, 1), (1, 6), (6, 1), (6, 6)]


def test_viewport_scissors_guard_band():
    # a triangle far larger than the viewport is confined to it
    fb = Framebuffer(16, 16)
    call = make_call([[-1e4, -1e4, .5], [1e4, -1e4, .5], [0, 1e4, .5]], size=(16, 16), pre=False,
                     api="gl")
    call.vertex_state.viewport = (4, 4, 8, 8, 0, 1)
    draw(fb, call)
    img = fb.to_rgba8()[..., 0] > 0
    assert img[4:12, 4:12].all() and img.sum() == 64
