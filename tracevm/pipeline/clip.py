"""Homogeneous clipping of triangles and lines, batched.

A clip plane is a 5-vector (a, b, c, d, e): a vertex (x, y, z, w) is inside when
``a x + b y + c z + d w + e >= 0``. The planes used by the pipeline (``planes``):

* near: D3D z >= 0, GL z >= -w (clip-space depth ranges [0, w] and [-w, w]);
* far:  z <= w;
* w >= epsilon (no vertex at or behind the eye reaches the divide);
* guard band: the screen x/y a vertex maps to stays within +-GUARD pixels, so the
  fixed-point edge functions of the rasterizer stay exact. Everything between the
  viewport and the guard band is handled by the rasterizer's scissor (guard-band
  clipping, as hardware of the period did).

Only primitives with a vertex outside some plane are clipped (most are not: the batch is
split). Attributes are interpolated linearly in clip space with the same parameter as the
position, which is the perspective-correct choice (GL 1.5 §2.14.8). Intersections are
always computed from the inside vertex towards the outside one, so two triangles sharing
an edge get bit-identical new vertices and stay watertight.
"""
from __future__ import annotations

import numpy as np

W_EPSILON = 1e-6
GUARD = 16384.0   # pixels beyond the render target


def planes(api: str, smap, rt_width: int, rt_height: int, depth_clip: bool = True) -> np.ndarray:
    """(P, 5) clip planes for a draw; ``smap`` is the vertex.ScreenMap."""
    pl = []
    if depth_clip:
        pl.append((0.0, 0.0, 1.0, 1.0 if api == "gl" else 0.0, 0.0))   # near
        pl.append((0.0, 0.0, -1.0, 1.0, 0.0))                            # far
    pl.append((0.0, 0.0, 0.0, 1.0, -W_EPSILON))                          # w >= eps
    # guard band, per axis: lo <= alpha + beta * x/w <= hi, i.e. (w > 0)
    #   beta x + (alpha - lo) w >= 0   and   -beta x + (hi - alpha) w >= 0
    for axis, (al, be, hi) in enumerate(((smap.ax, smap.bx, rt_width + GUARD),
                                         (smap.ay, smap.by, rt_height + GUARD))):
        lo = -GUARD
        v = [0.0] * 5
        v[axis], v[3] = be, al - lo
        pl.append(tuple(v))
        v = [0.0] * 5
        v[axis], v[3] = -be, hi - al
        pl.append(tuple(v))
    return np.asarray(pl, np.float64)


def _dist(pos: np.ndarray, plane: np.ndarray) -> np.ndarray:
    return pos @ plane[:4] + plane[4]


def clip_triangles(pos: np.ndarray, attr: np.ndarray, pl: np.ndarray, edges: np.ndarray = None):
    """Clip triangles against all planes.

    pos: (T, 3, 4) float64 clip coordinates; attr: (T, 3, K) float64 attributes.
    edges: (T, 3) bool boundary-edge flags (edge k joins vertex k and k+1), default all.
    Returns (pos (T', 3, 4), attr (T', 3, K), src (T',) index of the source triangle,
    edges (T', 3) bool: flagged where the triangle edge lies on a flagged edge of the
    source triangle -- edges made by clipping or by re-triangulating the clipped polygon
    are not flagged, so wireframe fill draws only the primitive's own edges). Output order is the primitive order (a clipped triangle's pieces take its
    place)."""
    T = pos.shape[0]
    K = attr.shape[2]
    if edges is None:
        edges = np.ones((T, 3), bool)
    if T == 0 or pl.shape[0] == 0:
        return pos, attr, np.arange(T), edges
    d = np.einsum("tvc,pc->tvp", pos, pl[:, :4]) + pl[:, 4]
    outside = d < 0.0
    any_out = outside.any(axis=(1, 2))
    if not any_out.any():
        return pos, attr, np.arange(T), edges
    all_out_one_plane = outside.all(axis=1).any(axis=1)     # trivially rejected
    keep = ~any_out
    todo = np.flatnonzero(any_out & ~all_out_one_plane)
    keep_idx = np.flatnonzero(keep)

    # -- vectorised Sutherland-Hodgman over the triangles that need it -------------------
    S = todo.size
    M = 3 + pl.shape[0]
    D = 4 + K
    poly = np.zeros((S, M, D))
    poly[:, :3, :4] = pos[todo]
    poly[:, :3, 4:] = attr[todo]
    # edge_src[s, i]: is the polygon edge from vertex i to i+1 part of an original edge
    eflag = np.zeros((S, M), bool)
    eflag[:, :3] = edges[todo]
    cnt = np.full(S, 3, np.int64)
    rows = np.arange(S)
    for p in pl:
        if S == 0:
            break
        dist = poly[:, :, :4] @ p[:4] + p[4]
        if not ((dist < 0.0) & (np.arange(M)[None, :] < cnt[:, None])).any():
            continue
        newp = np.zeros_like(poly)
        newf = np.zeros_like(eflag)
        k = np.zeros(S, np.int64)
        for i in range(M):
            valid = i < cnt
            if not valid.any():
                break
            j = np.where(i + 1 < cnt, i + 1, 0)
            di = dist[:, i]
            dj = dist[rows, j]
            ini = di >= 0.0
            inj = dj >= 0.0
            vi = poly[:, i]
            vj = poly[rows, j]
            # emit the current vertex when inside
            m1 = valid & ini
            r = rows[m1]
            newp[r, k[m1]] = vi[m1]
            # the edge leaving it keeps its flag if the next vertex is also inside;
            # when it exits, the part up to the intersection keeps the flag
            newf[r, k[m1]] = eflag[m1, i]
            k = k + m1
            # emit the intersection when the edge crosses the plane
            m2 = valid & (ini != inj)
            if m2.any():
                r = rows[m2]
                # interpolate from the inside vertex to the outside vertex (canonical)
                din = np.where(ini, di, dj)[m2]
                dout = np.where(ini, dj, di)[m2]
                vin = np.where(ini[:, None], vi, vj)[m2]
                vout = np.where(ini[:, None], vj, vi)[m2]
                t = din / (din - dout)
                newp[r, k[m2]] = vin + t[:, None] * (vout - vin)
                # entering edge (outside -> inside): the piece from the intersection to
                # vj is on the original edge; exiting: the next edge runs along the plane
                newf[r, k[m2]] = np.where(ini, False, eflag[:, i])[m2]
                k = k + m2
        poly, eflag, cnt = newp, newf, k

    # fan-triangulate the clipped polygons
    out_pos = [pos[keep_idx]]
    out_attr = [attr[keep_idx]]
    out_src = [keep_idx]
    out_local = [np.zeros(keep_idx.size, np.int64)]
    out_edge = [edges[keep_idx]]
    for i in range(1, M - 1):
        m = cnt > i + 1
        if not m.any():
            break
        r = np.flatnonzero(m)
        tri = np.stack([poly[r, 0], poly[r, i], poly[r, i + 1]], axis=1)
        out_pos.append(tri[:, :, :4])
        out_attr.append(tri[:, :, 4:])
        out_src.append(todo[r])
        out_local.append(np.full(r.size, i, np.int64))
        ef = np.stack([np.where(i == 1, eflag[r, 0], False),
                       eflag[r, i],
                       np.where(i + 2 == cnt[r], eflag[r, i + 1], False)], axis=1)
        out_edge.append(ef)
    P = np.concatenate(out_pos)
    A = np.concatenate(out_attr)
    src = np.concatenate(out_src)
    local = np.concatenate(out_local)
    E = np.concatenate(out_edge)
    order = np.lexsort((local, src))
    return P[order], A[order], src[order], E[order]


def clip_segments(pos: np.ndarray, attr: np.ndarray, pl: np.ndarray):
    """Clip line segments. pos (L, 2, 4), attr (L, 2, K) -> clipped (L', 2, 4),
    (L', 2, K), src (L',). Parametric (Liang-Barsky) in homogeneous coordinates; each end
    is moved from the inside point towards the outside point."""
    L = pos.shape[0]
    if L == 0:
        return pos, attr, np.arange(0)
    d = np.einsum("lvc,pc->lvp", pos, pl[:, :4]) + pl[:, 4]          # (L, 2, P)
    da, db = d[:, 0], d[:, 1]
    reject = ((da < 0) & (db < 0)).any(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = da / (da - db)
    t0 = np.max(np.where(da < 0, t, 0.0), axis=1)
    t1 = np.min(np.where(db < 0, t, 1.0), axis=1)
    ok = ~reject & (t0 <= t1)
    idx = np.flatnonzero(ok)
    a = pos[idx, 0]
    b = pos[idx, 1]
    aa = attr[idx, 0]
    ab = attr[idx, 1]
    t0 = t0[idx][:, None]
    t1 = t1[idx][:, None]
    np_ = np.stack([a + t0 * (b - a), b + (1.0 - t1) * (a - b)], axis=1)
    na = np.stack([aa + t0 * (ab - aa), ab + (1.0 - t1) * (aa - ab)], axis=1)
    # untouched ends stay bit-exact
    np_[:, 0] = np.where(t0 == 0.0, a, np_[:, 0])
    np_[:, 1] = np.where(t1 == 1.0, b, np_[:, 1])
    na[:, 0] = np.where(t0 == 0.0, aa, na[:, 0])
    na[:, 1] = np.where(t1 == 1.0, ab, na[:, 1])
    return np_, na, idx


def inside_points(pos: np.ndarray, pl: np.ndarray) -> np.ndarray:
    """(n,) bool: points inside every plane (GL 1.5 §2.14.8: a point is clipped whole)."""
    if pos.shape[0] == 0:
        return np.zeros(0, bool)
    d = pl[:, :4] @ pos.T + pl[:, 4:5]          # (P, n): reductions run along n
    return (d >= 0.0).all(axis=0)
