"""The fragment batch handed from the rasterizer to texturing and the combiner.

Structure of arrays: every per-fragment quantity is a row-major plane so that one channel
of all fragments is contiguous (the planar layout, see docs/ARCHITECTURE.md).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np


@dataclass
class FragmentInputs:
    """Inputs of texturing and the combiner for ``n`` fragments.

    primary: (4, n) float32 RGBA, the iterated diffuse / primary colour (after lighting).
    secondary: (4, n) float32 RGBA, the iterated specular / secondary colour.
    coords: list of 8 entries, one per texture unit: None when the unit is unused, else a
        (3, n) float32 array of final texture coordinates (s, t, r) -- already selected by
        the unit's coordinate set, transformed by its texture matrix, perspective-correctly
        interpolated and, where the API projects, divided by q.
    derivs: list of 8 entries: None, or a (6, n) float32 array of the screen-space
        derivatives (ds/dx, dt/dx, dr/dx, ds/dy, dt/dy, dr/dy) of ``coords`` (in texture
        coordinate units, not texels), for the level of detail.
    x, y: (n,) int32 pixel positions (screen, top-left origin) -- for the probe and dumps.
    fog: None, or the interpolated per-vertex fog value, (n,) float32 or a float (the same
        at every fragment): a fog coordinate or factor (pipeline/fog.py).
    """

    primary: np.ndarray
    secondary: np.ndarray
    coords: list = field(default_factory=lambda: [None] * 8)
    derivs: list = field(default_factory=lambda: [None] * 8)
    x: Optional[np.ndarray] = None
    y: Optional[np.ndarray] = None
    fog: object = None

    @property
    def n(self) -> int:
        return int(self.primary.shape[1])
