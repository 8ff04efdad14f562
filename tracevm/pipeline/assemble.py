"""Primitive assembly: the vertex stream of a draw -> triangles, line segments or points.

Everything is returned as positions into the (index-resolved) vertex stream, with the
provoking vertex of each primitive for flat shading, and for triangles the edge flags
that wireframe/point fill need (the internal diagonals of quads and polygons are not
boundary edges, GL 1.5 §2.6.2 edge flags / §3.5.4).

Provoking vertices (0-based), after GL 1.5 table 2.8 (last-vertex convention) and the
first-vertex convention of ARB_provoking_vertex, which is documented there as D3D's:

==============  ==============  =============
primitive i     "first"         "last"
==============  ==============  =============
triangles       3i              3i+2
triangle_strip  i               i+2
triangle_fan    i+1             i+2
quads           4i              4i+3
quad_strip      2i              2i+3
polygon         0               0
lines           2i              2i+1
line_strip      i               i+1
line_loop       i               i+1 (mod n)
==============  ==============  =============
"""
from __future__ import annotations

import numpy as np

TRIANGLE_PRIMS = ("triangles", "triangle_strip", "triangle_fan", "quads", "quad_strip", "polygon")
LINE_PRIMS = ("lines", "line_strip", "line_loop")


def triangles(primitive: str, n: int, flat_vertex: str = "first"):
    """(tris (T, 3) int64, provoking (T,) int64, edge_flags (T, 3) bool).

    Edge k of a triangle joins its vertex k and vertex (k+1) % 3. Strip triangles keep the
    first triangle's winding: odd triangles are (i+1, i, i+2) (GL 1.5 §2.6.1; D3D
    "Triangle Strips")."""
    last = flat_vertex == "last"
    e = np.zeros((0,), np.int64)
    if primitive == "triangles":
        t = n // 3
        base = np.arange(t) * 3
        tris = np.stack([base, base + 1, base + 2], axis=1)
        prov = base + (2 if last else 0)
        flags = np.ones((t, 3), bool)
    elif primitive == "triangle_strip":
        t = max(n - 2, 0)
        i = np.arange(t)
        odd = (i & 1) == 1
        a = np.where(odd, i + 1, i)
        b = np.where(odd, i, i + 1)
        tris = np.stack([a, b, i + 2], axis=1)
        prov = i + (2 if last else 0)
        flags = np.ones((t, 3), bool)
    elif primitive == "triangle_fan":
        t = max(n - 2, 0)
        i = np.arange(t)
        tris = np.stack([np.zeros(t, np.int64), i + 1, i + 2], axis=1)
        prov = i + (2 if last else 1)
        flags = np.ones((t, 3), bool)
    elif primitive == "quads":
        q = n // 4
        base = np.arange(q) * 4
        tris = np.stack([np.stack([base, base + 1, base + 2], 1),
                         np.stack([base, base + 2, base + 3], 1)], 1).reshape(-1, 3)
        pq = base + (3 if last else 0)
        prov = np.repeat(pq, 2)
        flags = np.tile(np.array([[True, True, False], [False, True, True]]), (q, 1))
    elif primitive == "quad_strip":
        q = max(n // 2 - 1, 0)
        j = np.arange(q)
        a, b, c, d = 2 * j, 2 * j + 1, 2 * j + 3, 2 * j + 2   # boundary order of quad j
        tris = np.stack([np.stack([a, b, c], 1), np.stack([a, c, d], 1)], 1).reshape(-1, 3)
        pq = 2 * j + (3 if last else 0)
        prov = np.repeat(pq, 2)
        flags = np.tile(np.array([[True, True, False], [False, True, True]]), (q, 1))
    elif primitive == "polygon":
        t = max(n - 2, 0)
        i = np.arange(t)
        tris = np.stack([np.zeros(t, np.int64), i + 1, i + 2], axis=1)
        prov = np.zeros(t, np.int64)          # GL: the first vertex of the polygon
        flags = np.ones((t, 3), bool)
        flags[:, 0] = i == 0
        flags[:, 2] = i == t - 1
    else:
        raise ValueError(f"not a triangle primitive: {primitive!r}")
    if tris.size == 0:
        return np.zeros((0, 3), np.int64), e, np.zeros((0, 3), bool)
    return tris.astype(np.int64), prov.astype(np.int64), flags


def lines(primitive: str, n: int, flat_vertex: str = "first"):
    """(segments (L, 2) int64, provoking (L,) int64)."""
    last = flat_vertex == "last"
    if primitive == "lines":
        s = n // 2
        a = np.arange(s) * 2
        segs = np.stack([a, a + 1], 1)
    elif primitive == "line_strip":
        s = max(n - 1, 0)
        a = np.arange(s)
        segs = np.stack([a, a + 1], 1)
    elif primitive == "line_loop":
        if n < 2:
            s = 0
            segs = np.zeros((0, 2), np.int64)
        else:
            a = np.arange(n)
            segs = np.stack([a, (a + 1) % n], 1)
    else:
        raise ValueError(f"not a line primitive: {primitive!r}")
    if segs.size == 0:
        return np.zeros((0, 2), np.int64), np.zeros((0,), np.int64)
    prov = segs[:, 1] if last else segs[:, 0]
    return segs.astype(np.int64), prov.astype(np.int64)


def points(n: int) -> np.ndarray:
    return np.arange(n, dtype=np.int64)
