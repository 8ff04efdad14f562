"""Output merger: blend factors, alpha test, RGBA8 rounding, colour mask."""
import numpy as np
import pytest

from tracevm.pipeline.drawcall import RasterState
from tracevm.pipeline.framebuffer import Framebuffer
from tracevm.pipeline.output import alpha_test, blend, merge_layer, quantize8

SRC = np.array([[0.8], [0.4], [0.2], [0.6]], np.float32)
DST = np.array([[0.5], [0.25], [1.0], [0.3]], np.float32)
K = (0.1, 0.2, 0.3, 0.4)

FACTORS = {
    "zero": [0, 0, 0, 0],
    "one": [1, 1, 1, 1],
    "src_color": [0.8, 0.4, 0.2, 0.6],
    "one_minus_src_color": [0.2, 0.6, 0.8, 0.4],
    "src_alpha": [0.6] * 4,
    "one_minus_src_alpha": [0.4] * 4,
    "dst_alpha": [0.3] * 4,
    "one_minus_dst_alpha": [0.7] * 4,
    "dst_color": [0.5, 0.25, 1.0, 0.3],
    "one_minus_dst_color": [0.5, 0.75, 0.0, 0.7],
    "src_alpha_saturate": [0.6, 0.6, 0.6, 1.0],          # min(As, 1 - Ad) = min(.6, .7)
    "constant_color": list(K),
    "one_minus_constant_color": [0.9, 0.8, 0.7, 0.6],
    "constant_alpha": [0.4] * 4,
    "one_minus_constant_alpha": [0.6] * 4,
}


@pytest.mark.parametrize("name", sorted(FACTORS))
def test_every_blend_factor(name):
    f = np.array(FACTORS[name], np.float32)
    # as the source factor with dst ZERO, and as the destination factor with src ZERO
    rs = RasterState(blend=True, src_blend=name, dst_blend="zero", blend_color=K)
    out = blend(SRC, DST, rs)
    assert np.allclose(out[:, 0], np.clip(SRC[:, 0] * f, 0, 1), atol=1e-6)
    if name != "src_alpha_saturate":      # a source-only factor (GL 1.5 table 4.1)
        rs = RasterState(blend=True, src_blend="zero", dst_blend=name, blend_color=K)
        out = blend(SRC, DST, rs)
        assert np.allclose(out[:, 0], np.clip(DST[:, 0] * f, 0, 1), atol=1e-6)


def test_blend_sum_is_clamped():
    rs = RasterState(blend=True, src_blend="one", dst_blend="one")
    out = blend(SRC, DST, rs)
    assert np.allclose(out[:, 0], [1.0, 0.65, 1.0, 0.9])


@pytest.mark.parametrize("func,expect", [
    ("never", [0, 0, 0]), ("less", [1, 0, 0]), ("equal", [0, 1, 0]), ("lequal", [1, 1, 0]),
    ("greater", [0, 0, 1]), ("notequal", [1, 0, 1]), ("gequal", [0, 1, 1]), ("always", [1, 1, 1])])
def test_alpha_funcs(func, expect):
    a = np.array([0.25, 0.5, 0.75], np.float32)
    assert alpha_test(func, 0.5, a).tolist() == [bool(e) for e in expect]


def test_alpha_test_compares_bytes():
    # 0.5 is byte 128 after rounding; 128/255 equals it
    assert alpha_test("equal", 128 / 255, np.array([0.5], np.float32))[0]
    assert not alpha_test("greater", 128 / 255, np.array([0.5019], np.float32))[0]


def test_rgba8_rounding():
    x = np.array([0.0, 0.5 / 255, 0.49 / 255, 1.5 / 255, 0.5, 1.0], np.float32)
    q = quantize8(x)
    assert np.round(q * 255).tolist() == [0, 1, 0, 2, 128, 255]
    assert np.array_equal(q, np.round(q * 255).astype(np.float32) / np.float32(255))
    fb = Framebuffer(2, 1)
    fb.clear(color=(0.5, 0.2, 1.0, 0.0))
    assert fb.to_rgba8()[0, 0].tolist() == [128, 51, 255, 0]
    # the framebuffer stores exactly what a write rounds to
    col = fb.color.reshape(4, -1)
    dep = fb.depth.reshape(-1)
    merge_layer(col, dep, np.array([1]), np.array([[0.3], [0.7], [0.1], [1.0]], np.float32),
                np.array([0.5], np.float32), RasterState())
    assert fb.to_rgba8()[0, 1].tolist() == [77, 179, 26, 255]
    assert np.array_equal(fb.color[:, 0, 1] * 255, np.round(fb.color[:, 0, 1] * 255))


def test_color_mask_and_alpha_test_in_merge():
    fb = Framebuffer(3, 1)
    fb.clear(color=(0.0, 0.0, 0.0, 0.0))
    col = fb.color.reshape(4, -1)
    dep = fb.depth.reshape(-1)
    rgba = np.array([[1, 1, 1], [1, 1, 1], [1, 1, 1], [0.2, 0.6, 0.9]], np.float32)
    rs = RasterState(color_mask=(True, False, True, False), alpha_test=True, alpha_func="greater",
                     alpha_ref=0.5, depth_test=True, depth_func="always")
    merge_layer(col, dep, np.arange(3), rgba, np.full(3, 0.25, np.float32), rs)
    img = fb.to_rgba8()[0]
    assert img.tolist() == [[0, 0, 0, 0], [255, 0, 255, 0], [255, 0, 255, 0]]
    # depth written only where the alpha test passed
    assert fb.depth[0].tolist() == [1.0, 0.25, 0.25]


def test_clear_rect():
    fb = Framebuffer(4, 4)
    fb.clear(color=(1, 1, 1, 1), depth=0.5, rect=(1, 1, 3, 4))
    img = fb.to_rgba8()[..., 0]
    assert img.sum() == 255 * 6 and img[1:4, 1:3].min() == 255
    assert (fb.depth[1:, 1:3] == 0.5).all() and fb.depth[0, 0] == 1.0


@pytest.mark.parametrize("blend_on", [False, True])
@pytest.mark.parametrize("depth", [False, True])
@pytest.mark.parametrize("alpha", [False, True])
@pytest.mark.parametrize("cmask", [(True, True, True, True), (True, False, True, False)])
@pytest.mark.parametrize("holes", [0.0, 0.05, 0.3])
def test_dense_slice_merge_equals_the_scatter_merge(blend_on, depth, alpha, cmask, holes):
    # A contiguous range merged as a slice -- fully covered, with a cover mask of holes,
    # and with fragments failing the alpha/depth tests (masked writes or the fallback to
    # indices, depending on how many survive) -- writes exactly what merging the same
    # fragments by pixel index writes.
    rng = np.random.default_rng(int(holes * 100) + 7 * blend_on + 3 * depth + alpha)
    m = 600
    lo, hi = 40, 540
    L = hi - lo
    cover = rng.random(L) >= holes
    if not cover.any():
        cover[0] = True
    rgba = rng.random((4, L)).astype(np.float32)
    z = rng.random(L).astype(np.float32)
    rs = RasterState(blend=blend_on, src_blend="src_alpha", dst_blend="one_minus_src_alpha",
                     depth_test=depth, depth_func="less", alpha_test=alpha, alpha_func="greater",
                     alpha_ref=0.2, color_mask=cmask)
    color0 = quantize8(rng.random((4, m)).astype(np.float32))
    depth0 = rng.random(m).astype(np.float32)
    a_col, a_dep = color0.copy(), depth0.copy()
    merge_layer(a_col, a_dep, slice(lo, hi), rgba, z, rs, rgba_clamped=True,
                cover=None if cover.all() else cover)
    b_col, b_dep = color0.copy(), depth0.copy()
    sel = np.flatnonzero(cover)
    merge_layer(b_col, b_dep, sel + lo, rgba[:, sel].copy(), z[sel].copy(), rs, rgba_clamped=True)
    np.testing.assert_array_equal(a_col, b_col)
    np.testing.assert_array_equal(a_dep, b_dep)
