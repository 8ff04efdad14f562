"""explain: equations and the data-flow picture, over hand-built combiner programs."""
import numpy as np
import pytest

from tracevm.combiner.program import (Bump, Channel, CombinerProgram, Op, Operand, Source, Stage,
                                      passthrough_alpha, passthrough_channel)
from tracevm.pipeline.drawcall import DrawCall, RasterState, TextureUnit, VertexState, Vertices
from tracevm.texture.texture import Texture
from tracevm.tools import explain

TEX, CUR, DIF = Source.TEXTURE, Source.PREVIOUS, Source.PRIMARY


def emboss_program():
    """The seed document's D3D emboss setup (stage 0 MODULATE, stage 1 ADDSIGNED of the
    complemented texture alpha)."""
    s0 = Stage(unit=0,
               rgb=Channel(Op.MODULATE, (Operand(TEX), Operand(DIF))),
               alpha=Channel(Op.REPLACE, (Operand(TEX, alpha=True),)), origin="D3D stage 0")
    s1 = Stage(unit=1,
               rgb=Channel(Op.REPLACE, (Operand(CUR),)),
               alpha=Channel(Op.ADD_SIGNED, (Operand(TEX, alpha=True, invert=True),
                                              Operand(CUR, alpha=True))), origin="D3D stage 1")
    return CombinerProgram((s0, s1))


def emboss_draw(api="d3d"):
    tex = Texture(levels=[np.zeros((4, 1, 8, 8), np.float32)], base_format="rgba",
                  format="A8R8G8B8", name="texture #1")
    units = [TextureUnit(texture=tex), TextureUnit(texture=tex)] + [TextureUnit() for _ in range(6)]
    rs = RasterState(blend=True, src_blend="src_alpha", dst_blend="zero")
    v = Vertices(position=np.zeros((3, 4)), color=np.ones((3, 4), np.float32),
                 specular=np.zeros((3, 4), np.float32), texcoords=[np.zeros((3, 4), np.float32)] * 8)
    vs = VertexState(np.eye(4), np.eye(4), (0, 0, 8, 8, 0, 1), api)
    return DrawCall("triangles", v, None, vs, rs, units, emboss_program(), api, call_no=17)


def test_emboss_equations_d3d():
    lines = explain.program_lines(emboss_program(), "d3d")
    assert lines == [
        "stage 0: rgb   = clamp(tex0.rgb * diffuse.rgb)",
        "stage 0: alpha = tex0.a",
        "stage 1: rgb   = cur.rgb",
        "stage 1: alpha = clamp(tex1.a' + cur.a - 0.5)",
    ]


def test_emboss_equations_gl_names():
    lines = explain.program_lines(emboss_program(), "gl")
    assert lines[0] == "unit 0: rgb   = clamp(tex0.rgb * primary.rgb)"
    assert lines[3] == "unit 1: alpha = clamp(tex1.a' + prev.a - 0.5)"


def test_blender_and_tests_lines():
    rs = RasterState(blend=True, src_blend="src_alpha", dst_blend="zero", alpha_test=True,
                     alpha_func="greater", alpha_ref=0.5, depth_test=True, depth_func="lequal",
                     depth_write=False)
    lines = explain.raster_lines(rs)
    assert lines[0] == "blend:   out = src * src.a + dst * 0"
    assert "alpha test: keep if src.a > 0.5" in lines
    assert "depth:   keep if z <= zbuf, write off" in lines
    off = explain.raster_lines(RasterState())
    assert off == ["blend:   off (out = src)", "alpha test: off", "depth:   off"]
    inv = explain.raster_lines(RasterState(blend=True, src_blend="one", dst_blend="one_minus_src_alpha"))
    assert inv[0] == "blend:   out = src * 1 + dst * src.a'"


def test_scale_dot3_interpolate_combine3_combine4_constants():
    st = Stage(unit=0, rgb=Channel(Op.MODULATE, (Operand(TEX), Operand(DIF)), scale=2.0),
               alpha=Channel(Op.ADD_SIGNED, (Operand(TEX), Operand(CUR)), scale=4.0))
    assert explain.channel_expr(st, "rgb", "d3d") == "clamp(tex0.rgb * diffuse.rgb * 2)"
    assert explain.channel_expr(st, "alpha", "d3d") == "clamp((tex0.a + cur.a - 0.5) * 4)"
    dot = Stage(unit=1, rgb=Channel(Op.DOT3, (Operand(TEX), Operand(Source.CONSTANT))),
                alpha=Channel(Op.DOT3, (Operand(TEX), Operand(Source.CONSTANT))),
                constant=(0.5, 0.5, 1.0, 1.0))
    assert explain.channel_expr(dot, "rgb", "d3d") == "clamp(4*dot(tex1.rgb-0.5, tfactor.rgb-0.5))"
    # DOT3 in the alpha group dots the RGB (program.py)
    assert explain.channel_expr(dot, "alpha", "d3d") == "clamp(4*dot(tex1.rgb-0.5, tfactor.rgb-0.5))"
    lerp = Stage(unit=0, rgb=Channel(Op.INTERPOLATE, (Operand(TEX), Operand(CUR),
                                                      Operand(TEX, alpha=True))),
                 alpha=passthrough_alpha())
    assert explain.channel_expr(lerp, "rgb", "gl") == "clamp(tex0.rgb * tex0.a + prev.rgb * tex0.a')"
    lerp_inv = Stage(unit=0, rgb=Channel(Op.INTERPOLATE, (Operand(TEX), Operand(CUR),
                                                          Operand(DIF, alpha=True, invert=True))),
                     alpha=passthrough_alpha())
    assert explain.channel_expr(lerp_inv, "rgb", "gl") == \
        "clamp(tex0.rgb * primary.a' + prev.rgb * primary.a)"
    c3 = Stage(unit=2, rgb=Channel(Op.MODULATE_ADD, (Operand(TEX), Operand(Source.ZERO, invert=True),
                                                     Operand(Source.TEXTURE_N, unit=0))),
               alpha=Channel(Op.ADD4, (Operand(TEX), Operand(Source.ONE), Operand(Source.SECONDARY),
                                       Operand(Source.ZERO))))
    assert explain.channel_expr(c3, "rgb", "gl") == "clamp(tex2.rgb * tex0.rgb + 1)"
    assert explain.channel_expr(c3, "alpha", "gl") == "clamp(tex2.a * 1 + secondary.a * 0)"
    prog = CombinerProgram((dot,), specular_add=True)
    assert explain.constant_lines(prog, "d3d") == ["tfactor = (0.5, 0.5, 1, 1)"]
    assert explain.program_lines(prog, "d3d")[-1] == "specular: rgb = clamp(cur.rgb + specular.rgb)"
    assert explain.program_lines(prog, "gl")[-1] == "color sum: rgb = clamp(prev.rgb + secondary.rgb)"


def test_bump_stage_and_empty_program():
    bump = Stage(unit=1, rgb=passthrough_channel(), alpha=passthrough_alpha(), kind="bump",
                 bump=Bump(target_unit=2, matrix=(0.5, 0.0, 0.25, 0.5), luminance=True,
                           lscale=2.0, loffset=0.1))
    lines = explain.program_lines(CombinerProgram((bump,)), "d3d")
    assert lines == ["stage 0: perturb tex2.uv by M * tex1.dudv, M = [[0.5, 0.25], [0, 0.5]]",
                     "stage 0: tex2 *= clamp(tex1.l * 2 + 0.1)"]
    assert explain.program_lines(CombinerProgram(()), "d3d") == ["(no stages): rgba = diffuse.rgba"]


def test_explain_draw_and_pictures(tmp_path):
    d = emboss_draw()
    lines = explain.explain_draw(d)
    assert lines[0].startswith("tex0 = texture #1 8x8 A8R8G8B8")
    assert "stage 1: alpha = clamp(tex1.a' + cur.a - 0.5)" in lines
    assert "blend:   out = src * src.a + dst * 0" in lines
    text = explain.format_draws([[d, "DrawPrimitive"], [d, "DrawPrimitive"]])
    assert text.count("stage 0: rgb") == 1 and "also at call 17" in text
    png = tmp_path / "emboss.png"
    explain.write_picture(d, str(png), "emboss")
    from PIL import Image
    with Image.open(png) as im:
        w, h = im.size
        px = np.asarray(im.convert("RGB"))
    assert w > 600 and h > 300
    # boxes and text are drawn: plenty of non-white pixels, and the bump-free layout has
    # two pipes (RGB box left of the alpha box on the first stage row)
    assert (px.min(axis=2) < 128).mean() > 0.01
    svg_path = tmp_path / "emboss.svg"
    explain.write_picture(d, str(svg_path))
    svg = svg_path.read_text()
    assert svg.startswith("<svg") and svg.rstrip().endswith("</svg>")
    assert "RGB: MODULATE" in svg and "alpha: ADD_SIGNED" in svg and "RGB: Passthrough" in svg
    assert "tex1.a&#x27; + cur.a - 0.5" in svg and "out = src * src.a + dst * 0" in svg
    assert svg.count("<rect") >= 7  # background, input, 4 stage boxes, 2 textures, blender


# ---------------------------------------------------------------- end to end (tracevm.api)

import argparse  # noqa: E402
import json  # noqa: E402

from test_golden import D3D_TRACE, GL_TRACE  # noqa: E402


def _args(argv):
    p = argparse.ArgumentParser()
    explain.add_explain_arguments(p)
    return p.parse_args(argv)


def test_explain_command_d3d(tmp_path, capsys):
    t = tmp_path / "d.trace"
    t.write_text(D3D_TRACE)
    assert explain.cmd_explain(_args([str(t)])) == 0
    out = capsys.readouterr().out
    assert out.count("draw at call ") == 2
    assert "  stage 0: rgb   = clamp(tex0.rgb * diffuse.rgb)" in out
    assert "  stage 1: alpha = clamp(tex1.a' + cur.a - 0.5)" in out
    assert "  stage 0: rgb   = diffuse.rgb" in out                 # the second draw
    assert "  blend:   out = src * src.a + dst * src.a'" in out
    assert "  tex0 = texture #" in out
    png = tmp_path / "e.png"
    assert explain.cmd_explain(_args([str(t), "--call", "0", "-o", str(png)])) == 0
    out = capsys.readouterr().out
    assert out.count("draw at call ") == 1 and "tex1.a' + cur.a - 0.5" in out
    from PIL import Image
    with Image.open(png) as im:
        assert im.size[0] > 600
    assert explain.cmd_explain(_args([str(t), "--call", "100000"])) == 1
    assert "no draw at or after call 100000" in capsys.readouterr().err


def test_explain_command_gl_json_svg(tmp_path, capsys):
    t = tmp_path / "g.trace"
    t.write_text(GL_TRACE)
    svg = tmp_path / "e.svg"
    assert explain.cmd_explain(_args([str(t), "--json", "-o", str(svg)])) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [d["api"] for d in doc["draws"]] == ["gl", "gl"]
    first = doc["draws"][0]["lines"]
    assert "unit 0: rgb   = clamp(tex0.rgb * primary.rgb)" in first
    assert "unit 0: alpha = tex0.a" in first
    assert "blend:   out = src * src.a + dst * src.a'" in doc["draws"][1]["lines"]
    text = svg.read_text()
    assert text.startswith("<svg") and "blender / output merger" in text   # the last draw
