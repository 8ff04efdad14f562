"""Projective texturing (GL 1.5 §3.8.8: s/q, t/q per fragment; D3DTTFF_PROJECTED) and 1D
textures (GL_TEXTURE_1D), hand-computed."""
from __future__ import annotations

import pytest

import tracevm.api as tv

GL_HEAD = """
tvRenderTarget(8, 8);
glMatrixMode(GL_PROJECTION); glLoadIdentity(); glOrtho(0, 8, 0, 8, -1, 1);
glMatrixMode(GL_MODELVIEW); glLoadIdentity();
"""


def _texels_2d():
    # 4x4 texture, texel (i, j) = (64 i, 64 j, 0)
    return ", ".join(f"{64 * i}, {64 * j}, 0, 255" for j in range(4) for i in range(4))


def _nearest_texture() -> str:
    """The 4x4 texture of _texels_2d bound to unit 0, NEAREST filtered (trace text)."""
    return f"""GLubyte p[] = {{{_texels_2d()}}};
GLuint t; glGenTextures(1, &t); glBindTexture(GL_TEXTURE_2D, t);
glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, 4, 4, 0, GL_RGBA, GL_UNSIGNED_BYTE, p);
glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
"""


def test_glTexCoord4f_divides_per_fragment():
    # every vertex has (s, t, r, q) = (1.5, 0.75, 0, 2): s/q = 0.75 -> texel 3, t/q = 0.375
    # -> texel 1, whatever q's scale (without the division s = 1.5 would wrap to texel 2)
    src = GL_HEAD + f"""
{_nearest_texture()}glEnable(GL_TEXTURE_2D); glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_REPLACE);
glBegin(GL_QUADS); glTexCoord4f(1.5, 0.75, 0.0, 2.0);
glVertex2f(0, 0); glVertex2f(8, 0); glVertex2f(8, 8); glVertex2f(0, 8); glEnd();
"""
    img = tv.run(tv.loads(src, "<q>")).image
    assert tuple(img[4, 4][:3]) == (192, 64, 0)


def test_q_interpolates_before_the_division():
    # q varies 1 -> 3 across the quad with s = q: s/q is 1 everywhere after the division
    # of the interpolated values (a divide per vertex first would also give 1; with s = 0.5
    # q at the left and 0.5 at the right, s/q goes from 0.5 to 1/6 hyperbolically)
    src = GL_HEAD + f"""
{_nearest_texture()}glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
glEnable(GL_TEXTURE_2D); glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_REPLACE);
glBegin(GL_QUADS);
glTexCoord4f(0.5, 0.1, 0.0, 1.0); glVertex2f(0, 0);
glTexCoord4f(0.5, 0.3, 0.0, 3.0); glVertex2f(8, 0);
glTexCoord4f(0.5, 0.3, 0.0, 3.0); glVertex2f(8, 8);
glTexCoord4f(0.5, 0.1, 0.0, 1.0); glVertex2f(0, 8);
glEnd();
"""
    img = tv.run(tv.loads(src, "<q2>")).image
    for x in range(8):
        # pixel centre x + 0.5: a = (x + 0.5) / 8; s/q = 0.5 / (1 + 2a); t/q = 0.1 always
        a = (x + 0.5) / 8
        i = min(int(0.5 / (1 + 2 * a) * 4), 3)
        assert img[4, x, 0] == 64 * i and img[4, x, 1] == 0, (x, img[4, x])


def test_1d_texture_nearest_linear_and_mipmaps():
    ramp = ", ".join(str(v) for v in (0, 100, 200, 250))
    src = GL_HEAD + f"""
GLubyte r[] = {{{ramp}}};
GLuint t; glGenTextures(1, &t); glBindTexture(GL_TEXTURE_1D, t);
glTexImage1D(GL_TEXTURE_1D, 0, GL_LUMINANCE8, 4, 0, GL_LUMINANCE, GL_UNSIGNED_BYTE, r);
glTexParameteri(GL_TEXTURE_1D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
glTexParameteri(GL_TEXTURE_1D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
glEnable(GL_TEXTURE_1D); glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_REPLACE);
glBegin(GL_QUADS);
glTexCoord1f(0.0); glVertex2f(0, 0); glTexCoord1f(1.0); glVertex2f(8, 0);
glTexCoord1f(1.0); glVertex2f(8, 8); glTexCoord1f(0.0); glVertex2f(0, 8);
glEnd();
"""
    res = tv.run(tv.loads(src, "<1d>"))
    assert not res.warnings
    # 8 pixels over 4 texels: two a texel, t plays no part
    assert [int(v) for v in res.image[3, :, 0]] == [0, 0, 100, 100, 200, 200, 250, 250]
    assert (res.image[:, :, 0] == res.image[3:4, :, 0]).all()
    lin = src.replace("GL_TEXTURE_MAG_FILTER, GL_NEAREST", "GL_TEXTURE_MAG_FILTER, GL_LINEAR")
    img = tv.run(tv.loads(lin, "<1dl>")).image
    # pixel 1: s = 1.5/8 = 0.1875 -> u = 0.75 - 0.5 = 0.25 between texels 0 and 1: 25
    assert int(img[3, 1, 0]) == 25
    # a 1D mip chain: 4 texels squeezed into 1 pixel (s 0..1 across one pixel column) read
    # level 2, the average 137.5 -> 138 of the box-filtered levels
    mip = src.replace("glTexParameteri(GL_TEXTURE_1D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);",
                      "glTexParameteri(GL_TEXTURE_1D, GL_TEXTURE_MIN_FILTER, GL_NEAREST_MIPMAP_NEAREST);\n"
                      "glTexParameteri(GL_TEXTURE_1D, GL_GENERATE_MIPMAP, GL_TRUE);").replace(
        "glVertex2f(8, 0);", "glVertex2f(1, 0);").replace("glVertex2f(8, 8);", "glVertex2f(1, 8);")
    res = tv.run(tv.loads(mip, "<1dm>"))
    assert abs(int(res.image[3, 0, 0]) - 138) <= 1, res.image[3, 0]


def test_d3d_projected_count3():
    # COUNT3 | PROJECTED: (u, v, w) through the matrix, then u/w, v/w: with the identity
    # matrix the input (u, v, 1, 0) gives q = 1; a matrix putting 2 in w halves u and v
    src = """
tvRenderTarget(8, 8);
DWORD tx[] = {0xFF000000, 0xFF400000, 0xFF800000, 0xFFC00000};
LPDIRECT3DTEXTURE2 t = tvCreateTexture(4, 1, "A8R8G8B8", tx);
pd3dDevice->SetTexture(0, t);
pd3dDevice->SetRenderState(D3DRENDERSTATE_ZENABLE, FALSE);
D3DMATRIX m = {1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 2, 0,  0, 0, 0, 1};
pd3dDevice->SetTransform(D3DTRANSFORMSTATE_TEXTURE0, &m);
pd3dDevice->SetTextureStageState(0, D3DTSS_TEXTURETRANSFORMFLAGS, D3DTTFF_COUNT3 | D3DTTFF_PROJECTED);
D3DTLVERTEX q[] = { {0, 0, 0.5, 1, 0xFFFFFFFF, 0, 1.5, 0.5}, {8, 0, 0.5, 1, 0xFFFFFFFF, 0, 1.5, 0.5},
                    {0, 8, 0.5, 1, 0xFFFFFFFF, 0, 1.5, 0.5}, {8, 8, 0.5, 1, 0xFFFFFFFF, 0, 1.5, 0.5} };
pd3dDevice->DrawPrimitive(D3DPT_TRIANGLESTRIP, D3DFVF_XYZRHW | D3DFVF_DIFFUSE | D3DFVF_SPECULAR | D3DFVF_TEX1, q, 4, 0);
"""
    img = tv.run(tv.loads(src, "<proj>")).image
    # u = 1.5 / 2 = 0.75: texel 3 (0xC0) with point filtering
    assert int(img[4, 4, 0]) == 0xC0
