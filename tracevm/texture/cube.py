"""Cube-map lookups (GL 1.5 §3.8.6, table 3.19; ARB_texture_cube_map; DX7 cube maps, which
Wine maps onto GL's faces one to one): face selection by the major axis of (r_x, r_y, r_z),
the face coordinates, and their derivatives for the level of detail.

| major axis | face | s_c   | t_c   | m_a  |
|------------|------|-------|-------|------|
| +r_x       | 0    | -r_z  | -r_y  | r_x  |
| -r_x       | 1    | +r_z  | -r_y  | r_x  |
| +r_y       | 2    | +r_x  | +r_z  | r_y  |
| -r_y       | 3    | +r_x  | -r_z  | r_y  |
| +r_z       | 4    | +r_x  | -r_y  | r_z  |
| -r_z       | 5    | -r_x  | -r_y  | r_z  |

s = (s_c / |m_a| + 1) / 2, t = (t_c / |m_a| + 1) / 2. Ties between axes are not defined by
GL; tracevm takes X when |r_x| >= |r_y| and |r_x| >= |r_z|, else Y when |r_y| >= |r_z|,
else Z -- the order Mesa's samplers test (softpipe sp_tex_sample.c, swrast s_texfilter.c).
Each face is then sampled as a 2D texture with the unit's wrap modes, per face: filtering
never crosses into a neighbouring face (GL 1.x has no seamless cube maps).
"""
from __future__ import annotations

import numpy as np

_F32 = np.float32

# per face: (index, sign) of s_c, (index, sign) of t_c, index of m_a
_TABLE = (((2, -1.0), (1, -1.0), 0), ((2, 1.0), (1, -1.0), 0),
          ((0, 1.0), (2, 1.0), 1), ((0, 1.0), (2, -1.0), 1),
          ((0, 1.0), (1, -1.0), 2), ((0, -1.0), (1, -1.0), 2))


def select_faces(r: np.ndarray) -> np.ndarray:
    """r (3, n) direction -> (n,) int face index 0..5."""
    ax, ay, az = np.abs(r[0]), np.abs(r[1]), np.abs(r[2])
    xmaj = (ax >= ay) & (ax >= az)
    ymaj = ~xmaj & (ay >= az)
    face = np.where(xmaj, np.where(r[0] >= 0, 0, 1),
                    np.where(ymaj, np.where(r[1] >= 0, 2, 3), np.where(r[2] >= 0, 4, 5)))
    return face.astype(np.int64)


def face_coords(r: np.ndarray, face: np.ndarray, derivs=None):
    """Face coordinates (3, n) float32 (s, t, 0) for directions ``r`` (3, n) on ``face``,
    and, given the (6, n) derivatives of r, the (6, n) derivatives of (s, t, 0): for
    u = s_c / |m_a|, du = (ds_c |m_a| - s_c d|m_a|) / m_a^2, halved."""
    n = r.shape[1]
    sc = np.empty(n, np.float64)
    tc = np.empty(n, np.float64)
    ma = np.empty(n, np.float64)
    dsc = dtc = dma = None
    if derivs is not None:
        dsc = np.empty((2, n))
        dtc = np.empty((2, n))
        dma = np.empty((2, n))
    r64 = r.astype(np.float64)
    for f, ((si, ss), (ti, ts), mi) in enumerate(_TABLE):
        sel = face == f
        if not sel.any():
            continue
        sc[sel] = ss * r64[si, sel]
        tc[sel] = ts * r64[ti, sel]
        sign = np.sign(r64[mi, sel])
        sign[sign == 0] = 1.0
        ma[sel] = sign * r64[mi, sel]             # |m_a|
        if derivs is not None:
            for ax in range(2):
                dsc[ax, sel] = ss * derivs[si + 3 * ax, sel]
                dtc[ax, sel] = ts * derivs[ti + 3 * ax, sel]
                dma[ax, sel] = sign * derivs[mi + 3 * ax, sel]
    ma = np.where(ma > 0.0, ma, 1.0)
    out = np.zeros((3, n), _F32)
    out[0] = (sc / ma + 1.0) * 0.5
    out[1] = (tc / ma + 1.0) * 0.5
    if derivs is None:
        return out, None
    d = np.zeros((6, n), _F32)
    m2 = ma * ma
    for ax in range(2):
        d[0 + 3 * ax] = 0.5 * (dsc[ax] * ma - sc * dma[ax]) / m2
        d[1 + 3 * ax] = 0.5 * (dtc[ax] * ma - tc * dma[ax]) / m2
    return out, d
