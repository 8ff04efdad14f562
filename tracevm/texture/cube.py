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


_SI = np.array([t[0][0] for t in _TABLE])
_SS = np.array([t[0][1] for t in _TABLE], _F32)
_TI = np.array([t[1][0] for t in _TABLE])
_TS = np.array([t[1][1] for t in _TABLE], _F32)
_MI = np.array([t[2] for t in _TABLE])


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
    u = s_c / |m_a|, du = (ds_c |m_a| - s_c d|m_a|) / m_a^2, halved. One gather per
    quantity (the table indexed by face), no per-face passes."""
    n = r.shape[1]
    ar = np.arange(n)
    si, ti, mi = _SI[face], _TI[face], _MI[face]
    ss, ts = _SS[face], _TS[face]
    r = np.asarray(r, _F32)
    sc = ss * r[si, ar]
    tc = ts * r[ti, ar]
    mraw = r[mi, ar]
    sign = np.where(mraw < 0, _F32(-1.0), _F32(1.0))
    ma = sign * mraw                                   # |m_a|
    ma = np.where(ma > 0.0, ma, _F32(1.0))
    out = np.zeros((3, n), _F32)
    out[0] = (sc / ma + _F32(1.0)) * _F32(0.5)
    out[1] = (tc / ma + _F32(1.0)) * _F32(0.5)
    if derivs is None:
        return out, None
    dv = np.asarray(derivs, _F32)
    d = np.zeros((6, n), _F32)
    m2 = ma * ma
    for ax in range(2):
        dsc = ss * dv[si + 3 * ax, ar]
        dtc = ts * dv[ti + 3 * ax, ar]
        dma = sign * dv[mi + 3 * ax, ar]
        d[0 + 3 * ax] = _F32(0.5) * (dsc * ma - sc * dma) / m2
        d[1 + 3 * ax] = _F32(0.5) * (dtc * ma - tc * dma) / m2
    return out, d
