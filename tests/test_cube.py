"""Cube maps (GL 1.5 §3.8.6, table 3.19; DX7 cube textures): face selection and face
coordinates against the scalar model over every face, its edges and corners, the sampled
texel end to end with coordinate-encoding faces, GL completeness and errors, and the DX7
host call."""
from __future__ import annotations

import math

import numpy as np
import pytest

import tracevm.api as tv
from tracevm.pipeline.drawcall import TextureUnit
from tracevm.texture.cube import face_coords, select_faces
from tracevm.texture.sample import sample
from tracevm.texture.texture import Texture

import refmodel as ref


def _directions():
    rng = np.random.default_rng(1999)
    d = [rng.normal(size=3) for _ in range(300)]
    # each face's centre, near its four edges and corners, and just across them
    for axis in range(3):
        for sign in (1.0, -1.0):
            for a, b in ((0, 0), (0.999, 0), (-0.999, 0), (0, 0.999), (0, -0.999),
                         (0.999, 0.999), (-0.999, 0.999), (1.001, 0.2), (0.3, -1.001)):
                v = [0.0, 0.0, 0.0]
                v[axis] = sign
                others = [k for k in range(3) if k != axis]
                v[others[0]], v[others[1]] = a, b
                d.append(np.array(v) * 2.5)
    # exact ties: the rule is X, then Y, then Z
    d += [np.array(v, float) for v in ((1, 1, 0), (-1, 1, 1), (0, 1, -1), (1, -1, -1), (0, 0, 1))]
    return np.array(d).T


def test_face_selection_and_coordinates_against_the_reference_model():
    r = _directions()
    face = select_faces(r.astype(np.float32))
    fc, _ = face_coords(r.astype(np.float32), face)
    for k in range(r.shape[1]):
        f, s, t = ref.cube_lookup(*(float(x) for x in r[:, k].astype(np.float32)))
        assert face[k] == f, (r[:, k], face[k], f)
        assert fc[0, k] == pytest.approx(s, abs=2e-6) and fc[1, k] == pytest.approx(t, abs=2e-6)


def test_face_coordinate_derivatives_match_finite_differences():
    rng = np.random.default_rng(5)
    r = rng.normal(size=(3, 50))
    dr = rng.normal(size=(6, 50)) * 1e-3
    face = select_faces(r)
    fc, d = face_coords(r, face, dr)
    for ax in range(2):
        r2 = r + dr[3 * ax:3 * ax + 3]
        same = select_faces(r2) == face
        fc2, _ = face_coords(r2, face)
        for c in range(2):
            np.testing.assert_allclose(d[c + 3 * ax][same], (fc2[c] - fc[c])[same], rtol=0.02, atol=1e-6)


def _encoded_cube(size=8):
    faces = []
    for f in range(6):
        lv = np.zeros((4, 1, size, size), np.float32)
        j, i = np.mgrid[0:size, 0:size]
        lv[0, 0] = i / 255.0
        lv[1, 0] = j / 255.0
        lv[2, 0] = f / 255.0
        lv[3, 0] = 1.0
        faces.append(Texture(levels=[lv], base_format="rgba"))
    return Texture(levels=faces[0].levels, base_format="rgba", target="cube", faces=faces)


@pytest.mark.parametrize("api", ["gl", "d3d"])
def test_nearest_cube_lookups_read_the_table_texel(api):
    size = 8
    tex = _encoded_cube(size)
    unit = TextureUnit(texture=tex, target="cube", address=("clamp_to_edge",) * 3)
    r = _directions().astype(np.float32)
    got = sample(unit, r, None, api=api)
    for k in range(r.shape[1]):
        f, s, t = ref.cube_lookup(*(float(x) for x in r[:, k]))
        i = min(max(int(math.floor(s * size)), 0), size - 1)
        j = min(max(int(math.floor(t * size)), 0), size - 1)
        assert (round(got[0, k] * 255), round(got[1, k] * 255), round(got[2, k] * 255)) == (i, j, f), k


def test_linear_filtering_stays_on_the_face():
    # at a face's edge the bilinear footprint clamps to that face's edge texels
    tex = _encoded_cube(8)
    unit = TextureUnit(texture=tex, target="cube", min_filter="linear", mag_filter="linear",
                       address=("clamp_to_edge",) * 3)
    got = sample(unit, np.array([[1.0], [0.0], [-0.9999]], np.float32), None, api="gl")
    # +X face (sc = -rz = 0.9999 -> s at the right edge): i = 7 exactly, t = 0.5 -> j 3.5
    assert round(got[2, 0] * 255) == 0 and got[0, 0] * 255 == pytest.approx(7.0, abs=1e-3)
    assert got[1, 0] * 255 == pytest.approx(3.5, abs=1e-3)


class _Obs:
    def __init__(self):
        self.draws = []

    def on_draw(self, call_no, call, device):
        self.draws.append(call)


def _gl_cube(faces_src, extra=""):
    return f"""
tvRenderTarget(8, 8);
GLuint c; glGenTextures(1, &c); glBindTexture(GL_TEXTURE_CUBE_MAP, c);
{faces_src}
glTexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
glTexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
glEnable(GL_TEXTURE_CUBE_MAP);
glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_REPLACE);
{extra}
glBegin(GL_QUADS); glTexCoord3f(-0.2, 0.3, -1.0);
glVertex2f(-1, -1); glVertex2f(1, -1); glVertex2f(1, 1); glVertex2f(-1, 1); glEnd();
"""


FACES = ("POSITIVE_X", "NEGATIVE_X", "POSITIVE_Y", "NEGATIVE_Y", "POSITIVE_Z", "NEGATIVE_Z")


def _face(name, rgba, size=2):
    px = ", ".join(str(v) for v in rgba * (size * size))
    return (f"{{ GLubyte p[] = {{{px}}}; glTexImage2D(GL_TEXTURE_CUBE_MAP_{name}, 0, GL_RGBA8, "
            f"{size}, {size}, 0, GL_RGBA, GL_UNSIGNED_BYTE, p); }}")


def test_gl_cube_map_end_to_end_and_completeness():
    cols = [(255, 0, 0, 255), (0, 255, 255, 255), (0, 255, 0, 255), (255, 0, 255, 255),
            (0, 0, 255, 255), (255, 255, 0, 255)]
    src = _gl_cube("\n".join(_face(n, c) for n, c in zip(FACES, cols)))
    res = tv.run(tv.loads(src, "<cube>"))
    assert not res.warnings
    # (-0.2, 0.3, -1): major axis -Z, face 5: yellow
    assert tuple(res.image[4, 4]) == (255, 255, 0, 255)
    # five faces only: not cube complete, the unit is disabled (the primary colour, white)
    src5 = _gl_cube("\n".join(_face(n, c) for n, c in list(zip(FACES, cols))[:5]))
    res = tv.run(tv.loads(src5, "<cube5>"))
    assert tuple(res.image[4, 4]) == (255, 255, 255, 255)
    # a face of another size: not cube complete either
    src_sz = _gl_cube("\n".join(_face(n, c, 4 if n == "NEGATIVE_Y" else 2) for n, c in zip(FACES, cols)))
    assert tuple(tv.run(tv.loads(src_sz, "<cubesz>")).image[4, 4]) == (255, 255, 255, 255)


def test_gl_cube_face_must_be_square():
    src = ("GLuint c; glGenTextures(1, &c); glBindTexture(GL_TEXTURE_CUBE_MAP, c);\n"
           "GLubyte p[] = {0, 0, 0, 0, 0, 0, 0, 0};\n"
           "glTexImage2D(GL_TEXTURE_CUBE_MAP_POSITIVE_X, 0, GL_RGBA8, 2, 1, 0, GL_RGBA, GL_UNSIGNED_BYTE, p);\n")
    res = tv.run(tv.loads(src, "<sq>"))
    assert len(res.warnings) == 1 and "GL_INVALID_VALUE" in res.warnings[0].message
    assert "square" in res.warnings[0].message


def test_d3d_cube_texture_host_call_and_errors():
    ok = """
tvRenderTarget(8, 8);
LPDIRECT3DTEXTURE2 cube = tvCubeTextureFromImages(
    tvCheckerImage(4, 4, 1, 0xFFFF0000, 0xFFFF0000), tvCheckerImage(4, 4, 1, 0xFF00FFFF, 0xFF00FFFF),
    tvCheckerImage(4, 4, 1, 0xFF00FF00, 0xFF00FF00), tvCheckerImage(4, 4, 1, 0xFFFF00FF, 0xFFFF00FF),
    tvCheckerImage(4, 4, 1, 0xFF0000FF, 0xFF0000FF), tvCheckerImage(4, 4, 1, 0xFFFFFF00, 0xFFFFFF00),
    "A8R8G8B8");
pd3dDevice->SetTexture(0, cube);
pd3dDevice->SetRenderState(D3DRENDERSTATE_ZENABLE, FALSE);
D3DTLVERTEX q[] = { {0, 0, 0.5, 1, 0xFFFFFFFF, 0, 0.3, 0.9, 0.2}, {8, 0, 0.5, 1, 0xFFFFFFFF, 0, 0.3, 0.9, 0.2},
                    {0, 8, 0.5, 1, 0xFFFFFFFF, 0, 0.3, 0.9, 0.2}, {8, 8, 0.5, 1, 0xFFFFFFFF, 0, 0.3, 0.9, 0.2} };
pd3dDevice->DrawPrimitive(D3DPT_TRIANGLESTRIP, D3DFVF_XYZRHW | D3DFVF_DIFFUSE | D3DFVF_SPECULAR |
                          D3DFVF_TEX1 | (D3DFVF_TEXTUREFORMAT3 << 16), q, 4, 0);
"""
    obs = _Obs()
    res = tv.run(tv.loads(ok, "<d3dcube>"), observer=obs)
    assert obs.draws[0].units[0].target == "cube"
    # (0.3, 0.9, 0.2): +Y, green, modulated by white
    assert tuple(res.image[4, 4]) == (0, 255, 0, 255), res.warnings
    bad = ok.replace("tvCheckerImage(4, 4, 1, 0xFF0000FF, 0xFF0000FF)", "tvCheckerImage(8, 8, 1, 0xFF0000FF, 0xFF0000FF)")
    with pytest.raises(tv.TraceError, match="square and of one size"):
        tv.run(tv.loads(bad, "<badcube>"))
