"""The host calls (tv*): images, textures, meshes and the per-vertex technique math."""
from __future__ import annotations

import numpy as np
import pytest
from PIL import Image as PILImage

import tracevm.api as tv
from tracevm.errors import TraceError


def run(text: str, **kw):
    return tv.run(tv.loads(text, "t.trace"), **kw)


def test_explicit_d3d_mip_levels_are_used():
    text = """
tvRenderTarget(8, 8);
int big[64];
for (int i = 0; i < 64; i++) big[i] = 0xFFFF0000;
LPDIRECT3DTEXTURE2 t = tvCreateTexture(8, 8, "A8R8G8B8", big);
int green[16];
for (int i = 0; i < 16; i++) green[i] = 0xFF00FF00;
tvSetTextureLevel(t, 1, green);
tvSetTextureLevel(t, 2, { 0xFF0000FF, 0xFF0000FF, 0xFF0000FF, 0xFF0000FF });
tvSetTextureLevel(t, 3, { 0xFFFFFFFF });
pd3dDevice->SetTexture(0, t);
pd3dDevice->SetTextureStageState(0, D3DTSS_MIPFILTER, D3DTFP_POINT);
D3DTLVERTEX q[] = { {0,0,0.5,1,0xFFFFFFFF,0,0}, {W,0,0.5,1,0xFFFFFFFF,1,0},
                    {0,W,0.5,1,0xFFFFFFFF,0,1}, {W,W,0.5,1,0xFFFFFFFF,1,1} };
pd3dDevice->DrawPrimitive(D3DPT_TRIANGLESTRIP, D3DFVF_XYZRHW | D3DFVF_DIFFUSE | D3DFVF_TEX1, q, 4, 0);
"""
    # 8 texels over W pixels: W=8 magnifies (level 0), 4 -> level 1, 2 -> level 2, 1 -> level 3
    for w, want in ((8, (255, 0, 0)), (4, (0, 255, 0)), (2, (0, 0, 255)), (1, (255, 255, 255))):
        img = run(f"#define W {w}\n" + text).image
        assert tuple(img[0, 0, :3]) == want, (w, img[0, 0])


@pytest.mark.parametrize("call, fragment", [
    ('tvSetTextureLevel(t, 1, { 1, 2, 3 });', "mip level 1 of a 4x4 texture is 2x2: it needs 4 texels"),
    ('tvSetTextureLevel(t, 2, { 1 });', "level 2 must be 1..1"),
    ('tvCreateTexture(2, 2, "A8R8G8B8", { 1, 2, 3 });', "3 texels given for a 2x2 texture"),
    ('tvCreateTexture(2, 2, "A8R8G8B9", { 1, 2, 3, 4 });', "did you mean 'A8R8G8B8'"),
    ('tvLoadTexture("no/such/file.png");', "image file not found"),
])
def test_host_call_errors_name_the_line(call, fragment):
    text = 'LPDIRECT3DTEXTURE2 t = tvCreateTexture(4, 4, "A8R8G8B8");\n' + call + "\n"
    with pytest.raises(TraceError) as e:
        run(text)
    d = e.value.diagnostics[0]
    assert fragment in d.message and d.span.line == 2


def test_png_texture_orientation_both_apis(tmp_path):
    # a 2x2 PNG: top row red, bottom row blue; it must look the same way up in both APIs
    png = np.zeros((2, 2, 4), np.uint8)
    png[0] = (255, 0, 0, 255)
    png[1] = (0, 0, 255, 255)
    PILImage.fromarray(png, "RGBA").save(tmp_path / "rb.png")
    d3d = f"""
tvRenderTarget(4, 4);
pd3dDevice->SetTexture(0, tvLoadTexture("rb.png"));
D3DTLVERTEX q[] = {{ {{-0.5,-0.5,0.5,1,0xFFFFFFFF,0,0}}, {{3.5,-0.5,0.5,1,0xFFFFFFFF,1,0}},
                    {{-0.5,3.5,0.5,1,0xFFFFFFFF,0,1}}, {{3.5,3.5,0.5,1,0xFFFFFFFF,1,1}} }};
pd3dDevice->DrawPrimitive(D3DPT_TRIANGLESTRIP, D3DFVF_XYZRHW | D3DFVF_DIFFUSE | D3DFVF_TEX1, q, 4, 0);
"""
    gl = """
tvRenderTarget(4, 4);
glBindTexture(GL_TEXTURE_2D, 1);
glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA, 2, 2, 0, GL_RGBA, GL_UNSIGNED_BYTE, tvImage("rb.png"));
glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
glEnable(GL_TEXTURE_2D);
glBegin(GL_QUADS);
glTexCoord2f(0, 0); glVertex2f(-1, -1);  glTexCoord2f(1, 0); glVertex2f(1, -1);
glTexCoord2f(1, 1); glVertex2f(1, 1);    glTexCoord2f(0, 1); glVertex2f(-1, 1);
glEnd();
"""
    for text in (d3d, gl):
        (tmp_path / "t.trace").write_text(text)
        img = tv.run(tmp_path / "t.trace").image
        assert tuple(img[0, 0, :3]) == (255, 0, 0) and tuple(img[3, 3, :3]) == (0, 0, 255)


def _host():
    from tracevm.device.host import Host
    from tracevm.interp.interpreter import Limits
    h = Host(None, Limits())
    h.node = tv.loads("int x = 0;", "h.trace").program.items[0]
    return h


def test_sphere_mesh_and_tangent_frames():
    h = _host()
    m = h.tvSphere(8, 16, 2.0)
    assert np.allclose(np.linalg.norm(m.positions, axis=1), 2.0)
    assert np.allclose(m.normals, m.positions / 2.0)
    assert m.uv.min() >= 0 and m.uv.max() <= 1 and m.faces.max() < m.count
    N, S, T = h._frames(m)
    assert np.allclose(np.sum(N * T, 1), 0, atol=1e-9) and np.allclose(np.sum(N * S, 1), 0, atol=1e-9)
    # on the equator facing +z, s grows towards -x (phi increases), t grows downwards (-y)
    i = 4 * 17 + 4
    assert T[i][1] < -0.99 and S[i][0] < -0.99


def test_emboss_shift_towards_the_light_and_none_when_facing_away():
    h = _host()
    m = h.tvSphere(8, 16)
    h.tvMeshEmbossShift(m, 0.0, 1.0, 0.0, 0.0, 0.01)   # light straight up
    shift = m.extra_uv[1] - m.uv
    N, S, T = h._frames(m)
    up_facing = N[:, 1] > 0.1
    down_facing = N[:, 1] < -0.1
    assert np.allclose(shift[down_facing], 0)
    # facing the light: the shift points up the surface, against increasing t
    assert (shift[up_facing & (np.abs(N[:, 1]) < 0.9)][:, 1] < 0).all()


def test_light_in_diffuse_and_encoded_vectors():
    h = _host()
    g = h.tvGrid(2, 2, 2.0)
    h.tvMeshLightToDiffuse(g, 0.0, 0.0, 1.0, 0.0)      # along the grid's normal
    assert np.allclose(g.colors, [0.5, 0.5, 1.0, 1.0])
    assert h.tvEncodeVector(0.0, 0.0, 5.0) == 0xFF8080FF
    assert h.tvEncodeVector(1.0, 0.0, 0.0) == 0xFFFF8080


def test_normal_and_dudv_maps_of_a_flat_height_map_are_neutral():
    h = _host()
    flat = h.tvCheckerImage(8, 8, 1, 0xFF808080, 0xFF808080)
    n = h.tvNormalMapImage(flat, 4.0).rgba
    assert np.allclose(n[..., :3], [0.5, 0.5, 1.0])
    d = h.tvDuDvImage(flat, 4.0).rgba
    assert np.allclose(d[..., :2], 0.0)
    bricks = h.tvBrickHeightImage(64, 32, 4, 2).rgba[..., 0]
    assert bricks.max() == 1.0 and bricks.min() == 0.0


def test_every_host_call_is_documented():
    from pathlib import Path
    from tracevm.spec.host import HOST_FUNCTIONS
    doc = (Path(__file__).resolve().parents[1] / "docs" / "LANGUAGE.md").read_text()
    missing = [n for n, f in HOST_FUNCTIONS.items() if f"`{n}(" not in doc or not f.doc]
    assert not missing
