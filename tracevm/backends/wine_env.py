"""The Wine environment of the ``wine`` backend: finding Wine, the cross compiler and Xvfb,
building the replayer, and running a private X server and wineserver.

Everything lives under ``$XDG_CACHE_HOME/tracevm/wine`` (default ``~/.cache/tracevm/wine``):

* ``prefix/`` -- a private 64-bit ``WINEPREFIX``, created by ``wineboot -i`` on first use
  (about 7 s and 700 MB, docs/WINE_BACKEND.md has the measurement);
* ``tvreplay-<hash>.exe`` -- the replayer, compiled by ``x86_64-w64-mingw32-gcc`` from the
  package's ``backends/wine/replay.c`` the first time; the hash covers the source and the
  compiler's version, so an edited source or a new compiler rebuilds it;
* ``mesa-cache/`` -- Mesa's shader cache (wined3d generates one GLSL program per stage
  setup; a warm cache makes a second run of the same trace fast).

One :class:`WineSession` per Python process starts its own ``Xvfb`` (on a display it picks
itself, ``-displayfd``) and stops it at exit (or at :func:`shutdown`); the prefix's
``wineserver`` is started lingering (``-p10``): replayer runs reuse it, and it stops by
itself ten seconds after the last one -- never killed, since another tracevm process may be
using the same prefix.
"""
from __future__ import annotations

import atexit
import fcntl
import hashlib
import os
import resource
import shutil
import subprocess
import threading
import time
from pathlib import Path
from typing import Optional

#: where Debian puts Wine's 64-bit loader (it is not on PATH there)
_WINE_DIRS = ("/usr/lib/wine", "/usr/lib/x86_64-linux-gnu/wine", "/opt/wine-stable/bin")
_MINGW = "x86_64-w64-mingw32-gcc"
#: seconds the prefix's wineserver outlives its last client
WINESERVER_LINGER = 10
_LIBS = ("-lddraw", "-ldxguid", "-luuid", "-luser32")


class WineUnavailable(RuntimeError):
    """Wine, the cross compiler or Xvfb is missing, or the environment would not start."""


def cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "tracevm" / "wine"


def _find(names, dirs=()) -> Optional[str]:
    for name in names:
        path = shutil.which(name)
        if path:
            return path
        for d in dirs:
            p = os.path.join(d, name)
            if os.access(p, os.X_OK):
                return p
    return None


def tools() -> dict:
    """Paths of wine64, wineserver, the mingw compiler and Xvfb (None where missing)."""
    return {"wine": _find(("wine64", "wine"), _WINE_DIRS),
            "wineserver": _find(("wineserver", "wineserver64"), _WINE_DIRS),
            "cc": _find((_MINGW,)),
            "xvfb": _find(("Xvfb",))}


def wine_available() -> tuple:
    """``(ok, reason)``: whether the wine backend can run here. Never raises; does not
    start anything."""
    t = tools()
    missing = [what for what, key in (("wine64 (Debian package wine64)", "wine"),
                                      ("wineserver", "wineserver"),
                                      (f"{_MINGW} (gcc-mingw-w64-x86-64)", "cc"),
                                      ("Xvfb (xvfb)", "xvfb")) if not t[key]]
    if missing:
        return False, "missing " + ", ".join(missing)
    if not (Path(_mingw_include(t["cc"]) or "/nonexistent") / "ddraw.h").exists():
        return False, "the mingw headers lack ddraw.h (mingw-w64-x86-64-dev)"
    return True, f"{t['wine']} with {t['cc']}"


def _mingw_include(cc: str) -> Optional[str]:
    for d in ("/usr/x86_64-w64-mingw32/include", "/usr/share/mingw-w64/include"):
        if os.path.isdir(d):
            return d
    return None


class _Lock:
    """An exclusive lock file, so concurrent tracevm processes build and boot once."""

    def __init__(self, path: Path):
        self.path = path

    def __enter__(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fd = os.open(self.path, os.O_CREAT | os.O_RDWR, 0o644)
        fcntl.flock(self.fd, fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc):
        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)


def replayer_source() -> Path:
    return Path(__file__).with_name("wine") / "replay.c"


def build_replayer(cc: Optional[str] = None) -> Path:
    """The compiled replayer, building it into the cache if needed (atomic rename)."""
    cc = cc or tools()["cc"]
    if not cc:
        raise WineUnavailable(f"{_MINGW} is not installed (Debian package gcc-mingw-w64-x86-64)")
    src = replayer_source().read_bytes()
    version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout
    digest = hashlib.sha256(src + version.encode() + " ".join(_LIBS).encode()).hexdigest()[:16]
    exe = cache_dir() / f"tvreplay-{digest}.exe"
    if exe.exists():
        return exe
    with _Lock(cache_dir() / "build.lock"):
        if exe.exists():
            return exe
        tmp = exe.with_suffix(f".{os.getpid()}.tmp.exe")
        r = subprocess.run([cc, "-O2", "-Wall", "-o", str(tmp), str(replayer_source()), *_LIBS],
                           capture_output=True, text=True)
        if r.returncode != 0:
            raise WineUnavailable(f"compiling the replayer failed:\n{r.stderr.strip()}")
        os.replace(tmp, exe)
    return exe


class WineSession:
    """A private Xvfb + persistent wineserver + prefix, shared by every replayer process
    of this Python process. ``driver`` is Mesa's GALLIUM_DRIVER (llvmpipe by default)."""

    def __init__(self, driver: Optional[str] = None):
        ok, why = wine_available()
        if not ok:
            raise WineUnavailable(why)
        self.tools = tools()
        self.driver = driver or "llvmpipe"
        self.root = cache_dir()
        self.prefix = self.root / "prefix"
        self.exe = build_replayer(self.tools["cc"])
        self.xvfb: Optional[subprocess.Popen] = None
        self.display: Optional[str] = None
        self.boot_seconds: Optional[float] = None   # wall time of a first prefix boot
        self.boot_cpu_seconds: Optional[float] = None
        self._start()

    # ------------------------------------------------------------ environment
    def env(self) -> dict:
        env = {k: v for k, v in os.environ.items() if not k.startswith(("WINE", "DISPLAY"))}
        env.update({
            "WINEPREFIX": str(self.prefix),
            "WINEARCH": "win64",
            # no Mono/Gecko installers, no desktop entries
            "WINEDLLOVERRIDES": "mscoree,mshtml=;winemenubuilder.exe=d",
            # keep wined3d's errors: they are the only sign of some failures (a generated
            # shader that does not compile draws nothing and returns D3D_OK)
            "WINEDEBUG": "-all,err+d3d,err+d3d_shader",
            "DISPLAY": self.display or "",
            "LIBGL_ALWAYS_SOFTWARE": "1",
            "GALLIUM_DRIVER": self.driver,
            "MESA_SHADER_CACHE_DIR": str(self.root / "mesa-cache"),
            "MESA_GLSL_CACHE_DIR": str(self.root / "mesa-cache"),
        })
        return env

    def _start(self) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        r, w = os.pipe()
        try:
            self.xvfb = subprocess.Popen(
                [self.tools["xvfb"], "-displayfd", str(w), "-nolisten", "tcp", "-noreset",
                 "-screen", "0", "640x480x24"],
                pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        finally:
            os.close(w)
        number = b""
        deadline = time.monotonic() + 20
        while not number.endswith(b"\n"):
            if time.monotonic() > deadline or self.xvfb.poll() is not None:
                os.close(r)
                self.stop()
                raise WineUnavailable("Xvfb did not start")
            chunk = os.read(r, 16)
            if not chunk:
                break
            number += chunk
        os.close(r)
        if not number.strip():
            self.stop()
            raise WineUnavailable("Xvfb did not report its display")
        self.display = ":" + number.decode().strip()
        with _Lock(self.root / "prefix.lock"):
            if not (self.prefix / "system.reg").exists():
                self._boot_prefix()
        # keep the prefix's wineserver alive between replayer runs (-pN: it stays N seconds
        # after its last client exits, then stops by itself), so each run skips the server
        # start-up. It is never killed: another tracevm process may be using the same
        # prefix at that moment (``wineserver -k`` would end its replayers too).
        subprocess.run([self.tools["wineserver"], f"-p{WINESERVER_LINGER}"], env=self.env(),
                       check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def _boot_prefix(self) -> None:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.monotonic()
        r = subprocess.run([self.tools["wine"], "wineboot", "-i"], env=self.env(),
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, timeout=600)
        subprocess.run([self.tools["wineserver"], "-w"], env=self.env(), check=False)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        self.boot_seconds = time.monotonic() - t0
        self.boot_cpu_seconds = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        if r.returncode != 0 or not (self.prefix / "system.reg").exists():
            raise WineUnavailable(f"creating the Wine prefix {self.prefix} failed: "
                                  f"{r.stderr.strip()[-500:]}")

    def popen(self) -> subprocess.Popen:
        """Start a replayer; its stderr goes to a fresh temporary file (``proc.errfile``)."""
        import tempfile
        err = tempfile.TemporaryFile()
        proc = subprocess.Popen([self.tools["wine"], str(self.exe)], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, stderr=err, env=self.env(),
                                cwd=str(self.root))
        proc.errfile = err
        return proc

    def stop(self) -> None:
        """Stop this session's Xvfb (its replayers have closed by now); the wineserver
        stops itself WINESERVER_LINGER seconds after the last Wine process of the prefix."""
        if self.xvfb is not None:
            if self.xvfb.poll() is None:
                self.xvfb.terminate()
                try:
                    self.xvfb.wait(5)
                except subprocess.TimeoutExpired:  # pragma: no cover
                    self.xvfb.kill()
                    self.xvfb.wait()
            self.xvfb = None


_SESSION: Optional[WineSession] = None
_SESSION_LOCK = threading.Lock()


def session(driver: Optional[str] = None) -> WineSession:
    """The process's session, started on first use (a different driver restarts it)."""
    global _SESSION
    with _SESSION_LOCK:
        if _SESSION is not None and driver is not None and driver != _SESSION.driver:
            _SESSION.stop()
            _SESSION = None
        if _SESSION is None:
            _SESSION = WineSession(driver)
        return _SESSION


@atexit.register
def shutdown() -> None:
    """Stop the session's wineserver and Xvfb (also run at exit)."""
    global _SESSION
    with _SESSION_LOCK:
        if _SESSION is not None:
            _SESSION.stop()
            _SESSION = None
