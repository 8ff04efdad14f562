"""Image comparison for golden tests: the pixel hash, the three tolerance modes and the
diff picture.

Rules (docs/TOOLS.md):

* Images are ``(H, W, 4)`` uint8 RGBA, top row first. **All four channels are compared**,
  alpha included (the framebuffer's alpha is part of what a trace produces; tracie's
  checksum also covers every decoded byte, ecosystem.md §2/§5). An expectation with
  ``alpha = false`` compares what the screen showed: the caller makes both images opaque
  (``golden.Entry.view``) before they reach this module.
* ``exact``: sha256 of ``b"<H>x<W>x4:"`` followed by the C-ordered RGBA8 bytes -- the
  decoded pixels plus the shape, never the PNG bytes, so encoder settings do not matter.
* ``max_abs``: per pixel, the largest absolute channel difference (0-255); the test passes
  when at most ``max_pixels`` pixels exceed ``limit``.
* ``rms``: the root mean square of the difference over all pixels and all four channels on
  the 0-255 scale; passes when ``<= limit`` (pytest-mpl's RMS, ecosystem.md §5).
"""
from __future__ import annotations

from dataclasses import dataclass
import hashlib
from typing import Optional

import numpy as np

MODES = ("exact", "max_abs", "rms")


def as_rgba8(img) -> np.ndarray:
    """Validate and return ``img`` as a C-contiguous (H, W, 4) uint8 array."""
    a = np.asarray(img)
    if a.ndim != 3 or a.shape[2] != 4 or a.dtype != np.uint8:
        raise ValueError(f"expected an (H, W, 4) uint8 image, got shape {a.shape} {a.dtype}")
    return np.ascontiguousarray(a)


def pixel_sha256(img) -> str:
    """Hex sha256 of the decoded RGBA8 pixels plus the shape (see module docstring)."""
    a = as_rgba8(img)
    h = hashlib.sha256(f"{a.shape[0]}x{a.shape[1]}x4:".encode("ascii"))
    h.update(a.tobytes())
    return h.hexdigest()


def load_png(path: str) -> np.ndarray:
    """Read an image file as (H, W, 4) uint8 RGBA (grey/RGB/palette are expanded)."""
    from PIL import Image

    with Image.open(path) as im:
        return np.array(im.convert("RGBA"), dtype=np.uint8)


def save_png(path: str, img, alpha: bool = True) -> None:
    """Write (H, W, 4) uint8 as an 8-bit RGBA PNG (RGB without ``alpha``) without gamma or
    colour-space chunks (the era's values are display-referred UNORM, ecosystem.md §5)."""
    from PIL import Image

    a = as_rgba8(img)
    if alpha:
        Image.fromarray(a, "RGBA").save(path, format="PNG")
    else:
        Image.fromarray(np.ascontiguousarray(a[..., :3]), "RGB").save(path, format="PNG")


@dataclass
class Comparison:
    """The outcome of one comparison.

    ok: passed. mode: the mode used. message: one line for humans.
    max_abs: largest channel difference (0-255) over the image, -1 if shapes differ.
    pixels_over: pixels whose largest channel difference exceeds ``limit`` (max_abs mode;
        for other modes, pixels that differ at all).
    rms: RMS difference over all channels (0-255 scale).
    differing: pixels that differ at all. channel_max: per channel (R, G, B, A) maxima.
    """

    ok: bool
    mode: str
    message: str
    max_abs: int = 0
    pixels_over: int = 0
    rms: float = 0.0
    differing: int = 0
    channel_max: tuple = (0, 0, 0, 0)
    obtained_sha256: str = ""
    expected_sha256: str = ""
    limit: Optional[float] = None
    max_pixels: int = 0
    shape_mismatch: bool = False

    def summary(self) -> str:
        """Numbers for a report: ``max |d| = 3 (R 3 G 1 B 0 A 0), 12 px differ, rms 0.41``."""
        if self.shape_mismatch:
            return self.message
        r, g, b, a = self.channel_max
        return (f"max |d| = {self.max_abs} (R {r} G {g} B {b} A {a}), "
                f"{self.differing} px differ, rms {self.rms:.3f}")


def difference_stats(obtained: np.ndarray, expected: np.ndarray) -> dict:
    """Difference statistics of two same-shape RGBA8 images: ``absdiff`` (H, W, 4) int16,
    ``per_pixel`` (H, W) max over channels, ``rms``, ``channel_max``."""
    d = np.abs(obtained.astype(np.int16) - expected.astype(np.int16))
    per_pixel = d.max(axis=2)
    rms = float(np.sqrt(np.mean(d.astype(np.float64) ** 2))) if d.size else 0.0
    channel_max = tuple(int(v) for v in d.reshape(-1, 4).max(axis=0)) if d.size else (0, 0, 0, 0)
    return {"absdiff": d, "per_pixel": per_pixel, "rms": rms, "channel_max": channel_max}


def compare(obtained, expected=None, mode: str = "exact", limit: Optional[float] = None,
            max_pixels: int = 0, sha256: Optional[str] = None) -> Comparison:
    """Compare ``obtained`` (H, W, 4) uint8 with ``expected`` (same, or None when an
    exact ``sha256`` alone is the expectation).

    exact: passes when the obtained hash equals ``sha256`` (or the expected image's hash).
    max_abs: ``limit`` (default 0) per channel, ``max_pixels`` pixels allowed over it.
    rms: ``limit`` (default 0.0) on the RMS over all channels.
    """
    if mode not in MODES:
        raise ValueError(f"unknown comparison mode {mode!r} (one of {', '.join(MODES)})")
    obtained = as_rgba8(obtained)
    got_hash = pixel_sha256(obtained)
    exp_hash = sha256 or (pixel_sha256(expected) if expected is not None else "")
    base = dict(mode=mode, obtained_sha256=got_hash, expected_sha256=exp_hash,
                limit=limit, max_pixels=max_pixels)
    if expected is not None:
        expected = as_rgba8(expected)
        if expected.shape != obtained.shape:
            return Comparison(False, message=(
                f"size differs: obtained {obtained.shape[1]}x{obtained.shape[0]}, expected "
                f"{expected.shape[1]}x{expected.shape[0]}"), max_abs=-1, shape_mismatch=True,
                **base)
        st = difference_stats(obtained, expected)
        per_pixel = st["per_pixel"]
        stats = dict(max_abs=int(st["per_pixel"].max()) if st["per_pixel"].size else 0,
                     rms=st["rms"], differing=int(np.count_nonzero(st["per_pixel"])),
                     channel_max=st["channel_max"])
    else:
        if mode != "exact":
            raise ValueError(f"mode {mode!r} needs an expected image")
        stats = {}

    if mode == "exact":
        ok = got_hash == exp_hash
        if ok:
            msg = "pixels identical (sha256 matches)"
        else:
            msg = f"sha256 differs: obtained {got_hash[:16]}..., expected {exp_hash[:16]}..."
            if stats:
                msg += f"; {stats['differing']} px differ, max |d| = {stats['max_abs']}"
        return Comparison(ok, message=msg, pixels_over=stats.get("differing", 0), **stats, **base)

    if mode == "max_abs":
        lim = int(limit) if limit is not None else 0
        over = int(np.count_nonzero(per_pixel > lim))
        ok = over <= max_pixels
        msg = (f"{over} px over max_abs {lim} (allowed {max_pixels}); max |d| = "
               f"{stats['max_abs']}")
        return Comparison(ok, message=msg, pixels_over=over, **stats, **base)

    lim = float(limit) if limit is not None else 0.0
    ok = stats["rms"] <= lim
    msg = f"rms {stats['rms']:.4f} {'<=' if ok else '>'} {lim:g}; max |d| = {stats['max_abs']}"
    return Comparison(ok, message=msg, pixels_over=stats["differing"], **stats, **base)


def diff_image(obtained, expected, limit: int = 0) -> np.ndarray:
    """A picture of the differences, (H', W', 4) uint8 opaque.

    The expected image shows as dim grey (one third of its luma) so the shape stays
    recognisable; pixels whose largest channel difference exceeds ``limit`` are red, from
    half to full brightness with the size of the difference; pixels that differ but stay
    within ``limit`` are dim amber. If the sizes differ, the canvas is the union and the
    area only one image covers is magenta. (In the spirit of apitrace's snapdiff /
    ImageMagick ``compare``: red highlights over the reference.)
    """
    a = as_rgba8(obtained)
    b = as_rgba8(expected)
    h, w = max(a.shape[0], b.shape[0]), max(a.shape[1], b.shape[1])
    out = np.empty((h, w, 4), np.uint8)
    out[...] = (255, 0, 255, 255)
    ch, cw = min(a.shape[0], b.shape[0]), min(a.shape[1], b.shape[1])
    ac, bc = a[:ch, :cw], b[:ch, :cw]
    luma = (bc[..., 0] * 0.299 + bc[..., 1] * 0.587 + bc[..., 2] * 0.114) / 3.0
    grey = luma.astype(np.uint8)
    region = out[:ch, :cw]
    region[..., 0] = grey
    region[..., 1] = grey
    region[..., 2] = grey
    d = np.abs(ac.astype(np.int16) - bc.astype(np.int16)).max(axis=2)
    small = (d > 0) & (d <= limit)
    region[small] = (160, 110, 0, 255)
    big = d > limit
    if big.any():
        red = (128 + (d[big].astype(np.int32) * 127) // 255).astype(np.uint8)
        region[big, 0] = red
        region[big, 1] = 0
        region[big, 2] = 0
    region[..., 3] = 255
    return out
