"""``tracevm import CAPTURE.trace -o OUT.trace``: an apitrace capture as a tracevm trace.

Writes OUT.trace and, when the capture has client arrays, indices or texels, OUT.npz beside
it (the trace loads it with ``tvLoadArray("OUT.npz", ...)``). Both are written through
temporary files, so an error leaves nothing half-written.
"""
from __future__ import annotations

import io
import os
import sys
from pathlib import Path

import numpy as np

from ..errors import TraceError


def parse_frames(text: str) -> tuple:
    """``N``, ``A-B`` or ``A-`` (frames counted from 0) -> (first, last)."""
    a, sep, b = text.partition("-")
    try:
        first = int(a)
        last = (int(b) if b else 1 << 62) if sep else first
    except ValueError:
        raise ValueError(f"'{text}' is not a frame range (N, A-B or A-)") from None
    if first < 0 or last < first:
        raise ValueError(f"'{text}' is an empty frame range")
    return first, last


def add_import_arguments(p) -> None:
    p.add_argument("capture", metavar="CAPTURE.trace", help="an apitrace capture (any container)")
    p.add_argument("-o", "--output", metavar="OUT.trace",
                   help="the trace to write (default: print it; arrays then need -o)")
    sel = p.add_mutually_exclusive_group()
    sel.add_argument("--frames", metavar="A-B", help="import frames A to B (counted from 0); the "
                     "state earlier frames set stays")
    sel.add_argument("--calls", metavar="CALLSET", help="import only these capture calls "
                     "(apitrace's call-set syntax and numbers)")
    p.add_argument("--report", action="store_true",
                   help="print the entry points with counts: imported, dropped, unsupported")
    p.add_argument("--strict", action="store_true", help="an unsupported call is an error")


def _write_atomic(path: Path, data: bytes) -> Path:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_bytes(data)
    return tmp


def cmd_import(args) -> int:
    from ..tools.callset import CallSet, CallSetError
    from .importer import import_file
    src = Path(args.capture)
    if not src.is_file():
        print(f"tracevm: error: {src}: no such file", file=sys.stderr)
        return 1
    frames = calls = None
    try:
        if args.frames:
            frames = parse_frames(args.frames)
        if args.calls:
            calls = CallSet.parse(args.calls, base_dir=Path.cwd())
    except (ValueError, CallSetError, OSError) as e:
        print(f"tracevm: error: {'--frames' if args.frames else '--calls'}: {e}", file=sys.stderr)
        return 2
    out = Path(args.output) if args.output else None
    side = (out.stem if out else src.stem) + ".npz"
    try:
        res = import_file(src, side_name=side, calls=calls, frames=frames, strict=args.strict)
    except TraceError as e:
        for d in e.diagnostics:
            print(d.format(), file=sys.stderr)
        return 1
    for w in res.warnings:
        print(w.format(str(src)), file=sys.stderr)
    if out is None:
        if res.arrays:
            print(f"tracevm: error: {src}: the capture has {len(res.arrays)} arrays for a side "
                  f"file; write the trace with -o OUT.trace", file=sys.stderr)
            return 2
        sys.stdout.write(res.text)
    else:
        temps = []
        try:
            temps.append((_write_atomic(out, res.text.encode("utf-8")), out))
            if res.arrays:
                buf = io.BytesIO()
                np.savez_compressed(buf, **res.arrays)
                npz = out.with_name(side)
                temps.append((_write_atomic(npz, buf.getvalue()), npz))
            for tmp, final in temps:
                os.replace(tmp, final)
        except OSError as e:
            print(f"tracevm: error: cannot write {out}: {e.strerror or e}", file=sys.stderr)
            return 1
        finally:
            for tmp, _ in temps:
                if tmp.exists():
                    tmp.unlink()
    if args.report:
        sys.stderr.write(res.report()) if out is None else sys.stdout.write(res.report())
    return 0
