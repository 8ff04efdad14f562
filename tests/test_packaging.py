"""Packaging: a non-editable ``pip install .`` into a fresh venv works, the grammar files are
installed with the package, and the installed ``tracevm`` console script checks and runs a
trace from another directory. Kept fast: the venv sees the environment's site-packages
(numpy, lark, ... are not reinstalled) and pip neither resolves dependencies nor builds in
isolation."""
from __future__ import annotations

import importlib.util
import os
import shutil
import site
import subprocess
import sys
import venv
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

REPO = Path(__file__).resolve().parent.parent

TRACE = """// one lit triangle, the GL way
glClearColor(0.0, 0.0, 0.25, 1.0);
glClear(GL_COLOR_BUFFER_BIT);
glColor3f(1.0, 1.0, 0.0);
glBegin(GL_TRIANGLES);
glVertex2f(-1.0, 1.0);
glVertex2f(1.0, 1.0);
glVertex2f(-1.0, -1.0);
glEnd();
"""


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    base = tmp_path_factory.mktemp("pkg")
    env_dir = base / "venv"
    try:
        venv.EnvBuilder(system_site_packages=True, with_pip=False, symlinks=True).create(env_dir)
    except Exception as e:  # pragma: no cover - depends on the platform
        pytest.skip(f"cannot create a virtual environment: {e}")
    py = env_dir / ("Scripts" if os.name == "nt" else "bin") / "python"
    # "the environment" is the interpreter running the tests, which may itself be a venv:
    # let the new one see its packages (numpy, lark, pip, setuptools, wheel) through a .pth
    r = subprocess.run([str(py), "-c", "import site; print(site.getsitepackages()[0])"],
                       capture_output=True, text=True)
    if r.returncode != 0:  # pragma: no cover
        pytest.skip(f"the new environment does not start: {r.stderr}")
    outer = [p for p in site.getsitepackages() if Path(p).is_dir()]
    (Path(r.stdout.strip()) / "outer_environment.pth").write_text("\n".join(outer) + "\n")
    for mod in ("pip", "setuptools", "wheel"):
        if importlib.util.find_spec(mod) is None:
            pytest.skip(f"'{mod}' is not installed; a --no-build-isolation build needs it")
    # pip comes from the outer environment (system site-packages); build from a copy so the
    # work tree gets no build/ or egg-info litter
    src = base / "src"
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(".git", "build", "*.egg-info", "__pycache__",
                                                            ".pytest_cache", ".hypothesis", "tests"))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PIP_REQUIRE_VIRTUALENV")}
    r = subprocess.run([str(py), "-m", "pip", "install", "--no-deps", "--no-build-isolation", "--no-index",
                        "--quiet", str(src)], cwd=base, env=env, capture_output=True, text=True, timeout=300)
    if r.returncode != 0 and "No module named pip" in r.stderr:
        pytest.skip("pip is not available to the new environment")
    assert r.returncode == 0, r.stdout + r.stderr
    shutil.rmtree(src)
    exe = env_dir / ("Scripts" if os.name == "nt" else "bin") / "tracevm"
    return py, exe, env


def test_installed_package_is_not_the_work_tree(installed, tmp_path):
    py, _, env = installed
    r = subprocess.run([str(py), "-c", "import tracevm, os; print(os.path.dirname(tracevm.__file__))"],
                       cwd=tmp_path, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    where = Path(r.stdout.strip())
    assert REPO not in where.parents and where != REPO / "tracevm"
    assert (where / "grammars" / "trace.lark").is_file(), "the grammar is not installed"
    # the wine backend's replayer source is package data (compiled on first use)
    assert (where / "backends" / "wine" / "replay.c").is_file(), "replay.c is not installed"
    for name in ("index.html", "app.js", "highlight.js", "style.css"):   # the workbench page
        assert (where / "serve" / "static" / name).is_file(), f"serve/static/{name} is not installed"


def test_installed_console_script_checks_and_runs(installed, tmp_path):
    _, exe, env = installed
    assert exe.is_file()
    (tmp_path / "tri.trace").write_text(TRACE)
    r = subprocess.run([str(exe), "check", "tri.trace"], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([str(exe), "run", "tri.trace", "-o", "tri.png", "--size", "16x16"], cwd=tmp_path,
                       env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    img = np.asarray(Image.open(tmp_path / "tri.png"))
    assert img.shape == (16, 16, 3)      # RGB: what the screen showed
    assert tuple(img[0, 0]) == (255, 255, 0)        # top-left: inside the triangle
    assert tuple(img[15, 15]) == (0, 0, 64)         # bottom-right: the clear colour
    (tmp_path / "bad.trace").write_text("glBegin(GL_TRIANGLES)\n")
    r = subprocess.run([str(exe), "check", "bad.trace"], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert r.returncode == 1 and "bad.trace:1:" in r.stderr and "Traceback" not in r.stderr


def test_installed_python_m_tracevm(installed, tmp_path):
    py, _, env = installed
    (tmp_path / "tri.trace").write_text(TRACE)
    r = subprocess.run([str(py), "-m", "tracevm", "check", "tri.trace"], cwd=tmp_path, env=env,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
