"""tracevm benchmark: ms/frame and peak memory of the numpy pipeline.

    python bench/bench.py [--frames N] [--only NAME]

Each scene is a (name, factory) pair; ``factory()`` does the start-up work (building
vertices, textures, the framebuffer) and returns a callable that renders one frame.
Start-up is excluded from the timing; the median of N frames is reported. Peak memory is
measured with tracemalloc (numpy registers its buffers with it) over one extra frame,
together with the process's peak RSS. ``run_scenes`` takes any list of scenes, so trace
files (rendered through ``tracevm.api``) can be added next to the built-in scenes.
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import time
import tracemalloc

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from tracevm.combiner.program import (Channel, CombinerProgram, Op, Operand, Source, Stage,  # noqa: E402
                                      passthrough_alpha)
from tracevm.pipeline.drawcall import (D3DLight, D3DMaterial, DrawCall, Lighting, RasterState,  # noqa: E402
                                       TextureUnit, VertexState, Vertices)
from tracevm.pipeline.framebuffer import Framebuffer  # noqa: E402
from tracevm.pipeline.render import draw  # noqa: E402
from tracevm.texture.texture import Texture, generate_mipmaps  # noqa: E402


# ---------------------------------------------------------------------------------------
# scene building blocks
# ---------------------------------------------------------------------------------------
def _texture(size: int, seed: int, mips: bool = False) -> Texture:
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:size, 0:size] / size
    h = 0.5 + 0.25 * np.sin(12 * np.pi * x) * np.cos(10 * np.pi * y) + 0.1 * rng.random((size, size))
    lvl = np.stack([h, h * 0.9, h * 0.8, np.ones_like(h)]).astype(np.float32)[:, None]
    levels = generate_mipmaps(lvl) if mips else [lvl]
    return Texture(levels=levels, base_format="rgba", format="A8R8G8B8", name=f"bench {seed}")


def _tc(n, st):
    out = np.zeros((n, 4), np.float32)
    out[:, :2] = st
    out[:, 3] = 1.0
    return out


def _emboss_program() -> CombinerProgram:
    # stage 0: the height map; stage 1: + (1 - shifted height) - 0.5 (ADDSIGNED), the
    # D3D emboss listing's shape (seed document, "Embossing with Direct3D")
    s0 = Stage(unit=0, rgb=Channel(Op.REPLACE, (Operand(Source.TEXTURE),)),
               alpha=Channel(Op.REPLACE, (Operand(Source.PRIMARY, alpha=True),)))
    s1 = Stage(unit=1, rgb=Channel(Op.ADD_SIGNED, (Operand(Source.TEXTURE, invert=True),
                                                   Operand(Source.PREVIOUS))),
               alpha=passthrough_alpha())
    return CombinerProgram(stages=(s0, s1))


def scene_emboss(width=512, height=512, perspective=False):
    """Full-screen quad (pretransformed), two bilinear 256x256 textures, two stages,
    multiplicative blend into the target -- an emboss pass."""
    def factory():
        fb = Framebuffer(width, height)
        W, H = float(width), float(height)
        rhw = [1.0, 1.0, 1.0, 1.0] if not perspective else [1.0, 1.0, 0.25, 0.25]
        pos = np.array([[-0.5, -0.5, 0.5, rhw[0]], [W - 0.5, -0.5, 0.5, rhw[1]],
                        [-0.5, H - 0.5, 0.5, rhw[2]], [W - 0.5, H - 0.5, 0.5, rhw[3]]])
        st0 = np.array([[0, 0], [2, 0], [0, 2], [2, 2]], np.float32)
        st1 = st0 + np.float32(1.0 / 256)
        n = 4
        verts = Vertices(position=pos, color=np.ones((n, 4), np.float32),
                         specular=np.zeros((n, 4), np.float32),
                         texcoords=[_tc(n, st0), _tc(n, st1)] + [_tc(n, 0)] * 6,
                         pretransformed=True)
        vs = VertexState(modelview=np.eye(4), projection=np.eye(4), viewport=(0, 0, width, height, 0, 1),
                         api="d3d", lighting=Lighting(api="d3d"))
        t0, t1 = _texture(256, 1), _texture(256, 2)
        units = [TextureUnit(texture=t0, min_filter="linear", mag_filter="linear"),
                 TextureUnit(texture=t1, min_filter="linear", mag_filter="linear", coord_set=1)]
        units += [TextureUnit() for _ in range(6)]
        rs = RasterState(cull="none", blend=True, src_blend="dst_color", dst_blend="zero",
                         depth_test=True, depth_func="lequal")
        call = DrawCall("triangle_strip", verts, None, vs, rs, units, _emboss_program(), "d3d")

        def frame():
            fb.clear(color=(0.5, 0.5, 0.5, 1.0), depth=1.0)
            draw(fb, call)
            return fb
        return frame
    return factory


def _grid_mesh(nx, ny):
    """A wavy grid in front of the camera: (positions (n,4), normals (n,3), uv (n,2),
    indices (T*3,))."""
    u, v = np.meshgrid(np.linspace(0, 1, nx + 1), np.linspace(0, 1, ny + 1))
    x = (u - 0.5) * 4.0
    y = (v - 0.5) * 4.0
    z = 0.15 * np.sin(6 * u * np.pi) * np.cos(5 * v * np.pi)
    pos = np.stack([x, y, z, np.ones_like(x)], -1).reshape(-1, 4)
    dzdx = 0.15 * 6 * np.pi / 4.0 * np.cos(6 * u * np.pi) * np.cos(5 * v * np.pi)
    dzdy = -0.15 * 5 * np.pi / 4.0 * np.sin(6 * u * np.pi) * np.sin(5 * v * np.pi)
    nrm = np.stack([-dzdx, -dzdy, -np.ones_like(x)], -1).reshape(-1, 3)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    uv = np.stack([u * 4, v * 4], -1).reshape(-1, 2)
    idx = np.arange((nx + 1) * (ny + 1)).reshape(ny + 1, nx + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
    tris = np.stack([np.stack([a, c, b], -1), np.stack([b, c, d], -1)], -2).reshape(-1)
    return pos, nrm, uv, tris


def _persp_lh(fovy, aspect, zn, zf):
    """D3DXMatrixPerspectiveFovLH in column-vector form."""
    ys = 1.0 / np.tan(fovy / 2)
    m = np.zeros((4, 4))
    m[0, 0] = ys / aspect
    m[1, 1] = ys
    m[2, 2] = zf / (zf - zn)
    m[2, 3] = -zn * zf / (zf - zn)
    m[3, 2] = 1.0
    return m


def scene_mesh(width=512, height=512, nx=250, ny=200):
    """nx*ny*2 lit, textured (mipmapped trilinear) triangles, D3D lighting, depth test."""
    def factory():
        fb = Framebuffer(width, height)
        pos, nrm, uv, tris = _grid_mesh(nx, ny)
        n = pos.shape[0]
        verts = Vertices(position=pos, normal=nrm, color=np.ones((n, 4), np.float32),
                         specular=np.zeros((n, 4), np.float32),
                         texcoords=[_tc(n, uv)] + [_tc(n, 0)] * 7,
                         has_color=False, has_normal=True)
        view = np.eye(4)
        view[2, 3] = 3.2                     # camera 3.2 units in front of the grid
        proj = _persp_lh(np.pi / 3, width / height, 0.5, 20.0)
        light = D3DLight(type="directional", diffuse=(1, 1, 1, 1), specular=(1, 1, 1, 1),
                         ambient=(0, 0, 0, 0), position=(0, 0, 0), direction=(0.3, -0.4, 1.0))
        lt = Lighting(api="d3d", enabled=True, lights=[light],
                      material=D3DMaterial(diffuse=(0.9, 0.8, 0.7, 1), ambient=(0.2, 0.2, 0.2, 1),
                                           specular=(0.5, 0.5, 0.5, 1), power=16.0),
                      ambient=(0.1, 0.1, 0.1, 1), specular=True, world=np.eye(4),
                      eye_position=(0, 0, -3.2))
        vs = VertexState(modelview=view, projection=proj, viewport=(0, 0, width, height, 0, 1),
                         api="d3d", lighting=lt)
        units = [TextureUnit(texture=_texture(256, 3, mips=True), min_filter="linear",
                             mag_filter="linear", mip_filter="linear")]
        units += [TextureUnit() for _ in range(7)]
        prog = CombinerProgram(stages=(Stage(
            unit=0, rgb=Channel(Op.MODULATE, (Operand(Source.TEXTURE), Operand(Source.PRIMARY))),
            alpha=Channel(Op.REPLACE, (Operand(Source.PRIMARY, alpha=True),))),), specular_add=True)
        rs = RasterState(cull="none", depth_test=True, depth_func="lequal")
        call = DrawCall("triangles", verts, tris, vs, rs, units, prog, "d3d")

        def frame():
            fb.clear(color=(0, 0, 0.2, 1), depth=1.0)
            draw(fb, call)
            return fb
        return frame
    return factory


def builtin_scenes():
    return [
        ("emboss 2-stage bilinear 512", scene_emboss()),
        ("emboss 2-stage bilinear 512 persp", scene_emboss(perspective=True)),
        ("mesh 100k tris lit+tex 512", scene_mesh()),
        ("emboss 2-stage bilinear 1024", scene_emboss(1024, 1024)),
    ]


# ---------------------------------------------------------------------------------------
# running
# ---------------------------------------------------------------------------------------
def measure(factory, frames: int = 7):
    """(median ms, min ms, peak traced MiB) of one scene. The memory figure covers
    start-up (framebuffer, textures, vertex data) and one frame."""
    tracemalloc.start()
    frame = factory()
    frame()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    frame()                                    # warm-up outside tracemalloc
    times = []
    for _ in range(frames):
        t0 = time.perf_counter()
        frame()
        times.append((time.perf_counter() - t0) * 1000.0)
    return statistics.median(times), min(times), peak / 2**20


def run_scenes(scenes, frames: int = 7, out=sys.stdout):
    """Print the table for ``scenes`` = [(name, factory)]; returns the rows."""
    rows = []
    out.write(f"{'scene':<40} {'median ms':>10} {'min ms':>8} {'peak MiB':>9}\n")
    out.write("-" * 70 + "\n")
    for name, factory in scenes:
        med, mn, peak = measure(factory, frames)
        rows.append((name, med, mn, peak))
        out.write(f"{name:<40} {med:>10.1f} {mn:>8.1f} {peak:>9.1f}\n")
        out.flush()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    out.write(f"process peak RSS: {rss:.0f} MiB\n")
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=7)
    ap.add_argument("--only", default=None, help="run scenes whose name contains this")
    a = ap.parse_args(argv)
    scenes = builtin_scenes()
    if a.only:
        scenes = [s for s in scenes if a.only in s[0]]
    run_scenes(scenes, a.frames)


if __name__ == "__main__":
    main()
