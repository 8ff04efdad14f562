"""Wine's ``test_signed_formats`` (dlls/ddraw/tests/ddraw7.c; its d3d9 twin is
dlls/d3d9/tests/visual.c), transcribed as D3D traces. Wine runs it on Windows drivers, so
its expectations record what hardware draws when a signed (DUDV) texel is read by an
ordinary colour argument: stage 0 is BLENDFACTORALPHA(TEXTURE, TFACTOR 0x80ffffff), i.e.
``tex * 0.5 + 0.5`` per channel, over a 4x4 texture.

The texel values and expected colours below are the test's data (facts, restated); the
channel layout they establish: R = du, G = dv, B = L (a format without L -- V8U8 --
supplies 1, the test ORs 0xff into blue), negatives survive until the op clamps (du = -1
gives 0x01, not the 0x80 a clamped 0 would).
"""
from __future__ import annotations

CONTENT = {
    "V8U8": ((0x0000, 0x7f7f, 0x8880, 0x0000), (0x0080, 0x8000, 0x7f00, 0x007f),
             (0x193b, 0xe8c8, 0x0808, 0xf8f8), (0x4444, 0xc0c0, 0xa066, 0x22e0)),
    "X8L8V8U8": ((0x00000000, 0x00ff7f7f, 0x00008880, 0x00ff0000),
                 (0x00000080, 0x00008000, 0x00007f00, 0x0000007f),
                 (0x0041193b, 0x0051e8c8, 0x00040808, 0x00fff8f8),
                 (0x00824444, 0x0000c0c0, 0x00c2a066, 0x009222e0)),
    "L6V5U5": ((0x0000, 0xfdef, 0x0230, 0xfc00), (0x0010, 0x0200, 0x01e0, 0x000f),
               (0x4067, 0x53b9, 0x0421, 0xffff), (0x8108, 0x0318, 0xc28c, 0x909c)),
}
EXPECTED = ((0x808080, 0xfefeff, 0x010780, 0x8080ff), (0x018080, 0x800180, 0x80fe80, 0xfe8080),
            (0xba98a0, 0x4767a8, 0x888881, 0x7878ff), (0xc3c3c0, 0x3f3f80, 0xe51fe1, 0x5fa2c8))
# the test's allowed difference per channel (its "slop")
SLOP = {"V8U8": 1, "X8L8V8U8": 1, "L6V5U5": 4}
CELL = 4


def expected(fmt: str, x: int, y: int) -> tuple:
    c = EXPECTED[y][x] | (0xFF if fmt == "V8U8" else 0)
    return (c >> 16) & 255, (c >> 8) & 255, c & 255


def trace_text(fmt: str) -> str:
    texels = ", ".join(f"0x{v:X}" for row in CONTENT[fmt] for v in row)
    s = 4 * CELL
    return f"""// Wine test_signed_formats, {fmt}: BLENDFACTORALPHA(TEXTURE, TFACTOR 0x80ffffff)
tvRenderTarget({s}, {s});
LPDIRECT3DTEXTURE2 t = tvCreateTexture(4, 4, "{fmt}", {{{texels}}});
D3DTLVERTEX q[] = {{
    {{ -0.5, -0.5, 0.5, 1, 0xFFFFFFFF, 0, 0, 0 }},
    {{ {s - 0.5}, -0.5, 0.5, 1, 0xFFFFFFFF, 0, 1, 0 }},
    {{ -0.5, {s - 0.5}, 0.5, 1, 0xFFFFFFFF, 0, 0, 1 }},
    {{ {s - 0.5}, {s - 0.5}, 0.5, 1, 0xFFFFFFFF, 0, 1, 1 }},
}};
pd3dDevice->SetRenderState(D3DRENDERSTATE_ZENABLE, D3DZB_FALSE);
pd3dDevice->SetRenderState(D3DRENDERSTATE_TEXTUREFACTOR, 0x80ffffff);
pd3dDevice->SetTexture(0, t);
pd3dDevice->SetTextureStageState(0, D3DTSS_COLOROP, D3DTOP_BLENDFACTORALPHA);
pd3dDevice->SetTextureStageState(0, D3DTSS_COLORARG1, D3DTA_TEXTURE);
pd3dDevice->SetTextureStageState(0, D3DTSS_COLORARG2, D3DTA_TFACTOR);
pd3dDevice->Clear(0, NULL, D3DCLEAR_TARGET, 0x00000000, 1.0, 0);
pd3dDevice->DrawPrimitive(D3DPT_TRIANGLESTRIP, D3DFVF_XYZRHW | D3DFVF_DIFFUSE | D3DFVF_SPECULAR | D3DFVF_TEX1, q, 4, 0);
pd3dDevice->Present(NULL, NULL, NULL, NULL);
"""


def texel_color(img, x: int, y: int) -> tuple:
    return tuple(int(v) for v in img[CELL * y + CELL // 2, CELL * x + CELL // 2, :3])
