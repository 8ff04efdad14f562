"""How fast tracevm reads and imports apitrace captures.

    python bench/bench_capture.py [--calls N] [--capture FILE] [--check]

Builds an N-call capture (default 1,000,000) from the corpus's real glxgears capture
(tests/captures/glxgears.trace): its first frames verbatim, then its last frame's events
repeated with the leave events renumbered -- a capture apitrace could have written of
glxgears running longer (the repeated frame defines no new signature). Then times, each
alone, with wall and CPU time (user + sys):

* ``decompress``: the Snappy container to the event stream;
* ``parse``: the event stream to calls (tracevm.capture.reader);
* ``import``: calls to trace text and arrays (tracevm.capture.importer), the whole of
  ``tracevm import`` except writing the files;
* with ``--check``, ``tracevm check`` of the imported text written to a file (the
  streaming trace front end and the checker).

``--capture FILE`` times a given capture instead of building one.
"""
from __future__ import annotations

import argparse
import os
import resource
import struct
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

import cramjam  # noqa: E402

from tracevm.capture.container import read_payload  # noqa: E402
from tracevm.capture.importer import import_payload  # noqa: E402
from tracevm.capture.reader import Call, Parser, parse  # noqa: E402

GEARS = os.path.join(ROOT, "tests", "captures", "glxgears.trace")


def _uint(v: int) -> bytes:
    out = bytearray()
    while True:
        b = v & 0x7F
        v >>= 7
        if v:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def events(payload: bytes):
    """(start, body, end, kind, call_no, name) of every event; ``body`` is where a leave
    event's details start (after its call number)."""
    p = Parser(payload)
    p.header()
    buf, out, calls = payload, [], {}
    while p.pos < len(buf):
        at = p.pos
        ev = buf[at]
        p.pos += 1
        if ev == 0:
            thread = p.uint()
            sig = p.function_sig()
            call = Call(p.next_call_no, sig, thread, at)
            p.next_call_no += 1
            p._details(call, False)
            calls[call.no] = call
            out.append((at, p.pos, p.pos, 0, call.no, sig.name))
        else:
            no = p.uint()
            body = p.pos
            p._details(calls[no], True)
            out.append((at, body, p.pos, 1, no, calls[no].name))
    return p, out


def build(n_calls: int) -> bytes:
    """An n-call capture (Snappy container) from glxgears: see the module docstring."""
    payload = read_payload(GEARS)
    p, evs = events(payload)
    swaps = [e[4] for e in evs if e[3] == 1 and e[5] == "glXSwapBuffers"]
    first, last = swaps[-2] + 1, swaps[-1]          # the calls of the last frame
    head_end = next(e[2] for e in evs if e[3] == 1 and e[4] == swaps[-1])
    template = [e for e in evs if first <= e[4] <= last]
    parts = [payload[:head_end]]
    no = last + 1
    per_frame = last - first + 1
    while no + per_frame <= n_calls:
        base = no - first
        for start, body, end, kind, cno, _ in template:
            if kind == 0:
                parts.append(payload[start:end])
            else:
                parts.append(b"\x01" + _uint(cno + base) + payload[body:end])
        no += per_frame
    stream = b"".join(parts)
    out = [b"at"]
    for i in range(0, len(stream), 1 << 20):
        block = bytes(cramjam.snappy.compress_raw(stream[i:i + (1 << 20)]))
        out.append(struct.pack("<I", len(block)) + block)
    return b"".join(out)


def timed(label, fn, count=None, unit="calls"):
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    result = fn()
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    rate = f"  {count / wall:12,.0f} {unit}/s wall, {count / cpu:12,.0f} {unit}/s CPU" if count else ""
    print(f"{label:12s} {wall:8.2f} s wall {cpu:8.2f} s CPU{rate}")
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--calls", type=int, default=1_000_000)
    ap.add_argument("--capture", help="time this capture instead of a generated one")
    ap.add_argument("--check", action="store_true", help="also time `tracevm check` of the text")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        path = args.capture
        if path is None:
            path = os.path.join(tmp, "gears-long.trace")
            data = timed("build", lambda: build(args.calls))
            with open(path, "wb") as f:
                f.write(data)
        size = os.path.getsize(path)
        payload = timed("decompress", lambda: read_payload(path))
        print(f"capture: {size:,} bytes, event stream {len(payload):,} bytes")
        n = sum(1 for _ in parse(payload))       # warm-up and the count
        timed("parse", lambda: sum(1 for _ in parse(payload)), n)
        res = timed("import", lambda: import_payload(payload, "gears-long.npz"), n)
        lines = res.text.count("\n")
        print(f"calls: {n:,}; imported text: {lines:,} lines, {len(res.text):,} bytes, "
              f"{res.frames:,} frames")
        if args.check:
            # the imported text as `tracevm check OUT.trace` reads it: the streaming front
            # end (fast path for call lines) and the checker
            import tracevm.api as tv
            out = os.path.join(tmp, "gears-long.tvtrace")
            with open(out, "w") as f:
                f.write(res.text)
            del res
            diags = timed("check file", lambda: tv.check_file(out), lines, "lines")
            errors = [d for d in diags if d.severity == "error"]
            print(f"check: {len(errors)} errors")
    print(f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:,.0f} MiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
