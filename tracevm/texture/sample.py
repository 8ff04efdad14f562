"""Texture sampling: addressing, nearest/linear filtering, level-of-detail and mip selection.

Everything works on whole fragment batches: coordinates are ``(3, n)`` float32 planes, a
texture level is a planar ``(4, d, h, w)`` array, and every texel fetch is one ``np.take``
on the flattened ``(k, d*h*w)`` rows of the level with integer indices computed once for
all channels -- ``k <= 4`` being the distinct varying channels the program reads (see
"channel compaction" below). Every gather passes ``mode="wrap"``: the addressing modes
already put each index in range, so wrapping never changes one, and numpy's wrap mode
skips the per-index range check of the default ``"raise"`` (measured ~25 % faster per
gather, here and in the pipeline's reorder and merge gathers).

Conventions (shared by both APIs):

* Texel space is ``u = s * width``, ``v = t * height``, ``w = r * depth``; texel ``i`` covers
  ``[i, i + 1)``, so texel centres sit at half-integers (GL 1.5 §3.8.8) -- for both APIs.
  No half-texel offset is applied for D3D: the D3D9-era "texels to pixels" offset comes
  from D3D's integer pixel centres, which the rasterizer already models
  (docs/ARCHITECTURE.md conventions); texel addressing itself is taken to be GL's. This
  is a project choice, not confirmed against D3D6/7 hardware.
* Level of detail: ``lambda = log2(rho) + lod_bias`` with ``rho`` the larger of the
  texel-space lengths of the x and y derivative vectors (GL 1.5 §3.8.8 eq. 3.17/3.18, using
  the base level's size). Minification when ``lambda > c``; ``c = 0.5`` for GL when the
  magnification filter is LINEAR and the minification filter is NEAREST_MIPMAP_* (GL 1.5
  §3.8.8), else 0. D3D has no such rule, so ``c = 0`` there.
* Mip selection per GL 1.5 §3.8.8: NEAREST picks ``base + ceil(lambda + 1/2) - 1``; LINEAR
  blends ``base + floor(lambda)`` and the next level by ``frac(lambda)``; both clamp to
  ``q = min(max_level, last level)``.
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from .cube import face_coords, select_faces

_F32 = np.float32

# ---------------------------------------------------------------- addressing
#
# Each addressing mode provides two functions for one axis of size ``size``:
#   nearest(x) -> (index int64 (m,), out_of_range bool (m,) or None)
#   linear(x)  -> (i0, i1, frac float32 (m,), out0, out1)
# ``x`` is the texture coordinate (not texels). ``out_*`` marks texel indices that read the
# border colour (None: never). Indices are always valid array indices.


def _floor_int(u: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return np.floor(u).astype(np.int64)


def _lin_split(x, size):
    # x is float32 (the caller converts), so the in-place steps round exactly like
    # ``x * size - 0.5`` and ``u - floor(u)`` written out.
    u = np.multiply(x, _F32(size), dtype=_F32)
    u -= _F32(0.5)
    fl = np.floor(u)
    with np.errstate(invalid="ignore"):
        i0 = fl.astype(np.int64)
    u -= fl
    return i0, i0 + 1, u


def _mod(i, size):
    """``i % size`` in place (floor modulo). For a power-of-two size the two's-complement
    mask gives the same value for every int64, negative ones included, and is cheaper."""
    if size & (size - 1) == 0:
        return np.bitwise_and(i, size - 1, out=i)
    return np.remainder(i, size, out=i)


def _wrap_nearest(x, size):
    # GL REPEAT / D3DTADDRESS_WRAP: only the fractional part counts (GL 1.5 §3.8.7).
    return _mod(_floor_int(x * _F32(size)), size), None


def _wrap_linear(x, size):
    i0, i1, f = _lin_split(x, size)
    return _mod(i0, size), _mod(i1, size), f, None, None


def _mirror_index(i, size):
    # GL 1.4 MIRRORED_REPEAT / D3DTADDRESS_MIRROR: period 2*size, the odd half reversed.
    k = i % (2 * size)
    return np.where(k >= size, 2 * size - 1 - k, k)


def _mirror_nearest(x, size):
    return _mirror_index(_floor_int(x * _F32(size)), size), None


def _mirror_linear(x, size):
    i0, i1, f = _lin_split(x, size)
    return _mirror_index(i0, size), _mirror_index(i1, size), f, None, None


def _edge_nearest(x, size):
    # GL CLAMP_TO_EDGE / D3DTADDRESS_CLAMP: never leave the edge texels.
    return np.clip(_floor_int(x * _F32(size)), 0, size - 1), None


def _clip_index(i, size):
    """``np.clip(i, 0, size - 1)`` in place (the ufuncs, without clip's wrapper cost)."""
    np.maximum(i, 0, out=i)
    return np.minimum(i, size - 1, out=i)


def _edge_linear(x, size):
    i0, i1, f = _lin_split(x, size)
    return _clip_index(i0, size), _clip_index(i1, size), f, None, None


def _border_nearest(x, size):
    # GL CLAMP_TO_BORDER / D3DTADDRESS_BORDER: texels outside the image read the border colour.
    i = _floor_int(x * _F32(size))
    out = (i < 0) | (i >= size)
    return np.clip(i, 0, size - 1), out


def _border_linear(x, size):
    i0, i1, f = _lin_split(x, size)
    out0 = (i0 < 0) | (i0 >= size)
    out1 = (i1 < 0) | (i1 >= size)
    return _clip_index(i0, size), _clip_index(i1, size), f, out0, out1


def _clamp_nearest(x, size):
    # GL_CLAMP: the coordinate is clamped to [0, 1] (GL 1.5 §3.8.7); with NEAREST the
    # texel index of s = 1 is size - 1 (Mesa s_texfilter.c nearest_texel_location), which
    # is the clamp-to-edge result.
    return _edge_nearest(np.clip(x, _F32(0), _F32(1)), size)


def _clamp_linear(x, size):
    # GL_CLAMP with LINEAR: clamp s to [0, 1], then the 2x2 footprint may straddle the edge
    # and the border colour blends in (GL 1.5 §3.8.7/§3.8.8; Mesa linear_texel_locations).
    return _border_linear(np.clip(x, _F32(0), _F32(1)), size)


_ADDRESS = {
    "wrap": (_wrap_nearest, _wrap_linear),
    "mirror": (_mirror_nearest, _mirror_linear),
    "clamp_to_edge": (_edge_nearest, _edge_linear),
    "border": (_border_nearest, _border_linear),
    "clamp": (_clamp_nearest, _clamp_linear),
}
_MODE_OF = {fn: name for name, fn in _ADDRESS.items()}


def _border_for(base_format: str, color, api: str) -> np.ndarray:
    """Border colour as the texture environment sees it, (4,) float32. GL interprets
    TEXTURE_BORDER_COLOR in the texture's internal format (GL 1.5 §3.8.8, table 3.15 then
    the table 3.21 expansion); D3DTSS_BORDERCOLOR is a plain colour used as is."""
    r, g, b, a = (float(c) for c in color)
    if api == "gl":
        if base_format == "alpha":
            return np.array([0.0, 0.0, 0.0, a], _F32)
        if base_format == "luminance":
            return np.array([r, r, r, 1.0], _F32)
        if base_format == "luminance_alpha":
            return np.array([r, r, r, a], _F32)
        if base_format == "intensity":
            return np.array([r, r, r, r], _F32)
        if base_format in ("rgb", "dudv"):
            return np.array([r, g, b if base_format == "rgb" else 0.0, 1.0], _F32)
    return np.array([r, g, b, a], _F32)


# ---------------------------------------------------------------- filtering


def _fetch(plane, idx, outs, border):
    """Gather texels ``(4, m)`` at flat indices; entries flagged in ``outs`` read border."""
    tex = np.take(plane, idx, axis=1, mode="wrap")
    bad = None
    for o in outs:
        if o is not None:
            bad = o if bad is None else (bad | o)
    if bad is not None and bad.any():
        tex = np.where(bad[None, :], border[:, None], tex)
    return tex


def _apply_border(tex, outs, border):
    """In place: columns of ``tex`` (4, m) flagged in any of ``outs`` read ``border``."""
    bad = None
    for o in outs:
        if o is not None:
            bad = o if bad is None else (bad | o)
    if bad is not None and bad.any():
        np.copyto(tex, border[:, None], where=bad[None, :])


def _lerp_footprint(tex, a, b):
    """In place on a gathered (k, 4, m) footprint block (corners (i0,j0), (i1,j0), (i0,j1),
    (i1,j1)): two horizontal lerps by ``a`` and a vertical one by ``b``, ``p + (q - p) * f``
    in float32. Returns the (k, m) result, a view of the block."""
    t00, t01, t10, t11 = tex[:, 0], tex[:, 1], tex[:, 2], tex[:, 3]
    # row j0: t00 + (t01 - t00) * a, into t01
    t01 -= t00
    t01 *= a
    t01 += t00
    # row j1: t10 + (t11 - t10) * a, into t11
    t11 -= t10
    t11 *= a
    t11 += t10
    # between the rows: top + (bottom - top) * b, into t11
    t11 -= t01
    t11 *= b
    t11 += t01
    return t11


def _bilinear_2d(plane, h, w, s, t, fns, border):
    """Bilinear filter of one 2D float32 level, the fast form of :func:`_filter_level`.

    plane: (k, h*w) float32 channel rows; border: (k,) their border values.
    The four footprint indices go into one (4, m) index block and all k channels of all
    4 texels come from a single ``np.take``. The weighting is two horizontal lerps and a
    vertical one, ``p + (q - p) * f`` in float32, done in place in the gathered block (no
    temporaries): 9 passes over (k, m) instead of the 4 weights and 7 passes of the
    ``sum(w_ij * t_ij)`` form. It equals that form up to float32 rounding (a few ulp);
    both are the GL 1.5 §3.8.8 eq. 3.23 weighting. Returns (k, m) float32 (a view of the
    gathered block)."""
    i0, i1, a, oi0, oi1 = fns[0][1](s, w)
    j0, j1, b, oj0, oj1 = fns[1][1](t, h)
    m = s.size
    k = plane.shape[0]
    idx = np.empty((4, m), np.intp)
    np.multiply(j0, w, out=idx[0])
    np.add(idx[0], i1, out=idx[1])
    idx[0] += i0
    np.multiply(j1, w, out=idx[2])
    np.add(idx[2], i1, out=idx[3])
    idx[2] += i0
    tex = np.take(plane, idx.reshape(-1), axis=1, mode="wrap").reshape(k, 4, m)   # channel, corner, m
    if oi0 is not None or oj0 is not None:
        for c, outs in enumerate(((oi0, oj0), (oi1, oj0), (oi0, oj1), (oi1, oj1))):
            _apply_border(tex[:, c], outs, border)
    return _lerp_footprint(tex, a, b)


def _trilinear_3d(plane, d, h, w, s, t, r, fns, border):
    """Trilinear filter of one 3D float32 level (GL 1.2 TEXTURE_3D, GL 1.5 §3.8.8
    eq. 3.24): the 8 footprint texels in one ``np.take`` and three rounds of in-place
    lerps (i, then j, then k), like :func:`_bilinear_2d`. plane: (k, d*h*w).
    Returns (k, m) float32."""
    i0, i1, a, oi0, oi1 = fns[0][1](s, w)
    j0, j1, b, oj0, oj1 = fns[1][1](t, h)
    k0, k1, c, ok0, ok1 = fns[2][1](r, d)
    m = s.size
    idx = np.empty((8, m), np.intp)
    corners = []
    for n, (k, ok) in enumerate(((k0, ok0), (k1, ok1))):
        for q, (j, oj) in enumerate(((j0, oj0), (j1, oj1))):
            row = idx[4 * n + 2 * q]
            np.multiply(k, h, out=row)
            row += j
            row *= w
            np.add(row, i1, out=idx[4 * n + 2 * q + 1])
            row += i0
            corners += [(oi0, oj, ok), (oi1, oj, ok)]
    tex = np.take(plane, idx.reshape(-1), axis=1, mode="wrap").reshape(plane.shape[0], 8, m)
    if any(o is not None for o in (oi0, oj0, ok0)):
        for n, outs in enumerate(corners):
            _apply_border(tex[:, n], outs, border)
    for n in range(0, 8, 2):                  # along i: into the odd corners
        lo, hi = tex[:, n], tex[:, n + 1]
        hi -= lo
        hi *= a
        hi += lo
    for n in (1, 5):                          # along j: into corners 3 and 7
        lo, hi = tex[:, n], tex[:, n + 2]
        hi -= lo
        hi *= b
        hi += lo
    lo, hi = tex[:, 3], tex[:, 7]             # along k
    hi -= lo
    hi *= c
    hi += lo
    return hi


# ---------------------------------------------------------------- channel compaction
#
# Many textures repeat or fix channels (luminance is L, L, L, 1; an X8R8G8B8 map has
# A = 1; a du/dv map is du, dv, 0, 1) and many programs read only some channels of a
# unit (RGB only, or alpha only). Gather cost is per element (ecosystem notes §4.2), so
# the fast paths fetch and filter only the distinct varying channels that are read and
# expand the result to (4, m) afterwards. Filtering is per channel, so a channel equal
# to another everywhere -- border included when the address mode can read the border --
# filters to the same value, and a constant one to that constant: the expanded result is
# bit-identical to filtering all four channels.

#: derived entries kept per texture level (oldest dropped first): room for a few
#: channel sets and address modes of every level, while a trace that animates a border
#: colour or cycles through programs cannot grow a texture's cache without bound
_DERIVED_PER_LEVEL = 4


def _derived_put(tex, key, level, value) -> None:
    d = tex._derived
    d[key] = (level, value)
    cap = _DERIVED_PER_LEVEL * max(len(tex.levels), 1) + 4
    while len(d) > cap:
        del d[next(iter(d))]


def _border_reads(fns, is3d) -> bool:
    axes = fns[:3] if is3d else fns[:2]
    return any(f in (_ADDRESS["border"], _ADDRESS["clamp"]) for f in axes)


def _compact(tex, level, border, channels):
    """(rows (k, N) float32, chmap [4 entries: plane row int, constant float, or None
    for a channel that is not read], border_rows (k,)) for a float32 ``level`` of
    ``tex``. ``border`` is the (4,) border colour when the address modes can read it,
    else None. ``channels``: 4 bools (read or not), or None for all. Cached on the
    texture (levels are replaced, never written in place)."""
    key = (id(level), None if border is None else border.tobytes(), channels)
    hit = tex._derived.get(key)
    if hit is not None and hit[0] is level:
        return hit[1]
    plane = level.reshape(4, -1)
    bits = plane.view(np.uint32)
    bb = None if border is None else border.view(np.uint32)
    chmap = [None] * 4
    src_rows = []                             # source channel of each plane row
    for c in range(4):
        if channels is not None and not channels[c]:
            continue
        row = bits[c]
        if row.size and (row == row[0]).all() and (bb is None or bb[c] == row[0]):
            chmap[c] = float(plane[c, 0])
            continue
        for k, sc in enumerate(src_rows):
            if np.array_equal(row, bits[sc]) and (bb is None or bb[c] == bb[sc]):
                chmap[c] = k
                break
        else:
            chmap[c] = len(src_rows)
            src_rows.append(c)
    if src_rows == list(range(len(src_rows))):
        rows = plane[:len(src_rows)]          # a leading run of channels: a view
    else:
        rows = np.ascontiguousarray(plane[src_rows])
    brd = np.zeros(len(src_rows), _F32) if border is None else border[src_rows]
    out = (rows, chmap, brd)
    _derived_put(tex, key, level, out)
    return out


def _expand(res, chmap, m):
    """(4, m) float32 from filtered plane rows ``res`` (k, m) and a channel map; channels
    that are not read hold 0. Returns ``res`` itself when the map is the identity."""
    if chmap == [0, 1, 2, 3] and res.shape[0] == 4:
        return res
    out = np.empty((4, m), _F32)
    for c, v in enumerate(chmap):
        if v is None:
            out[c] = 0.0
        elif isinstance(v, float):
            out[c] = v
        else:
            out[c] = res[v]
    return out


# ---------------------------------------------------------------- padded bilinear
#
# For GL REPEAT / D3D WRAP and GL CLAMP_TO_EDGE / D3D CLAMP (not GL's CLAMP, which can blend
# in the border) the second texel of the footprint along an axis is a function of the
# first one's position in a grid padded by one texel: wrap
# appends a copy of texel 0 after the last texel (i1 = i0 + 1 wraps to it), clamp puts
# a copy of the edge texel on both sides (floor(u) clamped to [-1, size - 1], shifted by
# one). The padded level (cached with the compaction) therefore needs one index per
# fragment -- the 4 corners are that index plus constant offsets -- and the same texels,
# weights and lerps as :func:`_bilinear_2d`, so the result is bit-identical.

_PAD_MODES = ("wrap", "clamp_to_edge")
_INT32_SAFE = _F32(2.0 ** 30)      # |u| below this: floor(u) fits int32 with room to spare


def _pad_index(mode: str, size: int) -> np.ndarray:
    """Source texel of each position of a padded axis."""
    if mode == "wrap":
        return np.concatenate((np.arange(size), [0]))
    return np.concatenate(([0], np.arange(size), [size - 1]))


def _padded(tex, level, rows, channels, modes):
    """``rows`` (k, h*w) of ``level`` laid out on the padded (h', w') grid of ``modes``
    (per axis "wrap" or "clamp_to_edge"), cached on the texture. Returns (k, h'*w')."""
    key = ("pad", id(level), channels, modes)
    hit = tex._derived.get(key)
    if hit is not None and hit[0] is level:
        return hit[1]
    _, _, h, w = level.shape
    grid = rows.reshape(rows.shape[0], h, w)
    out = np.ascontiguousarray(grid[:, _pad_index(modes[1], h)][:, :, _pad_index(modes[0], w)])
    out = out.reshape(rows.shape[0], -1)
    _derived_put(tex, key, level, out)
    return out


def _padded_axis(x, size, mode):
    """(first texel's position on the padded axis (m,) int, frac (m,) float32), or None
    when a coordinate is too large (or not finite) for the int32 path; the general path
    then handles the batch."""
    u = np.multiply(x, _F32(size), dtype=_F32)
    u -= _F32(0.5)
    # NaN fails both comparisons too
    if u.size and not (u.max() < _INT32_SAFE and u.min() > -_INT32_SAFE):
        return None
    fl = np.floor(u)
    u -= fl
    i0 = fl.astype(np.int32)
    if mode == "wrap":
        _mod(i0, size)
    else:
        np.maximum(i0, -1, out=i0)
        np.minimum(i0, size - 1, out=i0)
        i0 += 1
    return i0, u


def _bilinear_padded(prow, h, w, s, t, modes):
    """:func:`_bilinear_2d` on a padded level ``prow`` (k, h'*w') (see above), or None
    (coordinates out of the int32 range)."""
    ia = _padded_axis(s, w, modes[0])
    jb = _padded_axis(t, h, modes[1]) if ia is not None else None
    if jb is None:
        return None
    i0, a = ia
    j0, b = jb
    wp = w + 1 if modes[0] == "wrap" else w + 2
    j0 *= wp
    j0 += i0
    m = s.size
    k = prow.shape[0]
    idx = np.empty((4, m), np.intp)
    idx[0] = j0
    np.add(idx[0], 1, out=idx[1])
    np.add(idx[0], wp, out=idx[2])
    np.add(idx[0], wp + 1, out=idx[3])
    tex = np.take(prow, idx.reshape(-1), axis=1, mode="wrap").reshape(k, 4, m)
    return _lerp_footprint(tex, a, b)


def _filter_level(level, s, t, r, linear, fns, border, is3d, collect=None, tex=None,
                  channels=None):
    """Sample one planar level ``(4, d, h, w)`` at coordinates ``s, t, r`` (m,) with the
    nearest or (bi/tri)linear filter. Returns (4, m) float32. With ``tex`` (the level's
    Texture) the float32 fast paths filter only the distinct varying channels that
    ``channels`` (4 bools or None for all) says are read; unread channels hold 0."""
    _, d, h, w = level.shape
    plane = level.reshape(4, -1)
    if collect is None and plane.dtype == _F32 and (linear or not is3d):
        m = s.size
        if tex is not None:
            rows, chmap, brd = _compact(tex, level, border if _border_reads(fns, is3d) else None,
                                        channels)
        else:
            rows, chmap, brd = plane, [0, 1, 2, 3], border
        if rows.shape[0] == 0:
            res = rows[:, :0]
        elif is3d:
            res = _trilinear_3d(rows, d, h, w, s, t, r, fns, brd)
        elif linear:
            res = None
            modes = (_MODE_OF.get(fns[0]), _MODE_OF.get(fns[1]))
            if tex is not None and modes[0] in _PAD_MODES and modes[1] in _PAD_MODES:
                prow = _padded(tex, level, rows, channels, modes)
                res = _bilinear_padded(prow, h, w, s, t, modes)
            if res is None:
                res = _bilinear_2d(rows, h, w, s, t, fns, brd)
        else:
            i, oi = fns[0][0](s, w)
            j, oj = fns[1][0](t, h)
            j *= w
            j += i
            res = np.take(rows, j, axis=1, mode="wrap")
            _apply_border(res, (oi, oj), brd)
        return _expand(res, chmap, m)
    if not linear:
        i, oi = fns[0][0](s, w)
        j, oj = fns[1][0](t, h)
        if is3d:
            k, ok = fns[2][0](r, d)
        else:
            k, ok = 0, None
        idx = (k * h + j) * w + i
        out = _fetch(plane, idx, (oi, oj, ok), border)
        if collect is not None:
            collect.append(out)
        return out.astype(_F32, copy=False)

    i0, i1, a, oi0, oi1 = fns[0][1](s, w)
    j0, j1, b, oj0, oj1 = fns[1][1](t, h)
    if is3d:
        k0, k1, c, ok0, ok1 = fns[2][1](r, d)
        ks = ((k0, ok0, _F32(1) - c), (k1, ok1, c))
    else:
        ks = ((0, None, None),)
    acc = None
    for k, ok, wk in ks:
        for j, oj, wj in ((j0, oj0, _F32(1) - b), (j1, oj1, b)):
            row = (k * h + j) * w
            for i, oi, wi in ((i0, oi0, _F32(1) - a), (i1, oi1, a)):
                tex = _fetch(plane, row + i, (oi, oj, ok), border)
                if collect is not None:
                    collect.append(tex)
                wt = wi * wj if wk is None else wi * wj * wk
                term = tex * wt[None, :]
                acc = term if acc is None else acc + term
    return acc.astype(_F32, copy=False)


def _levels_and_filters(unit, tex, derivs, api, is3d, n):
    """Per-fragment level of detail. Returns (lam or None, level_a (n,), level_b (n,),
    blend (n,) float32, linear_a (n,) bool, linear_b bool)."""
    levels = tex.levels
    last = len(levels) - 1
    q = min(max(min(int(unit.max_level), last), 0), last)
    base = min(max(int(unit.base_level), 0), q)
    mag_lin = unit.mag_filter == "linear"
    min_lin = unit.min_filter == "linear"
    if derivs is None:
        # No derivatives (points, or a caller without LOD): base level, magnification.
        la = np.full(n, base, np.int64)
        return None, la, la, np.zeros(n, _F32), np.full(n, mag_lin), min_lin

    _, d0, h0, w0 = levels[base].shape
    dv = np.asarray(derivs, _F32)
    dudx, dvdx = dv[0] * _F32(w0), dv[1] * _F32(h0)
    dudy, dvdy = dv[3] * _F32(w0), dv[4] * _F32(h0)
    rx = dudx * dudx + dvdx * dvdx
    ry = dudy * dudy + dvdy * dvdy
    if is3d:
        rx = rx + (dv[2] * _F32(d0)) ** 2
        ry = ry + (dv[5] * _F32(d0)) ** 2
    rho2 = np.maximum(rx, ry)
    with np.errstate(divide="ignore", invalid="ignore"):
        # log2(rho) = 0.5 * log2(rho^2); rho = 0 gives -inf, i.e. magnification.
        lam = (_F32(0.5) * np.log2(rho2) + _F32(unit.lod_bias)).astype(_F32, copy=False)
    lam = np.nan_to_num(lam, nan=0.0, posinf=1e6, neginf=-1e6).astype(_F32, copy=False)

    mip = unit.mip_filter
    # GL 1.5 §3.8.8: c = 0.5 only for MAG LINEAR with MIN NEAREST_MIPMAP_{NEAREST,LINEAR}.
    c = 0.5 if (api == "gl" and mag_lin and not min_lin and mip != "none") else 0.0
    minify = lam > _F32(c)
    lin_a = np.where(minify, min_lin, mag_lin)
    la = np.full(n, base, np.int64)
    lb = la
    f = np.zeros(n, _F32)
    if mip == "nearest":
        step = np.ceil(np.clip(lam, -1.0, 1e4) + _F32(0.5)).astype(np.int64) - 1
        la = np.where(minify, base + np.clip(step, 0, q - base), base)
        lb = la
    elif mip == "linear":
        lp = np.clip(lam, 0.0, 1e4)
        fl = np.floor(lp)
        top = lp >= _F32(q - base)
        la = np.where(minify, np.where(top, q, base + fl.astype(np.int64)), base)
        lb = np.where(minify & ~top, la + 1, la)
        f = np.where(minify & ~top, lp - fl, _F32(0)).astype(_F32, copy=False)
    return lam, la, lb, f, lin_a, min_lin


def _blend_second_level(out, tex, s, t, r, la, lb, f, min_lin, fns, border, is3d, texels,
                        channels=None):
    """Second mip level of LINEAR mip filtering, blended into ``out`` by frac(lambda)."""
    blend = np.nonzero((f > 0) & (lb != la))[0]
    if blend.size:
        for lv in np.unique(lb[blend]):
            sel = blend[lb[blend] == lv]
            val = _filter_level(tex.levels[int(lv)], s[sel], t[sel], r[sel], min_lin, fns,
                                border, is3d, texels, tex=tex, channels=channels)
            fw = f[sel][None, :]
            out[:, sel] = out[:, sel] * (_F32(1) - fw) + val * fw
    return out


def _sample_cube(unit, tex, coords, derivs, api, collect=None, channels=None):
    """A cube map: per fragment the face by the major axis, then each face's fragments as a
    2D lookup of that face (texture/cube.py)."""
    face = select_faces(coords)
    fc, fd = face_coords(coords, face, derivs)
    n = coords.shape[1]
    out = np.zeros((4, n), _F32)
    for f in np.unique(face).tolist():
        sel = np.nonzero(face == f)[0]
        full = sel.size == n
        val = _sample_texture(unit, tex.faces[f], fc if full else fc[:, sel],
                              None if fd is None else (fd if full else fd[:, sel]), api,
                              collect, channels)
        if full:
            out = val
        else:
            out[:, sel] = val
    if collect is not None and n:
        collect["filter"] = f"{collect.get('filter', '')} face {int(face[0])}".strip()
    return out


def _sample_texture(unit, tex, coords, derivs, api, collect=None, channels=None):
    if tex.target == "cube":
        return _sample_cube(unit, tex, coords, derivs, api, collect, channels)
    if tex.target == "1d":
        # a 1D texture is a one-row 2D image read at the row's centre: only s addresses it
        # and only s's derivatives set the level of detail (GL 1.5 §3.8.8, rho from du/dx)
        coords = np.array(coords, _F32)
        coords[1] = 0.5
        if derivs is not None:
            derivs = np.array(derivs, _F32)
            derivs[1] = 0.0
            derivs[4] = 0.0
    n = coords.shape[1]
    is3d = unit.target == "3d" or tex.target == "3d"
    fns = [_ADDRESS.get(m, _ADDRESS["wrap"]) for m in tuple(unit.address) + ("wrap",) * 3][:3]
    border = _border_for(tex.base_format, unit.border_color, api)
    s = coords[0].astype(_F32, copy=False)
    t = coords[1].astype(_F32, copy=False)
    r = coords[2].astype(_F32, copy=False) if coords.shape[0] > 2 else np.zeros(n, _F32)
    if derivs is None and collect is None:
        # No derivatives: every fragment reads the base level with the magnification
        # filter (the general path's single-key case, without building per-fragment keys).
        last = len(tex.levels) - 1
        q = min(max(min(int(unit.max_level), last), 0), last)      # np.clip on scalars
        base = min(max(int(unit.base_level), 0), q)
        return _filter_level(tex.levels[base], s, t, r, unit.mag_filter == "linear", fns,
                             border, is3d, tex=tex, channels=channels).astype(_F32, copy=False)
    lam, la, lb, f, lin_a, min_lin = _levels_and_filters(unit, tex, derivs, api, is3d, n)
    texels = [] if collect is not None else None

    if collect is None and n and la.min() == la.max() and lin_a.min() == lin_a.max():
        # One level and one filter for the whole batch (the common case): no key sort.
        out = _filter_level(tex.levels[int(la[0])], s, t, r, bool(lin_a[0]), fns, border,
                            is3d, tex=tex, channels=channels).astype(_F32, copy=False)
        return _blend_second_level(out, tex, s, t, r, la, lb, f, min_lin, fns, border, is3d,
                                   None, channels)
    out = np.empty((4, n), _F32)
    key = la * 2 + lin_a.astype(np.int64)
    for kv in np.unique(key):
        sel = np.nonzero(key == kv)[0]
        full = sel.size == n
        ss, tt, rr = (s, t, r) if full else (s[sel], t[sel], r[sel])
        val = _filter_level(tex.levels[int(kv) // 2], ss, tt, rr, bool(kv % 2), fns, border,
                            is3d, texels, tex=tex, channels=channels)
        if full:
            out[:] = val
        else:
            out[:, sel] = val
    out = _blend_second_level(out, tex, s, t, r, la, lb, f, min_lin, fns, border, is3d, texels,
                              channels)
    if collect is not None:
        collect["lod"] = 0.0 if lam is None else float(lam[0])
        collect["level"] = int(la[0]) if lb[0] == la[0] or f[0] == 0 else [int(la[0]), int(lb[0])]
        name = "linear" if lin_a[0] else "nearest"
        if unit.mip_filter != "none" and lam is not None:
            name += f"_mip_{unit.mip_filter}"
        collect["filter"] = name
        collect["texels"] = [tuple(float(v) for v in tx[:, 0]) for tx in texels]
    return out


def sample(unit, coords: np.ndarray, derivs: Optional[np.ndarray], *, api: str,
           probe=None, probe_index: Optional[int] = None, unit_index: int = 0,
           channels: Optional[tuple] = None) -> np.ndarray:
    """Filtered texels of ``unit`` at ``coords``.

    coords: (3, n) final (s, t, r) texture coordinates (already projected).
    derivs: (6, n) (ds/dx, dt/dx, dr/dx, ds/dy, dt/dy, dr/dy) or None (base level,
        magnification filter).
    api: "gl" or "d3d" (the GL-only LOD constant c and border-colour interpretation).
    Returns (4, n) float32 RGBA in the texture's channel layout; a unit without a texture
    reads (1, 1, 1, 1) (the DX7 documentation's missing-texture value).
    With ``probe`` and ``probe_index`` the sample of that fragment is recorded as a
    ``"texture"`` event (``lod`` is 0.0 when there are no derivatives).
    channels: 4 bools, the channels the caller reads; the others may be skipped and then
    hold 0 (the general path still fills them). None for all four; a probe always gets
    all four.
    """
    coords = np.asarray(coords, _F32)
    n = coords.shape[1]
    tex = getattr(unit, "texture", None)
    if tex is None or not tex.levels:
        out = np.ones((4, n), _F32)
    else:
        if probe is not None and probe_index is not None:
            channels = None                   # the probe reports the whole texel
        out = _sample_texture(unit, tex, coords, derivs, api, channels=channels)
    if probe is not None and probe_index is not None and 0 <= probe_index < n:
        info = {"lod": 0.0, "level": None, "filter": "none", "texels": []}
        if tex is not None and tex.levels:
            one = coords[:, probe_index:probe_index + 1]
            d1 = None if derivs is None else np.asarray(derivs, _F32)[:, probe_index:probe_index + 1]
            _sample_texture(unit, tex, one, d1, api, info)
        probe.record("texture", unit=unit_index,
                     coords=tuple(float(c) for c in coords[:, probe_index]),
                     lod=info["lod"], level=info["level"], filter=info["filter"],
                     texels=info["texels"],
                     value=tuple(float(v) for v in out[:, probe_index]))
    return out
