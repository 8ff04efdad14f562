"""The emboss traces of traces/: the seed listings run verbatim, the cross-API pair agrees,
and the pictures mean what the document's figures show."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import tracevm.api as tv

ROOT = Path(__file__).resolve().parents[1]
TRACES = ROOT / "traces"
SEED_CANDIDATES = [ROOT.parent / "shared" / "seed" / "bump_mapping_on_consumer_3d_accelerators.txt",
                   ROOT / ".." / "shared" / "seed" / "bump_mapping_on_consumer_3d_accelerators.txt"]


def _seed_lines():
    for p in SEED_CANDIDATES:
        if p.is_file():
            return p.read_text(encoding="utf-8").split("\n")
    pytest.skip("the seed document is not beside this checkout")


def _listing(lines, first_marker, last_line, after=0):
    start = next(i for i, l in enumerate(lines) if first_marker in l) - 1  # the '//' above it
    end = next(i for i in range(start, len(lines)) if last_line(lines[i])) + after
    return lines[start:end + 1]


def _between_markers(path: Path):
    lines = path.read_text(encoding="utf-8").split("\n")
    b = next(i for i, l in enumerate(lines) if l.startswith("// ---- BEGIN:"))
    e = next(i for i, l in enumerate(lines) if l.startswith("// ---- END:"))
    return lines[b + 1:e]


def test_d3d_listing_is_verbatim():
    seed = _listing(_seed_lines(), "Program stage 0 to modulate diffuse.rgb",
                    lambda l: "The result is (height - shifted_height)" in l, after=1)
    assert seed[0] == "//" and seed[-1] == "//"
    got = _between_markers(TRACES / "emboss_sphere_d3d.trace")
    assert got == seed, "the D3D listing in the trace must equal the document's, line by line"


def test_gl_listing_is_verbatim():
    seed = _listing(_seed_lines(), "Program a display list to multiply the interpolators",
                    lambda l: l.strip() == "glDisable(GL_BLEND);")
    got = _between_markers(TRACES / "emboss_sphere_gl.trace")
    assert got == seed, "the GL listing in the trace must equal the document's, line by line"


@pytest.fixture(scope="module")
def spheres():
    d3d = tv.run(TRACES / "emboss_sphere_d3d.trace").image.astype(int)
    gl = tv.run(TRACES / "emboss_sphere_gl.trace").image.astype(int)
    return d3d, gl


def test_cross_api_spheres_agree(spheres):
    # Issue requirement: at most 2/255 per channel on at least 99% of the pixels.
    # Measured: every pixel within 1/255 (float32 lighting in two conventions).
    d3d, gl = spheres
    diff = np.abs(d3d - gl).max(axis=2)
    assert (diff <= 2).mean() >= 0.99
    assert diff.max() <= 2


def test_sphere_is_lit_from_the_upper_left_and_bumped(spheres):
    d3d, _ = spheres
    rgb = d3d[..., :3].sum(axis=2)
    covered = d3d[..., 3] < 255          # the blender wrote alpha = a * a over the sphere
    assert covered.mean() > 0.4
    upper_left = rgb[60:100, 60:100][covered[60:100, 60:100]].mean()
    lower_right = rgb[160:200, 160:200][covered[160:200, 160:200]].mean()
    assert upper_left > lower_right + 20
    # the emboss term varies across the surface: bright and dark brick edges
    alpha = d3d[..., 3][covered]
    assert alpha.max() - alpha.min() > 40


def test_emboss_2d_is_lit_from_the_upper_right():
    img = tv.run(TRACES / "emboss_2d.trace").image.astype(int)
    height = img[:, :256, 0]
    emb = img[:, 256:, 0]
    assert img[..., 3].min() == 255
    # Figure 1 is the height map: bricks high (white), mortar low (black)
    assert (height > 200).mean() > 0.5 and (height < 50).mean() > 0.05
    # Figure 2: flat areas are mid-grey; slopes facing up/right bright, down/left dark
    assert np.median(emb) == 128
    dh_dx = np.roll(height, -1, axis=1) - np.roll(height, 1, axis=1)
    dh_dy_up = np.roll(height, 1, axis=0) - np.roll(height, -1, axis=0)
    toward_light = dh_dx + dh_dy_up      # > 0 where the height rises towards the upper right
    assert emb[toward_light < -100].mean() > 170   # faces the light (height falls towards it)
    assert emb[toward_light > 100].mean() < 90


def test_light_circle_has_the_frames_and_turns():
    r = tv.run(TRACES / "emboss_light_circle.trace", size=(64, 64))
    assert len(r.frames) >= 36
    # opposite lights swap lit and shadowed slopes: what frame 0 (light from the right) shows
    # bright, the frame half a turn later (light from the left) shows dark, and vice versa
    a = r.frames[0][..., 0].astype(int)
    b = r.frames[len(r.frames) // 2][..., 0].astype(int)
    lit, dark = a > 170, a < 86
    assert lit.mean() > 0.01 and dark.mean() > 0.01
    assert (b[lit] < 128).mean() > 0.6   # measured 0.67: the 2-texel shift crosses thin mortar
    assert (b[dark] > 128).mean() > 0.6   # measured 0.73
    # and a quarter turn (light from the top) lights different edges than frame 0
    c = r.frames[len(r.frames) // 4][..., 0].astype(int)
    assert np.abs(c - a).max() > 100
