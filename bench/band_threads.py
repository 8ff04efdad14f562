"""The thread-pool experiment: the bands of one large frame on N threads
(``TRACEVM_BAND_THREADS``) against one thread, at 1024x1024.

    python bench/band_threads.py [--threads 2] [--frames 7] [--size 1024x1024]

For the built-in emboss and mesh scenes and every trace in ``traces/``: ms/frame (median,
as bench.py measures it) on one thread and on N, the ratio, the CPU time of the timed
frames, and whether the images are bit-identical. The rule the numbers are judged by
(bench/README.md): the pool becomes the default only at >= 1.3x on 2 cores.
"""
from __future__ import annotations

import argparse
import glob
import os
import resource
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import bench  # noqa: E402


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def scene_frames(name, factory, n):
    frame = factory()
    fb = frame()
    img = np.array(fb.color, copy=True)
    ts = []
    c0 = _cpu()
    for _ in range(n):
        t0 = time.perf_counter()
        frame()
        ts.append((time.perf_counter() - t0) * 1000)
    return sorted(ts)[len(ts) // 2], (_cpu() - c0) * 1000 / n, img


def trace_frames(path, n, size):
    import tracevm.api as tv
    r = bench.measure_trace(path, n, size)
    img = tv.run(path, size=size).image
    return r["ms"], None, img


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--frames", type=int, default=7)
    ap.add_argument("--size", default="1024x1024")
    a = ap.parse_args(argv)
    w, h = (int(v) for v in a.size.lower().split("x"))
    cases = [("emboss 2-stage bilinear", "scene", bench.scene_emboss(w, h)),
             ("mesh 100k tris lit+tex", "scene", bench.scene_mesh(w, h))]
    cases += [(os.path.basename(p), "trace", p)
              for p in sorted(glob.glob(os.path.join(os.path.dirname(HERE), "traces", "*.trace")))]
    print(f"bands on {a.threads} threads vs 1 at {w}x{h}; {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.2f} at the start")
    print(f"{'scene':34s} {'1 thr ms':>9s} {f'{a.threads} thr ms':>9s} {'ratio':>6s} "
          f"{'CPU ms 1/N':>13s}  identical")
    ratios = []
    for name, kind, arg in cases:
        res = {}
        for n in (1, a.threads):
            os.environ["TRACEVM_BAND_THREADS"] = str(n if n > 1 else 0)
            if kind == "scene":
                res[n] = scene_frames(name, arg, a.frames)
            else:
                res[n] = trace_frames(arg, a.frames, (w, h))
        os.environ.pop("TRACEVM_BAND_THREADS", None)
        (m1, c1, i1), (mn, cn, im) = res[1], res[a.threads]
        same = np.array_equal(i1, im)
        ratio = m1 / mn
        ratios.append(ratio)
        cpu = f"{c1:6.0f}/{cn:<6.0f}" if c1 is not None else ""
        print(f"{name:34s} {m1:9.1f} {mn:9.1f} {ratio:6.2f} {cpu:>13s}  {'yes' if same else 'NO'}")
    print(f"median ratio {sorted(ratios)[len(ratios) // 2]:.2f}x (keep if >= 1.3x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
