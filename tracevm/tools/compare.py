"""``tracevm compare``: render one trace with two backends (numpy and gl by default) and
compare the pictures.

The comparison covers all four channels of every presented frame (or the final framebuffer
when the trace never presents). It reports the per-channel maximum absolute difference,
the share of pixels whose every channel is within the tolerance, and where the largest
difference is; it writes a diff image; the exit status is 1 when any pixel is over the
tolerance.

Diff image (H, W, 4) uint8: pixels equal on both sides are the first image's grey level at
a quarter brightness; pixels that differ but stay within the tolerance are blue
(brighter = larger); pixels over the tolerance are red, from 128 up to 255 with the size
of the difference. Alpha is 255.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from typing import Optional

import numpy as np


@dataclass
class CompareReport:
    """The comparison of two renders.

    max_diff: per-channel (R, G, B, A) maximum absolute difference, 0-255.
    within: share of pixels (0..1) whose every channel differs by <= tolerance.
    over: number of pixels over the tolerance. worst: (x, y) of the largest difference
    (top-left origin), with ``worst_a`` / ``worst_b`` the two RGBA values there.
    diff: (H, W, 4) uint8 diff image (module docstring). frame: index of the compared frame
    that holds the worst difference (None for a single image). names / renderers: the
    backends compared."""

    tolerance: int
    max_diff: tuple
    within: float
    over: int
    pixels: int
    worst: tuple
    worst_a: tuple
    worst_b: tuple
    diff: np.ndarray
    frame: Optional[int] = None
    frames: int = 1
    names: tuple = ("a", "b")
    renderers: tuple = ("", "")
    shape: tuple = (0, 0)
    notes: list = field(default_factory=list)

    # frames over the tolerance that the wine backend attributes to known wined3d
    # defects (tracevm.backends.wine_defects): frame index -> the limitation lines
    limitations: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return self.over == 0 and not self.notes

    @property
    def explained(self) -> bool:
        """Every frame over the tolerance hit a documented wined3d limitation."""
        return not self.passed and not self.notes and bool(self.limitations) and \
            self.unexplained_over == 0

    unexplained_over: int = 0
    alpha_note: str = ""


def compare_images(a, b, tolerance: int) -> CompareReport:
    """Compare two (H, W, 4) uint8 images; ``tolerance`` is the largest allowed absolute
    difference per channel (0-255)."""
    a = np.asarray(a)
    b = np.asarray(b)
    if a.shape != b.shape or a.ndim != 3 or a.shape[2] != 4:
        raise ValueError(f"images differ in shape: {a.shape} vs {b.shape}")
    tolerance = int(tolerance)
    d = np.abs(a.astype(np.int16) - b.astype(np.int16))
    per_pixel = d.max(axis=2)
    max_diff = tuple(int(v) for v in d.reshape(-1, 4).max(axis=0)) if d.size else (0, 0, 0, 0)
    over_mask = per_pixel > tolerance
    h, w = per_pixel.shape
    flat = int(np.argmax(per_pixel)) if per_pixel.size else 0
    y, x = divmod(flat, max(w, 1))
    grey = (a[..., :3].astype(np.float32) @ np.float32([0.299, 0.587, 0.114])) * 0.25
    diff = np.zeros((h, w, 4), np.uint8)
    diff[..., 0] = diff[..., 1] = diff[..., 2] = grey.astype(np.uint8)
    small = (per_pixel > 0) & ~over_mask
    diff[small] = (0, 0, 0, 0)
    diff[..., 2][small] = np.minimum(96 + per_pixel[small] * 32, 255).astype(np.uint8)
    diff[over_mask] = (0, 0, 0, 0)
    diff[..., 0][over_mask] = np.minimum(128 + per_pixel[over_mask], 255).astype(np.uint8)
    diff[..., 3] = 255
    n = h * w
    over = int(over_mask.sum())
    return CompareReport(tolerance=tolerance, max_diff=max_diff,
                         within=(n - over) / n if n else 1.0, over=over, pixels=n,
                         worst=(int(x), int(y)),
                         worst_a=tuple(int(v) for v in a[y, x]) if n else (),
                         worst_b=tuple(int(v) for v in b[y, x]) if n else (),
                         diff=diff, shape=(w, h))


def _opaque(img):
    out = np.array(img, copy=True)
    out[..., 3] = 255
    return out


def _frames(result) -> list:
    return list(result.frames) if result.frames else [result.image]


def run_compare(trace_path, backends=("numpy", "gl"), tolerance: int = 2, size=None,
                diff_path: Optional[str] = None, gl_platform: str = "auto",
                gl_driver: Optional[str] = None) -> tuple:
    """Render ``trace_path`` (a path or a Trace) with both backends and compare every frame.
    Returns ``(CompareReport, exit_code)``: 0 within tolerance, 1 over it (or the frame
    counts differ). Trace errors propagate as :class:`tracevm.errors.TraceError`."""
    import tracevm.api as tv

    if len(backends) != 2:
        raise ValueError("compare needs exactly two backends")
    trace = trace_path if isinstance(trace_path, tv.Trace) else tv.load(trace_path)
    results, reports, no_alpha = [], [], []
    for name in backends:
        if name == "wine":
            # keep the backend to read what Wine said about each frame
            be = tv.make_backend("wine", gl_driver=gl_driver)
            try:
                results.append(tv.run(trace, size=size, backend=be))
            finally:
                be.close()
            reports.append(be.frame_reports)
            if not be.compares_alpha:
                no_alpha.append(name)
        else:
            results.append(tv.run(trace, size=size, backend=name, gl_platform=gl_platform,
                                  gl_driver=gl_driver))
            reports.append(None)
    fa, fb = _frames(results[0]), _frames(results[1])
    notes = []
    if no_alpha:
        # an X8R8G8B8 target keeps no alpha
        fa = [_opaque(f) for f in fa]
        fb = [_opaque(f) for f in fb]
    if len(fa) != len(fb):
        notes.append(f"frame counts differ: {backends[0]} {len(fa)}, {backends[1]} {len(fb)}")
    worst = None
    limitations, unexplained = {}, 0
    for i, (ia, ib) in enumerate(zip(fa, fb)):
        rep = compare_images(ia, ib, tolerance)
        rep.frame = i if len(fa) > 1 else None
        known = [line for r in reports if r is not None and i < len(r) for line in r[i].describe()
                 if line.startswith("wined3d limitation")]
        if rep.over:
            if known:
                limitations[i] = known
            else:
                unexplained += rep.over
        key = (max(rep.max_diff), rep.over)
        if worst is None or key > (max(worst.max_diff), worst.over):
            worst = rep
    if worst is None:   # no frames on one side
        worst = compare_images(np.zeros((1, 1, 4), np.uint8), np.zeros((1, 1, 4), np.uint8), tolerance)
    worst.frames = min(len(fa), len(fb))
    worst.names = tuple(backends)
    worst.renderers = tuple(str(r.renderer) for r in results)
    worst.notes = notes
    worst.limitations = limitations
    if no_alpha:
        worst.alpha_note = "alpha not compared: the wine target is X8R8G8B8"
    worst.unexplained_over = unexplained
    for r in reports:
        # Wine's errors (err:d3d) count whether or not pixels differ; in a frame with a
        # known defect they are its evidence, elsewhere a failure
        for i, fr in enumerate(r or ()):
            for e in fr.errors:
                if fr.limitations:
                    limitations.setdefault(i, [line for line in fr.describe()
                                               if line.startswith("wined3d")])
                    limitations[i].append(f"wine: {e}")
                else:
                    notes.append(f"frame {i}: wine: {e}")
    if diff_path:
        from .imagecmp import save_png
        save_png(str(diff_path), worst.diff)
    return worst, (0 if worst.passed or worst.explained else 1)


def format_report(report: CompareReport) -> str:
    """Human-readable summary (several lines, no trailing newline)."""
    a, b = report.names
    ra, rb = report.renderers
    w, h = report.shape
    lines = [f"compare: {a} ({ra}) vs {b} ({rb}), {w}x{h}, tolerance {report.tolerance}"]
    if report.frame is not None:
        lines.append(f"frames compared: {report.frames}; worst is frame {report.frame}")
    lines.append("max |difference| per channel: " + "  ".join(
        f"{c} {v}" for c, v in zip("RGBA", report.max_diff)))
    lines.append(f"within tolerance: {100.0 * report.within:.2f}% of {report.pixels} pixels "
                 f"({report.over} over)")
    x, y = report.worst
    if max(report.max_diff) > 0:
        lines.append(f"largest difference at (x={x}, y={y}): {a} {report.worst_a} vs {b} {report.worst_b}")
    if report.alpha_note:
        lines.append(report.alpha_note)
    for note in report.notes:
        lines.append(f"note: {note}")
    for i, known in sorted(report.limitations.items()):
        for line in known:
            lines.append(f"frame {i}: {line}")
    if report.passed:
        lines.append("result: PASS")
    elif report.explained:
        lines.append("result: DIFFERS where wined3d limitation(s) apply (see above); no "
                     "other difference")
    else:
        lines.append("result: FAIL (over tolerance)")
    return "\n".join(lines)


# ------------------------------------------------------------------ command line
def add_compare_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``tracevm compare``."""
    if not any(a.dest == "trace" for a in parser._actions):
        parser.add_argument("trace", metavar="TRACE")
    parser.add_argument("--backends", default="numpy,gl", metavar="A,B",
                        help="the two backends to compare (default numpy,gl)")
    parser.add_argument("--tolerance", type=int, default=2, metavar="N",
                        help="largest allowed per-channel difference, 0-255 (default 2)")
    parser.add_argument("--diff", default=None, metavar="PNG", help="write the diff image here")
    if "--size" not in parser._option_string_actions:
        parser.add_argument("--size", default=None, metavar="WxH")
    if "--gl-platform" not in parser._option_string_actions:
        parser.add_argument("--gl-platform", default="auto", choices=("auto", "egl", "osmesa"))
    if "--gl-driver" not in parser._option_string_actions:
        parser.add_argument("--gl-driver", default=None, metavar="NAME",
                            help="Mesa gallium driver (GALLIUM_DRIVER), e.g. softpipe or llvmpipe")


def cmd_compare(args: argparse.Namespace) -> int:
    """``tracevm compare``: 0 within tolerance, 1 over it or on a trace error, 2 on bad
    options."""
    from ..errors import TraceError

    backends = tuple(s.strip() for s in str(args.backends).split(",") if s.strip())
    size = getattr(args, "size", None)
    try:
        if len(backends) != 2:
            raise ValueError(f"--backends needs two names, got {args.backends!r}")
        if not 0 <= args.tolerance <= 255:
            raise ValueError("--tolerance must be 0..255")
        if isinstance(size, str):
            ws, hs = size.lower().split("x")
            size = (int(ws), int(hs))
            if size[0] <= 0 or size[1] <= 0:
                raise ValueError("--size must be positive")
    except ValueError as e:
        print(f"tracevm compare: error: {e}", file=sys.stderr)
        return 2
    try:
        report, code = run_compare(args.trace, backends, args.tolerance, size, args.diff,
                                   gl_platform=getattr(args, "gl_platform", "auto") or "auto",
                                   gl_driver=getattr(args, "gl_driver", None))
    except TraceError as e:
        for d in e.diagnostics:
            print(d.format(), file=sys.stderr)
        return 1
    print(format_report(report))
    return code
