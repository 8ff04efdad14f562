"""Texture-coordinate generation (GL 1.5 §2.11.4; DX7 D3DTSS_TCI_*): the vectorised stage
against the scalar reference model for every mode and coordinate, hand-computed values,
the GL state machine (eye planes through the inverse modelview, per-unit enables, errors)
and D3D TCI with TEXTURETRANSFORMFLAGS, end to end through the probe."""
from __future__ import annotations

import math

import numpy as np
import pytest

import tracevm.api as tv
from tracevm.pipeline.drawcall import TexGen, Vertices, VertexState
from tracevm.pipeline.texgen import generate

import refmodel as ref

MODES_FOR = {0: ("object_linear", "eye_linear", "sphere_map", "reflection_map", "normal_map"),
             1: ("object_linear", "eye_linear", "sphere_map", "reflection_map", "normal_map"),
             2: ("object_linear", "eye_linear", "reflection_map", "normal_map"),
             3: ("object_linear", "eye_linear")}
D3D_MODES = ("camera_normal", "camera_position", "camera_reflection")


def _scene(seed):
    rng = np.random.default_rng(seed)
    n = 12
    pos = np.concatenate([rng.uniform(-2, 2, (n, 3)), np.ones((n, 1))], axis=1)
    nrm = rng.normal(size=(n, 3))
    a = rng.uniform(0, 2 * math.pi)
    mv = np.eye(4)
    mv[:3, :3] = [[math.cos(a), 0, math.sin(a)], [0, 1.3, 0], [-math.sin(a), 0, math.cos(a)]]
    mv[:3, 3] = (0.3, -0.2, -6.0)
    V = Vertices(position=pos, color=np.ones((n, 4), np.float32), specular=np.zeros((n, 4), np.float32),
                 texcoords=[np.zeros((n, 4), np.float32)] * 8, normal=nrm, has_normal=True)
    vs = VertexState(modelview=mv, projection=np.eye(4), viewport=(0, 0, 8, 8, 0, 1), api="gl")
    return V, vs, rng


@pytest.mark.parametrize("coord", [0, 1, 2, 3])
@pytest.mark.parametrize("normalize", [False, True])
def test_every_gl_mode_per_coordinate_against_the_reference_model(coord, normalize):
    V, vs, rng = _scene(coord + 10 * normalize)
    for mode in MODES_FOR[coord]:
        plane = tuple(rng.uniform(-1, 1, 4))
        modes = [None] * 4
        modes[coord] = mode
        planes = [(0.0,) * 4] * 4
        planes[coord] = plane
        tg = TexGen(modes=tuple(modes), planes=tuple(planes), normalize=normalize)
        tc = np.tile([0.25, 0.5, 0.75, 1.0], (V.count, 1))
        out = generate(V, vs, tg, tc)
        mvl = vs.modelview.tolist()
        for k in range(V.count):
            want = ref.texgen_vertex(mode, coord, V.position[k].tolist(), V.normal[k].tolist(),
                                     mvl, plane, normalize)
            assert out[k, coord] == pytest.approx(want, abs=1e-9), (mode, coord, k)
        # the other coordinates pass unchanged
        keep = [c for c in range(4) if c != coord]
        assert np.array_equal(out[:, keep], tc[:, keep])


@pytest.mark.parametrize("local", [True, False])
def test_d3d_modes_against_the_reference_model(local):
    V, vs, _ = _scene(3)
    for mode in D3D_MODES:
        out = generate(V, vs, TexGen(modes=(mode,) * 4, normalize=True, local_viewer=local),
                       np.zeros((V.count, 4)))
        for k in range(V.count):
            for c in range(4):
                want = ref.texgen_vertex(mode, c, V.position[k].tolist(), V.normal[k].tolist(),
                                         vs.modelview.tolist(), None, True, local)
                assert out[k, c] == pytest.approx(want, abs=1e-9), (mode, c, k)


def test_sphere_map_hand_computed():
    # eye at the origin looking down -z; a vertex straight ahead at (0, 0, -5) with the
    # normal towards the viewer reflects straight back: r = (0, 0, 1), m = 4, (s, t) = (.5, .5)
    V = Vertices(position=np.array([[0.0, 0.0, -5.0, 1.0], [3.0, 0.0, -4.0, 1.0]]),
                 color=np.ones((2, 4), np.float32), specular=np.zeros((2, 4), np.float32),
                 texcoords=[np.zeros((2, 4), np.float32)] * 8,
                 normal=np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]), has_normal=True)
    vs = VertexState(modelview=np.eye(4), projection=np.eye(4), viewport=(0, 0, 8, 8, 0, 1), api="gl")
    out = generate(V, vs, TexGen(modes=("sphere_map", "sphere_map", None, None)), np.zeros((2, 4)))
    assert out[0, :2].tolist() == [0.5, 0.5]
    # u = (0.6, 0, -0.8), n.u = -0.8, r = (0.6, 0, 0.8), m = 2 sqrt(0.36 + 3.24) = 3.7947
    m = 2 * math.sqrt(0.36 + 1.8 ** 2)
    assert out[1, 0] == pytest.approx(0.6 / m + 0.5) and out[1, 1] == pytest.approx(0.5)


class _Obs:
    device = None
    draws = []

    def on_call(self, call_no, name, args, span, device):
        self.device = device

    def on_draw(self, call_no, call, device):
        self.draws.append(call)


def run(src):
    obs = _Obs()
    obs.draws = []
    res = tv.run(tv.loads(src, "<texgen>"), observer=obs)
    return obs, res


def test_gl_eye_plane_is_taken_by_the_modelview_of_its_call_and_enables_are_per_unit():
    src = """
glMatrixMode(GL_MODELVIEW); glLoadIdentity(); glTranslatef(2.0, 0.0, 0.0);
float p[] = {1.0, 0.0, 0.0, 0.0};
glActiveTexture(GL_TEXTURE1);
glTexGenfv(GL_S, GL_EYE_PLANE, p);
glEnable(GL_TEXTURE_GEN_S);
glLoadIdentity();
glBegin(GL_TRIANGLES); glVertex3f(5, 0, 0); glVertex3f(0, 1, 0); glVertex3f(0, 0, 1); glEnd();
int on0, on1;
glActiveTexture(GL_TEXTURE0); on0 = glIsEnabled(GL_TEXTURE_GEN_S);
glActiveTexture(GL_TEXTURE1); on1 = glIsEnabled(GL_TEXTURE_GEN_S);
"""
    obs, res = run(src)
    assert not res.warnings
    call = obs.draws[0]
    tg = call.vertex_state.texgen
    assert tg[0] is None and tg[1].modes == ("eye_linear", None, None, None)
    # p M^-1 with M = translate(2, 0, 0): (1, 0, 0, -2); at eye x = 5: s = 3
    assert tg[1].planes[0] == pytest.approx((1.0, 0.0, 0.0, -2.0))
    out = generate(call.vertices, call.vertex_state, tg[1], np.zeros((3, 4)))
    assert out[0, 0] == pytest.approx(3.0)


def test_gl_texgen_errors():
    src = """
glTexGeni(GL_R, GL_TEXTURE_GEN_MODE, GL_SPHERE_MAP);
glTexGeni(GL_Q, GL_TEXTURE_GEN_MODE, GL_NORMAL_MAP);
glTexGeni(GL_TEXTURE0, GL_TEXTURE_GEN_MODE, GL_EYE_LINEAR);
glTexGeni(GL_S, GL_TEXTURE_GEN_MODE, GL_REFLECTION_MAP_ARB);
"""
    obs, res = run(src)
    assert [("GL_INVALID_ENUM" in w.message) for w in res.warnings] == [True, True, True]
    assert obs.device.units[0].texgen[0]["mode"] == 0x8512


def test_d3d_camera_space_position_with_a_count2_transform_end_to_end():
    # TCI_CAMERASPACEPOSITION of a quad at camera z = 4 through an identity view; the
    # texture matrix scales (x, y) by 1/8 and offsets by 0.5 (row 3 of D3D's matrix, the
    # generated (x, y, z, 1)'s w): u = x/8 + 0.5, so the probe sees camera x / 8 + 0.5
    src = """
tvRenderTarget(16, 16);
D3DMATRIX P; D3DXMatrixPerspectiveFovLH(&P, 0.5 * D3DX_PI, 1.0, 1.0, 100.0);
pd3dDevice->SetTransform(D3DTRANSFORMSTATE_PROJECTION, &P);
D3DMATRIX T = {0.125, 0, 0, 0,  0, 0.125, 0, 0,  0, 0, 1, 0,  0.5, 0.5, 0, 1};
pd3dDevice->SetTransform(D3DTRANSFORMSTATE_TEXTURE0, &T);
pd3dDevice->SetRenderState(D3DRENDERSTATE_LIGHTING, FALSE);
pd3dDevice->SetRenderState(D3DRENDERSTATE_ZENABLE, FALSE);
DWORD texels[] = {0xFF000000, 0xFFFFFFFF, 0xFF000000, 0xFFFFFFFF};
LPDIRECT3DTEXTURE2 t = tvCreateTexture(2, 2, "A8R8G8B8", texels);
pd3dDevice->SetTexture(0, t);
pd3dDevice->SetTextureStageState(0, D3DTSS_TEXCOORDINDEX, D3DTSS_TCI_CAMERASPACEPOSITION);
pd3dDevice->SetTextureStageState(0, D3DTSS_TEXTURETRANSFORMFLAGS, D3DTTFF_COUNT2);
D3DVERTEX v[] = { {-4, 4, 4, 0, 0, -1, 0, 0}, {4, 4, 4, 0, 0, -1, 0, 0},
                  {-4, -4, 4, 0, 0, -1, 0, 0}, {4, -4, 4, 0, 0, -1, 0, 0} };
pd3dDevice->DrawPrimitive(D3DPT_TRIANGLESTRIP, D3DFVF_XYZ | D3DFVF_NORMAL | D3DFVF_TEX1, v, 4, 0);
"""
    obs, res = run(src)
    assert not res.warnings
    call = obs.draws[0]
    assert call.vertex_state.texgen[0].modes[0] == "camera_position"
    from tracevm.pipeline.vertex import texcoords
    tc = texcoords(call.vertices, call.vertex_state, call.units, [0])[0]
    assert tc[:, 0].tolist() == pytest.approx([0.0, 1.0, 0.0, 1.0])
    assert tc[:, 1].tolist() == pytest.approx([1.0, 1.0, 0.0, 0.0])
    assert tc[:, 3].tolist() == pytest.approx([1.0] * 4)
    # the left half samples texel column 0 (black), the right half column 1 (white)
    assert res.image[8, 3, 0] == 0 and res.image[8, 12, 0] == 255
