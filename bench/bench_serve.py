"""Latency of the workbench (``tracevm serve``): how long the page waits after an edit.

Starts ``python -m tracevm serve`` on a folder (default traces/) on a free port and, for every
trace, times the requests the page sends after a keystroke -- ``/api/check`` and
``/api/render`` (the frame, every draw's framebuffer, state, combiner and textures) -- and a
click (``/api/probe``) and the frame's PNG, over HTTP on 127.0.0.1. Each figure is the
median of N rounds after one warm-up round. The server's CPU time (user + sys of the server
and its workers, from /proc) is printed for the whole run, since wall times on a shared
machine are noisy.

    python bench/bench_serve.py [--traces DIR] [--repeats N] [--only TEXT]
"""
from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _post(base, url, doc):
    req = urllib.request.Request(base + url, data=json.dumps(doc).encode(), method="POST",
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=120) as r:
        return json.loads(r.read())


def _get(base, url):
    with urllib.request.urlopen(base + url, timeout=120) as r:
        return r.read()


def _cpu(pid: int) -> float:
    """user + sys seconds of ``pid`` itself and of its children it has reaped."""
    try:
        f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return sum(int(x) for x in f[11:15]) / os.sysconf("SC_CLK_TCK")


def _cpu_of_tree(pid: int) -> float:
    """The server, its fork server and (reaped by the fork server) every worker."""
    kids = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            kids += [int(k) for k in (task / "children").read_text().split()]
        except OSError:
            pass
    return _cpu(pid) + sum(_cpu(k) for k in kids)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--traces", default=str(ROOT / "traces"))
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--only", default="")
    args = ap.parse_args(argv)
    proc = subprocess.Popen([sys.executable, "-m", "tracevm", "serve", args.traces, "--port", "0"],
                            stdout=subprocess.PIPE, text=True)
    try:
        m = re.search(r"(http://127\.0\.0\.1:\d+)/", proc.stdout.readline())
        if not m:
            print("bench_serve: the server did not start", file=sys.stderr)
            return 1
        base = m.group(1)
        files = [f["path"] for f in json.loads(_get(base, "/api/files"))["files"]
                 if args.only in f["path"]]
        print(f"{'trace':32s} {'check':>8s} {'render':>8s} {'png':>6s} {'probe':>8s}  (ms, median of {args.repeats})")
        cpu0 = time.process_time()
        for path in files:
            text = (Path(args.traces) / path).read_text()
            rows = {"check": [], "render": [], "png": [], "probe": []}
            for i in range(args.repeats + 1):
                t = time.perf_counter()
                _post(base, "/api/check", {"path": path, "text": text})
                t1 = time.perf_counter()
                r = _post(base, "/api/render", {"path": path, "text": text})
                t2 = time.perf_counter()
                _get(base, f"/api/result/{r['result']}/image/frame.png")
                t3 = time.perf_counter()
                w, h = r["size"]
                _post(base, "/api/probe", {"path": path, "text": text, "x": w // 2, "y": h // 2,
                                           "frame": r["frame"]})
                t4 = time.perf_counter()
                if i:   # the first round warms the caches
                    for k, v in zip(rows, (t1 - t, t2 - t1, t3 - t2, t4 - t3)):
                        rows[k].append(v * 1000)
            med = {k: statistics.median(v) for k, v in rows.items()}
            print(f"{path:32s} {med['check']:8.0f} {med['render']:8.0f} {med['png']:6.0f} {med['probe']:8.0f}")
        _get(base, "/api/info")
        print(f"client CPU {time.process_time() - cpu0:.2f} s; server CPU (server + workers) "
              f"{_cpu_of_tree(proc.pid):.2f} s")
    finally:
        proc.terminate()
        proc.wait(10)
    return 0


if __name__ == "__main__":
    sys.exit(main())
