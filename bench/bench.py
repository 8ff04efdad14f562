"""tracevm benchmark: ms/frame and peak memory of the numpy pipeline.

    python bench/bench.py [--quick] [--frames N] [--only TEXT] [--no-traces]
                          [--traces DIR] [--size WxH] [--precision P] [--in-process]
                          [--json FILE]
    python bench/bench.py --vs-mesa [--frames N] [--only TEXT] [--size WxH]

Two kinds of scene, one table:

* built-in scenes (DrawCalls built here). ``factory()`` does the start-up work (vertices,
  textures, framebuffer) and returns a callable that renders one frame; start-up is not
  timed. ms/frame is the median over N frames after one warm-up frame.
* every ``*.trace`` in ``traces/``, rendered through ``tracevm.api`` at 512x512. The trace
  is parsed once; each repeat is a full ``api.run`` with a backend that times its own
  ``clear`` and ``draw`` calls, so interpretation, host calls (texture and mesh
  generation), the device state machines and the final RGBA8 read-back are excluded.
  ms/frame = (clear + draw time of one run) / presented frames; the median over N runs
  (after one warm-up run) is reported, with the draws per frame beside it.

``--vs-mesa``: every trace side by side through the numpy pipeline and through the gl
backend on Mesa's llvmpipe (one thread: ``LP_NUM_THREADS=0``) and softpipe, in the same
run (one child process per trace and renderer: Mesa reads its driver from the environment
once). Here each repeat is a whole ``api.run`` with one backend kept across repeats --
interpretation and host calls included for all three alike, the gl backend's read-back of
every presented frame too -- divided by the presented frames; the ratios are Mesa's
ms/frame over numpy's (above 1: numpy is faster).

Memory: ``traced`` is the tracemalloc peak (numpy registers its buffers) over start-up and
one frame (a built-in scene) or one whole run (a trace); ``RSS`` is the process's
``ru_maxrss``. Each scene runs in a fresh interpreter (a child process) so that RSS is that
scene's own peak; ``--in-process`` runs all in this process (RSS is then cumulative).
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import resource
import statistics
import subprocess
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
            draw(fb, call, precision=PRECISION)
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
            draw(fb, call, precision=PRECISION)
            return fb
        return frame
    return factory


def builtin_scenes(quick: bool = False):
    """[(name, factory, target)]; target = (ms per frame or None, traced MiB or None)."""
    scenes = [
        ("emboss 2-stage bilinear 512", scene_emboss(), (25.0, None)),
        ("emboss 2-stage bilinear 512 persp", scene_emboss(perspective=True), (25.0, None)),
        ("mesh 100k tris lit+tex 512", scene_mesh(), (1000.0, 500.0)),
    ]
    if not quick:
        scenes += [
            ("mesh 100k tris lit+tex 1024", scene_mesh(1024, 1024), (1000.0, 500.0)),
            ("emboss 2-stage bilinear 1024", scene_emboss(1024, 1024), (None, None)),
        ]
    return scenes


#: combiner precision of every scene ("float32", the default, or "unorm8"; --precision)
PRECISION = "float32"

TRACE_TARGET = (25.0, None)       # every seed technique: <= 25 ms per frame at 512x512


def trace_scenes(directory: str):
    """[(name, path, target)] for every ``*.trace`` in ``directory``."""
    return [("trace " + os.path.basename(p), p, TRACE_TARGET)
            for p in sorted(glob.glob(os.path.join(directory, "*.trace")))]


# ---------------------------------------------------------------------------------------
# running
# ---------------------------------------------------------------------------------------
def _rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def measure(factory, frames: int = 7):
    """A built-in scene: dict(ms median, ms min, traced MiB). The memory figure covers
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
    return {"ms": statistics.median(times), "min_ms": min(times), "traced_mib": peak / 2**20,
            "frames": 1, "draws_per_frame": 1.0}


def _timing_backend():
    """A NumpyBackend whose clear/draw calls add their wall time to ``.busy`` (seconds)."""
    from tracevm.backends.numpy_backend import NumpyBackend

    class TimedBackend(NumpyBackend):
        def __init__(self):
            super().__init__()
            self.busy = 0.0
            self.draws = 0

        def clear(self, color, depth, rect=None, **stencil):
            t0 = time.perf_counter()
            super().clear(color, depth, rect, **stencil)
            self.busy += time.perf_counter() - t0

        def draw(self, call):
            t0 = time.perf_counter()
            super().draw(call)
            self.busy += time.perf_counter() - t0
            self.draws += 1

    return TimedBackend()


def measure_trace(path: str, frames: int = 7, size=(512, 512)):
    """A trace: dict(ms median per presented frame, ms min, traced MiB, frames, draws per
    frame, run ms). Parsing is done once, outside the timing."""
    import tracevm.api as tv
    trace = tv.load(path)

    def once():
        be = _timing_backend()
        t0 = time.perf_counter()
        res = tv.run(trace, size=size, backend=be, precision=PRECISION)
        total = time.perf_counter() - t0
        nf = max(len(res.frames), 1)
        return be.busy * 1000.0 / nf, nf, be.draws, total * 1000.0

    tracemalloc.start()
    once()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    once()                                     # warm-up outside tracemalloc
    per, runs = [], []
    for _ in range(frames):
        ms, nf, nd, total = once()
        per.append(ms)
        runs.append(total)
    return {"ms": statistics.median(per), "min_ms": min(per), "traced_mib": peak / 2**20,
            "frames": nf, "draws_per_frame": nd / nf, "run_ms": statistics.median(runs)}


def _run_one(kind, name, arg, frames, size):
    if kind == "builtin":
        r = measure(arg, frames)
    else:
        r = measure_trace(arg, frames, size)
    r["rss_mib"] = _rss_mib()
    return r


def _met(r, target):
    ms_t, mem_t = target
    if ms_t is None and mem_t is None:
        return "-"
    ok = (ms_t is None or r["ms"] <= ms_t) and (mem_t is None or (r["traced_mib"] <= mem_t
                                                                  and r["rss_mib"] <= mem_t))
    return "yes" if ok else "NO"


def _target_text(target):
    ms_t, mem_t = target
    parts = []
    if ms_t is not None:
        parts.append(f"<={ms_t:g} ms")
    if mem_t is not None:
        parts.append(f"<={mem_t:g} MB")
    return ", ".join(parts) or "-"


HEADER = (f"{'scene':<42} {'ms/frame':>9} {'min':>7} {'draws/fr':>8} {'traced MiB':>10} "
          f"{'RSS MiB':>8}  {'target':<20} {'met?':<4}")


def format_row(name, r, target):
    return (f"{name:<42} {r['ms']:>9.1f} {r['min_ms']:>7.1f} {r['draws_per_frame']:>8.1f} "
            f"{r['traced_mib']:>10.1f} {r['rss_mib']:>8.0f}  {_target_text(target):<20} "
            f"{_met(r, target):<4}")


def run_scenes(scenes, frames: int = 7, out=sys.stdout, isolate: bool = True, quick=False,
               size=(512, 512), traces_dir=None):
    """Print the table for ``scenes`` = [(kind, name, arg, target)]; returns the rows
    [(name, result dict, target)]. With ``isolate`` every scene runs in a child process."""
    rows = []
    out.write(HEADER + "\n" + "-" * len(HEADER) + "\n")
    out.flush()
    for kind, name, arg, target in scenes:
        if isolate:
            cmd = [sys.executable, os.path.abspath(__file__), "--child", name, "--frames",
                   str(frames), "--size", f"{size[0]}x{size[1]}", "--precision", PRECISION]
            if quick:
                cmd.append("--quick")
            if traces_dir:
                cmd += ["--traces", traces_dir]
            p = subprocess.run(cmd, capture_output=True, text=True)
            if p.returncode != 0:
                out.write(f"{name:<42} FAILED: {p.stderr.strip().splitlines()[-1:]}\n")
                continue
            r = json.loads(p.stdout.strip().splitlines()[-1])
        else:
            r = _run_one(kind, name, arg, frames, size)
        rows.append((name, r, target))
        out.write(format_row(name, r, target) + "\n")
        out.flush()
    return rows


def all_scenes(quick: bool, traces_dir, with_traces: bool = True):
    scenes = [("builtin", n, f, t) for n, f, t in builtin_scenes(quick)]
    if with_traces and traces_dir:
        scenes += [("trace", n, p, t) for n, p, t in trace_scenes(traces_dir)]
    return scenes


# ---------------------------------------------------------------------------------------
# --vs-mesa
# ---------------------------------------------------------------------------------------
MESA_DRIVERS = (("llvmpipe", {"GALLIUM_DRIVER": "llvmpipe", "LP_NUM_THREADS": "0"}),
                ("softpipe", {"GALLIUM_DRIVER": "softpipe"}))


def measure_run(path: str, frames: int, size, renderer: str) -> dict:
    """ms per presented frame of whole runs of ``path`` (parsed once) on one backend kept
    across runs: ``numpy`` or ``gl`` (the driver comes from the environment)."""
    import tracevm.api as tv

    trace = tv.load(path)
    be = tv.make_backend(renderer, precision=PRECISION) if renderer == "gl" else tv.make_backend("numpy")
    res = tv.run(trace, size=size, backend=be)          # warm-up (and the context)
    per = []
    for _ in range(frames):
        t0 = time.perf_counter()
        res = tv.run(trace, size=size, backend=be)
        per.append((time.perf_counter() - t0) * 1000.0 / max(len(res.frames), 1))
    renderer_name = getattr(be, "renderer", renderer)
    if hasattr(be, "close"):
        be.close()
    return {"ms": statistics.median(per), "min_ms": min(per), "renderer": renderer_name}


def vs_mesa(traces_dir: str, frames: int, size, only=None, out=sys.stdout) -> list:
    """The side-by-side table; returns its rows."""
    paths = [p for p in sorted(glob.glob(os.path.join(traces_dir, "*.trace")))
             if not only or only in os.path.basename(p)]
    head = (f"{'trace at ' + str(size[0]) + 'x' + str(size[1]):34s} {'numpy ms':>9s} "
            f"{'llvmpipe-1':>10s} {'softpipe':>9s} {'llvm/np':>8s} {'soft/np':>8s}")
    out.write(head + "\n" + "-" * len(head) + "\n")
    rows = []
    for p in paths:
        row = {"trace": os.path.basename(p)}
        for label, env in (("numpy", {}),) + MESA_DRIVERS:
            cmd = [sys.executable, os.path.abspath(__file__), "--child-run", p, "--renderer",
                   "numpy" if label == "numpy" else "gl", "--frames", str(frames),
                   "--size", f"{size[0]}x{size[1]}"]
            proc = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ, **env))
            if proc.returncode != 0:
                row[label] = None
                row[label + "_error"] = (proc.stderr.strip().splitlines() or ["failed"])[-1]
            else:
                r = json.loads(proc.stdout.strip().splitlines()[-1])
                row[label] = r["ms"]
                row[label + "_renderer"] = r["renderer"]
        np_ms = row["numpy"]

        def cell(v, w):
            return f"{v:{w}.1f}" if v is not None else f"{'n/a':>{w}s}"

        def ratio(v):
            return f"{v / np_ms:8.2f}" if v is not None and np_ms else f"{'n/a':>8s}"

        out.write(f"{row['trace']:34s} {cell(np_ms, 9)} {cell(row['llvmpipe'], 10)} "
                  f"{cell(row['softpipe'], 9)} {ratio(row['llvmpipe'])} {ratio(row['softpipe'])}\n")
        out.flush()
        rows.append(row)
    for label, _ in MESA_DRIVERS:
        errs = [r for r in rows if r.get(label) is None]
        if errs:
            out.write(f"{label}: not measured ({errs[0].get(label + '_error')})\n")
        names = {r.get(label + "_renderer") for r in rows if r.get(label) is not None}
        if names:
            out.write(f"{label}: {', '.join(sorted(names))}\n")
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=None,
                    help="repeats per scene (median reported; default 7, 3 with --quick)")
    ap.add_argument("--quick", action="store_true",
                    help="3 repeats, no 1024x1024 scenes")
    ap.add_argument("--only", default=None, help="run scenes whose name contains this")
    ap.add_argument("--traces", default=os.path.join(ROOT, "traces"),
                    help="directory of *.trace files to add (default: traces/)")
    ap.add_argument("--no-traces", action="store_true", help="built-in scenes only")
    ap.add_argument("--size", default="512x512", help="trace render size WxH (default 512x512)")
    ap.add_argument("--precision", choices=("float32", "unorm8"), default="float32",
                    help="combiner arithmetic of every scene (default float32)")
    ap.add_argument("--in-process", action="store_true",
                    help="run every scene in this process (RSS column is then cumulative)")
    ap.add_argument("--json", default=None, help="also write the rows to this JSON file")
    ap.add_argument("--vs-mesa", action="store_true",
                    help="the traces through numpy, Mesa llvmpipe (1 thread) and softpipe, with ratios")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--child-run", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--renderer", default="numpy", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    global PRECISION
    PRECISION = a.precision
    frames = a.frames if a.frames is not None else (3 if a.quick else 7)
    size = tuple(int(v) for v in a.size.lower().split("x"))
    if a.child_run is not None:
        print(json.dumps(measure_run(a.child_run, frames, size, a.renderer)))
        return
    if a.vs_mesa:
        rows = vs_mesa(a.traces, frames, size, a.only)
        if a.json:
            with open(a.json, "w") as f:
                json.dump(rows, f, indent=1)
        return
    scenes = all_scenes(a.quick, a.traces, not a.no_traces)
    if a.child is not None:
        kind, name, arg, _ = next(s for s in scenes if s[1] == a.child)
        print(json.dumps(_run_one(kind, name, arg, frames, size)))
        return
    if a.only:
        scenes = [s for s in scenes if a.only in s[1]]
    rows = run_scenes(scenes, frames, isolate=not a.in_process, quick=a.quick, size=size,
                      traces_dir=a.traces)
    missed = [n for n, r, t in rows if _met(r, t) == "NO"]
    print(f"{len(rows)} scenes, {len(rows) - len(missed)} within target or without one; "
          f"missed: {', '.join(missed) if missed else 'none'}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump([{"scene": n, "target": t, **r} for n, r, t in rows], f, indent=1)


if __name__ == "__main__":
    main()
