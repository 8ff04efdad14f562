"""Triangle setup, coverage, attribute interpolation, lines and points.

Method (all vectorised; no Python loop per pixel or per fragment):

* **Snapping.** Screen positions are snapped to 1/256 pixel (8 sub-pixel bits, the
  precision D3D10+ rasterization rules require; DX6/7 and GL 1.x leave it to the
  implementation). Edge functions are evaluated on these integers in float64, where every
  product stays below 2**53, so they are *exact*: an edge shared by two triangles gives
  exactly opposite values and no pixel is lost or hit twice.
* **Fill rule.** Top-left (D3D documented; GL only asks for consistency, we use the same
  rule in screen space): a sample exactly on an edge belongs to the triangle when the edge
  is a top edge (horizontal, interior below) or a left edge. Pixel (i, j) is sampled at
  (i + c, j + c), c = 0 for D3D and 0.5 for GL.
* **Bands.** The screen is cut into bands of rows (about 16k pixels each, so the
  temporaries of a band stay in L2). Triangles are binned to the bands their bounding
  box touches; inside a band the exact covered span of every (triangle, row) is
  computed from the edge functions at once (``_spans``), and the spans are enumerated
  into fragments -- no candidate pixel is tested and rejected.
* **Interpolation.** Per triangle and attribute a plane ``c0 + ci*(i - i0) + cj*(j - j0)``
  (relative to the triangle's bounding-box corner, so float32 keeps its precision).
  Perspective correctness: attributes are interpolated as a/w and 1/w and divided per
  fragment; depth is linear in screen space. Derivatives for the LOD are analytic (from
  the same planes, the quotient rule) -- exact and cheap.
* **Order.** Fragments come out in primitive order. ``layers`` splits a batch into layers
  of distinct pixels -- the k-th fragment of every pixel -- by a stable sort on the pixel,
  so the order-dependent output merger runs vectorised per layer and still sees each
  pixel's fragments in primitive order.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SUB = 256.0            # sub-pixel steps per pixel
BAND_PIXELS = 16384    # target pixels per band
CHUNK = 65536          # candidate pixels per batch inside a band
SLICE_RUN = 48         # mean fragments per triangle above which plane evaluation uses slices


@dataclass
class Triangles:
    """Set-up triangles (T of them).

    src: (T,) index of each triangle in the list given to :func:`setup`.
    i0, j0, i1, j1: (T,) int64 inclusive pixel bounding box (scissored).
    edge: (T, 9) float64 edge coefficients (A, B, C) x 3: inside iff A i + B j + C >= 0.
    planes: (T, 3, K) float32 (c0, ci, cj) per plane column, relative to (i0, j0).
    cw: (T,) bool, True when the triangle is clockwise on screen (y down)."""

    src: np.ndarray
    i0: np.ndarray
    j0: np.ndarray
    i1: np.ndarray
    j1: np.ndarray
    edge: np.ndarray
    planes: np.ndarray
    cw: np.ndarray

    @property
    def count(self) -> int:
        return int(self.src.size)


def snap(v: np.ndarray) -> np.ndarray:
    return np.rint(v * SUB)


def signed_area(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Twice the signed area of (T, 3) screen triangles on the snapped grid (1/256 px
    units); > 0 is clockwise on screen (y down). Exact."""
    X = snap(xs)
    Y = snap(ys)
    return (X[:, 1] - X[:, 0]) * (Y[:, 2] - Y[:, 0]) - (X[:, 2] - X[:, 0]) * (Y[:, 1] - Y[:, 0])


def keep_after_cull(area: np.ndarray, cull: str) -> np.ndarray:
    """Drop zero-area triangles and the culled winding ("cw": area > 0, "ccw": < 0)."""
    keep = area != 0.0
    if cull == "cw":
        keep &= area < 0.0
    elif cull == "ccw":
        keep &= area > 0.0
    return keep


def setup(xs, ys, vals, c: float, scissor: tuple, cull: str = "none") -> Triangles:
    """Set up (T, 3) screen triangles. vals: (T, 3, K) float64 values of the plane columns
    at the corners (already multiplied by 1/w where perspective applies)."""
    X = snap(xs)
    Y = snap(ys)
    area = (X[:, 1] - X[:, 0]) * (Y[:, 2] - Y[:, 0]) - (X[:, 2] - X[:, 0]) * (Y[:, 1] - Y[:, 0])
    keep = keep_after_cull(area, cull)
    # bounding box of sample points: pixel i is a candidate when min x <= i + c <= max x
    U = X / SUB - c
    Vv = Y / SUB - c
    si0, sj0, si1, sj1 = scissor
    i0 = np.maximum(np.ceil(U.min(axis=1)), si0)
    i1 = np.minimum(np.floor(U.max(axis=1)), si1)
    j0 = np.maximum(np.ceil(Vv.min(axis=1)), sj0)
    j1 = np.minimum(np.floor(Vv.max(axis=1)), sj1)
    keep &= (i0 <= i1) & (j0 <= j1)
    src = np.flatnonzero(keep)
    X, Y, U, Vv, area = X[src], Y[src], U[src], Vv[src], area[src]
    i0, i1, j0, j1 = (a[src].astype(np.int64) for a in (i0, i1, j0, j1))
    vals = vals[src]
    T = src.size
    cw = area > 0.0
    # orient every triangle clockwise for the edge functions (swap corners 1 and 2)
    Xo = X.copy()
    Yo = Y.copy()
    neg = ~cw
    Xo[neg, 1], Xo[neg, 2] = X[neg, 2], X[neg, 1]
    Yo[neg, 1], Yo[neg, 2] = Y[neg, 2], Y[neg, 1]
    h = c * SUB
    edge = np.empty((T, 9))
    for k in range(3):
        ax, ay = Xo[:, k], Yo[:, k]
        bx, by = Xo[:, (k + 1) % 3], Yo[:, (k + 1) % 3]
        ex = bx - ax
        ey = by - ay
        # E(i, j) = ex * (SUB j + h - ay) - ey * (SUB i + h - ax), integers
        A = -ey * SUB
        B = ex * SUB
        C = ex * (h - ay) - ey * (h - ax)
        # top-left rule: a sample on a top or left edge is inside, on others outside
        topleft = (ey < 0.0) | ((ey == 0.0) & (ex > 0.0))
        C = C - np.where(topleft, 0.0, 1.0)
        edge[:, 3 * k] = A
        edge[:, 3 * k + 1] = B
        edge[:, 3 * k + 2] = C
    # attribute planes in pixel-index space, relative to (i0, j0)
    du1 = U[:, 1] - U[:, 0]
    dv1 = Vv[:, 1] - Vv[:, 0]
    du2 = U[:, 2] - U[:, 0]
    dv2 = Vv[:, 2] - Vv[:, 0]
    det = (du1 * dv2 - du2 * dv1)[:, None]
    d1 = vals[:, 1] - vals[:, 0]
    d2 = vals[:, 2] - vals[:, 0]
    ci = (d1 * dv2[:, None] - d2 * dv1[:, None]) / det
    cj = (d2 * du1[:, None] - d1 * du2[:, None]) / det
    c0 = vals[:, 0] + ci * (i0 - U[:, 0])[:, None] + cj * (j0 - Vv[:, 0])[:, None]
    planes = np.stack([c0, ci, cj], axis=1).astype(np.float32)
    return Triangles(src, i0, j0, i1, j1, edge, planes, cw)


def band_height(width: int) -> int:
    return max(4, min(256, BAND_PIXELS // max(int(width), 1)))


def bin_bands(tris: Triangles, bh: int):
    """Sort (triangle, band) work items by band, primitive order inside each band.
    Returns (band (N,), tri (N,)) int64."""
    b0 = tris.j0 // bh
    b1 = tris.j1 // bh
    nb = b1 - b0 + 1
    tot = int(nb.sum())
    tri = np.repeat(np.arange(tris.count), nb)
    start = np.repeat(np.cumsum(nb) - nb, nb)
    band = np.repeat(b0, nb) + (np.arange(tot) - start)
    order = np.argsort(band, kind="stable")
    return band[order], tri[order]


def _spans(tris: Triangles, items: np.ndarray, r0: np.ndarray, r1: np.ndarray):
    """Exact covered span of every (item, row): returns (t, j, lo, hi) per row.

    For edge A i + B j + C >= 0 the bound on i is ceil(-(B j + C) / A) (A > 0) or
    floor(-(B j + C) / A) (A < 0). All operands are integers below 2**53, so the products
    are exact and the correctly rounded quotient is an integer exactly when the true
    quotient is one; otherwise it is at least 1/|A| away from any integer, far more than
    the rounding error -- ceil/floor of the float quotient is therefore exact."""
    nr = r1 - r0 + 1
    R = int(nr.sum())
    it = np.repeat(np.arange(items.size), nr)
    j = r0[it] + (np.arange(R) - np.repeat(np.cumsum(nr) - nr, nr))
    t = items[it]
    fj = j.astype(np.float64)
    lo = tris.i0[t].astype(np.float64)
    hi = tris.i1[t].astype(np.float64)
    e = tris.edge[t]
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in range(3):
            A = e[:, 3 * k]
            rhs = -(e[:, 3 * k + 1] * fj + e[:, 3 * k + 2])
            q = rhs / A
            pos = A > 0.0
            neg = A < 0.0
            lo = np.where(pos, np.maximum(lo, np.ceil(q)), lo)
            hi = np.where(neg, np.minimum(hi, np.floor(q)), hi)
            # A == 0 (horizontal edge): the whole row is in or out
            out = (A == 0.0) & (rhs > 0.0)
            hi = np.where(out, lo - 1.0, hi)
    return t, j, lo.astype(np.int64), hi.astype(np.int64)


def _enumerate(t, j, lo, hi):
    cnt = np.maximum(hi - lo + 1, 0)
    tot = int(cnt.sum())
    r = np.repeat(np.arange(t.size), cnt)
    i = np.repeat(lo - (np.cumsum(cnt) - cnt), cnt) + np.arange(tot)
    return t[r], i, j[r]


def band_chunks(tris: Triangles, items: np.ndarray, y0: int, y1: int):
    """Yield fragment batches (tri (n,), i (n,), j (n,)) int64 of one band, in primitive
    order (triangle, then row, then column); a band with many candidate pixels is split
    into consecutive chunks of items."""
    r0 = np.maximum(tris.j0[items], y0)
    r1 = np.minimum(tris.j1[items], y1 - 1)
    rows = r1 - r0 + 1
    cols = tris.i1[items] - tris.i0[items] + 1
    area = rows * cols
    cum = np.cumsum(area)
    cid = (cum - area) // CHUNK
    if cid.size and cid[-1] > 0:
        bounds = np.flatnonzero(np.diff(cid)) + 1
        pieces = np.split(np.arange(items.size), bounds)
    else:
        pieces = [slice(None)]
    for sl in pieces:
        t, j, lo, hi = _spans(tris, items[sl], r0[sl], r1[sl])
        t, i, j = _enumerate(t, j, lo, hi)
        if t.size:
            yield t, i, j


def interpolate(tris: Triangles, t: np.ndarray, i: np.ndarray, j: np.ndarray,
                grad_cols=()):
    """Evaluate the plane columns at fragments.

    Returns V (K, n) float32 and G (2, len(grad_cols), n) float32: the plane gradients
    (d/di, d/dj) of the requested columns (None when none are requested). Fragments must
    be grouped by triangle (as :func:`band_chunks` yields them). Both evaluation paths
    compute ``(ci*di + cj*dj) + c0`` in the same order, so results are bit-identical
    whichever path a fragment takes."""
    n = t.size
    K = tris.planes.shape[2]
    di = (i - tris.i0[t]).astype(np.float32)
    dj = (j - tris.j0[t]).astype(np.float32)
    gc = list(grad_cols)
    if n == 0:
        return np.zeros((K, 0), np.float32), (np.zeros((2, len(gc), 0), np.float32) if gc else None)
    brk = np.flatnonzero(t[1:] != t[:-1]) + 1
    nruns = brk.size + 1
    G = np.empty((2, len(gc), n), np.float32) if gc else None
    if nruns * SLICE_RUN <= n:
        V = np.empty((K, n), np.float32)
        starts = np.concatenate(([0], brk))
        ends = np.concatenate((brk, [n]))
        tmp = np.empty((K, int((ends - starts).max())), np.float32)
        for s, e in zip(starts.tolist(), ends.tolist()):
            P = tris.planes[t[s]]
            out = V[:, s:e]
            tm = tmp[:, : e - s]
            np.multiply(P[1][:, None], di[None, s:e], out=out)
            np.multiply(P[2][:, None], dj[None, s:e], out=tm)
            np.add(out, tm, out=out)
            np.add(out, P[0][:, None], out=out)
            if gc:
                G[0, :, s:e] = P[1][gc][:, None]
                G[1, :, s:e] = P[2][gc][:, None]
        return V, G
    R = tris.planes[t]                     # (n, 3, K) row gather
    V = R[:, 1, :] * di[:, None]
    V += R[:, 2, :] * dj[:, None]
    V += R[:, 0, :]
    if gc:
        G[0] = R[:, 1, gc].T
        G[1] = R[:, 2, gc].T
    return np.ascontiguousarray(V.T), G


def layers(pix: np.ndarray, size: int) -> list:
    """Split a batch into layers of distinct pixels, in primitive order.

    pix: (n,) flat pixel indices (< size) of fragments given in primitive order.
    Returns [None] when all pixels are distinct (one layer: everything), else a list of
    index arrays: layer k holds the k-th fragment (in primitive order) of every pixel
    that has more than k fragments."""
    n = pix.size
    if n == 0:
        return []
    cnt = np.bincount(pix, minlength=size)
    if cnt.max() <= 1:
        return [None]
    order = np.argsort(pix, kind="stable")     # stable: primitive order within a pixel
    sp = pix[order]
    first = np.empty(n, bool)
    first[0] = True
    np.not_equal(sp[1:], sp[:-1], out=first[1:])
    gstart = np.flatnonzero(first)
    rank = np.arange(n) - np.repeat(gstart, np.diff(np.append(gstart, n)))
    o2 = np.argsort(rank, kind="stable")
    byrank = order[o2]
    bounds = np.cumsum(np.bincount(rank))
    return np.split(byrank, bounds[:-1])


# ---------------------------------------------------------------------------------------
# lines and points
# ---------------------------------------------------------------------------------------
def line_fragments(xs: np.ndarray, ys: np.ndarray, c: float, scissor: tuple):
    """Rasterize (L, 2) screen segments one pixel wide.

    A DDA along the major axis: the segment produces one fragment for every column (x
    major) or row (y major) whose pixel centre lies in [start, end) along that axis -- the
    start is included and the end excluded, as GL's diamond-exit rule does for segments
    between pixel centres (GL 1.5 §3.4.1) and as D3D's line rules do, so connected strips
    hit their shared vertex once. The minor coordinate is the pixel nearest the line
    (ties round up). Returns (seg, i, j, t) with t the screen-space parameter in [0, 1)."""
    L = xs.shape[0]
    if L == 0:
        z = np.zeros(0, np.int64)
        return z, z, z, np.zeros(0)
    u = xs - c
    v = ys - c
    du = u[:, 1] - u[:, 0]
    dv = v[:, 1] - v[:, 0]
    xmaj = np.abs(du) >= np.abs(dv)
    a = np.where(xmaj, u[:, 0], v[:, 0])          # major-axis start / end
    b = np.where(xmaj, u[:, 1], v[:, 1])
    pa = np.where(xmaj, v[:, 0], u[:, 0])         # minor-axis start / end
    pb = np.where(xmaj, v[:, 1], u[:, 1])
    fwd = b > a
    first = np.where(fwd, np.ceil(a), np.floor(a))
    count = np.where(fwd, np.ceil(b) - np.ceil(a), np.floor(a) - np.floor(b)).astype(np.int64)
    count = np.maximum(count, 0)
    tot = int(count.sum())
    seg = np.repeat(np.arange(L), count)
    m = np.arange(tot) - np.repeat(np.cumsum(count) - count, count)
    step = np.where(fwd, 1.0, -1.0)[seg]
    k = first[seg] + m * step
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (k - a[seg]) / (b - a)[seg]
    minor = np.floor(pa[seg] + t * (pb - pa)[seg] + 0.5)
    xm = xmaj[seg]
    i = np.where(xm, k, minor).astype(np.int64)
    j = np.where(xm, minor, k).astype(np.int64)
    si0, sj0, si1, sj1 = scissor
    ok = (i >= si0) & (i <= si1) & (j >= sj0) & (j <= sj1)
    return seg[ok], i[ok], j[ok], t[ok]


def point_fragments(xs: np.ndarray, ys: np.ndarray, size: float, c: float, scissor: tuple):
    """Square points of side ``size`` (1 by default): the pixels whose centre lies in
    [x - s/2, x + s/2) x [y - s/2, y + s/2) (GL 1.5 §3.3, non-antialiased points).
    Returns (point, i, j)."""
    s = max(float(size), 1.0)
    u = xs - c
    v = ys - c
    ia = np.ceil(u - s / 2)
    ib = np.ceil(u + s / 2) - 1
    ja = np.ceil(v - s / 2)
    jb = np.ceil(v + s / 2) - 1
    w = (ib - ia + 1).astype(np.int64)
    h = (jb - ja + 1).astype(np.int64)
    sizes = np.maximum(w, 0) * np.maximum(h, 0)
    tot = int(sizes.sum())
    p = np.repeat(np.arange(xs.size), sizes)
    off = np.arange(tot) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    ww = w[p]
    rr = off // ww
    i = (ia[p] + (off - rr * ww)).astype(np.int64)
    j = (ja[p] + rr).astype(np.int64)
    si0, sj0, si1, sj1 = scissor
    ok = (i >= si0) & (i <= si1) & (j >= sj0) & (j <= sj1)
    return p[ok], i[ok], j[ok]
