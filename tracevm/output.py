"""Writing frames: 8-bit RGBA PNG (no gamma chunk: D3D6/GL 1.x values are display-referred
8-bit, ecosystem notes §5), animated GIF and APNG."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image


def write_image(path, image: np.ndarray) -> None:
    """Write an (H, W, 4) uint8 frame, top row first, as an RGBA PNG."""
    Image.fromarray(np.ascontiguousarray(image, dtype=np.uint8), "RGBA").save(path, format="PNG")


def write_animation(path, frames: list, suffix: str, fps: float = 24.0) -> None:
    """Write frames as a looping GIF (colour-quantised: GIF holds 256 colours and 1-bit
    alpha) or a lossless APNG."""
    ims = [Image.fromarray(np.ascontiguousarray(f, dtype=np.uint8), "RGBA") for f in frames]
    ms = int(round(1000 / fps))
    if suffix == ".apng":
        ims[0].save(path, format="PNG", save_all=True, append_images=ims[1:], duration=ms, loop=0)
    else:
        # GIF has no real alpha: composite over black as the framebuffer is shown.
        rgb = [im.convert("RGB") for im in ims]
        rgb[0].save(path, format="GIF", save_all=True, append_images=rgb[1:], duration=ms, loop=0,
                    optimize=False, disposal=1)
