"""The colour logic operation (GL 1.5 §4.1.10, GL_COLOR_LOGIC_OP; table 4.5): on the
framebuffer's fixed-point values, s the fragment's colour converted to the target's 8 bits
per channel (round to nearest, as every write to the RGBA8 target is) and d the stored
value. When it is enabled, blending is bypassed. The result is written through the colour
mask like any other."""
from __future__ import annotations

import numpy as np

#: op name (GL_ prefix dropped, lower case) -> f(s, d) on uint8 arrays
OPS = {
    "clear": lambda s, d: np.zeros_like(s),
    "and": lambda s, d: s & d,
    "and_reverse": lambda s, d: s & ~d,
    "copy": lambda s, d: s,
    "and_inverted": lambda s, d: ~s & d,
    "noop": lambda s, d: d,
    "xor": lambda s, d: s ^ d,
    "or": lambda s, d: s | d,
    "nor": lambda s, d: ~(s | d),
    "equiv": lambda s, d: ~(s ^ d),
    "invert": lambda s, d: ~d,
    "or_reverse": lambda s, d: s | ~d,
    "copy_inverted": lambda s, d: ~s,
    "or_inverted": lambda s, d: ~s | d,
    "nand": lambda s, d: ~(s & d),
    "set": lambda s, d: np.full_like(s, 255),
}


def apply(op: str, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """src (4, n) float colour in [0, 1], dst (4, n) stored k/255 values -> (4, n) float32
    k/255 results."""
    s = np.floor(np.clip(src, 0.0, 1.0) * np.float32(255.0) + np.float32(0.5)).astype(np.uint8)
    d = np.rint(dst * np.float32(255.0)).astype(np.uint8)
    return OPS[op](s, d).astype(np.float32) / np.float32(255.0)
