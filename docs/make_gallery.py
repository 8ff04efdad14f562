"""Render the README gallery: one picture per technique, from the traces in traces/.

    python docs/make_gallery.py

Writes docs/gallery/<trace>.png. The framebuffer's alpha is dropped (shown opaque) so the
pictures read on any page background; `tracevm run` itself keeps the alpha."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import tracevm.api as tv  # noqa: E402

#: trace -> which presented frame the gallery shows (-1: the last)
SHOWN = {
    "emboss_2d": -1,
    "emboss_light_circle": 6,
    "emboss_tangent_space": 0,
    "emboss_sphere_d3d": -1,
    "emboss_sphere_gl": -1,
    "dot3_d3d": 0,
    "dot3_gl": 3,
    "dot3_multilight_d3d": -1,
    "dot3_multilight_gl": 0,
    "envbump_d3d": 1,
    "envbump_gl": 2,
}


def main() -> int:
    out = ROOT / "docs" / "gallery"
    out.mkdir(parents=True, exist_ok=True)
    for name, frame in SHOWN.items():
        r = tv.run(ROOT / "traces" / f"{name}.trace")
        img = (r.frames or [r.image])[frame]
        Image.fromarray(np.ascontiguousarray(img[..., :3])).save(out / f"{name}.png")
        print(f"docs/gallery/{name}.png  (frame {frame if frame >= 0 else len(r.frames) - 1})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
