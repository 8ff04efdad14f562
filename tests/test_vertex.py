"""Vertex processing: transforms, viewport mapping, D3D and GL lighting."""
import math

import numpy as np
import pytest

from tracevm.pipeline.drawcall import (D3DLight, D3DMaterial, GLLight, GLMaterial, Lighting,
                                       VertexState, Vertices)
from tracevm.pipeline.vertex import (clip_positions, light_d3d, light_gl, screen_map, texcoords,
                                     vertex_colors)


def verts(pos, normal=None, color=None, pre=False, has_color=False):
    pos = np.asarray(pos, np.float64)
    n = len(pos)
    if pos.shape[1] == 3:
        pos = np.c_[pos, np.ones(n)]
    col = np.ones((n, 4), np.float32) if color is None else np.asarray(color, np.float32)
    tcs = [np.tile(np.array([0, 0, 0, 1], np.float32), (n, 1)) for _ in range(8)]
    return Vertices(position=pos, color=col, specular=np.zeros((n, 4), np.float32), texcoords=tcs,
                    normal=None if normal is None else np.asarray(normal, np.float64),
                    pretransformed=pre, has_color=has_color, has_normal=normal is not None)


def vstate(api, mv=None, proj=None, viewport=(0, 0, 100, 50, 0.0, 1.0), lighting=None):
    return VertexState(modelview=np.eye(4) if mv is None else np.asarray(mv, float),
                       projection=np.eye(4) if proj is None else np.asarray(proj, float),
                       viewport=viewport, api=api, lighting=lighting or Lighting(api=api))


def test_d3d_transform_and_viewport():
    mv = np.eye(4)
    mv[:3, 3] = [1, 2, 3]                   # translate
    proj = np.diag([2.0, 2.0, 1.0, 1.0])
    proj[3] = [0, 0, 0.5, 0]                # w = z/2
    V = verts([[0, 0, 1]])
    vs = vstate("d3d", mv, proj, viewport=(10, 20, 100, 50, 0.25, 0.75))
    clip = clip_positions(V, vs)
    assert np.allclose(clip, [[2, 4, 4, 2]])
    sm = screen_map(vs, 200, 100, False)
    xs, ys, zs, iw = sm.apply(clip)
    # x_s = X + (1 + x/w) W/2 = 10 + 2 * 50; y_s = Y + (1 - y/w) H/2 = 20 + (1 - 2) * 25
    # z = minz + z/w (maxz - minz) = 0.25 + 2 * 0.5
    assert np.allclose([xs[0], ys[0], zs[0], iw[0]], [110, -5, 1.25, 0.5])
    assert sm.c == 0.0 and sm.scissor == (10, 20, 109, 69)


def test_gl_transform_viewport_flip():
    V = verts([[0.5, 0.5, 0.5], [-1, -1, -1]])
    vs = vstate("gl", viewport=(0, 10, 100, 50, 0.0, 1.0))
    sm = screen_map(vs, 100, 80, False)
    xs, ys, zs, iw = sm.apply(clip_positions(V, vs))
    # window x = 0 + 1.5 * 50 = 75; y_win = 10 + 1.5 * 25 = 47.5; screen y = 80 - 47.5
    assert np.allclose(xs, [75, 0]) and np.allclose(ys, [32.5, 70]) and np.allclose(zs, [0.75, 0])
    assert sm.c == 0.5 and sm.scissor == (0, 20, 99, 69)


def test_pretransformed_pass_through():
    V = verts([[3.0, 4.0, 0.25, 0.5]], pre=True)
    vs = vstate("d3d")
    sm = screen_map(vs, 100, 50, True)
    xs, ys, zs, iw = sm.apply(clip_positions(V, vs))
    assert np.allclose([xs[0], ys[0], zs[0], iw[0]], [3, 4, 0.25, 0.5])


def test_texture_matrix_and_coord_set():
    from tracevm.pipeline.drawcall import TextureUnit
    V = verts([[0, 0, 0], [1, 1, 1]])
    V.texcoords[2] = np.array([[0.5, 0.25, 0, 1], [1, 1, 0, 1]], np.float32)
    vs = vstate("d3d")
    m = np.eye(4)
    m[0, 3] = 0.5                           # s += 0.5 q
    vs.texture_matrices = [m] + [None] * 7
    units = [TextureUnit(coord_set=2)] + [TextureUnit() for _ in range(7)]
    tc = texcoords(V, vs, units, {0})
    assert np.allclose(tc[0], [[1.0, 0.25, 0, 1], [1.5, 1, 0, 1]])


def test_d3d_directional_light_diffuse():
    lt = D3DLight(type="directional", diffuse=(1, 0.5, 0.25, 1), specular=(0, 0, 0, 0),
                  ambient=(0.1, 0.1, 0.1, 0), position=(0, 0, 0), direction=(0, 0, 1))
    mat = D3DMaterial(diffuse=(0.8, 0.8, 0.8, 0.5), ambient=(1, 1, 1, 1), emissive=(0.05, 0, 0, 0))
    L = Lighting(api="d3d", enabled=True, lights=[lt], material=mat, ambient=(0.2, 0.2, 0.2, 1),
                 world=np.eye(4))
    # normal tilted 60 degrees from the light direction: N.L = cos 60 = 0.5
    n = [[0, math.sin(math.radians(60)), -0.5]]
    V = verts([[0, 0, 0]], normal=[[2 * c for c in n[0]]])      # not unit length: normalised
    d, s = light_d3d(V, vstate("d3d", lighting=L))
    # emissive + Ma*(Ga + La) + Md*Ld*(N.L)
    exp = [0.05 + 0.3 + 0.8 * 1 * 0.5, 0.3 + 0.8 * 0.5 * 0.5, 0.3 + 0.8 * 0.25 * 0.5, 0.5]
    assert np.allclose(d[0], exp)


def test_d3d_point_light_attenuation_range_and_specular():
    lt = D3DLight(type="point", diffuse=(1, 1, 1, 1), specular=(1, 1, 1, 1), ambient=(0, 0, 0, 0),
                  position=(0, 0, -2), direction=(0, 0, 1), range=3.0, attenuation=(0.5, 0.25, 0.0))
    mat = D3DMaterial(diffuse=(1, 1, 1, 1), specular=(1, 1, 1, 1), power=4.0)
    L = Lighting(api="d3d", enabled=True, lights=[lt], material=mat, world=np.eye(4), specular=True,
                 eye_position=(0, 0, -2))
    V = verts([[0, 0, 0], [0, 0, 2]], normal=[[0, 0, -1], [0, 0, -1]])
    d, s = light_d3d(V, vstate("d3d", lighting=L))
    # vertex 0: d = 2, att = 1/(0.5 + 0.5) = 1, N.L = 1; H = L = V -> N.H = 1
    assert np.allclose(d[0, :3], 1.0) and np.allclose(s[0, :3], 1.0)
    # vertex 1: d = 4 > range: no light
    assert np.allclose(d[1, :3], 0.0) and np.allclose(s[1, :3], 0.0)
    # world transform moves the vertex: distance 2.5 -> att 1/(0.5 + 0.625)
    L.world = np.eye(4)
    L.world[2, 3] = 0.5
    d, s = light_d3d(verts([[0, 0, 0]], normal=[[0, 0, -1]]), vstate("d3d", lighting=L))
    assert np.allclose(d[0, 0], 1 / 1.125)


def test_d3d_spot_falloff_and_colour_vertex():
    lt = D3DLight(type="spot", diffuse=(1, 1, 1, 1), specular=(0, 0, 0, 0), ambient=(0, 0, 0, 0),
                  position=(0, 0, -1), direction=(0, 0, 1), theta=math.radians(20),
                  phi=math.radians(60), falloff=1.0)
    L = Lighting(api="d3d", enabled=True, lights=[lt], material=D3DMaterial(), world=np.eye(4))
    # vertex at 20 degrees off the axis: rho = cos 20; between cos 30 and cos 10
    x = math.tan(math.radians(20))
    V = verts([[0, 0, 0], [x, 0, 0], [5, 0, 0]], normal=[[0, 0, -1]] * 3,
              color=[[0.5, 0.5, 0.5, 1]] * 3, has_color=True)
    d, _ = light_d3d(V, vstate("d3d", lighting=L))
    rho = math.cos(math.radians(20))
    spot = (rho - math.cos(math.radians(30))) / (math.cos(math.radians(10)) - math.cos(math.radians(30)))
    ndl = math.cos(math.radians(20))
    assert np.isclose(d[0, 0], 0.5)                      # inside theta: full; vertex colour used
    assert np.isclose(d[1, 0], 0.5 * ndl * spot)
    assert np.isclose(d[2, 0], 0.0)                      # outside phi


def test_gl_lighting_ambient_diffuse_specular():
    lt = GLLight(ambient=(0.1, 0.1, 0.1, 1), diffuse=(1, 1, 1, 1), specular=(1, 1, 1, 1),
                 position=(0, 0, 1, 0))                  # directional, towards +z (the eye)
    mat = GLMaterial(ambient=(0.2, 0.2, 0.2, 1), diffuse=(0.5, 0.4, 0.3, 0.7),
                     specular=(0.25, 0.25, 0.25, 1), emission=(0.01, 0.02, 0.03, 1), shininess=8)
    L = Lighting(api="gl", enabled=True, lights=[lt], material=mat, ambient=(0.2, 0.2, 0.2, 1),
                 local_viewer=False)
    c = math.cos(math.radians(30))
    N = [[0, math.sin(math.radians(30)), c]]
    V = verts([[0, 0, -5]], normal=N)
    p, s, bp, bs = light_gl(V, vstate("gl", lighting=L))
    # h = VP + (0,0,1) = (0,0,2) -> n.h = cos 30
    spec = 0.25 * c ** 8
    exp = [0.01 + 0.04 + 0.02 + 0.5 * c + spec, 0.02 + 0.04 + 0.02 + 0.4 * c + spec,
           0.03 + 0.04 + 0.02 + 0.3 * c + spec]
    assert np.allclose(p[0, :3], exp) and np.isclose(p[0, 3], 0.7)
    assert bp is None and np.allclose(s, 0)
    # separate specular moves the specular term to the secondary colour
    L.separate_specular = True
    p2, s2, _, _ = light_gl(V, vstate("gl", lighting=L))
    assert np.allclose(p2[0, :3], np.array(exp) - spec) and np.allclose(s2[0, :3], spec)


def test_gl_point_light_attenuation_spot_and_two_side():
    lt = GLLight(diffuse=(1, 1, 1, 1), position=(0, 0, 0, 1), attenuation=(1.0, 0.5, 0.25),
                 spot_direction=(0, 0, -1), spot_cutoff=45.0, spot_exponent=2.0)
    mat = GLMaterial(ambient=(0, 0, 0, 1), diffuse=(1, 1, 1, 1))
    back = GLMaterial(ambient=(0, 0, 0, 1), diffuse=(0, 1, 0, 1))
    L = Lighting(api="gl", enabled=True, lights=[lt], material=mat, back_material=back,
                 ambient=(0, 0, 0, 1), two_side=True)
    # vertex 2 units down -z, 30 degrees off the spot axis; normal towards the light
    a = math.radians(30)
    P = [2 * math.sin(a), 0, -2 * math.cos(a)]
    Nn = [-math.sin(a), 0, math.cos(a)]
    V = verts([P, [0, 0, -2 * 0 + 2]], normal=[Nn, [0, 0, 1]])
    p, s, bp, bs = light_gl(V, vstate("gl", lighting=L))
    att = 1 / (1 + 0.5 * 2 + 0.25 * 4)
    spot = math.cos(a) ** 2
    assert np.isclose(p[0, 0], att * spot)
    assert np.isclose(p[1, 0], 0.0)                        # behind the spot cone (cutoff)
    assert np.allclose(bp[0, :3], 0.0)                     # back side: -N faces away
    # GL_NORMALIZE off: a scaled modelview scales the normal (and the result)
    L.two_side = False
    mv = np.diag([2.0, 2.0, 2.0, 1.0])
    lt2 = GLLight(diffuse=(1, 1, 1, 1), position=(0, 0, 1, 0))
    L2 = Lighting(api="gl", enabled=True, lights=[lt2], material=mat, ambient=(0, 0, 0, 1))
    V2 = verts([[0, 0, 0]], normal=[[0, 0, 1]])
    p, _, _, _ = light_gl(V2, vstate("gl", mv=mv, lighting=L2))
    assert np.isclose(p[0, 0], 0.5)                        # inverse transpose halves n
    L2.normalize = True
    p, _, _, _ = light_gl(V2, vstate("gl", mv=mv, lighting=L2))
    assert np.isclose(p[0, 0], 1.0)


def test_gl_color_material_and_lighting_off():
    lt = GLLight(diffuse=(1, 1, 1, 1), position=(0, 0, 1, 0))
    L = Lighting(api="gl", enabled=True, lights=[lt], material=GLMaterial(ambient=(0, 0, 0, 1)),
                 ambient=(0, 0, 0, 1), color_material="AMBIENT_AND_DIFFUSE")
    V = verts([[0, 0, 0]], normal=[[0, 0, 1]], color=[[0.25, 0.5, 1.0, 0.5]])
    p, _, _, _ = light_gl(V, vstate("gl", lighting=L))
    assert np.allclose(p[0], [0.25, 0.5, 1.0, 0.5])
    L.enabled = False
    p, s, _, _ = vertex_colors(V, vstate("gl", lighting=L))
    assert np.allclose(p[0], [0.25, 0.5, 1.0, 0.5])
