"""The HTTP side of ``tracevm serve``: a Starlette application over one folder of traces.

Routes (JSON unless noted; every error is ``{"error": message}`` with a status that says
what went wrong: 400 malformed, 403 a path outside the folder, 404 missing, 409 superseded
by a newer request, 412 a save over a file changed on disk, 413 too large, 415 not JSON,
500 a worker died, 504 a time limit)::

    GET  /                              the page (static/index.html)
    GET  /static/...                    its scripts and styles (vendored, no build step)
    GET  /api/info                      folder, limits, whether the gl backend is there
    GET  /api/files                     the traces under the folder
    GET  /api/file?path=P               a trace's text
    PUT  /api/file {path, text[, base_mtime, force]}   save (atomic replace; 412 if the
                                        file changed since base_mtime, unless force)
    POST /api/check {path, text}        diagnostics (parse + static check)
    POST /api/render {path, text, frame}            run: frame, draws, state, combiner, textures
    POST /api/probe {path, text, frame, x, y}       pixel history
    POST /api/expectations {path, text}             golden entries: expected / obtained / diff
    POST /api/accept {path, key, confirm: true}     record the saved trace's render as golden
    POST /api/compare {path, text, frame}           numpy vs gl pictures and difference
    GET  /api/result/R/image/NAME.png               an image of result R (png)
    GET  /api/result/R/texture/T/L.png[?slice=Z]    texture T level L as a picture (png)
    GET  /api/result/R/texels/T/L[?slice=Z]         its texel values, float32 RGBA rows (binary)

Every job runs in a worker process (:mod:`.workers`); a request carrying ``channel``
supersedes the previous one on that channel (the page's render after each edit).
"""
from __future__ import annotations

import asyncio
import contextlib
import io
import json
import os
import secrets
from collections import OrderedDict
from dataclasses import asdict, dataclass, field
from pathlib import Path, PurePosixPath
from typing import Optional

import numpy as np
from starlette.applications import Starlette
from starlette.middleware import Middleware
from starlette.middleware.trustedhost import TrustedHostMiddleware
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from ..interp.interpreter import Limits
from .workers import JobError, WorkerLimits, WorkerPool

STATIC = Path(__file__).parent / "static"
SKIP_DIRS = {"golden", "__pycache__", "node_modules", "tracevm-test-output"}


class HTTPError(Exception):
    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status
        self.message = message


@dataclass
class ServeOptions:
    """What ``tracevm serve`` was started with. ``limits``: the interpreter's limits for
    every job (tighter than the command line's: a page re-renders on every edit);
    ``max_body``: the largest request body in bytes; ``max_files``: listing cap."""

    root: str
    limits: Limits = field(default_factory=lambda: Limits(max_statements=2_000_000,
                                                          max_target_size=2048,
                                                          max_texture_size=4096))
    worker: WorkerLimits = field(default_factory=WorkerLimits)
    slots: int = 2
    max_body: int = 2 * 1024 * 1024
    max_files: int = 2000
    hosts: tuple = ("127.0.0.1", "localhost", "[::1]", "::1")


# ---------------------------------------------------------------- paths


def safe_path(root: Path, rel, *, must_exist: bool = True, suffix: Optional[str] = ".trace") -> tuple:
    """Resolve a page-supplied relative path inside ``root``: returns ``(absolute, posix
    relative)``. Refuses (403) absolute paths, ``..``, backslashes and NUL, and anything
    whose real location -- symlinks resolved -- is outside ``root``."""
    if not isinstance(rel, str) or not rel or len(rel) > 1024:
        raise HTTPError(400, "'path' must be a non-empty string of at most 1024 characters")
    if "\x00" in rel or "\\" in rel:
        raise HTTPError(403, f"path {rel!r} is outside the served folder")
    pp = PurePosixPath(rel)
    if pp.is_absolute() or ".." in pp.parts or rel.startswith("~"):
        raise HTTPError(403, f"path {rel!r} is outside the served folder")
    full = Path(os.path.realpath(root / pp))
    if full != root and root not in full.parents:
        raise HTTPError(403, f"path {rel!r} leads outside the served folder (a symlink)")
    if suffix and full.suffix != suffix:
        raise HTTPError(403, f"path {rel!r}: only {suffix} files are served")
    if must_exist and not full.is_file():
        raise HTTPError(404, f"no such trace: {rel}")
    return full, pp.as_posix()


def list_traces(root: Path, limit: int) -> list:
    """``*.trace`` files under root, sorted, each ``{path, folder_has_expectations}``;
    hidden and output folders skipped, symlinked folders not followed."""
    out = []
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith(".") and d not in SKIP_DIRS)
        has_exp = "expectations.toml" in filenames
        for fn in sorted(filenames):
            if not fn.endswith(".trace") or fn.startswith("."):
                continue
            full = Path(dirpath) / fn
            real = Path(os.path.realpath(full))
            if root not in real.parents:
                continue   # a symlink out of the folder: not listed, not served
            out.append({"path": full.relative_to(root).as_posix(), "expectations": has_exp})
            if len(out) >= limit:
                return out
    return out


# ---------------------------------------------------------------- requests


async def read_json(request: Request, limit: int) -> dict:
    """The request body as a JSON object: 415 if not JSON, 413 past ``limit`` bytes (read
    no further than that), 400 if malformed."""
    ctype = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if ctype != "application/json":
        raise HTTPError(415, "the request body must be application/json")
    length = request.headers.get("content-length")
    if length is not None:
        if not length.isdigit():
            raise HTTPError(400, "bad Content-Length")
        if int(length) > limit:
            raise HTTPError(413, f"request body of {int(length):,} bytes is over the limit of "
                                 f"{limit:,} bytes")
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise HTTPError(413, f"request body is over the limit of {limit:,} bytes")
        chunks.append(chunk)
    try:
        doc = json.loads(b"".join(chunks).decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise HTTPError(400, f"malformed JSON: {e}")
    if not isinstance(doc, dict):
        raise HTTPError(400, "the request body must be a JSON object")
    return doc


def _str(doc: dict, key: str) -> str:
    v = doc.get(key)
    if not isinstance(v, str):
        raise HTTPError(400, f"'{key}' must be a string")
    return v


def _int(doc: dict, key: str, lo: int, hi: int, optional: bool = False) -> Optional[int]:
    v = doc.get(key)
    if v is None and optional:
        return None
    if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
        raise HTTPError(400, f"'{key}' must be an integer in {lo}..{hi}")
    return v


def _channel(doc: dict, kind: str) -> Optional[str]:
    ch = doc.get("channel")
    if ch is None:
        return None
    if not isinstance(ch, str) or not 0 < len(ch) <= 64:
        raise HTTPError(400, "'channel' must be a short string")
    return f"{kind}:{ch}"


def png_bytes(img: np.ndarray) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(img, dtype=np.uint8), "RGBA").save(buf, "PNG", compress_level=1)
    return buf.getvalue()


def texture_picture(level: np.ndarray, z: int, signed: bool) -> np.ndarray:
    """One level (4, d, h, w) float32 as (h, w, 4) uint8: row 0 of the texture at the top
    (texel t = 0, as ``probe`` and the texel readout count); signed du/dv shown as
    (v + 1) / 2 so zero is mid-grey."""
    sl = level[:, z]
    if signed:
        sl = sl.copy()
        sl[:2] = (sl[:2] + 1.0) * 0.5
    return (np.clip(sl, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8).transpose(1, 2, 0)


# ---------------------------------------------------------------- the application


class Workbench:
    """State of one server: options, the worker pool and recent results' images."""

    def __init__(self, opts: ServeOptions):
        self.opts = opts
        self.root = Path(os.path.realpath(opts.root))
        self.pool = WorkerPool(str(self.root), opts.worker, opts.slots)
        self.results: "OrderedDict[str, dict]" = OrderedDict()
        self.keep = 16
        self._gl = None

    def limits_json(self) -> dict:
        return asdict(self.opts.limits)

    def store(self, result: dict) -> str:
        rid = secrets.token_hex(8)
        self.results[rid] = {"images": result.pop("images", {}) or {},
                             "texels": result.pop("texels", {}) or {},
                             "textures": result.get("textures", [])}
        while len(self.results) > self.keep:
            self.results.popitem(last=False)
        result["result"] = rid
        result["images"] = sorted(self.results[rid]["images"])
        return rid

    async def job(self, name: str, kwargs: dict, channel: Optional[str]) -> dict:
        kwargs = dict(kwargs, limits=self.limits_json()) if name != "check" else kwargs
        res = await self.pool.run(name, kwargs, channel)
        if "images" in res or "texels" in res:
            self.store(res)
        return res

    def gl_available(self) -> tuple:
        if self._gl is None:
            try:
                from ..backends.gl_backend import gl_available
                # probed in the server once: only whether the libraries load, no context
                self._gl = gl_available("auto")
            except Exception as e:  # pragma: no cover - depends on the machine
                self._gl = (False, str(e))
        return self._gl


def _error(status: int, message: str) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status)


def _handler(fn):
    async def wrapped(request: Request):
        try:
            return await fn(request)
        except HTTPError as e:
            return _error(e.status, e.message)
        except JobError as e:
            return _error(e.status, e.message)
    return wrapped


def create_app(opts: ServeOptions) -> Starlette:
    """The Starlette application serving ``opts.root``."""
    wb = Workbench(opts)
    root = wb.root
    max_body = opts.max_body

    def check_origin(request: Request) -> None:
        # a page on another site may send simple cross-origin requests; writes must come
        # from this server's own page (the JSON content type also forces a preflight)
        origin = request.headers.get("origin")
        if origin and origin != "null":
            host = request.headers.get("host", "")
            if origin.split("://", 1)[-1] != host:
                raise HTTPError(403, "cross-origin request refused")

    async def index(request):
        return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})

    async def info(request):
        ok, why = wb.gl_available()
        return JSONResponse({"root": str(root), "name": root.name, "gl": ok, "gl_why": why,
                             "limits": wb.limits_json(), "max_body": max_body,
                             "seconds": opts.worker.seconds})

    async def files(request):
        return JSONResponse({"files": list_traces(root, opts.max_files)})

    async def get_file(request):
        full, rel = safe_path(root, request.query_params.get("path"))
        data = full.read_bytes()
        if len(data) > max_body:
            raise HTTPError(413, f"{rel} is {len(data):,} bytes, over the limit of {max_body:,}")
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError as e:
            raise HTTPError(400, f"{rel} is not UTF-8 text: {e}")
        return JSONResponse({"path": rel, "text": text, "mtime": full.stat().st_mtime})

    async def put_file(request):
        check_origin(request)
        doc = await read_json(request, max_body)
        full, rel = safe_path(root, doc.get("path"), must_exist=False)
        text = _str(doc, "text")
        if not full.parent.is_dir():
            raise HTTPError(404, f"no such folder for {rel}")
        base = doc.get("base_mtime")
        if base is not None and doc.get("force") is not True and full.exists() \
                and full.stat().st_mtime != base:
            # written by someone else since the page read it: say so rather than overwrite
            raise HTTPError(412, f"{rel} changed on disk since it was opened")
        tmp = full.with_name(f".{full.name}.tmp{os.getpid()}")
        try:
            tmp.write_text(text, encoding="utf-8", newline="")
            os.replace(tmp, full)
        finally:
            if tmp.exists():
                tmp.unlink()
        return JSONResponse({"path": rel, "saved": len(text.encode("utf-8")),
                             "mtime": full.stat().st_mtime})

    async def _trace_job(request, name: str, extra=None):
        check_origin(request)
        doc = await read_json(request, max_body)
        full, rel = safe_path(root, doc.get("path"), must_exist=False)
        kw = {"path": rel, "text": _str(doc, "text")}
        if extra:
            kw.update(extra(doc))
        return JSONResponse(await wb.job(name, kw, _channel(doc, name)))

    async def check(request):
        return await _trace_job(request, "check")

    async def render(request):
        return await _trace_job(request, "render",
                                lambda d: {"frame": _int(d, "frame", 0, 1 << 20, optional=True)})

    async def probe(request):
        return await _trace_job(request, "probe", lambda d: {
            "frame": _int(d, "frame", 0, 1 << 20, optional=True),
            "x": _int(d, "x", 0, 65535), "y": _int(d, "y", 0, 65535)})

    async def expectations(request):
        return await _trace_job(request, "expectations")

    async def compare(request):
        ok, why = wb.gl_available()
        if not ok:
            return JSONResponse({"ok": False, "available": False,
                                 "message": f"the gl backend is not available: {why}"})
        return await _trace_job(request, "compare",
                                lambda d: {"frame": _int(d, "frame", 0, 1 << 20, optional=True)})

    async def accept(request):
        check_origin(request)
        doc = await read_json(request, max_body)
        full, rel = safe_path(root, doc.get("path"))
        key = _str(doc, "key")
        if doc.get("confirm") is not True:
            raise HTTPError(400, "accepting a golden image needs \"confirm\": true")
        res = await wb.job("accept", {"path": rel, "key": key}, None)
        return JSONResponse(res, status_code=200 if res.get("ok") else 422)

    def _result(request) -> dict:
        r = wb.results.get(request.path_params["rid"])
        if r is None:
            raise HTTPError(404, "no such result (expired: results are kept for the latest requests)")
        return r

    async def image(request):
        r = _result(request)
        img = r["images"].get(request.path_params["name"])
        if img is None:
            raise HTTPError(404, "no such image")
        return Response(await asyncio.to_thread(png_bytes, img), media_type="image/png",
                        headers={"Cache-Control": "private, max-age=3600"})

    def _level(request):
        r = _result(request)
        try:
            tid, lv = int(request.path_params["tid"]), int(request.path_params["level"])
            z = int(request.query_params.get("slice", "0"))
        except ValueError:
            raise HTTPError(400, "texture, level and slice must be integers")
        arr = r["texels"].get((tid, lv))
        if arr is None:
            raise HTTPError(404, "no such texture level")
        if not 0 <= z < arr.shape[1]:
            raise HTTPError(400, f"slice must be in 0..{arr.shape[1] - 1}")
        signed = bool(r["textures"][tid].get("signed")) if tid < len(r["textures"]) else False
        return arr, z, signed

    async def texture_png(request):
        arr, z, signed = _level(request)
        pic = texture_picture(arr, z, signed)
        return Response(await asyncio.to_thread(png_bytes, pic), media_type="image/png",
                        headers={"Cache-Control": "private, max-age=3600"})

    async def texels(request):
        arr, z, _ = _level(request)
        # (h, w, 4) float32 little-endian: texel (s, t) at ((t * w) + s) * 4
        data = np.ascontiguousarray(arr[:, z].transpose(1, 2, 0), dtype="<f4").tobytes()
        return Response(data, media_type="application/octet-stream",
                        headers={"X-Width": str(arr.shape[3]), "X-Height": str(arr.shape[2]),
                                 "Cache-Control": "private, max-age=3600"})

    async def not_found(request, exc):
        return _error(getattr(exc, "status_code", 404), getattr(exc, "detail", "not found"))

    @contextlib.asynccontextmanager
    async def lifespan(app):
        await asyncio.to_thread(wb.pool.warm_up)
        yield
        wb.pool.close()

    h = _handler
    routes = [
        Route("/", index),
        Route("/api/info", h(info)),
        Route("/api/files", h(files)),
        Route("/api/file", h(get_file), methods=["GET"]),
        Route("/api/file", h(put_file), methods=["PUT"]),
        Route("/api/check", h(check), methods=["POST"]),
        Route("/api/render", h(render), methods=["POST"]),
        Route("/api/probe", h(probe), methods=["POST"]),
        Route("/api/expectations", h(expectations), methods=["POST"]),
        Route("/api/accept", h(accept), methods=["POST"]),
        Route("/api/compare", h(compare), methods=["POST"]),
        Route("/api/result/{rid}/image/{name}.png", h(image)),
        Route("/api/result/{rid}/texture/{tid}/{level}.png", h(texture_png)),
        Route("/api/result/{rid}/texels/{tid}/{level}", h(texels)),
        Mount("/static", StaticFiles(directory=str(STATIC)), name="static"),
    ]
    hosts = list(opts.hosts)
    middleware = [Middleware(TrustedHostMiddleware, allowed_hosts=hosts)]
    app = Starlette(routes=routes, middleware=middleware, lifespan=lifespan,
                    exception_handlers={404: not_found, 405: not_found})
    app.state.workbench = wb
    return app
