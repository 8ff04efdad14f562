"""lower_d3d / lower_gl produce the expected canonical programs; the two seed listings'
stage setups (seed document, D3D and GL emboss/bump listings) lower to equivalent programs."""
import numpy as np

from tracevm.combiner.evaluate import evaluate
from tracevm.combiner.lower_d3d import lower_d3d
from tracevm.combiner.lower_gl import lower_gl
from tracevm.combiner.program import Channel, Op, Operand, Source
from tracevm.pipeline.drawcall import TextureUnit
from tracevm.pipeline.fragments import FragmentInputs
from tracevm.spec.enums import value_of as V
from tracevm.texture.texture import Texture


def tex(seed, w=4, h=4, fmt="rgba"):
    rng = np.random.default_rng(seed)
    return Texture(levels=[rng.random((4, 1, h, w)).astype(np.float32)], base_format=fmt)


def d3d_states(*stages):
    out = [dict(s) for s in stages]
    while len(out) < 8:
        out.append({"D3DTSS_COLOROP": V("D3DTOP_DISABLE"), "D3DTSS_ALPHAOP": V("D3DTOP_DISABLE")})
    return out


def seed_d3d():
    # Seed listing, D3D (stage 0 / stage 1 SetTextureStageState calls as written).
    s0 = {"D3DTSS_TEXCOORDINDEX": 0, "D3DTSS_COLOROP": V("D3DTOP_MODULATE"),
          "D3DTSS_COLORARG1": V("D3DTA_TEXTURE"), "D3DTSS_COLORARG2": V("D3DTA_DIFFUSE"),
          "D3DTSS_ALPHAOP": V("D3DTOP_SELECTARG1"), "D3DTSS_ALPHAARG1": V("D3DTA_TEXTURE"),
          "D3DTSS_ALPHAARG2": V("D3DTA_CURRENT")}
    s1 = {"D3DTSS_TEXCOORDINDEX": 1, "D3DTSS_COLOROP": V("D3DTOP_SELECTARG2"),
          "D3DTSS_COLORARG1": V("D3DTA_TEXTURE"), "D3DTSS_COLORARG2": V("D3DTA_CURRENT"),
          "D3DTSS_ALPHAOP": V("D3DTOP_ADDSIGNED"),
          "D3DTSS_ALPHAARG1": V("D3DTA_TEXTURE") | V("D3DTA_COMPLEMENT"),
          "D3DTSS_ALPHAARG2": V("D3DTA_CURRENT")}
    return d3d_states(s0, s1)


def seed_gl():
    # Seed listing, GL: glTexEnvf passes the enums as floats.
    f = lambda n: float(V(n))  # noqa: E731
    u0 = {"GL_TEXTURE_ENV_MODE": f("GL_COMBINE_EXT"), "GL_COMBINE_RGB": f("GL_MODULATE"),
          "GL_SOURCE0_RGB": f("GL_TEXTURE"), "GL_OPERAND0_RGB": f("GL_SRC_COLOR"),
          "GL_SOURCE1_RGB": f("GL_PREVIOUS_EXT"), "GL_OPERAND1_RGB": f("GL_SRC_COLOR"),
          "GL_COMBINE_ALPHA": f("GL_REPLACE"), "GL_SOURCE0_ALPHA": f("GL_TEXTURE"),
          "GL_OPERAND0_ALPHA": f("GL_SRC_ALPHA")}
    u1 = {"GL_TEXTURE_ENV_MODE": f("GL_COMBINE_EXT"), "GL_COMBINE_RGB": f("GL_REPLACE"),
          "GL_SOURCE0_RGB": f("GL_PREVIOUS_EXT"), "GL_OPERAND0_RGB": f("GL_SRC_COLOR"),
          "GL_COMBINE_ALPHA": f("GL_ADD_SIGNED_EXT"), "GL_SOURCE0_ALPHA": f("GL_TEXTURE"),
          "GL_OPERAND0_ALPHA": f("GL_ONE_MINUS_SRC_ALPHA"), "GL_SOURCE1_ALPHA": f("GL_PREVIOUS_EXT"),
          "GL_OPERAND1_ALPHA": f("GL_SRC_ALPHA")}
    return [u0, u1] + [{}] * 6


def test_seed_d3d_program():
    t = [tex(1), tex(2)] + [None] * 6
    p = lower_d3d(seed_d3d(), t, {"D3DRENDERSTATE_TEXTUREFACTOR": 0xFFFFFFFF,
                                  "D3DRENDERSTATE_SPECULARENABLE": 0})
    assert len(p.stages) == 2 and not p.specular_add
    s0, s1 = p.stages
    assert s0.origin == "D3D stage 0" and s1.origin == "D3D stage 1"
    assert (s0.unit, s1.unit) == (0, 1)
    assert s0.rgb == Channel(Op.MODULATE, (Operand(Source.TEXTURE), Operand(Source.PRIMARY)))
    assert s0.alpha == Channel(Op.REPLACE, (Operand(Source.TEXTURE),))
    assert s1.rgb == Channel(Op.REPLACE, (Operand(Source.PREVIOUS),))
    assert s1.alpha == Channel(Op.ADD_SIGNED, (Operand(Source.TEXTURE, invert=True),
                                               Operand(Source.PREVIOUS)))
    assert p.units_used() == {0, 1}


def test_seed_gl_program():
    t = [tex(1), tex(2)] + [None] * 6
    p = lower_gl(seed_gl(), t)
    assert len(p.stages) == 2
    s0, s1 = p.stages
    assert s0.origin == "GL unit 0 (COMBINE)"
    assert s0.rgb == Channel(Op.MODULATE, (Operand(Source.TEXTURE), Operand(Source.PREVIOUS)))
    assert s0.alpha == Channel(Op.REPLACE, (Operand(Source.TEXTURE, alpha=True),))
    assert s1.rgb == Channel(Op.REPLACE, (Operand(Source.PREVIOUS),))
    assert s1.alpha == Channel(Op.ADD_SIGNED, (Operand(Source.TEXTURE, alpha=True, invert=True),
                                               Operand(Source.PREVIOUS, alpha=True)))


def test_seed_listings_evaluate_identically():
    t = [tex(11), tex(12)] + [None] * 6
    units = [TextureUnit(texture=x, mag_filter="linear") for x in t]
    pd = lower_d3d(seed_d3d(), t, {"D3DRENDERSTATE_TEXTUREFACTOR": 0x12345678})
    pg = lower_gl(seed_gl(), t)
    rng = np.random.default_rng(5)
    n = 500
    fr = FragmentInputs(primary=rng.random((4, n)).astype(np.float32),
                        secondary=rng.random((4, n)).astype(np.float32))
    fr.coords = [rng.random((3, n)).astype(np.float32) * 2 - 0.5 for _ in range(8)]
    for precision in ("float32", "unorm8"):
        a = evaluate(pd, units, fr, api="d3d", precision=precision)
        b = evaluate(pg, units, fr, api="gl", precision=precision)
        np.testing.assert_array_equal(a, b)
        assert a.std() > 0.05  # non-trivial inputs


def test_d3d_tfactor_specular_and_cascade():
    st = d3d_states({"D3DTSS_COLOROP": V("D3DTOP_BLENDFACTORALPHA"),
                     "D3DTSS_COLORARG1": V("D3DTA_TFACTOR") | V("D3DTA_COMPLEMENT"),
                     "D3DTSS_COLORARG2": V("D3DTA_SPECULAR"),
                     "D3DTSS_ALPHAOP": V("D3DTOP_DISABLE")})
    p = lower_d3d(st, [None] * 8, {"D3DRENDERSTATE_TEXTUREFACTOR": 0x80FF4000,
                                   "D3DRENDERSTATE_SPECULARENABLE": 1})
    assert p.specular_add and len(p.stages) == 1
    s = p.stages[0]
    assert s.constant == (1.0, 64 / 255, 0.0, 128 / 255)
    # the blend factor is the raw TFACTOR alpha: the COMPLEMENT on ARG1 does not touch it
    assert s.rgb == Channel(Op.INTERPOLATE, (Operand(Source.CONSTANT, invert=True),
                                             Operand(Source.SECONDARY),
                                             Operand(Source.CONSTANT, alpha=True)))
    assert s.alpha == Channel(Op.REPLACE, (Operand(Source.PREVIOUS, alpha=True),))
    assert s.unit is None and p.units_used() == set()


def test_d3d_op_forms():
    T, C, D = V("D3DTA_TEXTURE"), V("D3DTA_CURRENT"), V("D3DTA_DIFFUSE")
    t = [tex(1)] + [None] * 7

    def one(op, a1=T, a2=C):
        p = lower_d3d(d3d_states({"D3DTSS_COLOROP": V(op), "D3DTSS_COLORARG1": a1,
                                  "D3DTSS_COLORARG2": a2, "D3DTSS_ALPHAOP": V("D3DTOP_SELECTARG1"),
                                  "D3DTSS_ALPHAARG1": D}), t, {})
        return p.stages[0]

    tx, cur = Operand(Source.TEXTURE), Operand(Source.PREVIOUS)
    assert one("D3DTOP_ADDSMOOTH").rgb == Channel(Op.MODULATE_ADD, (cur, tx, Operand(Source.TEXTURE, invert=True)))
    assert one("D3DTOP_MODULATE4X").rgb == Channel(Op.MODULATE, (tx, cur), 4.0)
    assert one("D3DTOP_ADDSIGNED2X").rgb == Channel(Op.ADD_SIGNED, (tx, cur), 2.0)
    assert one("D3DTOP_BLENDTEXTUREALPHAPM").rgb == Channel(
        Op.MODULATE_ADD, (cur, tx, Operand(Source.TEXTURE, alpha=True, invert=True)))
    assert one("D3DTOP_MODULATEINVCOLOR_ADDALPHA").rgb == Channel(
        Op.MODULATE_ADD, (Operand(Source.TEXTURE, invert=True), Operand(Source.TEXTURE, alpha=True), cur))
    s = one("D3DTOP_DOTPRODUCT3", T, D)
    assert s.rgb.op is Op.DOT3 and s.alpha == Channel(Op.DOT3, (tx, Operand(Source.PRIMARY)))


def test_d3d_bump_stage():
    st = d3d_states({"D3DTSS_COLOROP": V("D3DTOP_BUMPENVMAPLUMINANCE"),
                     "D3DTSS_BUMPENVMAT00": 0.5, "D3DTSS_BUMPENVMAT01": -0.25,
                     "D3DTSS_BUMPENVMAT10": 0.125, "D3DTSS_BUMPENVMAT11": 2.0,
                     "D3DTSS_BUMPENVLSCALE": 1.5, "D3DTSS_BUMPENVLOFFSET": 0.25,
                     "D3DTSS_ALPHAOP": V("D3DTOP_ADD")},
                    {"D3DTSS_COLOROP": V("D3DTOP_SELECTARG1"), "D3DTSS_COLORARG1": V("D3DTA_TEXTURE"),
                     "D3DTSS_ALPHAOP": V("D3DTOP_SELECTARG1"), "D3DTSS_ALPHAARG1": V("D3DTA_CURRENT")})
    p = lower_d3d(st, [tex(1, fmt="dudvl"), tex(2)] + [None] * 6, {})
    b = p.stages[0]
    assert b.kind == "bump" and b.unit == 0
    assert b.bump.target_unit == 1 and b.bump.luminance
    assert b.bump.matrix == (0.5, -0.25, 0.125, 2.0)
    assert (b.bump.lscale, b.bump.loffset) == (1.5, 0.25)
    assert b.rgb == Channel(Op.REPLACE, (Operand(Source.PREVIOUS),))
    assert p.units_used() == {0, 1}
    # without a bump texture the stage is a pass-through
    p = lower_d3d(st, [None, tex(2)] + [None] * 6, {})
    assert p.stages[0].kind == "combine" and p.stages[0].unit is None


def test_gl_legacy_lowering_shapes():
    def low(mode, fmt):
        return lower_gl([{"GL_TEXTURE_ENV_MODE": V(mode), "GL_TEXTURE_ENV_COLOR": (0.1, 0.2, 0.3, 0.4)}]
                        + [{}] * 7, [tex(1, fmt=fmt)] + [None] * 7)

    s = low("GL_DECAL", "rgba").stages[0]
    assert s.origin == "GL unit 0 (DECAL)"
    assert s.rgb == Channel(Op.INTERPOLATE, (Operand(Source.TEXTURE), Operand(Source.PREVIOUS),
                                             Operand(Source.TEXTURE, alpha=True)))
    assert low("GL_DECAL", "luminance").stages == ()          # undefined: pass-through
    s = low("GL_BLEND", "intensity").stages[0]
    assert s.constant == (0.1, 0.2, 0.3, 0.4)
    assert s.alpha.op is Op.INTERPOLATE and s.alpha.args[0] == Operand(Source.CONSTANT, alpha=True)
    s = low("GL_REPLACE", "alpha").stages[0]
    assert s.rgb.args[0].source is Source.PREVIOUS and s.alpha.args[0].source is Source.TEXTURE
    s = low("GL_ADD", "luminance").stages[0]
    assert s.rgb.op is Op.ADD and s.alpha.args[0].source is Source.PREVIOUS


def test_gl_combine_choices():
    def low(d, mode="GL_COMBINE", textures=None):
        env = {"GL_TEXTURE_ENV_MODE": V(mode)}
        env.update({k: (v if isinstance(v, (float, tuple)) else V(v)) for k, v in d.items()})
        return lower_gl([env] + [{}] * 7, textures or [tex(1)] + [None] * 7)

    p = low({"GL_COMBINE_RGB": "GL_DOT3_RGBA", "GL_RGB_SCALE": 2.0, "GL_ALPHA_SCALE": 4.0})
    assert p.stages[0].rgb.scale == 2.0 and p.stages[0].alpha == Channel(Op.DOT3, p.stages[0].rgb.args, 4.0)
    p = low({"GL_COMBINE_RGB": "GL_DOT3_RGB_EXT", "GL_RGB_SCALE": 2.0, "GL_ALPHA_SCALE": 4.0})
    assert p.stages[0].rgb.scale == 1.0 and p.stages[0].alpha.op is Op.MODULATE
    assert p.stages[0].alpha.scale == 4.0
    p = low({"GL_COMBINE_RGB": "GL_DOT3_RGBA_EXT", "GL_RGB_SCALE": 4.0, "GL_ALPHA_SCALE": 2.0})
    assert p.stages[0].rgb.scale == 1.0 and p.stages[0].alpha.scale == 1.0
    # COMBINE4_NV: ADD -> ADD4 over 4 sources; another function falls back to the COMBINE form
    p = low({"GL_COMBINE_RGB": "GL_ADD", "GL_COMBINE_ALPHA": "GL_INTERPOLATE"}, "GL_COMBINE4_NV")
    assert p.stages[0].rgb.op is Op.ADD4 and len(p.stages[0].rgb.args) == 4
    assert p.stages[0].rgb.args[3] == Operand(Source.ZERO, invert=True)  # NV defaults
    assert p.stages[0].alpha.op is Op.INTERPOLATE and len(p.stages[0].alpha.args) == 3
    assert p.stages[0].origin == "GL unit 0 (COMBINE4_NV)"
    # ATI bump: GL matrix (R00, R01, R10, R11) -> program (R00, R10, R01, R11)
    p = low({"GL_COMBINE_RGB": "GL_BUMP_ENVMAP_ATI", "GL_BUMP_TARGET_ATI": "GL_TEXTURE3",
             "GL_BUMP_ROT_MATRIX_ATI": (1.0, 2.0, 3.0, 4.0)})
    assert p.stages[0].kind == "bump" and p.stages[0].bump.target_unit == 3
    assert p.stages[0].bump.matrix == (1.0, 3.0, 2.0, 4.0)
    # crossbar: TEXTURE1 with unit 1 enabled -> TEXTURE_N; with it disabled -> no stage
    d = {"GL_COMBINE_RGB": "GL_REPLACE", "GL_SOURCE0_RGB": "GL_TEXTURE1"}
    p = low(d, textures=[tex(1), tex(2)] + [None] * 6)
    assert p.stages[0].rgb.args[0] == Operand(Source.TEXTURE_N, unit=1)
    assert p.units_used() == {0, 1}
    assert low(d).stages == ()
    # color_sum -> specular_add
    assert lower_gl([{}] * 8, [None] * 8, color_sum=True).specular_add
