"""The DOTPRODUCT3 and environment-mapped bump-mapping traces (traces/dot3_*, envbump_*):
every presented frame against its golden, the D3D/GL pairs against each other, and what
the pictures must show (lit relief, coloured light, attenuation, accumulated lights times
the base map, a wobbled reflection, the luminance scale).

Each trace is rendered once per session (a few tenths of a second each).
"""
from __future__ import annotations

import os
from types import SimpleNamespace

import numpy as np
import pytest

from tracevm import api
from tracevm.device.host import Host
from tracevm.tools import golden, imagecmp

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TRACES = os.path.join(ROOT, "traces")
SIZE = 256

#: trace -> number of presented frames
FRAMES = {
    "dot3_d3d.trace": 4,
    "dot3_gl.trace": 5,
    "dot3_multilight_d3d.trace": 2,
    "dot3_multilight_gl.trace": 2,
    "envbump_d3d.trace": 5,
    "envbump_gl.trace": 3,
}

_cache: dict = {}


def frames(name: str) -> list:
    """The presented frames of a trace, (H, W, 4) uint8 each (rendered once)."""
    if name not in _cache:
        res = api.run(os.path.join(TRACES, name))
        assert not res.warnings, res.warnings
        _cache[name] = res.frames
    return _cache[name]


def f32(img: np.ndarray) -> np.ndarray:
    """(H, W, 4) uint8 -> float in [0, 1]."""
    return img.astype(np.float64) / 255.0


# ---------------------------------------------------------------- the application's maps
# The traces' procedural maps, made by the same host calls, so the semantic checks can
# compute what the pictures must contain.

def _host() -> Host:
    return Host(device=None, limits=SimpleNamespace(max_texture_size=8192, max_texture3d_size=512))


def _q8(x: np.ndarray) -> np.ndarray:
    """What an 8-bit texture holds (round half up, as the D3D texel packing does)."""
    return np.floor(np.clip(x, 0, 1) * 255 + 0.5) / 255


@pytest.fixture(scope="module")
def maps():
    h = _host()
    heights = h.tvBrickHeightImage(SIZE, SIZE, 8, 4)
    normal = _q8(h.tvNormalMapImage(heights, 4.0).rgba)        # (h, w, 4), image rows
    base = _q8(h.tvBrickColorImage(SIZE, SIZE, 8, 4).rgba)
    dudv = h.tvDuDvImage(heights, 2.5).rgba
    n = normal[..., :3] * 2 - 1                                 # tangent-space normals
    return SimpleNamespace(height=heights.rgba[..., 0], n=n, base=base,
                           flat=(np.abs(dudv[..., 0]) < 1e-6) & (np.abs(dudv[..., 1]) < 1e-6))


# ---------------------------------------------------------------- goldens

def _entries():
    ex = golden.Expectations.load(TRACES)
    out = []
    for name in FRAMES:
        assert ex.has(name), f"{name} has no entry in traces/expectations.toml"
        out += [e for e in ex.entries(name)]
    return out


def test_expectations_cover_every_frame():
    ex = golden.Expectations.load(TRACES)
    for name, count in FRAMES.items():
        keys = {e.key for e in ex.entries(name)}
        assert keys == {f"frame.{i}" for i in range(count)}, name
        assert len(frames(name)) == count, name


@pytest.mark.parametrize("entry", _entries(), ids=lambda e: f"{e.trace}:{e.key}")
def test_golden_exact(entry):
    kind, idx = golden.parse_key(entry.key)
    img = frames(entry.trace)[idx]
    assert entry.mode == "exact" and entry.sha256
    assert imagecmp.pixel_sha256(img) == entry.sha256
    # the PNG beside it holds the same pixels (it is what a reviewer looks at)
    assert np.array_equal(imagecmp.load_png(entry.golden), img)


# ---------------------------------------------------------------- D3D vs GL

# Measured (numpy renderer), per channel over all four channels:
#   dot3 frames 0-2: identical (max 0); frame 3: max 1/255 on 16.6% of the channel values
#     (D3D's 2D map minus a constant vs GL's 3D texture).
#   dot3_multilight frames 0-1: identical (max 0).
#   envbump frame 0: max 1, frame 1: max 2 (99.986% <= 1), frame 2: max 3 on 1 pixel
#     (99.998% <= 2) -- GL_BYTE du/dv decodes as (2b+1)/255, D3D's V8U8 as b/127.
PAIRS = [
    ("dot3_d3d.trace", "dot3_gl.trace", 4),
    ("dot3_multilight_d3d.trace", "dot3_multilight_gl.trace", 2),
    ("envbump_d3d.trace", "envbump_gl.trace", 3),
]


@pytest.mark.parametrize("d3d,gl,count", PAIRS, ids=[p[0].split("_d3d")[0] for p in PAIRS])
def test_cross_api_pairs_match(d3d, gl, count):
    for i in range(count):
        a = frames(d3d)[i].astype(int)
        b = frames(gl)[i].astype(int)
        worst = np.abs(a - b).max(axis=-1)
        assert (worst <= 2).mean() >= 0.99, f"frame {i}: {(worst <= 2).mean():.4f} within 2/255"
        assert worst.max() <= 8, f"frame {i}: max difference {worst.max()}"


# ---------------------------------------------------------------- DOT3 semantics

def _light(x, y, z):
    """tvEncodeVector's bytes decoded back as DOT3 reads them: 2c - 1."""
    v = np.array([x, y, z], float)
    c = _q8(v / np.linalg.norm(v) * 0.5 + 0.5)
    return c * 2 - 1


def test_dot3_constant_light_is_n_dot_l(maps):
    """Frame 1 (L in TEXTUREFACTOR / TEXTURE_ENV_COLOR) is clamp(N.L) per texel: the wall maps
    texel centres onto pixel centres, so bilinear filtering returns the texels."""
    want = np.clip(maps.n @ _light(-1.0, -1.0, 1.0), 0, 1)
    for name in ("dot3_d3d.trace", "dot3_gl.trace"):
        got = f32(frames(name)[1])
        assert np.abs(got[..., 0] - want).max() <= 1.01 / 255, name
        assert np.array_equal(got[..., 0], got[..., 1]) and np.array_equal(got[..., 0], got[..., 2])
        assert (frames(name)[1][..., 3] == 255).all(), "frames are opaque"


def test_dot3_lit_relief(maps):
    """Frame 0: bevels facing the light (upper left) bright, the far ones dark; the wall
    brighter near the light than on the far side, mortar included."""
    img = f32(frames("dot3_d3d.trace")[0])[..., 0]
    facing = (maps.n[..., 0] < -0.3) | (maps.n[..., 1] < -0.3)     # normals towards -x / up
    away = (maps.n[..., 0] > 0.3) | (maps.n[..., 1] > 0.3)
    assert img[facing].mean() > img[away].mean() + 0.4
    assert img[away].mean() < 0.25
    mortar = maps.height < 0.01
    q = SIZE // 2
    ul, lr = np.zeros_like(mortar), np.zeros_like(mortar)
    ul[:q, :q] = True
    lr[q:, q:] = True
    assert img[ul].mean() > img[lr].mean() + 0.1
    assert img[ul & mortar].mean() > img[lr & mortar].mean() + 0.1


def test_dot3_coloured_light():
    """Frame 2 = frame 0 times the light colour 0xFFA040."""
    for name in ("dot3_d3d.trace", "dot3_gl.trace"):
        nl = f32(frames(name)[0])[..., :3]
        got = f32(frames(name)[2])[..., :3]
        want = nl * np.array([1.0, 160 / 255, 64 / 255])
        assert np.abs(got - want).max() <= 1.01 / 255, name


def test_dot3_attenuation_falls_off(maps):
    """Frame 3: the light over the centre; the corners fall to a fraction of the middle."""
    for name in ("dot3_d3d.trace", "dot3_gl.trace"):
        img = f32(frames(name)[3])[..., 0]
        centre = img[112:144, 112:144].mean()
        corners = np.mean([img[:32, :32].mean(), img[:32, -32:].mean(),
                           img[-32:, :32].mean(), img[-32:, -32:].mean()])
        assert corners < 0.3 * centre, (name, corners, centre)
        # on flat faces N = z: the picture is L.z * attenuation, falling monotonically
        # along the diagonal from the centre
        diag = np.array([img[128 + k, 128 + k] for k in range(0, 128, 16)
                         if maps.flat[128 + k, 128 + k] and maps.n[128 + k, 128 + k, 2] > 0.999])
        assert len(diag) >= 3 and np.all(np.diff(diag) < 0), (name, diag)


def test_dot3_arb_and_ext_scale_rules():
    """GL frame 4: ARB DOT3_RGB applies RGB_SCALE 2 (left half), DOT3_RGB_EXT ignores it
    (right half) -- ARB_texture_env_dot3 issue 2, semantics.md §4.3."""
    f1 = f32(frames("dot3_gl.trace")[1])[..., :3]
    f4 = f32(frames("dot3_gl.trace")[4])[..., :3]
    h = SIZE // 2
    assert np.abs(f4[:, :h] - np.minimum(1.0, 2 * f1[:, :h])).max() <= 2.01 / 255
    assert np.abs(f4[:, h:] - f1[:, h:]).max() <= 1.01 / 255
    assert f4[:, :h].mean() > f1[:, :h].mean() + 0.2


def test_dot3_multilight_sum_then_base(maps):
    """Frame 0: three lights from three sides, three colours on three sets of bevels;
    frame 1 = base map * frame 0 (the DESTCOLOR/ZERO pass)."""
    for name in ("dot3_multilight_d3d.trace", "dot3_multilight_gl.trace"):
        acc = f32(frames(name)[0])[..., :3]
        right = maps.n[..., 0] > 0.3        # faces the blue light on the right
        left = maps.n[..., 0] < -0.3        # faces the warm light on the upper left
        below = maps.n[..., 1] > 0.3        # faces the green light below (+v is down)
        blue = acc[..., 2] - acc[..., 0]
        assert blue[right].mean() > blue[left].mean() + 0.2
        green = acc[..., 1] - 0.5 * (acc[..., 0] + acc[..., 2])
        assert green[below].mean() > green[right].mean() + 0.1
        # the flat faces add up the light of all three (one alone gives them under 0.4 on
        # average at these distances and colours)
        assert acc[maps.flat & (maps.n[..., 2] > 0.999)].mean() > 0.5
        final = f32(frames(name)[1])[..., :3]
        assert np.abs(final - maps.base[..., :3] * acc).max() <= 1.01 / 255, name


# ---------------------------------------------------------------- envbump semantics

def test_envbump_wobbles_the_reflection(maps):
    """Frame 1 vs frame 0 (the un-bumped environment): unchanged where the du/dv map is zero
    (brick faces, mortar), changed along the bevels."""
    for name in ("envbump_d3d.trace", "envbump_gl.trace"):
        env = f32(frames(name)[0])
        bumped = f32(frames(name)[1])
        diff = np.abs(bumped - env).max(axis=-1)
        # away from the bevels by a pixel (bilinear filtering of the du/dv map spreads them)
        flat = maps.flat.copy()
        for ax in (0, 1):
            flat &= np.roll(maps.flat, 1, ax) & np.roll(maps.flat, -1, ax)
        assert diff[flat].max() <= 2.01 / 255, name
        moved = (diff > 8 / 255).mean()
        assert 0.01 < moved < 0.5, (name, moved)
        assert diff[~flat].mean() > 5 * max(diff[flat].mean(), 1e-3)


def test_envbump_base_map_modulate2x(maps):
    """Frame 2: on the flat parts the reflection (frame 0) times 2 * base."""
    for name in ("envbump_d3d.trace", "envbump_gl.trace"):
        env = f32(frames(name)[0])[..., :3]
        got = f32(frames(name)[2])[..., :3]
        want = np.minimum(1.0, 2 * maps.base[..., :3] * env)
        assert np.abs(got - want)[maps.flat].max() <= 2.01 / 255, name
        assert (frames(name)[2][..., 3] == 255).all()


def test_envbump_luminance(maps):
    """Frames 3-4 (D3D only): the environment times clamp(L * 0.6 + 0.4) with L = height:
    0.4 in the mortar, 1 on the brick faces; L6V5U5 close to X8L8V8U8 but not the same."""
    env = f32(frames("envbump_d3d.trace")[0])[..., :3]
    lum = f32(frames("envbump_d3d.trace")[3])[..., :3]
    mortar = maps.flat & (maps.height < 1e-6)
    face = maps.flat & (maps.height > 1 - 1e-6)
    assert np.abs(lum - 0.4 * env)[mortar].max() <= 2.01 / 255
    assert np.abs(lum - env)[face].max() <= 2.01 / 255
    l16 = f32(frames("envbump_d3d.trace")[4])[..., :3]
    d = np.abs(l16 - lum)
    assert 0 < d.mean() < 2 / 255
    # 6-bit L: the mortar's L' is still 0.4 (L = 0 is exact in any width)
    assert np.abs(l16 - 0.4 * env)[mortar].max() <= 2.01 / 255
