"""Depth offset of polygons (GL 1.5 §3.5.5 polygon offset; DX7 ZBIAS).

For each polygon, o = m * factor + r * units is added to the window z of every fragment
it produces (in fill, line or point mode, per the mode's enable), then the z is clamped
to [0, 1] as the depth test reads it. m = max(|dz/dx|, |dz/dy|) of the polygon's window z
(the spec allows an approximation; tracevm computes it exactly from the three corners), and
r is the minimum resolvable difference of the depth buffer. tracevm's depth values are
float32, but the depth buffer it stands for is the 24-bit unsigned-normalised depth of the
era (D3DFMT_D24S8, GL's DEPTH24 -- what the gl backend's Mesa target holds), so
r = 1 / (2^24 - 1), the value Mesa uses (its framebuffer ``_MRD`` = 1 / _DepthMaxF).

D3D ZBIAS (0..16, "polygons with a higher z-bias appear in front", DX7 docs) leaves the
step to the driver: the wrappers of today disagree (dxwrapper: 1/200000 of the depth range
per step; d8vk: its own scale); tracevm takes one minimum resolvable difference per step
toward the viewer, units = -ZBIAS with factor 0, which separates coplanar polygons exactly
as far as the depth buffer can and never more.
"""
from __future__ import annotations

import numpy as np

#: minimum resolvable difference of the 24-bit depth buffer
MRD = 1.0 / float((1 << 24) - 1)


def enabled_for(rs) -> bool:
    """Whether the draw's polygon mode has its offset enabled."""
    mode = getattr(rs, "fill", "solid")
    return bool({"solid": getattr(rs, "offset_fill", False),
                 "wireframe": getattr(rs, "offset_line", False),
                 "point": getattr(rs, "offset_point", False)}.get(mode, False))


def apply(xs: np.ndarray, ys: np.ndarray, zs: np.ndarray, rs) -> np.ndarray:
    """zs (T, 3) window z of the triangles' corners -> offset zs (a new array)."""
    x0, y0, z0 = xs[:, 0], ys[:, 0], zs[:, 0]
    ax, ay, az = xs[:, 1] - x0, ys[:, 1] - y0, zs[:, 1] - z0
    bx, by, bz = xs[:, 2] - x0, ys[:, 2] - y0, zs[:, 2] - z0
    det = ax * by - bx * ay
    with np.errstate(divide="ignore", invalid="ignore"):
        dzdx = np.where(det != 0.0, (az * by - bz * ay) / det, 0.0)
        dzdy = np.where(det != 0.0, (ax * bz - bx * az) / det, 0.0)
    m = np.maximum(np.abs(dzdx), np.abs(dzdy))
    o = m * float(rs.offset_factor) + MRD * float(rs.offset_units)
    return zs + o[:, None]
