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
* **Bands.** The screen is cut into bands of rows (about 24k pixels each, so the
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
# Target pixels per band. Measured (bench/README.md, round 4): 16k-24k-pixel bands keep a
# band's temporaries in the 2 MiB L2; since the sampler gathers only the channels it
# needs, 24k beats 16k by 5-10 % (fewer per-band calls) and 32k starts to lose again.
BAND_PIXELS = 24576
CHUNK = 65536          # candidate pixels per batch inside a band
# Mean fragments per triangle above which plane evaluation uses slices; measured: the
# per-run Python loop only beats the np.repeat expansion for runs of thousands of fragments.
SLICE_RUN = 2048


@dataclass
class Triangles:
    """Set-up triangles (T of them).

    src: (T,) index of each triangle in the list given to :func:`setup`.
    i0, j0, i1, j1: (T,) int64 inclusive pixel bounding box (scissored).
    edge: (T, 9) float64 edge coefficients (A, B, C) x 3: inside iff A i + B j + C >= 0.
    planes: (3, K, T) float32 (c0, ci, cj) per plane column, relative to (i0, j0).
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


SETUP_BLOCK = 8192     # triangles per set-up block (temporaries stay in cache)


def _min3(a):
    return np.minimum(np.minimum(a[0], a[1]), a[2])


def _max3(a):
    return np.maximum(np.maximum(a[0], a[1]), a[2])


def setup(xs, ys, zs, invw, attrs, c: float, scissor: tuple, cull: str = "none",
          persp: bool = True) -> Triangles:
    """Set up T screen triangles.

    xs, ys, zs, invw: (T, 3) float64 corner values; attrs: (A, 3, T) corner values of the
    interpolated attributes (attribute-major, so every numpy loop runs along the T axis).
    The plane columns are [z, 1/w, a_k/w ...] with ``persp`` and [z, a_k ...] without (an
    affine draw: every 1/w equal). Work is done in blocks of SETUP_BLOCK triangles."""
    X = snap(np.ascontiguousarray(xs.T))          # (3, T)
    Y = snap(np.ascontiguousarray(ys.T))
    area = (X[1] - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (Y[1] - Y[0])
    keep = keep_after_cull(area, cull)
    # bounding box of sample points: pixel i is a candidate when min x <= i + c <= max x
    U = X / SUB - c
    Vv = Y / SUB - c
    si0, sj0, si1, sj1 = scissor
    i0 = np.maximum(np.ceil(_min3(U)), si0)
    i1 = np.minimum(np.floor(_max3(U)), si1)
    j0 = np.maximum(np.ceil(_min3(Vv)), sj0)
    j1 = np.minimum(np.floor(_max3(Vv)), sj1)
    keep &= (i0 <= i1) & (j0 <= j1)
    zs = np.ascontiguousarray(zs.T)
    invw = np.ascontiguousarray(invw.T)
    if keep.all():
        src = np.arange(keep.size)
    else:
        src = np.flatnonzero(keep)
        X, Y, U, Vv = X[:, src], Y[:, src], U[:, src], Vv[:, src]
        area, i0, i1, j0, j1 = area[src], i0[src], i1[src], j0[src], j1[src]
        zs, invw, attrs = zs[:, src], invw[:, src], attrs[:, :, src]
    T = src.size
    na = attrs.shape[0]
    K = na + (2 if persp else 1)
    edge = np.empty((9, T))
    planes = np.empty((3, K, T), np.float32)
    cw = area > 0.0
    h = c * SUB
    for b0 in range(0, T, SETUP_BLOCK):
        b1 = min(b0 + SETUP_BLOCK, T)
        sl = slice(b0, b1)
        Xb, Yb = X[:, sl], Y[:, sl]
        # orient every triangle clockwise for the edge functions (swap corners 1 and 2)
        pos_ = cw[sl]
        Xo = (Xb[0], np.where(pos_, Xb[1], Xb[2]), np.where(pos_, Xb[2], Xb[1]))
        Yo = (Yb[0], np.where(pos_, Yb[1], Yb[2]), np.where(pos_, Yb[2], Yb[1]))
        for k in range(3):
            ax, ay = Xo[k], Yo[k]
            bx, by = Xo[(k + 1) % 3], Yo[(k + 1) % 3]
            ex = bx - ax
            ey = by - ay
            # E(i, j) = ex * (SUB j + h - ay) - ey * (SUB i + h - ax), integers
            edge[3 * k, sl] = -ey * SUB
            edge[3 * k + 1, sl] = ex * SUB
            # top-left rule: a sample on a top or left edge is inside, on others outside
            topleft = (ey < 0.0) | ((ey == 0.0) & (ex > 0.0))
            edge[3 * k + 2, sl] = ex * (h - ay) - ey * (h - ax) - np.where(topleft, 0.0, 1.0)
        # attribute planes in pixel-index space, relative to (i0, j0)
        Ub, Vb = U[:, sl], Vv[:, sl]
        du1 = Ub[1] - Ub[0]
        dv1 = Vb[1] - Vb[0]
        du2 = Ub[2] - Ub[0]
        dv2 = Vb[2] - Vb[0]
        rdet = 1.0 / (du1 * dv2 - du2 * dv1)
        n = b1 - b0
        vals = np.empty((3, K, n))                 # corner, column, triangle
        vals[:, 0] = zs[:, sl]
        if persp:
            vals[:, 1] = invw[:, sl]
            np.multiply(attrs[:, :, sl].transpose(1, 0, 2), invw[:, sl][:, None, :], out=vals[:, 2:])
        else:
            vals[:, 1:] = attrs[:, :, sl].transpose(1, 0, 2)
        d1 = vals[1] - vals[0]
        d2 = vals[2] - vals[0]
        ci = d1 * (dv2 * rdet) - d2 * (dv1 * rdet)
        cj = d2 * (du1 * rdet) - d1 * (du2 * rdet)
        planes[1, :, sl] = ci
        planes[2, :, sl] = cj
        ci *= i0[sl] - Ub[0]
        cj *= j0[sl] - Vb[0]
        ci += cj
        ci += vals[0]
        planes[0, :, sl] = ci
    return Triangles(src, i0.astype(np.int64), j0.astype(np.int64), i1.astype(np.int64),
                     j1.astype(np.int64), np.ascontiguousarray(edge.T), planes, cw)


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
    # Per-item values are repeated to their rows (no per-row gathers), and the three
    # edges are handled together as (3, R) planes: the bounds are a max / min over the
    # edges, which is exact and order-free.
    nr = r1 - r0 + 1
    R = int(nr.sum())
    start = np.cumsum(nr)
    start -= nr
    j = (r0 - start).repeat(nr)
    j += _arange(R)
    t = items.repeat(nr)
    fj = j.astype(np.float64)
    lo = tris.i0[items].astype(np.float64).repeat(nr)
    hi = tris.i1[items].astype(np.float64).repeat(nr)
    e = tris.edge[items].T.repeat(nr, axis=1)          # (9, R)
    A = e[0::3]
    with np.errstate(divide="ignore", invalid="ignore"):
        rhs = np.multiply(e[1::3], fj)
        rhs += e[2::3]
        np.negative(rhs, out=rhs)
        q = rhs / A
        # A > 0: i >= ceil(q); A < 0: i <= floor(q)
        lo = np.maximum(lo, np.where(A > 0.0, np.ceil(q), -np.inf).max(axis=0))
        hi = np.minimum(hi, np.where(A < 0.0, np.floor(q), np.inf).min(axis=0))
        # A == 0 (horizontal edge): the whole row is in or out; an out row is left empty
        # (hi < lo), which is all the enumeration looks at
        out = ((A == 0.0) & (rhs > 0.0)).any(axis=0)
        hi[out] = lo[out] - 1.0
    return t, j, lo.astype(np.int64), hi.astype(np.int64)


_ARANGE = np.arange(0)


def _arange(n: int) -> np.ndarray:
    """``np.arange(n)`` (int64), as a read-only view of a cached, grown-on-demand range."""
    global _ARANGE
    a = _ARANGE  # one read of the global: band threads may grow it concurrently
    if a.size < n:
        a = np.arange(max(n, 2 * a.size))
        a.flags.writeable = False
        _ARANGE = a
    return a[:n]


def _enumerate(t, j, lo, hi):
    cnt = np.maximum(hi - lo + 1, 0)
    tot = int(cnt.sum())
    off = np.cumsum(cnt)
    off -= cnt
    np.subtract(lo, off, out=off)
    i = off.repeat(cnt)
    i += _arange(tot)
    # repeating t and j directly equals gathering them at repeat(arange, cnt)
    return t.repeat(cnt), i, j.repeat(cnt)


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
    K = tris.planes.shape[1]
    gc = list(grad_cols)
    if n == 0:
        return np.zeros((K, 0), np.float32), (np.zeros((2, len(gc), 0), np.float32) if gc else None)
    brk = np.flatnonzero(t[1:] != t[:-1]) + 1
    nruns = brk.size + 1
    # fragments come in runs of one triangle: per-triangle values are repeated over the
    # runs (cheaper than a per-fragment gather, same values)
    starts = np.empty(nruns, np.int64)
    starts[0] = 0
    starts[1:] = brk
    lens = np.empty(nruns, np.int64)
    lens[:-1] = brk
    lens[-1] = n
    lens -= starts
    tr = t[starts]
    di = np.subtract(i, tris.i0[tr].repeat(lens)).astype(np.float32)
    dj = np.subtract(j, tris.j0[tr].repeat(lens)).astype(np.float32)
    G = np.empty((2, len(gc), n), np.float32) if gc else None
    if nruns * SLICE_RUN <= n:
        V = np.empty((K, n), np.float32)
        ends = np.concatenate((brk, [n]))
        tmp = np.empty((K, int(lens.max())), np.float32)
        for s, e in zip(starts.tolist(), ends.tolist()):
            P = tris.planes[:, :, t[s]]            # (3, K)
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
    # many small triangles: expand the plane coefficients to their fragments, one
    # coefficient set at a time (each (K, n) block stays in cache), in the slice path's
    # order (ci*di + cj*dj) + c0
    P = tris.planes[:, :, tr]                      # (3, K, runs)
    V = P[1].repeat(lens, axis=1)
    V *= di
    tmp = P[2].repeat(lens, axis=1)
    tmp *= dj
    V += tmp
    V += P[0].repeat(lens, axis=1)
    for g, k in enumerate(gc):
        G[0, g] = P[1, k].repeat(lens)
        G[1, g] = P[2, k].repeat(lens)
    return V, G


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
def line_fragments(xs: np.ndarray, ys: np.ndarray, c: float, scissor: tuple,
                   width: float = 1.0, y_up: bool = False):
    """Rasterize (L, 2) screen segments with the diamond-exit rule, ``width`` pixels wide.

    GL 1.5 §3.4.1 (and the D3D line rules, which are the same diamond test): pixel f is
    produced when the segment *exits* the diamond |x - x_f| + |y - y_f| < 1/2 around its
    sample point, i.e. the exit point lies on the segment (start excluded, end included).
    For an x-major segment only the nearest row of each column can be hit; per candidate
    column the exit point along the major axis is solved exactly (u + |e + m u| = 1/2, e the
    minor offset at the column centre, m the slope), so the rule is vectorised over all
    columns of all segments. Returns (seg, i, j, t) with t the screen-space parameter of the
    column centre, clamped to [0, 1].

    Wide lines (GL 1.5 §3.4.2, non-antialiased): the width is rounded to the nearest
    integer w (0 counts as 1); the segment is moved by -(w - 1)/2 in the minor direction
    (window y for x-major, x for y-major) and rasterized one pixel wide, and each fragment
    becomes a column (row) of w fragments growing in +minor, every one with the base
    fragment's parameter t. ``y_up``: window y runs up the screen (GL, whose window y this
    screen space flips), so the window's -y offset and +y growth are +y and -y here. D3D
    has no line width."""
    L = xs.shape[0]
    if L == 0:
        z = np.zeros(0, np.int64)
        return z, z, z, np.zeros(0)
    u = xs - c                      # pixel-index space: sample of pixel k at k
    v = ys - c
    du = u[:, 1] - u[:, 0]
    dv = v[:, 1] - v[:, 0]
    xmaj = np.abs(du) >= np.abs(dv)
    wide = max(int(np.floor(float(width) + 0.5)), 1)
    if wide > 1:
        half = (wide - 1) / 2.0
        ysign = 1.0 if y_up else -1.0        # screen-y offset of the window's -minor
        v = v + np.where(xmaj, ysign * half, 0.0)[:, None]
        u = u - np.where(xmaj, 0.0, half)[:, None]
    a = np.where(xmaj, u[:, 0], v[:, 0])          # major-axis start / end
    b = np.where(xmaj, u[:, 1], v[:, 1])
    pa = np.where(xmaj, v[:, 0], u[:, 0])         # minor-axis start / end
    pb = np.where(xmaj, v[:, 1], u[:, 1])
    sgn = np.where(b >= a, 1.0, -1.0)             # walk in the forward direction
    A = a * sgn
    B = b * sgn
    length = B - A
    with np.errstate(divide="ignore", invalid="ignore"):
        m = np.where(length > 0, (pb - pa) / length, 0.0)
    # candidate columns (forward coordinates): A - 1/2 < K <= B
    k0 = np.floor(A - 0.5) + 1.0
    k1 = np.floor(B)
    count = np.maximum(k1 - k0 + 1.0, 0.0).astype(np.int64)
    count[length <= 0] = 0
    tot = int(count.sum())
    seg = np.repeat(np.arange(L), count)
    K = k0[seg] + (np.arange(tot) - np.repeat(np.cumsum(count) - count, count))
    As, Bs, ms = A[seg], B[seg], m[seg]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (K - As) / length[seg]
    minor = pa[seg] + t * (pb - pa)[seg]
    row = np.floor(minor + 0.5)
    # e in [-1/2, 1/2). A line exactly between two rows (e = -1/2) only touches the
    # diamonds' corners and strictly would produce nothing; like hardware, we perturb it
    # towards the higher row (GL 1.5 §3.4.1 allows such deviations from the diamond rule).
    e = minor - row
    with np.errstate(divide="ignore", invalid="ignore"):
        u1 = (0.5 - e) / (1.0 + ms)                # exit where e + m u >= 0
        u2 = (0.5 + e) / (1.0 - ms)                # exit where e + m u < 0
    v1 = np.isfinite(u1) & (e + ms * u1 >= -1e-12)
    v2 = np.isfinite(u2) & (e + ms * u2 < 1e-12)
    uexit = np.maximum(np.where(v1, u1, -np.inf), np.where(v2, u2, -np.inf))
    xe = K + uexit
    ok = (xe > As) & (xe <= Bs)
    seg, K, row, t = seg[ok], K[ok], row[ok], np.clip(t[ok], 0.0, 1.0)
    k = K * sgn[seg]
    xm = xmaj[seg]
    i = np.where(xm, k, row).astype(np.int64)
    j = np.where(xm, row, k).astype(np.int64)
    if wide > 1:
        # the column (row) of each fragment: offsets 0..w-1 along +minor in window space
        n = seg.size
        off = np.tile(np.arange(wide, dtype=np.int64), n)
        seg, i, j, t, xm = (a.repeat(wide) for a in (seg, i, j, t, xm))
        i = i + np.where(xm, 0, off)
        j = j + np.where(xm, -off if y_up else off, 0)
    si0, sj0, si1, sj1 = scissor
    ok = (i >= si0) & (i <= si1) & (j >= sj0) & (j <= sj1)
    return seg[ok], i[ok], j[ok], t[ok]


def point_fragments(xs: np.ndarray, ys: np.ndarray, size: float, c: float, scissor: tuple):
    """Square points of side ``size`` (1 by default). Returns (point, i, j).

    GL (``c == 0.5``), GL 1.5 §3.3, non-antialiased points: the size is rounded to the
    nearest integer; the square is centred at (floor(x) + 1/2, floor(y) + 1/2) for an odd
    size and at (floor(x + 1/2), floor(y + 1/2)) for an even one, and covers the size x size
    pixels whose centres lie inside it (so a point at an integer position, a tie for a
    square centred on the vertex, lands where the spec and Mesa put it). D3D: the pixels
    whose centre lies in [x - s/2, x + s/2) x [y - s/2, y + s/2)."""
    s = max(float(size), 1.0)
    if c == 0.5:
        s = float(max(int(np.floor(s + 0.5)), 1))
        # ys here is screen y (down) = height - window y, so the window rule's floor
        # becomes a ceiling: height - floor(height - y) = ceil(y)
        if int(s) % 2:
            xs = np.floor(xs) + 0.5
            ys = np.ceil(ys) - 0.5
        else:
            xs = np.floor(xs + 0.5)
            ys = np.ceil(ys - 0.5)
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
