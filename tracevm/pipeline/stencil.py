"""The stencil test and its buffer updates, both APIs (GL 1.5 §4.1.5; DX7 "Stencil
Buffer Techniques"): an 8-bit stencil buffer, the comparison
``(ref & mask) func (stored & mask)`` and, per fragment, one of three operations -- on a
failed stencil test (sfail), on a passed stencil test and a failed depth test (zfail), on
both passed (zpass, also when the depth test is off) -- written through the write mask:
``stored' = (stored & ~writemask) | (op(stored) & writemask)``.

Operations (RasterState names; GL / D3D):

* keep, zero, replace (the reference value), invert (bitwise)
* incr_sat / decr_sat: GL_INCR / GL_DECR, D3DSTENCILOP_INCRSAT / DECRSAT, clamped to [0, 255]
* incr_wrap / decr_wrap: GL_INCR_WRAP / GL_DECR_WRAP (EXT_stencil_wrap),
  D3DSTENCILOP_INCR / DECR, modulo 256
"""
from __future__ import annotations

import numpy as np

from .output import compare

#: the stencil buffer's bits (the D3DFMT_D24S8 / GL 24+8 depth-stencil of the era's boards)
BITS = 8
MAX = (1 << BITS) - 1


def apply_op(op: str, stored: np.ndarray, ref: int) -> np.ndarray:
    """op(stored): (n,) int16 results in [0, 255]."""
    s = stored.astype(np.int16)
    if op == "keep":
        return s
    if op == "zero":
        return np.zeros_like(s)
    if op == "replace":
        return np.full_like(s, ref & MAX)
    if op == "invert":
        return (~s) & MAX
    if op == "incr_sat":
        return np.minimum(s + 1, MAX)
    if op == "decr_sat":
        return np.maximum(s - 1, 0)
    if op == "incr_wrap":
        return (s + 1) & MAX
    if op == "decr_wrap":
        return (s - 1) & MAX
    raise ValueError(f"unknown stencil operation {op!r}")


def stencil_stage(rs, stored: np.ndarray, alive, depth_pass) -> tuple:
    """The stencil stage of one layer of distinct pixels.

    stored: (n,) uint8 stencil values of the fragments' pixels; alive: (n,) bool or None
    (all) -- the fragments that reached the stencil test (after the alpha test);
    depth_pass: (n,) bool, or None when the depth test is off (every fragment passes).
    Returns (new_values (n,) uint8, passed (n,) bool: stencil and depth both passed)."""
    mask = int(rs.stencil_mask) & MAX
    ref = min(max(int(rs.stencil_ref), 0), MAX)
    s_ok = compare(rs.stencil_func, np.int16(ref & mask), stored.astype(np.int16) & mask)
    s_ok = np.broadcast_to(s_ok, stored.shape)
    d_ok = np.ones(stored.shape, bool) if depth_pass is None else depth_pass
    n = stored.shape[0]
    live = np.ones(n, bool) if alive is None else alive
    result = stored.astype(np.int16)
    for op, sel in ((rs.stencil_fail, live & ~s_ok), (rs.stencil_zfail, live & s_ok & ~d_ok),
                    (rs.stencil_zpass, live & s_ok & d_ok)):
        if op != "keep" and sel.any():
            result = np.where(sel, apply_op(op, stored, ref), result)
    wm = int(rs.stencil_write_mask) & MAX
    new = (stored.astype(np.int16) & (~wm & MAX)) | (result & wm)
    return new.astype(np.uint8), live & s_ok & d_ok
