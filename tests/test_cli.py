"""The command line (contract §1, §6) as a subprocess: outputs (.png/.gif/.apng, --frames),
--size, the empty trace, PNG orientation and alpha for both APIs, check with several
files, --strict, usage errors (exit 2), ``python -m tracevm`` = ``tracevm``, and every limit
with its flag."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

REPO = Path(__file__).resolve().parent.parent


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("TRACEVM_DEBUG", None)
    return env


def tracevm(*args, cwd):
    return subprocess.run([sys.executable, "-m", "tracevm", *map(str, args)], cwd=cwd, env=_env(),
                          capture_output=True, text=True, timeout=120)


def png(path) -> np.ndarray:
    """The pixels as stored: (H, W, 3) for the default RGB output, (H, W, 4) with --alpha."""
    return np.asarray(Image.open(path))


# D3D: a red rectangle over the top half, alpha 0x80, drawn in pixels (XYZRHW).
D3D_TOP = """pd3dDevice->Clear(0, NULL, D3DCLEAR_TARGET, 0x00000000, 1.0f, 0);
pd3dDevice->BeginScene();
pd3dDevice->SetRenderState(D3DRENDERSTATE_ZENABLE, FALSE);
pd3dDevice->SetTextureStageState(0, D3DTSS_COLOROP, D3DTOP_SELECTARG2);
pd3dDevice->SetTextureStageState(0, D3DTSS_ALPHAOP, D3DTOP_SELECTARG2);
D3DTLVERTEX quad[] = {
    {   0.0,   0.0, 0.5, 1.0, 0x80FF0000 },
    { 256.0,   0.0, 0.5, 1.0, 0x80FF0000 },
    {   0.0, 128.0, 0.5, 1.0, 0x80FF0000 },
    { 256.0, 128.0, 0.5, 1.0, 0x80FF0000 },
};
pd3dDevice->DrawPrimitive(D3DPT_TRIANGLESTRIP, D3DFVF_XYZRHW | D3DFVF_DIFFUSE, quad, 4, 0);
pd3dDevice->EndScene();
"""

# GL: a green quad over the top half (y > 0 in normalized device coordinates), alpha 0.5.
GL_TOP = """glClearColor(0.0, 0.0, 0.0, 0.0);
glClear(GL_COLOR_BUFFER_BIT);
glColor4ub(0, 255, 0, 128);
glBegin(GL_QUADS);
glVertex2f(-1.0, 0.0);
glVertex2f(1.0, 0.0);
glVertex2f(1.0, 1.0);
glVertex2f(-1.0, 1.0);
glEnd();
"""

# Three presented frames, each cleared to a different colour.
FRAMES = """float level[3] = { 0.25, 0.5, 1.0 };
for (int i = 0; i < 3; i++) {
    glClearColor(level[i], 0.0, 0.0, 1.0);
    glClear(GL_COLOR_BUFFER_BIT);
    SwapBuffers();
}
"""


@pytest.fixture
def work(tmp_path):
    (tmp_path / "d3d.trace").write_text(D3D_TOP)
    (tmp_path / "gl.trace").write_text(GL_TOP)
    (tmp_path / "frames.trace").write_text(FRAMES)
    (tmp_path / "empty.trace").write_text("")
    return tmp_path


def test_empty_trace_writes_a_cleared_256_png(work):
    r = tracevm("run", "empty.trace", "-o", "out.png", cwd=work)
    assert r.returncode == 0 and r.stderr == ""
    img = png(work / "out.png")
    assert img.shape == (256, 256, 3) and not img.any()      # (0,0,0): what the screen showed
    assert Image.open(work / "out.png").mode == "RGB"
    r = tracevm("run", "empty.trace", "-o", "alpha.png", "--alpha", cwd=work)
    assert r.returncode == 0 and r.stderr == ""
    img = png(work / "alpha.png")
    assert img.shape == (256, 256, 4) and not img.any()      # (0,0,0,0) with --alpha
    assert Image.open(work / "alpha.png").mode == "RGBA"


@pytest.mark.parametrize("name", ["d3d", "gl"])
def test_png_orientation_and_alpha(work, name):
    r = tracevm("run", f"{name}.trace", "-o", "out.png", cwd=work)
    assert r.returncode == 0, r.stderr
    img = png(work / "out.png")
    # what the screen showed: RGB, the framebuffer's alpha (0x80 here) is not in the file
    assert img.shape == (256, 256, 3)
    top, bottom = img[:120], img[136:]
    chan = 0 if name == "d3d" else 1
    # the first row is the top of the screen for both APIs
    assert (top[..., chan] == 255).all() and (bottom == 0).all()
    r = tracevm("run", f"{name}.trace", "-o", "alpha.png", "--alpha", cwd=work)
    assert r.returncode == 0, r.stderr
    img = png(work / "alpha.png")
    assert img.shape == (256, 256, 4)
    # with --alpha, alpha is the framebuffer's (what the draw wrote), not forced opaque
    assert (img[:120, :, chan] == 255).all() and (img[:120, :, 3] == 128).all()
    assert (img[136:] == 0).all()


def test_size_overrides_render_target_and_default_viewport(work):
    (work / "rt.trace").write_text("tvRenderTarget(64, 32);\n" + GL_TOP)
    r = tracevm("run", "rt.trace", "-o", "a.png", cwd=work)
    assert r.returncode == 0, r.stderr
    a = png(work / "a.png")
    assert a.shape == (32, 64, 3)
    assert (a[:15, :, 1] == 255).all() and (a[17:] == 0).all()
    r = tracevm("run", "rt.trace", "-o", "b.png", "--size", "40x20", cwd=work)
    assert r.returncode == 0, r.stderr
    b = png(work / "b.png")
    # the default viewport is the whole (new) target: the quad still covers the top half
    assert b.shape == (20, 40, 3)
    assert (b[:9, :, 1] == 255).all() and (b[11:] == 0).all()


def test_explicit_viewport_is_honoured(work):
    (work / "vp.trace").write_text("glViewport(0, 0, 16, 16);\n" + GL_TOP)
    r = tracevm("run", "vp.trace", "-o", "v.png", "--size", "32x32", cwd=work)
    assert r.returncode == 0, r.stderr
    v = png(work / "v.png")
    # GL's viewport origin is the bottom-left: the quad lands in rows 16..23, columns 0..15
    assert (v[16:23, :16, 1] == 255).all()
    assert not v[:16].any() and not v[:, 16:].any() and not v[24:].any()


def test_frames_gif_and_apng(work):
    r = tracevm("run", "frames.trace", "-o", "last.png", "--frames", "fr", "--size", "8x8", cwd=work)
    assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in (work / "fr").iterdir())
    assert names == ["frame_0000.png", "frame_0001.png", "frame_0002.png"]
    reds = [png(work / "fr" / n)[0, 0, 0] for n in names]
    assert reds == [64, 128, 255]
    assert png(work / "last.png")[0, 0, 0] == 255   # the last presented frame
    for ext in ("gif", "apng"):
        r = tracevm("run", "frames.trace", "-o", f"anim.{ext}", "--size", "8x8", cwd=work)
        assert r.returncode == 0, r.stderr
        im = Image.open(work / f"anim.{ext}")
        assert getattr(im, "n_frames", 1) == 3
        seen = []
        for i in range(3):
            im.seek(i)
            seen.append(np.asarray(im.convert("RGBA"))[0, 0, 0])
        assert seen[-1] == 255 and seen[0] < seen[1] < seen[2]


def test_unknown_output_type_is_a_usage_error(work):
    r = tracevm("run", "gl.trace", "-o", "out.bmp", cwd=work)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert not (work / "out.bmp").exists()


def test_check_several_files(work):
    (work / "bad.trace").write_text("glEnable(GL_BLEND);\nglEnable(GL_BLNED);\n")
    r = tracevm("check", "d3d.trace", "gl.trace", "empty.trace", cwd=work)
    assert r.returncode == 0 and r.stderr == ""
    r = tracevm("check", "d3d.trace", "bad.trace", "gl.trace", cwd=work)
    assert r.returncode == 1
    assert "bad.trace:2:10: error: unknown name 'GL_BLNED' (did you mean 'GL_BLEND'?)" in r.stderr
    assert "d3d.trace" not in r.stderr and "gl.trace:" not in r.stderr
    r = tracevm("check", "missing.trace", "gl.trace", cwd=work)
    assert r.returncode == 1 and "missing.trace" in r.stderr and "Traceback" not in r.stderr


def test_check_does_not_execute(work):
    (work / "slow.trace").write_text("int i = 0;\nwhile (1) { i++; }\nint z = 1 / 0;\n")
    r = tracevm("check", "slow.trace", cwd=work)
    assert r.returncode == 0 and r.stderr == ""


def test_strict_turns_api_warnings_into_errors(work):
    (work / "warn.trace").write_text(GL_TOP + "glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_LINEAR);\n")
    r = tracevm("run", "warn.trace", "-o", "w.png", cwd=work)
    assert r.returncode == 0 and "warn.trace:10:1: warning: GL_INVALID_ENUM" in r.stderr
    assert (work / "w.png").is_file()
    r = tracevm("run", "--strict", "warn.trace", "-o", "s.png", cwd=work)
    assert r.returncode == 1 and "warn.trace:10:1: error: GL_INVALID_ENUM" in r.stderr
    assert not (work / "s.png").exists()


@pytest.mark.parametrize("args", [
    ["run", "gl.trace", "--no-such-option"],
    ["run", "gl.trace", "--size", "12"],
    ["run", "gl.trace", "--size", "0x10"],
    ["run", "gl.trace", "--size", "axb"],
    ["run"],
    ["check"],
    ["frobnicate", "gl.trace"],
    [],
    ["run", "gl.trace", "--max-statements", "many"],
])
def test_usage_errors_exit_2(work, args):
    r = tracevm(*args, cwd=work)
    assert r.returncode == 2, (args, r.returncode, r.stderr)
    assert "Traceback" not in r.stderr and "usage:" in r.stderr


def test_python_m_tracevm_is_the_tracevm_entry_point(work):
    from tracevm import cli
    code = ("import sys; sys.argv = ['tracevm', 'run', 'gl.trace', '-o', 'entry.png']; "
            "from tracevm.cli import main; sys.exit(main())")
    a = subprocess.run([sys.executable, "-c", code], cwd=work, env=_env(), capture_output=True, text=True)
    b = tracevm("run", "gl.trace", "-o", "module.png", cwd=work)
    assert a.returncode == b.returncode == 0
    assert (png(work / "entry.png") == png(work / "module.png")).all()
    # the console script points at the same function
    import tomllib
    meta = tomllib.loads((REPO / "pyproject.toml").read_text())
    assert meta["project"]["scripts"]["tracevm"] == "tracevm.cli:main"
    assert callable(cli.main)


def test_missing_trace_file(work):
    r = tracevm("run", "nowhere.trace", "-o", "x.png", cwd=work)
    assert r.returncode == 1 and "nowhere.trace" in r.stderr and "Traceback" not in r.stderr


# ------------------------------------------------------------------ limits (contract §6)

LIMIT_CASES = {
    # flag: (trace text, the failing line, a value of the flag that lets it run)
    "--max-statements": ("int i = 0;\nwhile (i < 500) {\n    i++;\n}\n", (2, 3), "5000"),
    "--max-call-depth": ("int Down(int n) { if (n == 0) return 0; return Down(n - 1); }\nint r = Down(300);\n",
                         (1,), "400"),
    "--max-target-size": ("tvRenderTarget(300, 200);\nglClear(GL_COLOR_BUFFER_BIT);\n", (1,), "512"),
    "--max-texture-size": ("GLuint t;\nglGenTextures(1, &t);\nglBindTexture(GL_TEXTURE_2D, t);\n"
                           "glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA, 128, 64, 0, GL_RGBA, GL_UNSIGNED_BYTE, NULL);\n",
                           (4,), "256"),
    "--max-texture3d-size": ("GLuint t;\nglGenTextures(1, &t);\nglBindTexture(GL_TEXTURE_3D, t);\n"
                             "glTexImage3D(GL_TEXTURE_3D, 0, GL_LUMINANCE, 8, 8, 32, 0, GL_LUMINANCE, GL_UNSIGNED_BYTE, NULL);\n",
                             (4,), "32"),
}
LOW = {"--max-statements": "100", "--max-call-depth": "200", "--max-target-size": "256",
       "--max-texture-size": "64", "--max-texture3d-size": "16"}


@pytest.mark.parametrize("flag", sorted(LIMIT_CASES))
def test_limits_stop_at_the_statement_and_the_flag_raises_them(work, flag):
    text, lines, high = LIMIT_CASES[flag]
    (work / "lim.trace").write_text(text)
    # the default limits (or a low one) stop the run with an error naming the flag
    args = [] if flag == "--max-call-depth" else [flag, LOW[flag]]
    r = tracevm("run", "lim.trace", "-o", "lim.png", *args, cwd=work)
    assert r.returncode == 1, r.stderr
    head = r.stderr.splitlines()[0]
    assert head.startswith("lim.trace:") and ": error: " in head and flag in head, r.stderr
    assert int(head.split(":")[1]) in lines
    assert "Traceback" not in r.stderr and not (work / "lim.png").exists()
    r = tracevm("run", "lim.trace", "-o", "lim.png", flag, high, cwd=work)
    assert r.returncode == 0, r.stderr
    assert (work / "lim.png").is_file()


def test_size_over_the_target_limit(work):
    r = tracevm("run", "gl.trace", "-o", "x.png", "--size", "9000x16", cwd=work)
    assert r.returncode in (1, 2) and "--max-target-size" in r.stderr and "Traceback" not in r.stderr
    r = tracevm("run", "gl.trace", "-o", "x.png", "--size", "300x16", "--max-target-size", "256", cwd=work)
    assert r.returncode in (1, 2) and "Traceback" not in r.stderr
