"""Golden-suite speed: ``tracevm test -j 1`` against ``-j N`` over a suite of >= 200 traces,
and a re-run served by the result cache.

    python bench/suite_bench.py [--copies 19] [--jobs 2] [--repeat 1] [--keep DIR]

The suite is the project's traces (``traces/*.trace``), each copied ``--copies`` times
under its own name (11 traces x 19 = 209), recorded once with ``--update --add``. Each
timed run is a fresh ``python -m tracevm test`` process with ``--no-cache`` (so everything
renders), ``-q``; wall time is measured around the process and CPU time is its
``RUSAGE_CHILDREN`` user+sys (the worker processes included). The last line re-runs with
the cache on (every trace from the cache). Prints a small table; ``--json FILE`` writes it.
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def make_suite(folder: str, copies: int) -> int:
    os.makedirs(folder, exist_ok=True)
    n = 0
    for src in sorted(glob.glob(os.path.join(ROOT, "traces", "*.trace"))):
        stem = os.path.splitext(os.path.basename(src))[0]
        for k in range(copies):
            shutil.copy(src, os.path.join(folder, f"{stem}_{k:02d}.trace"))
            n += 1
    return n


def timed(args: list, cwd: str) -> tuple:
    """(wall s, cpu s, exit status, stdout) of one tracevm process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, "-m", "tracevm", *args], cwd=cwd, capture_output=True,
                       text=True, env=dict(os.environ, PYTHONPATH=ROOT))
    wall = time.monotonic() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, p.returncode, p.stdout.strip().splitlines()[-1] if p.stdout.strip() else p.stderr


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--copies", type=int, default=19, help="copies of each project trace (default 19)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes of the parallel run (default 2)")
    ap.add_argument("--repeat", type=int, default=1, help="runs of each configuration; the median is shown")
    ap.add_argument("--keep", default=None, metavar="DIR", help="build the suite in DIR and keep it")
    ap.add_argument("--json", default=None, metavar="FILE")
    a = ap.parse_args(argv)
    work = a.keep or tempfile.mkdtemp(prefix="tracevm-suite-bench-")
    try:
        n = make_suite(os.path.join(work, "suite"), a.copies)
        wall, cpu, rc, line = timed(["test", "suite", "--update", "--add", "-q", "-j", str(a.jobs),
                                     "--no-cache", "--cache-dir", "cache"], work)
        if rc != 0:
            print(f"recording the suite failed: {line}", file=sys.stderr)
            return 1
        rows = {}
        for label, jobs in (("-j 1", 1), (f"-j {a.jobs}", a.jobs)):
            runs = [timed(["test", "suite", "-q", "-j", str(jobs), "--no-cache", "--cache-dir", "cache"], work)
                    for _ in range(a.repeat)]
            if any(r[2] != 0 for r in runs):
                print(f"{label}: the suite did not pass: {runs[0][3]}", file=sys.stderr)
                return 1
            rows[label] = {"wall_s": statistics.median(r[0] for r in runs),
                           "cpu_s": statistics.median(r[1] for r in runs), "summary": runs[-1][3]}
        cw, cc, crc, cline = timed(["test", "suite", "-q", "-j", str(a.jobs), "--cache-dir", "cache"], work)
        rows["cached"] = {"wall_s": cw, "cpu_s": cc, "summary": cline}
        serial, par = rows["-j 1"], rows[f"-j {a.jobs}"]
        print(f"suite: {n} traces (the project's {n // a.copies} x {a.copies}), {os.cpu_count()} cores, "
              f"load average {os.getloadavg()[0]:.2f} at the end")
        print(f"{'run':14s} {'wall s':>8s} {'CPU s':>8s}")
        for label, r in rows.items():
            print(f"{'tracevm test ' + label if label != 'cached' else 'cache re-run':14s} "
                  f"{r['wall_s']:8.2f} {r['cpu_s']:8.2f}")
        speed = serial["wall_s"] / par["wall_s"]
        print(f"speed-up -j {a.jobs} vs -j 1: {speed:.2f}x wall "
              f"(CPU {par['cpu_s'] / serial['cpu_s']:.2f}x of the serial run's)")
        print(f"cache re-run: {cline}")
        if a.json:
            with open(a.json, "w") as f:
                json.dump({"traces": n, "rows": rows, "speedup": speed}, f, indent=1)
    finally:
        if not a.keep:
            shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
