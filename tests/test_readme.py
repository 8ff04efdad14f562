"""The README's examples work as written: the language tour runs, the Python API example
prints what the README says, and every command it lists exists."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import tracevm.api as tv

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_language_tour_runs(tmp_path):
    block = re.findall(r"```c\n(.*?)```", README, re.S)[0]
    (tmp_path / "tour.trace").write_text(block)
    r = tv.run(tmp_path / "tour.trace")
    assert r.draw_count == 1 and len(r.frames) == 1 and not r.warnings


def test_python_api_example_prints_what_it_says():
    block = re.findall(r"```python\n(.*?)```", README, re.S)[0]
    expected = [l[2:] for l in block.splitlines() if l.startswith("# ")]
    code = "\n".join(l for l in block.splitlines() if not l.startswith("# "))
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         env={"PYTHONPATH": str(ROOT), "PATH": ""})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines() == expected


def test_every_listed_command_exists():
    from tracevm.cli import build_parser
    listed = set(re.findall(r"^\| `tracevm ([a-z-]+)", README, re.M))
    parser = build_parser()
    known = set(parser._subparsers._group_actions[0].choices)
    assert listed and listed <= known, listed - known


def test_gallery_images_exist():
    for img in re.findall(r"\]\((docs/gallery/[^)]+\.png)\)", README):
        assert (ROOT / img).is_file(), img
