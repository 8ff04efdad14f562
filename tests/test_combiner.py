"""lower_d3d / lower_gl + evaluate against the independent scalar model in refmodel.py.

Table-driven: every D3DTOP as COLOROP and ALPHAOP with every argument selector and modifier,
every GL legacy mode x base format, the COMBINE functions x sources x operands x scales
(mixed-radix samples, glean-style), dot3 EXT vs ARB, crossbar, combine3/4, bump (D3D and
ATI) and the luminance variant with hand-computed values, unorm8 mode and the probe.
"""
import itertools

import numpy as np
import pytest

import refmodel as R
from tracevm.combiner.evaluate import evaluate, quantize_unorm8
from tracevm.combiner.lower_d3d import lower_d3d
from tracevm.combiner.lower_gl import lower_gl
from tracevm.combiner.program import Op, Source
from tracevm.pipeline.drawcall import TextureUnit
from tracevm.pipeline.fragments import FragmentInputs
from tracevm.spec.enums import value_of as V
from tracevm.texture.texture import Texture

TOL = 1e-5  # float32 evaluation vs float64 reference

# Distinct solid texels per stage (values like 0.2, 0.45, 0.7), two fragments.
TEXELS = [(0.2, 0.45, 0.7, 0.35), (0.6, 0.15, 0.85, 0.55), (0.9, 0.3, 0.05, 0.75),
          (0.4, 0.65, 0.25, 0.15)]
DIFFUSE = [(0.25, 0.5, 0.75, 0.4), (0.8, 0.1, 0.55, 0.9)]
SPECULAR = [(0.1, 0.3, 0.2, 0.6), (0.5, 0.05, 0.4, 0.2)]
TFACTOR = 0x8040C0A0

SELECTORS = [V("D3DTA_DIFFUSE"), V("D3DTA_CURRENT"), V("D3DTA_TEXTURE"), V("D3DTA_TFACTOR"),
             V("D3DTA_SPECULAR")]
MODIFIERS = [0, V("D3DTA_COMPLEMENT"), V("D3DTA_ALPHAREPLICATE"),
             V("D3DTA_COMPLEMENT") | V("D3DTA_ALPHAREPLICATE")]
ARGS = [s | m for s in SELECTORS for m in MODIFIERS]  # 20 argument values
OPS = list(range(1, 25))


def solid(rgba, fmt="rgba", w=1, h=1):
    lv = np.empty((4, 1, h, w), np.float32)
    lv[:] = np.asarray(rgba, np.float32).reshape(4, 1, 1, 1)
    return Texture(levels=[lv], base_format=fmt)


def frags(n=2, diffuse=DIFFUSE, specular=SPECULAR, coords=None):
    prim = np.array([diffuse[i % len(diffuse)] for i in range(n)], np.float32).T.copy()
    sec = np.array([specular[i % len(specular)] for i in range(n)], np.float32).T.copy()
    fr = FragmentInputs(primary=prim, secondary=sec)
    fr.coords = coords if coords is not None else [np.zeros((3, n), np.float32) for _ in range(8)]
    return fr


def stage(cop=None, c1=None, c2=None, aop=None, a1=None, a2=None, **extra):
    d = {}
    for k, v in (("D3DTSS_COLOROP", cop), ("D3DTSS_COLORARG1", c1), ("D3DTSS_COLORARG2", c2),
                 ("D3DTSS_ALPHAOP", aop), ("D3DTSS_ALPHAARG1", a1), ("D3DTSS_ALPHAARG2", a2)):
        if v is not None:
            d[k] = v
    d.update(extra)
    return d


def run_d3d(states, texels, *, spec_enable=False, precision="float32", diffuse=DIFFUSE):
    states = list(states) + [stage(cop=1, aop=1)] * (8 - len(states))
    textures = [None if t is None else solid(t) for t in texels] + [None] * (8 - len(texels))
    units = [TextureUnit(texture=t) for t in textures]
    prog = lower_d3d(states, textures, {"D3DRENDERSTATE_TEXTUREFACTOR": TFACTOR,
                                        "D3DRENDERSTATE_SPECULARENABLE": int(spec_enable)})
    out = evaluate(prog, units, frags(diffuse=diffuse), api="d3d", precision=precision)
    return prog, out


def check_d3d(states, texels, *, spec_enable=False, precision="float32", diffuse=DIFFUSE, tol=TOL):
    _, out = run_d3d(states, texels, spec_enable=spec_enable, precision=precision, diffuse=diffuse)
    for f in range(out.shape[1]):
        exp = R.ref_d3d(states, texels, diffuse[f], SPECULAR[f], TFACTOR,
                        specular_enable=spec_enable, quantize=precision == "unorm8")
        np.testing.assert_allclose(out[:, f], exp, atol=tol,
                                   err_msg=f"states={states} texels={texels} frag={f}")


def mixed_radix(radices, count, seed=0):
    """``count`` index tuples spread over the product space (glean-style sampling): a
    stride walk with a stride coprime to the space size, starting at ``seed``."""
    total = 1
    for r in radices:
        total *= r
    stride = 7919 if total % 7919 else 104729
    out = []
    for k in range(min(count, total)):
        x = (seed + k * stride) % total
        digits = []
        for r in radices:
            digits.append(x % r)
            x //= r
        out.append(tuple(digits))
    return out


def suffix(op=V("D3DTOP_MODULATE")):
    return stage(cop=op, c1=V("D3DTA_TEXTURE"), c2=V("D3DTA_CURRENT"),
                 aop=V("D3DTOP_ADD"), a1=V("D3DTA_TEXTURE"), a2=V("D3DTA_CURRENT"))


BUMP_EXTRA = dict(D3DTSS_BUMPENVLSCALE=0.8, D3DTSS_BUMPENVLOFFSET=0.1,
                  D3DTSS_BUMPENVMAT00=0.5, D3DTSS_BUMPENVMAT11=0.5)
PREFIX = [stage(cop=V("D3DTOP_MODULATE2X"), c1=V("D3DTA_TEXTURE"), c2=V("D3DTA_DIFFUSE"),
                aop=V("D3DTOP_SUBTRACT"), a1=V("D3DTA_DIFFUSE"), a2=V("D3DTA_TEXTURE")),
          stage(cop=V("D3DTOP_ADDSIGNED"), c1=V("D3DTA_TEXTURE"), c2=V("D3DTA_CURRENT"),
                aop=V("D3DTOP_MODULATE"), a1=V("D3DTA_TEXTURE"), a2=V("D3DTA_CURRENT"))]


# ------------------------------------------------------------------ D3D tables


@pytest.mark.parametrize("op", OPS)
def test_d3d_colorop_all_arguments(op):
    """COLOROP ``op`` on stage 0 with every ARG1 x ARG2 (selector x modifier), then a
    MODULATE stage that reads the result."""
    for c1, c2 in itertools.product(ARGS, ARGS):
        if (c1 + c2) % 3:  # a third of the 400 pairs; every value occurs in both slots
            continue
        st = [stage(cop=op, c1=c1, c2=c2, aop=V("D3DTOP_SELECTARG1"), a1=V("D3DTA_DIFFUSE"),
                    **BUMP_EXTRA), suffix()]
        check_d3d(st, TEXELS[:2])


@pytest.mark.parametrize("op", OPS)
def test_d3d_alphaop_all_arguments(op):
    for a1, a2 in itertools.product(ARGS, ARGS):
        if (a1 + 2 * a2) % 3:
            continue
        st = [stage(cop=V("D3DTOP_MODULATE"), c1=V("D3DTA_TEXTURE"), c2=V("D3DTA_DIFFUSE"),
                    aop=op, a1=a1, a2=a2), suffix()]
        check_d3d(st, TEXELS[:2])


@pytest.mark.parametrize("op", OPS)
@pytest.mark.parametrize("pos", [1, 2])
def test_d3d_op_on_later_stages(op, pos):
    """The op on stage 1 or 2 behind a prefix, sampled arguments, colour and alpha."""
    for k, (i1, i2, j1, j2) in enumerate(mixed_radix([20, 20, 20, 20], 30, seed=op * 31 + pos)):
        st = list(PREFIX[:pos]) + [
            stage(cop=op, c1=ARGS[i1], c2=ARGS[i2], aop=op if k % 2 else V("D3DTOP_ADD"),
                  a1=ARGS[j1], a2=ARGS[j2], **BUMP_EXTRA), suffix()]
        check_d3d(st, TEXELS[:pos + 2], spec_enable=bool(k % 3 == 0))


def test_d3d_disable_ends_cascade_and_alpha_disable_passes():
    st = [stage(cop=V("D3DTOP_MODULATE"), c1=V("D3DTA_TEXTURE"), c2=V("D3DTA_DIFFUSE"),
                aop=V("D3DTOP_DISABLE")),
          stage(cop=V("D3DTOP_DISABLE"), aop=V("D3DTOP_SELECTARG1"), a1=V("D3DTA_TFACTOR")),
          stage(cop=V("D3DTOP_ADD"), c1=V("D3DTA_TEXTURE"), c2=V("D3DTA_CURRENT"))]
    prog, out = run_d3d(st, TEXELS[:3])
    assert len(prog.stages) == 1
    for f in range(2):
        exp = [TEXELS[0][c] * DIFFUSE[f][c] for c in range(3)] + [DIFFUSE[f][3]]
        np.testing.assert_allclose(out[:, f], exp, atol=TOL)
    check_d3d(st, TEXELS[:3])


def test_d3d_missing_texture_wine_is_invalid_op():
    # Default stage 0 (MODULATE(TEXTURE, CURRENT), SELECTARG1(TEXTURE)) without a texture:
    # Wine passes diffuse rgb and alpha through (semantics.md §1.2).
    prog, out = run_d3d([stage()], [None])
    np.testing.assert_allclose(out, np.array(DIFFUSE, np.float32).T, atol=TOL)
    assert prog.units_used() == set()
    # TEXTURE only in the ignored argument: the op stands.
    st = [stage(cop=V("D3DTOP_SELECTARG1"), c1=V("D3DTA_TFACTOR"), c2=V("D3DTA_TEXTURE"),
                aop=V("D3DTOP_SELECTARG2"), a1=V("D3DTA_TEXTURE"), a2=V("D3DTA_SPECULAR"))]
    _, out = run_d3d(st, [None])
    tf = R.d3dcolor(TFACTOR)
    for f in range(2):
        np.testing.assert_allclose(out[:, f], list(tf[:3]) + [SPECULAR[f][3]], atol=TOL)
    check_d3d(st, [None])


def test_d3d_dotproduct3_windows_vectors():
    # Wine texop_test (Windows): texture 0x00ff00, TFACTOR 0x333333 -> 0.6 in every channel.
    st = [stage(cop=V("D3DTOP_DOTPRODUCT3"), c1=V("D3DTA_TEXTURE"), c2=V("D3DTA_TFACTOR"),
                aop=V("D3DTOP_SELECTARG1"), a1=V("D3DTA_DIFFUSE"))]
    textures = [solid((0.0, 1.0, 0.0, 1.0))] + [None] * 7
    prog = lower_d3d(st + [stage(cop=1)] * 7, textures, {"D3DRENDERSTATE_TEXTUREFACTOR": 0x333333})
    assert prog.stages[0].alpha.op is Op.DOT3
    out = evaluate(prog, [TextureUnit(texture=t) for t in textures], frags(), api="d3d")
    np.testing.assert_allclose(out, 0.6, atol=1e-6)
    # Wine dp3_alpha_test: DP3(DIFFUSE 0x408080c0, TFACTOR white) then
    # SELECTARG1(CURRENT | ALPHAREPLICATE) gives the dot product (~0x80), not 0x40.
    st = [stage(cop=V("D3DTOP_DOTPRODUCT3"), c1=V("D3DTA_DIFFUSE"), c2=V("D3DTA_TFACTOR"),
                aop=V("D3DTOP_SELECTARG1"), a1=V("D3DTA_DIFFUSE")),
          stage(cop=V("D3DTOP_SELECTARG1"), c1=V("D3DTA_CURRENT") | V("D3DTA_ALPHAREPLICATE"),
                aop=V("D3DTOP_SELECTARG1"), a1=V("D3DTA_CURRENT"))]
    d = R.d3dcolor(0x408080C0)
    prog = lower_d3d(st + [stage(cop=1)] * 6, [None] * 8, {"D3DRENDERSTATE_TEXTUREFACTOR": 0xFFFFFFFF})
    out = evaluate(prog, [TextureUnit()] * 8, frags(diffuse=[d]), api="d3d")
    assert abs(out[0, 0] * 255 - 0x80) <= 4 and abs(out[0, 0] * 255 - 0x40) > 20


def test_d3d_premodulate_choice():
    """PREMODULATE (our documented choice): stage 0 outputs Arg1; stage 1's TEXTURE reads
    tex1 * tex0."""
    st = [stage(cop=V("D3DTOP_PREMODULATE"), c1=V("D3DTA_DIFFUSE"),
                aop=V("D3DTOP_PREMODULATE"), a1=V("D3DTA_DIFFUSE")),
          stage(cop=V("D3DTOP_MODULATE"), c1=V("D3DTA_TEXTURE"), c2=V("D3DTA_CURRENT"),
                aop=V("D3DTOP_SELECTARG1"), a1=V("D3DTA_TEXTURE"))]
    prog, out = run_d3d(st, TEXELS[:2])
    assert prog.stages[0].premodulate and prog.stages[1].texture_scale_unit == 0
    assert prog.units_used() == {0, 1}
    t0, t1 = TEXELS[0], TEXELS[1]
    for f in range(2):
        exp = [DIFFUSE[f][c] * t1[c] * t0[c] for c in range(3)] + [t1[3] * t0[3]]
        np.testing.assert_allclose(out[:, f], exp, atol=TOL)
    check_d3d(st, TEXELS[:2])
    # Without a texture on the next stage nothing is premultiplied.
    prog, _ = run_d3d(st, [TEXELS[0], None])
    assert all(s.texture_scale_unit is None for s in prog.stages)


# ------------------------------------------------------------------ bump mapping


def _ramp_texture(n=4):
    """n x 1 texture whose texel i has red = (i + 1) / 10."""
    lv = np.zeros((4, 1, 1, n), np.float32)
    lv[0, 0, 0, :] = [(i + 1) / 10 for i in range(n)]
    lv[3] = 1.0
    return Texture(levels=[lv], base_format="rgba")


def test_d3d_bumpenvmap_matrix_orientation():
    # du = 0, dv = 0.5; M10 = 0.5 -> du' = M00*du + M10*dv = 0.25 (Wine GLSL/ARB/ATI form);
    # the transposed form would give du' = 0 and read texel 0.
    bump = solid((0.0, 0.5, 0.0, 1.0), fmt="dudv")
    env = _ramp_texture()
    textures = [bump, env] + [None] * 6
    st = [stage(cop=V("D3DTOP_BUMPENVMAP"), c1=V("D3DTA_TEXTURE"), c2=V("D3DTA_CURRENT"),
                aop=V("D3DTOP_ADD"), a1=V("D3DTA_DIFFUSE"), a2=V("D3DTA_TFACTOR"),
                D3DTSS_BUMPENVMAT00=1.0, D3DTSS_BUMPENVMAT01=0.0, D3DTSS_BUMPENVMAT10=0.5,
                D3DTSS_BUMPENVMAT11=0.0),
          stage(cop=V("D3DTOP_SELECTARG1"), c1=V("D3DTA_TEXTURE"), aop=V("D3DTOP_SELECTARG1"),
                a1=V("D3DTA_CURRENT"))] + [stage(cop=1)] * 6
    prog = lower_d3d(st, textures, {"D3DRENDERSTATE_TEXTUREFACTOR": 0})
    assert prog.stages[0].kind == "bump" and prog.stages[0].bump.target_unit == 1
    assert prog.stages[0].bump.matrix == (1.0, 0.0, 0.5, 0.0)
    n = 2
    coords = [np.zeros((3, n), np.float32) for _ in range(8)]
    coords[1][0] = [0.1, 0.6]  # texel 0 and 2 without the offset -> 1 and 3 with it
    out = evaluate(prog, [TextureUnit(texture=t) for t in textures], frags(coords=coords), api="d3d")
    np.testing.assert_allclose(out[0], [0.2, 0.4], atol=1e-6)
    # The bump stage's own ALPHAOP is ignored: alpha is the diffuse alpha (Wine, Windows).
    np.testing.assert_allclose(out[3], [DIFFUSE[0][3], DIFFUSE[1][3]], atol=1e-6)


def test_bump_offsets_move_the_lookup_not_the_level_of_detail():
    # A mipmapped target whose levels are solid red 0.1 / 0.2 / 0.3 / ...: the level comes
    # from the unperturbed coordinates' derivatives however large the offsets (Mesa
    # swrast's ATI_envmap_bumpmap reuses the span's lambda; README choices table).
    from tracevm.texture.texture import generate_mipmaps
    lv0 = np.zeros((4, 1, 8, 8), np.float32)
    levels = generate_mipmaps(lv0)
    for k, lv in enumerate(levels):
        lv[0] = (k + 1) / 10
        lv[3] = 1.0
    env = Texture(levels=levels, base_format="rgba")
    bump = solid((3.0, -2.0, 0.0, 1.0), fmt="dudv")        # offsets of whole textures
    textures = [bump, env] + [None] * 6
    st = [stage(cop=V("D3DTOP_BUMPENVMAP"), c1=V("D3DTA_TEXTURE"), c2=V("D3DTA_CURRENT"),
                D3DTSS_BUMPENVMAT00=1.0, D3DTSS_BUMPENVMAT01=0.0, D3DTSS_BUMPENVMAT10=0.0,
                D3DTSS_BUMPENVMAT11=1.0),
          stage(cop=V("D3DTOP_SELECTARG1"), c1=V("D3DTA_TEXTURE"), aop=V("D3DTOP_SELECTARG1"),
                a1=V("D3DTA_CURRENT"))] + [stage(cop=1)] * 6
    prog = lower_d3d(st, textures, {"D3DRENDERSTATE_TEXTUREFACTOR": 0})
    n = 2
    fr = frags(n=n)
    fr.coords[1][0] = [0.3, 0.55]
    # d(s, t)/dx = 2/8 per pixel: rho = 2 texels, lambda = 1 -> level 1 (red 0.2)
    d = np.zeros((6, n), np.float32)
    d[0] = d[4] = 0.25
    fr.derivs = [None, d] + [None] * 6
    units = [TextureUnit(texture=bump),
             TextureUnit(texture=env, mip_filter="nearest", min_filter="nearest",
                         mag_filter="nearest")] + [TextureUnit() for _ in range(6)]
    out = evaluate(prog, units, fr, api="d3d")
    np.testing.assert_allclose(out[0], [0.2, 0.2], atol=1e-6)


@pytest.mark.parametrize("scale,offset,expected", [
    (2.0, 0.1, 0x994C72),      # Wine Windows-run vector: L' = 0.6
    (10.0, 10.0, 0xFF80C0),    # L' clamped to 1: unchanged
    (1000.0, -1.0, 0xFF80C0),  # unchanged
])
def test_d3d_bumpenvmap_luminance_windows_vectors(scale, offset, expected):
    bump = solid((0.0, 0.0, 0.25, 1.0), fmt="dudvl")  # du = dv = 0, L = 0.25
    env = solid(R.d3dcolor(0xFFFF80C0))
    textures = [bump, env] + [None] * 6
    st = [stage(cop=V("D3DTOP_BUMPENVMAPLUMINANCE"), D3DTSS_BUMPENVLSCALE=scale,
                D3DTSS_BUMPENVLOFFSET=offset),
          stage(cop=V("D3DTOP_SELECTARG1"), c1=V("D3DTA_TEXTURE"), aop=V("D3DTOP_SELECTARG1"),
                a1=V("D3DTA_CURRENT"))] + [stage(cop=1)] * 6
    prog = lower_d3d(st, textures, {})
    out = evaluate(prog, [TextureUnit(texture=t) for t in textures], frags(), api="d3d")
    exp = np.array(R.d3dcolor(expected)[:3])
    # The Windows-recorded value differs from the exact product L' * texel by up to 1.2/255
    # (the hardware's 8-bit arithmetic); ours is the exact float product.
    assert np.all(np.abs(out[:3, 0] - exp) <= 1.5 / 255), (out[:3, 0] * 255, exp * 255)
    ref = R.ref_d3d(st, [(0, 0, 0.25, 1), R.d3dcolor(0xFFFF80C0)], DIFFUSE[0], SPECULAR[0], 0)
    np.testing.assert_allclose(out[:, 0], ref, atol=TOL)


def test_gl_ati_bump_envmap():
    # GL rot matrix [R00, R01, R10, R11] = [1, 0.5, 0, 0]: du' = R00*du + R01*dv = 0.25 for
    # (du, dv) = (0, 0.5) (ATI_envmap_bumpmap; semantics.md §4.6).
    bump = solid((0.0, 0.5, 0.0, 1.0), fmt="dudv")
    env = _ramp_texture()
    units = [{"GL_TEXTURE_ENV_MODE": V("GL_COMBINE"), "GL_COMBINE_RGB": V("GL_BUMP_ENVMAP_ATI"),
              "GL_BUMP_TARGET_ATI": V("GL_TEXTURE1"), "GL_BUMP_ROT_MATRIX_ATI": (1.0, 0.5, 0.0, 0.0)},
             {"GL_TEXTURE_ENV_MODE": V("GL_REPLACE")}] + [{}] * 6
    textures = [bump, env] + [None] * 6
    prog = lower_gl(units, textures)
    assert prog.stages[0].kind == "bump" and prog.stages[0].bump.matrix == (1.0, 0.0, 0.5, 0.0)
    coords = [np.zeros((3, 2), np.float32) for _ in range(8)]
    coords[1][0] = [0.1, 0.6]
    out = evaluate(prog, [TextureUnit(texture=t) for t in textures], frags(coords=coords), api="gl")
    np.testing.assert_allclose(out[0], [0.2, 0.4], atol=1e-6)


def test_gl_dudv_as_color_source_reads_black_opaque():
    # ATI_envmap_bumpmap table 3.23: a DUDV texture as a colour source is (0, 0, 0, 1).
    units = [{"GL_TEXTURE_ENV_MODE": V("GL_COMBINE"), "GL_COMBINE_RGB": V("GL_REPLACE"),
              "GL_COMBINE_ALPHA": V("GL_REPLACE")}] + [{}] * 7
    textures = [solid((0.3, -0.4, 0.0, 1.0), fmt="dudv")] + [None] * 7
    out = evaluate(lower_gl(units, textures), [TextureUnit(texture=t) for t in textures],
                   frags(), api="gl")
    np.testing.assert_allclose(out, [[0, 0], [0, 0], [0, 0], [1, 1]], atol=0)
    # D3D reads the raw channels (clamped to [0, 1] as a colour).
    textures = [solid((0.3, -0.4, 0.0, 1.0), fmt="dudv")] + [None] * 7
    st = [stage(cop=V("D3DTOP_SELECTARG1"), c1=V("D3DTA_TEXTURE"))] + [stage(cop=1)] * 7
    out = evaluate(lower_d3d(st, textures, {}), [TextureUnit(texture=t) for t in textures],
                   frags(), api="d3d")
    np.testing.assert_allclose(out[:3, 0], [0.3, 0.0, 0.0], atol=1e-6)


# ------------------------------------------------------------------ GL tables

GL_FORMATS = ["alpha", "luminance", "luminance_alpha", "intensity", "rgb", "rgba", "dudv"]
GL_MODES = ["GL_REPLACE", "GL_MODULATE", "GL_DECAL", "GL_BLEND", "GL_ADD"]


def gl_texel(base, fmt):
    r, g, b, a = base
    return {"alpha": (0, 0, 0, a), "luminance": (r, r, r, 1), "luminance_alpha": (r, r, r, a),
            "intensity": (r, r, r, r), "rgb": (r, g, b, 1), "rgba": (r, g, b, a),
            "dudv": (r, g, 0, 1)}[fmt]


def check_gl(units, texels, fmts, *, color_sum=False, precision="float32", tol=TOL):
    textures = [None if f is None else solid(t, f) for t, f in zip(texels, fmts)]
    textures += [None] * (8 - len(textures))
    prog = lower_gl(list(units) + [{}] * (8 - len(units)), textures, color_sum=color_sum)
    out = evaluate(prog, [TextureUnit(texture=t) for t in textures], frags(), api="gl",
                   precision=precision)
    for f in range(2):
        exp = R.ref_gl(units, texels, fmts, DIFFUSE[f], secondary=SPECULAR[f],
                       color_sum=color_sum, quantize=precision == "unorm8")
        np.testing.assert_allclose(out[:, f], exp, atol=tol,
                                   err_msg=f"units={units} fmts={fmts} frag={f}")
    return prog


ENV_COLOR = (0.3, 0.6, 0.9, 0.45)


@pytest.mark.parametrize("mode", GL_MODES)
@pytest.mark.parametrize("fmt", GL_FORMATS)
def test_gl_legacy_modes_every_format(mode, fmt):
    for fmt0 in ("rgba", "luminance", "alpha"):
        units = [{"GL_TEXTURE_ENV_MODE": V("GL_MODULATE")},
                 {"GL_TEXTURE_ENV_MODE": V(mode), "GL_TEXTURE_ENV_COLOR": ENV_COLOR}]
        texels = [gl_texel(TEXELS[0], fmt0), gl_texel(TEXELS[1], fmt)]
        check_gl(units, texels, [fmt0, fmt], color_sum=fmt0 == "alpha")


def test_gl_disabled_unit_is_skipped():
    units = [{"GL_TEXTURE_ENV_MODE": V("GL_REPLACE")}, {"GL_TEXTURE_ENV_MODE": V("GL_ADD")},
             {"GL_TEXTURE_ENV_MODE": V("GL_MODULATE")}]
    prog = check_gl(units, [TEXELS[0], TEXELS[1], TEXELS[2]], ["rgba", None, "rgb"])
    assert [s.unit for s in prog.stages] == [0, 2]


GL_FUNCS = ["GL_REPLACE", "GL_MODULATE", "GL_ADD", "GL_ADD_SIGNED", "GL_INTERPOLATE",
            "GL_SUBTRACT", "GL_MODULATE_ADD_ATI", "GL_MODULATE_SIGNED_ADD_ATI",
            "GL_MODULATE_SUBTRACT_ATI"]
GL_RGB_FUNCS = GL_FUNCS + ["GL_DOT3_RGB", "GL_DOT3_RGBA", "GL_DOT3_RGB_EXT", "GL_DOT3_RGBA_EXT"]
GL_SOURCES = ["GL_TEXTURE", "GL_CONSTANT", "GL_PRIMARY_COLOR", "GL_PREVIOUS", "GL_TEXTURE0",
              "GL_TEXTURE2", "GL_ZERO", "GL_ONE"]
GL_RGB_OPERANDS = ["GL_SRC_COLOR", "GL_ONE_MINUS_SRC_COLOR", "GL_SRC_ALPHA", "GL_ONE_MINUS_SRC_ALPHA"]
GL_ALPHA_OPERANDS = ["GL_SRC_ALPHA", "GL_ONE_MINUS_SRC_ALPHA"]
SCALES = [1.0, 2.0, 4.0]


def combine_env(d, mode="GL_COMBINE"):
    env = {"GL_TEXTURE_ENV_MODE": V(mode), "GL_TEXTURE_ENV_COLOR": ENV_COLOR}
    for k, val in d.items():
        env[k] = val if isinstance(val, float) else V(val)
    return env


@pytest.mark.parametrize("func", GL_RGB_FUNCS)
def test_gl_combine_sampled(func):
    """COMBINE_RGB ``func`` with sampled sources x operands x scales and a sampled alpha
    function (mixed radix over 8^3 x 4^3 x 9 x 8^3 x 2^3 x 3 x 3)."""
    radices = [8, 8, 8, 4, 4, 4, len(GL_FUNCS), 8, 8, 8, 2, 2, 2, 3, 3]
    for dg in mixed_radix(radices, 60, seed=GL_RGB_FUNCS.index(func) * 977):
        d = {"GL_COMBINE_RGB": func, "GL_COMBINE_ALPHA": GL_FUNCS[dg[6]],
             "GL_RGB_SCALE": SCALES[dg[13]], "GL_ALPHA_SCALE": SCALES[dg[14]]}
        for i in range(3):
            d[f"GL_SOURCE{i}_RGB"] = GL_SOURCES[dg[i]]
            d[f"GL_OPERAND{i}_RGB"] = GL_RGB_OPERANDS[dg[3 + i]]
            d[f"GL_SOURCE{i}_ALPHA"] = GL_SOURCES[dg[7 + i]]
            d[f"GL_OPERAND{i}_ALPHA"] = GL_ALPHA_OPERANDS[dg[10 + i]]
        units = [combine_env({"GL_COMBINE_RGB": "GL_MODULATE", "GL_COMBINE_ALPHA": "GL_ADD"}),
                 combine_env(d), {"GL_TEXTURE_ENV_MODE": V("GL_ADD")}]
        check_gl(units, TEXELS[:3], ["rgba", "rgba", "luminance_alpha"])


def test_gl_combine_every_source_and_operand():
    for src, op in itertools.product(GL_SOURCES, GL_RGB_OPERANDS):
        d = {"GL_COMBINE_RGB": "GL_REPLACE", "GL_SOURCE0_RGB": src, "GL_OPERAND0_RGB": op,
             "GL_COMBINE_ALPHA": "GL_REPLACE", "GL_SOURCE0_ALPHA": src,
             "GL_OPERAND0_ALPHA": GL_ALPHA_OPERANDS[GL_RGB_OPERANDS.index(op) % 2]}
        check_gl([{"GL_TEXTURE_ENV_MODE": V("GL_DECAL")}, combine_env(d)], TEXELS[:3],
                 ["rgba", "rgb", "rgba"])


def test_gl_dot3_ext_vs_arb_scaling():
    t = (0.9, 0.5, 0.7, 0.3)
    base = {"GL_SOURCE0_RGB": "GL_TEXTURE", "GL_SOURCE1_RGB": "GL_CONSTANT",
            "GL_RGB_SCALE": 2.0, "GL_ALPHA_SCALE": 4.0, "GL_COMBINE_ALPHA": "GL_REPLACE",
            "GL_SOURCE0_ALPHA": "GL_TEXTURE"}
    # texel . ENV_COLOR, biased: 4 * (0.4 * -0.2 + 0 * 0.1 + 0.2 * 0.4) = 0.0 -> use the
    # exact expression so the table below stays readable.
    d = 4 * ((0.9 - 0.5) * (0.3 - 0.5) + (0.5 - 0.5) * (0.6 - 0.5) + (0.7 - 0.5) * (0.9 - 0.5))
    expect = {"GL_DOT3_RGB": (min(2 * d, 1), 1.0),  # alpha: REPLACE(0.3) * 4, clamped
              "GL_DOT3_RGBA": (min(2 * d, 1), min(4 * d, 1)),
              "GL_DOT3_RGB_EXT": (d, min(0.3 * 4, 1)),
              "GL_DOT3_RGBA_EXT": (d, d)}
    for func, (er, ea) in expect.items():
        units = [combine_env(dict(base, GL_COMBINE_RGB=func))]
        textures = [solid(t)] + [None] * 7
        prog = lower_gl(units + [{}] * 7, textures)
        out = evaluate(prog, [TextureUnit(texture=x) for x in textures], frags(), api="gl")
        np.testing.assert_allclose(out[:3, 0], er, atol=1e-6, err_msg=func)
        np.testing.assert_allclose(out[3, 0], ea, atol=1e-6, err_msg=func)
        check_gl(units, [t], ["rgba"])


def test_gl_crossbar_disabled_unit_passes_through():
    d = {"GL_COMBINE_RGB": "GL_MODULATE", "GL_SOURCE0_RGB": "GL_TEXTURE2",
         "GL_SOURCE1_RGB": "GL_PREVIOUS", "GL_COMBINE_ALPHA": "GL_REPLACE",
         "GL_SOURCE0_ALPHA": "GL_PREVIOUS"}
    units = [{"GL_TEXTURE_ENV_MODE": V("GL_REPLACE")}, combine_env(d)]
    prog = check_gl(units, [TEXELS[0], TEXELS[1], TEXELS[2]], ["rgba", "rgba", None])
    assert [s.unit for s in prog.stages] == [0]
    # With unit 2 enabled the crossbar reads its texel (downstream of unit 1).
    prog = check_gl(units, [TEXELS[0], TEXELS[1], TEXELS[2]], ["rgba", "rgba", "rgb"])
    assert prog.stages[1].rgb.args[0].source is Source.TEXTURE_N and prog.stages[1].rgb.args[0].unit == 2


def test_gl_combine3_hand_values():
    t = TEXELS[0]
    for func, f in (("GL_MODULATE_ADD_ATI", lambda a0, a1, a2: a0 * a2 + a1),
                    ("GL_MODULATE_SIGNED_ADD_ATI", lambda a0, a1, a2: a0 * a2 + a1 - 0.5),
                    ("GL_MODULATE_SUBTRACT_ATI", lambda a0, a1, a2: a0 * a2 - a1)):
        d = {"GL_COMBINE_RGB": func, "GL_SOURCE0_RGB": "GL_TEXTURE", "GL_SOURCE1_RGB": "GL_PRIMARY_COLOR",
             "GL_SOURCE2_RGB": "GL_CONSTANT", "GL_OPERAND2_RGB": "GL_SRC_COLOR",
             "GL_COMBINE_ALPHA": func, "GL_SOURCE0_ALPHA": "GL_ONE", "GL_SOURCE1_ALPHA": "GL_ZERO",
             "GL_OPERAND1_ALPHA": "GL_ONE_MINUS_SRC_ALPHA", "GL_SOURCE2_ALPHA": "GL_TEXTURE"}
        units = [combine_env(d)]
        textures = [solid(t)] + [None] * 7
        out = evaluate(lower_gl(units + [{}] * 7, textures), [TextureUnit(texture=x) for x in textures],
                       frags(), api="gl")
        exp = [min(max(f(t[c], DIFFUSE[0][c], ENV_COLOR[c]), 0), 1) for c in range(3)]
        exp.append(min(max(f(1.0, 1.0, t[3]), 0), 1))
        np.testing.assert_allclose(out[:, 0], exp, atol=1e-6, err_msg=func)


@pytest.mark.parametrize("func", ["GL_ADD", "GL_ADD_SIGNED", "GL_MODULATE"])
def test_gl_combine4(func):
    radices = [8, 8, 8, 8, 4, 4, 4, 4, 3]
    for dg in mixed_radix(radices, 40, seed=len(func)):
        d = {"GL_COMBINE_RGB": func, "GL_COMBINE_ALPHA": func, "GL_RGB_SCALE": SCALES[dg[8]]}
        for i in range(4):
            sfx = "_NV" if i == 3 else ""
            d[f"GL_SOURCE{i}_RGB{sfx}"] = GL_SOURCES[dg[i]]
            d[f"GL_OPERAND{i}_RGB{sfx}"] = GL_RGB_OPERANDS[dg[4 + i]]
            d[f"GL_SOURCE{i}_ALPHA{sfx}"] = GL_SOURCES[dg[(i + 1) % 4]]
            d[f"GL_OPERAND{i}_ALPHA{sfx}"] = GL_ALPHA_OPERANDS[dg[4 + i] % 2]
        units = [{"GL_TEXTURE_ENV_MODE": V("GL_MODULATE")}, combine_env(d, "GL_COMBINE4_NV")]
        prog = check_gl(units, TEXELS[:3], ["rgba", "rgba", "intensity"])
        if func != "GL_MODULATE":
            assert prog.stages[1].rgb.op in (Op.ADD4, Op.ADD4_SIGNED)


def test_gl_combine4_default_operands_make_zero_one():
    # Defaults: SOURCE3 ZERO with ONE_MINUS_SRC_COLOR -> Arg3 = 1, so ADD gives a0*a1 + a2.
    d = {"GL_COMBINE_RGB": "GL_ADD", "GL_SOURCE0_RGB": "GL_TEXTURE", "GL_SOURCE1_RGB": "GL_ONE",
         "GL_SOURCE2_RGB": "GL_PRIMARY_COLOR", "GL_OPERAND2_RGB": "GL_SRC_COLOR"}
    units = [combine_env(d, "GL_COMBINE4_NV")]
    textures = [solid(TEXELS[0])] + [None] * 7
    out = evaluate(lower_gl(units + [{}] * 7, textures), [TextureUnit(texture=x) for x in textures],
                   frags(), api="gl")
    exp = [min(TEXELS[0][c] + DIFFUSE[0][c], 1) for c in range(3)]
    np.testing.assert_allclose(out[:3, 0], exp, atol=1e-6)


# ------------------------------------------------------------------ unorm8 and probe


def test_unorm8_quantizer_rounding():
    x = np.array([0.0, 1.0, 0.5, 127.5 / 255, 100.49 / 255, 100.51 / 255, -0.2, 1.3], np.float32)
    np.testing.assert_array_equal(np.round(quantize_unorm8(x) * 255).astype(int),
                                  [0, 255, 128, 128, 100, 101, 0, 255])


@pytest.mark.parametrize("op", OPS)
def test_d3d_unorm8(op):
    for i1, i2 in mixed_radix([20, 20], 12, seed=op):
        st = [stage(cop=op, c1=ARGS[i1], c2=ARGS[i2], aop=op, a1=ARGS[i2], a2=ARGS[i1], **BUMP_EXTRA),
              suffix(V("D3DTOP_ADDSIGNED"))]
        check_d3d(st, TEXELS[:2], precision="unorm8", spec_enable=True)
        _, out = run_d3d(st, TEXELS[:2], precision="unorm8", spec_enable=True)
        np.testing.assert_allclose(out * 255, np.round(out * 255), atol=1e-3)


def test_gl_unorm8():
    for mode, fmt in itertools.product(GL_MODES, GL_FORMATS):
        units = [{"GL_TEXTURE_ENV_MODE": V("GL_ADD")},
                 {"GL_TEXTURE_ENV_MODE": V(mode), "GL_TEXTURE_ENV_COLOR": ENV_COLOR}]
        check_gl(units, [TEXELS[0], gl_texel(TEXELS[1], fmt)], ["rgba", fmt], precision="unorm8")


class TinyProbe:
    def __init__(self, index):
        self.index = index
        self.events = []

    def record(self, kind, **data):
        self.events.append(dict(data, event=kind))


def test_probe_records_stage_values_equal_output():
    st = [stage(cop=V("D3DTOP_MODULATE"), c1=V("D3DTA_TEXTURE"), c2=V("D3DTA_DIFFUSE"),
                aop=V("D3DTOP_SELECTARG1"), a1=V("D3DTA_TEXTURE")),
          stage(cop=V("D3DTOP_ADDSMOOTH"), c1=V("D3DTA_TEXTURE") | V("D3DTA_COMPLEMENT"),
                c2=V("D3DTA_CURRENT"), aop=V("D3DTOP_ADDSIGNED"), a1=V("D3DTA_TEXTURE"),
                a2=V("D3DTA_CURRENT"))] + [stage(cop=1)] * 6
    textures = [solid(TEXELS[0]), solid(TEXELS[1])] + [None] * 6
    for spec_on in (False, True):
        prog = lower_d3d(st, textures, {"D3DRENDERSTATE_TEXTUREFACTOR": TFACTOR,
                                        "D3DRENDERSTATE_SPECULARENABLE": int(spec_on)})
        probe = TinyProbe(1)
        out = evaluate(prog, [TextureUnit(texture=t) for t in textures], frags(), api="d3d", probe=probe)
        stages = [e for e in probe.events if e["event"] == "stage"]
        texev = [e for e in probe.events if e["event"] == "texture"]
        assert len(stages) == 2 + spec_on and [e["unit"] for e in texev] == [0, 1]
        np.testing.assert_allclose(texev[1]["value"], TEXELS[1], atol=1e-6)
        last = stages[-1]
        np.testing.assert_allclose(list(last["rgb"]) + [last["alpha"]], out[:, 1], atol=0)
        first = stages[0]
        np.testing.assert_allclose(first["rgb_args"][1], DIFFUSE[1][:3], atol=1e-6)
        np.testing.assert_allclose(first["alpha_args"], [TEXELS[0][3]], atol=1e-6)
        assert first["origin"] == "D3D stage 0"
        # ADDSMOOTH lowered as MODULATE_ADD(Arg2, Arg1, 1 - Arg1): the complemented texel.
        np.testing.assert_allclose(stages[1]["rgb_args"][1], [1 - x for x in TEXELS[1][:3]], atol=1e-6)
    # A probe whose fragment is not in the batch records nothing.
    probe = TinyProbe(None)
    evaluate(prog, [TextureUnit(texture=t) for t in textures], frags(), api="d3d", probe=probe)
    assert probe.events == []
