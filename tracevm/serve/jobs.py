"""What one worker process of ``tracevm serve`` computes: check, render, probe, golden
expectations, accept-as-golden and the gl comparison of one trace text.

Every job runs in a process of its own (:mod:`.workers`), with the folder's confinement set
(:mod:`tracevm.confine`) and the working directory at the served root, so span file names
are root-relative paths. Each function takes plain keyword data and returns a plain dict
(numpy arrays allowed: the result is pickled back to the server). The work itself is done
by the tools' Python APIs -- ``tracevm.api``, ``tools.statedump``, ``tools.explain``,
``tools.probe``, ``tools.golden``, ``tools.compare`` -- nothing is re-implemented here.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

import numpy as np

from .. import api
from ..errors import Diagnostic, TraceError
from ..interp.interpreter import Limits

#: Framebuffer copies kept for the draw scrubber of one frame, at most (bytes): beyond it
#: the later draws of that frame are listed without a picture.
MAX_CAPTURE_BYTES = 192 * 1024 * 1024


def diag_json(d: Diagnostic) -> dict:
    """A diagnostic as the page shows it: position (1-based) and the formatted text."""
    sp = d.span
    out = {"severity": d.severity, "message": d.message, "text": d.format(),
           "file": None, "line": 0, "col": 0, "end_line": 0, "end_col": 0}
    if sp is not None:
        out.update(file=sp.file, line=sp.line, col=sp.col,
                   end_line=sp.end_line or sp.line, end_col=sp.end_col or sp.col + 1)
    return out


def _trace(path: str, text: str) -> api.Trace:
    """Parse the editor's text as the file ``path`` (root-relative, cwd = root)."""
    return api.loads(text, name=path, base_dir=Path(path).parent if Path(path).parent.parts else Path("."))


def _limits(lim: dict) -> Limits:
    return Limits(**lim) if lim else Limits()


def _errors(e: TraceError) -> dict:
    return {"ok": False, "diagnostics": [diag_json(d) for d in e.diagnostics],
            "warnings": [diag_json(d) for d in getattr(e, "warnings", [])]}


# ---------------------------------------------------------------- check


def check(path: str, text: str, **_) -> dict:
    """Parse and check statically: ``{"ok", "diagnostics", "api"}``."""
    try:
        tr = _trace(path, text)
    except TraceError as e:
        return _errors(e)
    diags = api.check(tr)
    return {"ok": not any(d.severity == "error" for d in diags), "api": tr.api,
            "diagnostics": [diag_json(d) for d in diags]}


# ---------------------------------------------------------------- render


class _Recorder:
    """Observer: every draw's call, name, position and frame; for the wanted frame also the
    framebuffer after each draw, the state at it (``dump --state``) and its DrawCall (for
    ``explain`` and the bound textures). ``wanted`` None means the last presented frame."""

    def __init__(self, wanted: Optional[int]):
        from ..tools.statedump import StateCollector

        self.wanted = wanted
        self.frame = 0
        self.draws: list = []        # light records of every draw
        self.cur: list = []          # heavy records of the frame being drawn
        self.kept: Optional[list] = None
        self.last_done: list = []
        self.bytes = 0
        self.states = StateCollector(None)   # dump --state at every draw
        self._after: Optional[dict] = None

    def _heavy_wanted(self) -> bool:
        return self.wanted is None or self.wanted == self.frame

    def on_draw(self, call_no, draw, device):
        rec = {"index": len(self.draws), "call": call_no, "name": "", "frame": self.frame,
               "span": str(draw.span) if draw.span is not None else None,
               "line": getattr(draw.span, "line", 0) or 0,
               "file": getattr(draw.span, "file", None)}
        self.draws.append(rec)
        if not self._heavy_wanted() or self.kept is not None:
            self._after = None
            self.states.draws += 1
            return
        n_before = len(self.states.snapshots)
        self.states.frame = self.frame
        self.states.on_draw(call_no, draw, device)
        snap = self.states.snapshots[n_before] if len(self.states.snapshots) > n_before else None
        del self.states.snapshots[:]   # only the one just taken is needed
        self.states._pending.clear()
        heavy = {"rec": rec, "draw": draw, "snap": snap, "image": None}
        self.cur.append(heavy)
        self._after = heavy

    def on_call(self, call_no, name, args, span, device):
        if self.draws and self.draws[-1]["call"] == call_no and not self.draws[-1]["name"]:
            self.draws[-1]["name"] = name
        h = self._after
        if h is not None and h["rec"]["call"] == call_no:
            h["rec"]["name"] = name
            if h["snap"] is not None:
                h["snap"].name = name
            img = np.array(device.backend.read(), dtype=np.uint8, copy=True)
            if self.bytes + img.nbytes <= MAX_CAPTURE_BYTES:
                h["image"] = img
                self.bytes += img.nbytes
            self._after = None

    def on_frame(self, frame_no, call_no, image):
        if self.kept is None:
            if self.wanted == frame_no:
                self.kept = self.cur
            elif self.wanted is None:
                # keep the frame just finished until a later one replaces it: at most two
                # frames of captures are held, within MAX_CAPTURE_BYTES
                self.last_done = self.cur
                self.bytes = sum(h["image"].nbytes for h in self.cur if h["image"] is not None)
            self.cur = []
        self.frame = frame_no + 1

    def result(self, presented: int) -> list:
        if self.kept is not None:
            return self.kept
        if self.wanted is None:
            return self.last_done if presented else self.cur
        return []


def _textures(heavy: list) -> tuple:
    """The distinct textures bound at the kept draws: (descriptions, arrays), and per draw
    the list of ``(unit, texture id)`` it reads."""
    ids: dict = {}
    descs: list = []
    arrays: dict = {}
    per_draw: list = []
    for h in heavy:
        draw = h["draw"]
        used = []
        for u in sorted(draw.program.units_used()):
            unit = draw.units[u] if u < len(draw.units) else None
            tex = getattr(unit, "texture", None)
            if tex is None:
                continue
            key = id(tex)
            if key not in ids:
                tid = len(descs)
                ids[key] = tid
                descs.append({"id": tid, "name": tex.name or f"texture {tid}",
                              "describe": tex.describe(), "format": tex.format or tex.base_format,
                              "base_format": tex.base_format, "signed": bool(tex.is_bump),
                              "levels": [{"level": i, "width": int(l.shape[3]), "height": int(l.shape[2]),
                                          "depth": int(l.shape[1])} for i, l in enumerate(tex.levels)]})
                for i, lv in enumerate(tex.levels):
                    arrays[(tid, i)] = np.ascontiguousarray(lv, dtype=np.float32)
            used.append({"unit": u, "texture": ids[key],
                         "filter": f"{unit.min_filter}/{unit.mag_filter}, mip {unit.mip_filter}",
                         "address": "/".join(unit.address[:2])})
        per_draw.append(used)
    return descs, arrays, per_draw


def render(path: str, text: str, frame: Optional[int] = None, size=None, limits=None,
           strict: bool = False, **_) -> dict:
    """Run the trace; return the diagnostics, the frame count, every draw, and for the
    selected frame: its image, the framebuffer after each of its draws, the state and the
    combiner (equations and SVG picture) at each, and the bound textures' levels."""
    from ..tools.explain import build_layout, draw_heading, explain_draw, render_svg
    from ..tools.statedump import format_snapshot

    try:
        tr = _trace(path, text)
    except TraceError as e:
        return _errors(e)
    diags = api.check(tr)
    if any(d.severity == "error" for d in diags):
        return {"ok": False, "diagnostics": [diag_json(d) for d in diags], "warnings": []}
    rec = _Recorder(frame)
    try:
        res = api.run(tr, size=tuple(size) if size else None, strict=strict,
                      limits=_limits(limits), observer=rec)
    except TraceError as e:
        out = _errors(e)
        out["diagnostics"] = [diag_json(d) for d in diags] + out["diagnostics"]
        return out
    nframes = len(res.frames)
    if frame is not None and not 0 <= frame < max(nframes, 1):
        # the edit removed that frame: show the last one instead (a second run, rare)
        return render(path, text, None, size, limits, strict)
    heavy = rec.result(nframes)
    if frame is None:
        frame = nframes - 1 if nframes else None
    image = np.asarray(res.frames[frame] if frame is not None and nframes else res.image, dtype=np.uint8)
    descs, arrays, per_draw = _textures(heavy)
    draws_out = []
    images = {"frame": image}
    for k, (h, used) in enumerate(zip(heavy, per_draw)):
        d = h["draw"]
        r = dict(h["rec"])
        r["state"] = format_snapshot(h["snap"]) if h["snap"] is not None else ""
        r["explain"] = [draw_heading(d, r["name"])] + ["  " + ln for ln in explain_draw(d)]
        title = f"{os.path.basename(path)}: draw at call {d.call_no} ({r['name'] or 'draw'}, line {r['line']})"
        r["svg"] = render_svg(build_layout(d.program, d.raster, d.api, title, d.units))
        r["textures"] = used
        r["has_image"] = h["image"] is not None
        if h["image"] is not None:
            images[f"draw{k}"] = h["image"]
        draws_out.append(r)
    return {"ok": True, "api": res.api, "renderer": res.renderer,
            "diagnostics": [diag_json(d) for d in diags],
            "warnings": [diag_json(d) for d in res.warnings],
            "frames": nframes, "frame": frame, "size": [int(image.shape[1]), int(image.shape[0])],
            "calls": res.call_count, "draw_count": res.draw_count,
            "all_draws": rec.draws, "draws": draws_out, "textures": descs,
            "images": images, "texels": arrays}


# ---------------------------------------------------------------- probe


def probe(path: str, text: str, x: int, y: int, frame: Optional[int] = None, size=None,
          limits=None, **_) -> dict:
    """The pixel history (``tracevm probe``) as text and as JSON."""
    from ..tools.probe import format_report, run_probe

    try:
        tr = _trace(path, text)
        rep = run_probe(tr, int(x), int(y), frame=frame, size=tuple(size) if size else None,
                        limits=_limits(limits))
    except TraceError as e:
        return _errors(e)
    except ValueError as e:
        return {"ok": False, "diagnostics": [], "message": str(e)}
    rep.trace = path   # run_probe names the trace by str(); the page names it by its path
    return {"ok": True, "text": format_report(rep),
            "final": list(rep.final), "writer": rep.writer, "draws": rep.draws,
            "json": rep.to_json()}


# ---------------------------------------------------------------- golden expectations


def _entries(path: str):
    """The folder's Expectations and this trace's entries (or None when it has none)."""
    from ..tools.golden import Expectations

    folder, name = os.path.split(path)
    if not _inside_root(os.path.join(folder or ".", golden_name())):
        raise OSError(f"{os.path.join(folder, golden_name())} leads outside the served folder")
    ex = Expectations.load(folder or ".")
    if not ex.has(name):
        return ex, name, None
    return ex, name, ex.entries(name)


def golden_name() -> str:
    from ..tools.golden import EXPECTATIONS_NAME

    return EXPECTATIONS_NAME


def _inside_root(p: str) -> bool:
    from .. import confine

    return not confine.outside(os.path.abspath(p))


def expectations(path: str, text: str, limits=None, **_) -> dict:
    """Check the editor's text against the trace's golden entries: for each, the status and
    message (``tracevm test``) and the expected, obtained and diff images."""
    from ..tools import golden, imagecmp

    try:
        ex, name, entries = _entries(path)
    except (golden.ExpectationsError, OSError) as e:
        return {"ok": False, "message": str(e), "entries": []}
    if entries is None:
        return {"ok": True, "entries": [], "message": f"{name} has no entry in "
                f"{os.path.join(os.path.dirname(path), golden.EXPECTATIONS_NAME)}"}
    opts = ex.options(name)
    runnable = [e for e in entries if e.skip is None]
    out, images = [], {}
    try:
        tr = _trace(path, text)
        rendered = golden.render_keys(tr, [e.key for e in runnable], size=opts["size"],
                                      backend=opts["backend"], limits=_limits(limits))
    except TraceError as e:
        return dict(_errors(e), entries=[])
    except LookupError as e:
        return {"ok": False, "message": str(e.args[0]), "entries": []}
    for i, en in enumerate(entries):
        row = {"key": en.key, "mode": en.mode, "limit": en.limit, "golden": os.path.relpath(en.golden),
               "skip": en.skip, "broken": en.broken}
        if en.skip is not None:
            row.update(status="skip", message=en.skip)
            out.append(row)
            continue
        if not _inside_root(en.golden):
            row.update(status="error", message=f"golden {en.golden} is outside the served folder")
            out.append(row)
            continue
        o = golden.apply_labels(golden.check_image(en, rendered[en.key]))
        row.update(status=o.status, message=o.message)
        images[f"obtained{i}"] = np.asarray(o.obtained, dtype=np.uint8)
        if o.expected is not None:
            images[f"expected{i}"] = np.asarray(o.expected, dtype=np.uint8)
            lim = int(en.limit or 0) if en.mode == "max_abs" else 0
            images[f"diff{i}"] = imagecmp.diff_image(o.obtained, o.expected, lim)
        row["images"] = [k for k in ("expected", "obtained", "diff") if f"{k}{i}" in images]
        out.append(row)
    return {"ok": True, "entries": out, "images": images}


def accept(path: str, key: str, limits=None, **_) -> dict:
    """``tracevm test --update`` for one entry: render the trace *as saved on disk* and record
    the image as its golden (PNG, and the sha256 of an exact entry), in place."""
    from ..tools import golden

    try:
        ex, name, entries = _entries(path)
    except (golden.ExpectationsError, OSError) as e:
        return {"ok": False, "message": str(e)}
    match = [e for e in (entries or []) if e.key == key]
    if not match:
        return {"ok": False, "message": f"{name} has no expectation {key!r}"}
    en = match[0]
    if not _inside_root(en.golden) or not _inside_root(ex.path):
        return {"ok": False, "message": f"golden {en.golden} is outside the served folder"}
    opts = ex.options(name)
    try:
        img = golden.render_keys(path, [key], size=opts["size"], backend=opts["backend"],
                                 limits=_limits(limits))[key]
    except TraceError as e:
        return dict(_errors(e), message="the saved trace does not run")
    except LookupError as e:
        return {"ok": False, "message": str(e.args[0])}
    changed = ex.record(en, img)
    ex.save()
    return {"ok": True, "changed": changed, "golden": os.path.relpath(en.golden),
            "sha256": en.sha256}


# ---------------------------------------------------------------- compare with Mesa


def compare(path: str, text: str, frame: Optional[int] = None, size=None, limits=None,
            tolerance: int = 2, **_) -> dict:
    """Render with numpy and gl as ``tracevm compare`` does (the numpy side records which
    pixels lines and points wrote, judged apart) and return the whole trace's report with
    both pictures of the selected frame and that frame's difference image."""
    from ..backends.gl_backend import gl_available
    from ..tools.compare import (DEFAULT_ALLOW_SHARE, LineCoverageBackend, compare_images,
                                 compare_results, format_report)

    ok, why = gl_available("auto")
    if not ok:
        return {"ok": False, "available": False, "message": f"the gl backend is not available: {why}"}
    try:
        tr = _trace(path, text)
        cover = LineCoverageBackend()
        kw = dict(size=tuple(size) if size else None, limits=_limits(limits))
        runs = [api.run(tr, backend=cover, **kw), api.run(tr, backend="gl", **kw)]
    except TraceError as e:
        return dict(_errors(e), available=True)
    whole = compare_results(runs[0], runs[1], tolerance, names=("numpy", "gl"), coverage=cover)
    fa = list(runs[0].frames) or [runs[0].image]
    fb = list(runs[1].frames) or [runs[1].image]
    f = frame if frame is not None and 0 <= frame < min(len(fa), len(fb)) else min(len(fa), len(fb)) - 1
    a, b = np.asarray(fa[f], dtype=np.uint8), np.asarray(fb[f], dtype=np.uint8)
    if a.shape != b.shape:
        return {"ok": False, "available": True, "message": f"sizes differ: {a.shape} vs {b.shape}"}
    rep = compare_images(a, b, tolerance, allow=DEFAULT_ALLOW_SHARE, lines=cover.mask_of(fa[f]))
    return {"ok": True, "available": True, "passed": whole.passed, "frame_passed": rep.frame_passed,
            "report": format_report(whole), "renderer": str(runs[1].renderer), "frame": f,
            "images": {"numpy": a, "gl": b, "diff": rep.diff}}


JOBS = {"check": check, "render": render, "probe": probe, "expectations": expectations,
        "accept": accept, "compare": compare}
