"""texture.sample: hand-computed texels for the filters, addressing modes, LOD and mips."""
import numpy as np
import pytest

from tracevm.pipeline.drawcall import TextureUnit
from tracevm.texture.sample import sample
from tracevm.texture.texture import Texture


def grid_texture(w=4, h=2, fmt="rgba"):
    """Texel (i, j) has R = i / 10, G = j / 10, B = (i + w*j) / 100, A = 1."""
    lv = np.zeros((4, 1, h, w), np.float32)
    for j in range(h):
        for i in range(w):
            lv[:, 0, j, i] = (i / 10, j / 10, (i + w * j) / 100, 1.0)
    return Texture(levels=[lv], base_format=fmt)


def texel(i, j, w=4):
    return np.array([i / 10, j / 10, (i + w * j) / 100, 1.0], np.float32)


def coords(*st):
    c = np.zeros((3, len(st)), np.float32)
    for k, p in enumerate(st):
        c[:len(p), k] = p
    return c


def run(unit, *st, derivs=None, api="gl"):
    return sample(unit, coords(*st), derivs, api=api)


def test_nearest_picks_texel_containing_the_coordinate():
    u = TextureUnit(texture=grid_texture())
    # texel i covers [i, i+1) in u = s*4; row 0 is t = 0 (v = t*2)
    out = run(u, (0.0, 0.0), (0.26, 0.0), (0.74, 0.51), (0.999, 0.99))
    np.testing.assert_allclose(out.T, [texel(0, 0), texel(1, 0), texel(2, 1), texel(3, 1)], atol=1e-6)


def test_bilinear_hand_computed():
    u = TextureUnit(texture=grid_texture(), mag_filter="linear", min_filter="linear")
    # s = 0.3 -> u - 0.5 = 0.7: texels 0/1, a = 0.7; t = 0.5 -> v - 0.5 = 0.5: rows 0/1, b = 0.5
    out = run(u, (0.3, 0.5))[:, 0]
    exp = (0.3 * 0.5 * texel(0, 0) + 0.7 * 0.5 * texel(1, 0)
           + 0.3 * 0.5 * texel(0, 1) + 0.7 * 0.5 * texel(1, 1))
    np.testing.assert_allclose(out, exp, atol=1e-6)
    # exactly on a texel centre: that texel alone
    np.testing.assert_allclose(run(u, (0.625, 0.25))[:, 0], texel(2, 0), atol=1e-6)


@pytest.mark.parametrize("mode,s,expect_i", [
    ("wrap", 1.1, 0), ("wrap", -0.1, 3), ("mirror", 1.1, 3), ("mirror", -0.1, 0),
    ("mirror", 1.9, 0), ("clamp_to_edge", 1.3, 3), ("clamp_to_edge", -0.2, 0),
    ("clamp", 1.0, 3), ("clamp", 1.3, 3), ("clamp", -0.5, 0),
])
def test_addressing_nearest(mode, s, expect_i):
    u = TextureUnit(texture=grid_texture(), address=(mode, "clamp_to_edge", "wrap"))
    np.testing.assert_allclose(run(u, (s, 0.0))[:, 0], texel(expect_i, 0), atol=1e-6)


def test_addressing_border_nearest_and_linear():
    border = (0.9, 0.8, 0.7, 0.6)
    u = TextureUnit(texture=grid_texture(), address=("border", "border", "wrap"), border_color=border)
    np.testing.assert_allclose(run(u, (1.3, 0.2))[:, 0], border, atol=1e-6)
    np.testing.assert_allclose(run(u, (0.1, 0.2))[:, 0], texel(0, 0), atol=1e-6)
    ul = TextureUnit(texture=grid_texture(), address=("border", "clamp_to_edge", "wrap"),
                     border_color=border, mag_filter="linear")
    # s = 0: u - 0.5 = -0.5 -> texel -1 (border) and texel 0, half each; t on row 0's centre
    np.testing.assert_allclose(run(ul, (0.0, 0.25))[:, 0], 0.5 * np.array(border) + 0.5 * texel(0, 0),
                               atol=1e-6)


def test_addressing_linear_wrap_mirror_edge():
    lin = dict(mag_filter="linear", min_filter="linear")
    t = grid_texture()
    u = TextureUnit(texture=t, address=("wrap", "clamp_to_edge", "wrap"), **lin)
    np.testing.assert_allclose(run(u, (0.0, 0.25))[:, 0], 0.5 * (texel(3, 0) + texel(0, 0)), atol=1e-6)
    u = TextureUnit(texture=t, address=("mirror", "clamp_to_edge", "wrap"), **lin)
    np.testing.assert_allclose(run(u, (0.0, 0.25))[:, 0], texel(0, 0), atol=1e-6)
    # s = 1.3 in the mirrored period: u - 0.5 = 4.7 -> texels 4, 5 = mirrored 3, 2, a = 0.7
    np.testing.assert_allclose(run(u, (1.3, 0.25))[:, 0], 0.3 * texel(3, 0) + 0.7 * texel(2, 0), atol=1e-6)
    u = TextureUnit(texture=t, address=("clamp_to_edge", "clamp_to_edge", "wrap"), **lin)
    np.testing.assert_allclose(run(u, (1.0, 0.25))[:, 0], texel(3, 0), atol=1e-6)


def test_gl_clamp_blends_border_at_edges():
    # GL_CLAMP + LINEAR: s clamped to [0, 1], the 2x2 footprint straddles the edge and the
    # border colour blends in (GL 1.5 §3.8.7).
    border = (1.0, 1.0, 1.0, 1.0)
    u = TextureUnit(texture=grid_texture(), address=("clamp", "clamp", "wrap"), border_color=border,
                    mag_filter="linear")
    out = run(u, (-0.7, 0.25), (1.0, 0.25), (0.0, 0.0))
    np.testing.assert_allclose(out[:, 0], 0.5 * np.array(border) + 0.5 * texel(0, 0), atol=1e-6)
    np.testing.assert_allclose(out[:, 1], 0.5 * np.array(border) + 0.5 * texel(3, 0), atol=1e-6)
    np.testing.assert_allclose(out[:, 2], 0.75 * np.array(border) + 0.25 * texel(0, 0), atol=1e-6)
    # border of a luminance texture reads (R, R, R, 1) in GL (GL 1.5 §3.8.8, table 3.15)
    lum = grid_texture(fmt="luminance")
    u = TextureUnit(texture=lum, address=("border", "border", "wrap"), border_color=(0.3, 0.6, 0.9, 0.2))
    np.testing.assert_allclose(run(u, (2.0, 0.0))[:, 0], (0.3, 0.3, 0.3, 1.0), atol=1e-6)
    np.testing.assert_allclose(run(u, (2.0, 0.0), api="d3d")[:, 0], (0.3, 0.6, 0.9, 0.2), atol=1e-6)


def mip_texture(size=8, target="2d"):
    """Every level l is a constant (l / 10, ...)."""
    levels, s, l = [], size, 0
    while True:
        d = s if target == "3d" else 1
        lv = np.zeros((4, d, s, s), np.float32)
        lv[0] = l / 10
        lv[3] = 1
        levels.append(lv)
        if s == 1:
            break
        s //= 2
        l += 1
    return Texture(levels=levels, base_format="rgba", target=target)


def derivs_for(rho_texels, size=8, n=1):
    d = np.zeros((6, n), np.float32)
    d[0] = rho_texels / size   # ds/dx in texture units
    d[4] = rho_texels / size   # dt/dy
    return d


@pytest.mark.parametrize("lam,level", [(-1.0, 0), (0.0, 0), (0.4, 0), (1.0, 1), (1.4, 1), (1.6, 2),
                                       (2.6, 3), (9.0, 3)])
def test_mip_nearest_level_from_derivatives(lam, level):
    u = TextureUnit(texture=mip_texture(), min_filter="nearest", mag_filter="nearest",
                    mip_filter="nearest")
    out = run(u, (0.3, 0.3), derivs=derivs_for(2.0 ** lam))
    assert out[0, 0] == pytest.approx(level / 10, abs=1e-6)


@pytest.mark.parametrize("lam,expect", [(0.5, 0.05), (1.4, 0.14), (2.25, 0.225), (3.5, 0.3), (7.0, 0.3)])
def test_mip_linear_blend(lam, expect):
    u = TextureUnit(texture=mip_texture(), min_filter="linear", mag_filter="linear", mip_filter="linear")
    out = run(u, (0.3, 0.3), derivs=derivs_for(2.0 ** lam))
    assert out[0, 0] == pytest.approx(expect, abs=1e-5)


def test_lod_bias_base_and_max_level():
    t = mip_texture()
    u = TextureUnit(texture=t, mip_filter="nearest", lod_bias=1.0)
    assert run(u, (0.3, 0.3), derivs=derivs_for(2.0))[0, 0] == pytest.approx(0.2)
    u = TextureUnit(texture=t, mip_filter="nearest", base_level=1)
    assert run(u, (0.3, 0.3))[0, 0] == pytest.approx(0.1)           # no derivatives: base level
    # rho is measured on the base level: 4 texels of level 1 -> lambda 2 -> level 3
    assert run(u, (0.3, 0.3), derivs=derivs_for(8.0))[0, 0] == pytest.approx(0.3)
    u = TextureUnit(texture=t, mip_filter="linear", max_level=2)
    assert run(u, (0.3, 0.3), derivs=derivs_for(2.0 ** 5))[0, 0] == pytest.approx(0.2)
    u = TextureUnit(texture=t, mip_filter="none")
    assert run(u, (0.3, 0.3), derivs=derivs_for(2.0 ** 5))[0, 0] == pytest.approx(0.0)


def test_gl_magnification_switch_point_c():
    # MAG LINEAR + MIN NEAREST_MIPMAP_NEAREST: c = 0.5 in GL, so lambda = 0.3 still magnifies
    # (linear at the base level); D3D has c = 0 and minifies (nearest).
    t = grid_texture()
    u = TextureUnit(texture=t, mag_filter="linear", min_filter="nearest", mip_filter="nearest")
    d = np.zeros((6, 1), np.float32)
    d[0] = 2.0 ** 0.3 / 4
    lin = run(u, (0.3, 0.5), derivs=d, api="gl")[:, 0]
    near = run(u, (0.3, 0.5), derivs=d, api="d3d")[:, 0]
    np.testing.assert_allclose(near, texel(1, 1), atol=1e-6)
    assert not np.allclose(lin, near)
    exp = (0.3 * 0.5 * texel(0, 0) + 0.7 * 0.5 * texel(1, 0)
           + 0.3 * 0.5 * texel(0, 1) + 0.7 * 0.5 * texel(1, 1))
    np.testing.assert_allclose(lin, exp, atol=1e-6)


def test_3d_trilinear_in_space():
    lv = np.zeros((4, 2, 2, 2), np.float32)
    vals = np.arange(8, dtype=np.float32).reshape(2, 2, 2) / 10  # [k, j, i]
    lv[0] = vals
    lv[3] = 1
    t = Texture(levels=[lv], base_format="rgba", target="3d")
    u = TextureUnit(texture=t, target="3d", mag_filter="linear", min_filter="linear")
    out = run(u, (0.5, 0.5, 0.5), (0.25, 0.25, 0.5), (0.25, 0.75, 0.75))
    assert out[0, 0] == pytest.approx(vals.mean())
    assert out[0, 1] == pytest.approx((vals[0, 0, 0] + vals[1, 0, 0]) / 2)
    # w - 0.5 = 1.0 -> slice 1 (k1 clamped by wrap to 0 with weight 0)
    assert out[0, 2] == pytest.approx(vals[1, 1, 0])
    un = TextureUnit(texture=t, target="3d")
    assert run(un, (0.75, 0.25, 0.75))[0, 0] == pytest.approx(vals[1, 0, 1])


def test_no_texture_reads_white_and_probe():
    assert np.all(run(TextureUnit(), (0.2, 0.3)) == 1.0)

    class P:
        def __init__(self):
            self.ev = []

        def record(self, kind, **data):
            self.ev.append((kind, data))

    p = P()
    u = TextureUnit(texture=grid_texture(), mag_filter="linear", min_filter="linear")
    c = coords((0.1, 0.1), (0.3, 0.5))
    out = sample(u, c, None, api="gl", probe=p, probe_index=1, unit_index=3)
    assert len(p.ev) == 1
    kind, data = p.ev[0]
    assert kind == "texture" and data["unit"] == 3 and data["filter"] == "linear"
    assert len(data["texels"]) == 4 and data["level"] == 0
    np.testing.assert_allclose(data["value"], out[:, 1], atol=0)
    np.testing.assert_allclose(data["coords"], (0.3, 0.5, 0.0), atol=1e-7)


def test_batches_mix_levels_and_filters():
    # One batch with fragments at different LODs gives the same values as one at a time.
    t = mip_texture()
    u = TextureUnit(texture=t, min_filter="linear", mag_filter="nearest", mip_filter="linear")
    lams = np.array([-2, 0.2, 1.3, 2.7, 5.0], np.float32)
    d = np.zeros((6, 5), np.float32)
    d[0] = 2.0 ** lams / 8
    c = np.tile(np.array([[0.3], [0.6], [0.0]], np.float32), (1, 5))
    batch = sample(u, c, d, api="gl")
    for k in range(5):
        one = sample(u, c[:, k:k + 1], d[:, k:k + 1], api="gl")
        np.testing.assert_allclose(batch[:, k], one[:, 0], atol=1e-7)


# ---------------------------------------------------------------- channel compaction
# The fast paths filter only the distinct varying channels a program reads
# (texture/sample.py ``_compact``); the result must be bit-identical to filtering all four.

def _texture_with_channel_patterns(d=1, h=8, w=8, seed=3):
    rng = np.random.default_rng(seed)
    lv = np.empty((4, d, h, w), np.float32)
    lv[0] = rng.random((d, h, w))
    lv[1] = lv[0]                       # a duplicate of R
    lv[2] = 0.25                        # constant
    lv[3] = rng.random((d, h, w))       # distinct
    return Texture(levels=[lv], base_format="rgba", target="3d" if d > 1 else "2d")


def _bits(a):
    return np.ascontiguousarray(a, np.float32).view(np.uint32)


@pytest.mark.parametrize("mode", ["wrap", "mirror", "clamp_to_edge", "border", "clamp"])
@pytest.mark.parametrize("filt", ["nearest", "linear"])
@pytest.mark.parametrize("border", [(0.5, 0.5, 0.25, 0.9), (0.1, 0.7, 0.0, 1.0)])
@pytest.mark.parametrize("is3d", [False, True])
def test_compacted_channels_are_bit_identical(mode, filt, border, is3d):
    tex = _texture_with_channel_patterns(d=4 if is3d else 1)
    u = TextureUnit(texture=tex, mag_filter=filt, min_filter=filt, address=(mode,) * 3,
                    border_color=border, target="3d" if is3d else "2d")
    rng = np.random.default_rng(11)
    c = (rng.random((3, 300)) * 1.6 - 0.3).astype(np.float32)
    plain = Texture(levels=tex.levels, base_format="rgba", target=tex.target)
    ref = sample(TextureUnit(texture=plain, mag_filter=filt, min_filter=filt, address=(mode,) * 3,
                             border_color=border, target=u.target), c, None, api="gl",
                 channels=None)
    for chans in [None, (True, True, True, True), (True, True, True, False),
                  (False, False, False, True), (False, True, True, False),
                  (False, False, True, False)]:
        out = sample(u, c, None, api="gl", channels=chans)
        for k in range(4):
            if chans is None or chans[k]:
                np.testing.assert_array_equal(_bits(out[k]), _bits(ref[k]), err_msg=f"{chans} ch{k}")
            else:
                # unread: 0 on the fast paths, the real value on the general path
                assert not out[k].any() or np.array_equal(_bits(out[k]), _bits(ref[k]))


def test_compaction_keeps_a_border_that_breaks_a_channel_pattern():
    # G equals R and B is constant in the image, but not in the border colour: with a
    # border-reading mode the channels must be filtered separately.
    tex = _texture_with_channel_patterns()
    u = TextureUnit(texture=tex, mag_filter="linear", min_filter="linear",
                    address=("border", "border", "wrap"), border_color=(0.0, 1.0, 0.75, 0.0))
    c = coords((-0.01, 0.5), (0.5, 0.5), (1.0, 1.0))
    out = sample(u, c, None, api="gl")
    assert out[1, 0] != out[0, 0] and out[2, 0] != 0.25      # border blended in
    assert out[1, 1] == out[0, 1] and out[2, 1] == np.float32(0.25)   # inside: the pattern


def test_texel_channels_of_programs():
    from tracevm.combiner.program import (Bump, Channel, CombinerProgram, Op, Operand, Source,
                                          Stage, passthrough_alpha)
    T, P = Source.TEXTURE, Source.PREVIOUS
    rgb_only = Stage(unit=0, rgb=Channel(Op.MODULATE, (Operand(T), Operand(P))),
                     alpha=passthrough_alpha())
    alpha_only = Stage(unit=1, rgb=Channel(Op.MODULATE, (Operand(T, alpha=True), Operand(P))),
                       alpha=Channel(Op.REPLACE, (Operand(T),)))
    dot_alpha = Stage(unit=2, rgb=Channel(Op.REPLACE, (Operand(P),)),
                      alpha=Channel(Op.DOT3, (Operand(T), Operand(P))))
    cross = Stage(unit=None, rgb=Channel(Op.REPLACE, (Operand(Source.TEXTURE_N, unit=5),)),
                  alpha=passthrough_alpha())
    bump = Stage(unit=3, rgb=Channel(Op.REPLACE, (Operand(P),)), alpha=passthrough_alpha(),
                 kind="bump", bump=Bump(target_unit=4, luminance=True))
    bump2 = Stage(unit=6, rgb=Channel(Op.REPLACE, (Operand(P),)), alpha=passthrough_alpha(),
                  kind="bump", bump=Bump(target_unit=4))
    premod = Stage(unit=4, rgb=Channel(Op.REPLACE, (Operand(T),)), alpha=passthrough_alpha(),
                   texture_scale_unit=7)
    prog = CombinerProgram(stages=(rgb_only, alpha_only, dot_alpha, cross, bump, bump2, premod))
    F, Tr = False, True
    assert prog.texel_channels == {
        0: (Tr, Tr, Tr, F), 1: (F, F, F, Tr), 2: (Tr, Tr, Tr, F), 5: (Tr, Tr, Tr, F),
        3: (Tr, Tr, Tr, F), 6: (Tr, Tr, F, F), 4: (Tr, Tr, Tr, F), 7: (Tr, Tr, Tr, F)}


@pytest.mark.parametrize("modes", [("wrap", "wrap"), ("clamp_to_edge", "clamp_to_edge"),
                                   ("wrap", "clamp_to_edge"), ("clamp_to_edge", "wrap")])
@pytest.mark.parametrize("size", [(8, 8), (5, 3), (1, 1), (16, 2)])
def test_padded_bilinear_equals_the_general_path(modes, size):
    # The padded-level fast path (wrap / clamp-to-edge) against _bilinear_2d on the
    # unpadded level: the same texels and lerps, so the same bits -- for coordinates far
    # outside [0, 1], on texel centres and edges, and for sizes that are not powers of two.
    from tracevm.texture.sample import _ADDRESS, _bilinear_2d
    w, h = size
    rng = np.random.default_rng(w * 31 + h)
    lv = rng.random((4, 1, h, w)).astype(np.float32)
    tex = Texture(levels=[lv], base_format="rgba")
    u = TextureUnit(texture=tex, mag_filter="linear", min_filter="linear",
                    address=modes + ("wrap",))
    s = np.concatenate([rng.random(200) * 9 - 4, (np.arange(-3, 3 * w) + 0.5) / w,
                        np.arange(-2, 2 * w) / w]).astype(np.float32)
    t = np.resize(np.concatenate([rng.random(200) * 9 - 4, (np.arange(-3, 3 * h) + 0.5) / h]),
                  s.size).astype(np.float32)
    c = np.stack([s, t, np.zeros_like(s)])
    out = sample(u, c, None, api="d3d")
    fns = [_ADDRESS[modes[0]], _ADDRESS[modes[1]]]
    ref = _bilinear_2d(lv.reshape(4, -1), h, w, s, t, fns, np.zeros(4, np.float32))
    np.testing.assert_array_equal(_bits(out), _bits(ref))


def test_huge_coordinates_take_the_general_path():
    # |u| beyond the int32-safe range (and NaN) falls back to the int64 addressing
    from tracevm.texture.sample import _ADDRESS, _bilinear_2d
    lv = np.random.default_rng(5).random((4, 1, 4, 4)).astype(np.float32)
    u = TextureUnit(texture=Texture(levels=[lv], base_format="rgba"), mag_filter="linear",
                    min_filter="linear", address=("wrap", "wrap", "wrap"))
    s = np.array([3e8, -7e9, 0.3, np.nan], np.float32)
    c = np.stack([s, np.full(4, 0.2, np.float32), np.zeros(4, np.float32)])
    out = sample(u, c, None, api="gl")
    ref = _bilinear_2d(lv.reshape(4, -1), 4, 4, s, c[1], [_ADDRESS["wrap"]] * 2,
                       np.zeros(4, np.float32))
    np.testing.assert_array_equal(_bits(out), _bits(ref))


def test_derived_cache_is_bounded():
    # an animated border colour makes a new compaction key per value; the per-texture
    # cache keeps only the most recent entries
    tex = _texture_with_channel_patterns()
    c = coords((-0.01, 0.5), (0.5, 0.5))
    for k in range(200):
        u = TextureUnit(texture=tex, mag_filter="linear", min_filter="linear",
                        address=("border", "border", "wrap"), border_color=(k / 200, 0, 0, 1))
        sample(u, c, None, api="gl")
    assert len(tex._derived) <= 4 * len(tex.levels) + 4


# ---------------------------------------------------------------- fast paths vs general path
from hypothesis import HealthCheck, given, settings, strategies as hst  # noqa: E402

_MODES = ["wrap", "mirror", "clamp_to_edge", "border", "clamp"]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(w=hst.integers(1, 9), h=hst.integers(1, 9), d=hst.sampled_from([1, 1, 3]),
       pattern=hst.lists(hst.sampled_from(["rand", "dup", "const"]), min_size=4, max_size=4),
       ms=hst.sampled_from(_MODES), mt=hst.sampled_from(_MODES), mr=hst.sampled_from(_MODES),
       linear=hst.booleans(), seed=hst.integers(0, 2**31 - 1),
       read=hst.lists(hst.booleans(), min_size=4, max_size=4))
def test_fast_sampling_paths_match_the_general_path(w, h, d, pattern, ms, mt, mr, linear, seed,
                                                    read):
    # Random level shapes (not powers of two too), channel patterns, address modes per
    # axis, filters and read channels: the fast paths (compaction, padded levels, the
    # in-place lerps) against _filter_level's general path (the sum of w_ij * t_ij form,
    # taken with ``collect``), which shares none of them. Equal up to float32 rounding.
    from tracevm.texture.sample import _ADDRESS, _border_for, _filter_level
    rng = np.random.default_rng(seed)
    lv = np.empty((4, d, h, w), np.float32)
    for c, kind in enumerate(pattern):
        if kind == "dup" and c > 0:
            lv[c] = lv[c - 1]
        elif kind == "const":
            lv[c] = np.float32(rng.random())
        else:
            lv[c] = rng.random((d, h, w))
    tex = Texture(levels=[lv], base_format="rgba", target="3d" if d > 1 else "2d")
    fns = [_ADDRESS[ms], _ADDRESS[mt], _ADDRESS[mr]]
    border = _border_for("rgba", tuple(rng.random(4)), "gl")
    m = 64
    s, t, r = ((rng.random(m) * 5 - 2).astype(np.float32) for _ in range(3))
    s[:4] = [0.0, 1.0, 0.5 / w, -0.5 / w]
    chans = tuple(read) if any(read) else None
    fast = _filter_level(lv, s, t, r, linear, fns, border, d > 1, tex=tex, channels=chans)
    slow = _filter_level(lv, s, t, r, linear, fns, border, d > 1, collect=[])
    for c in range(4):
        if chans is None or chans[c]:
            np.testing.assert_allclose(fast[c], slow[c], rtol=0, atol=2e-6)
