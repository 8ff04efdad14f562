"""Texture-coordinate generation, per vertex, both APIs (GL 1.5 §2.11.4; DX7
"Automatically Generated Texture Coordinates"). Float64 ``(n, k)`` arrays like the rest of
the vertex stage; the result replaces the generated components of the unit's (s, t, r, q)
before its texture matrix.

GL, with e = (x_e, y_e, z_e, w_e) the eye position and n' the eye normal (n M^-1):

* OBJECT_LINEAR  g = p . (x_o, y_o, z_o, w_o)
* EYE_LINEAR     g = p' . e, with p' = p M^-1 for M the modelview when p was specified
* SPHERE_MAP     u = e / |e| (xyz), r = u - 2 n' (n' . u), m = 2 sqrt(r_x^2 + r_y^2 + (r_z + 1)^2),
                 s = r_x / m + 1/2, t = r_y / m + 1/2
* REFLECTION_MAP (r_x, r_y, r_z) into s, t, r; NORMAL_MAP (n'_x, n'_y, n'_z)

D3D TCI_CAMERASPACENORMAL / POSITION / REFLECTIONVECTOR generate the camera-space normal,
position or reflection vector (the same r, with u = (0, 0, 1) when LOCALVIEWER is FALSE)
into s, t, r with q = 1 -- what Wine lowers them to (GL's NORMAL_MAP, EYE_LINEAR with the
identity planes, REFLECTION_MAP).
"""
from __future__ import annotations

import numpy as np


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.sqrt(np.einsum("ij,ij->i", v, v))
    return v / np.where(n > 0.0, n, 1.0)[:, None]


def _eye_normals(vertices, mv: np.ndarray, normalize: bool) -> np.ndarray:
    n = vertices.normal
    if n is None:
        n = np.zeros((vertices.count, 3))
    # n' = n M^-1 (row vector times the inverse of the upper-left 3x3; GL 1.5 §2.11.3)
    ne = np.asarray(n, np.float64) @ np.linalg.inv(mv[:3, :3])
    return _unit(ne) if normalize else ne


def _reflection(eye: np.ndarray, ne: np.ndarray, local: bool) -> np.ndarray:
    if local:
        u = _unit(eye[:, :3])
    else:
        u = np.tile(np.array([0.0, 0.0, 1.0]), (eye.shape[0], 1))
    d = np.einsum("ij,ij->i", ne, u)
    return u - 2.0 * ne * d[:, None]


def generate(vertices, vs, tg, tc: np.ndarray) -> np.ndarray:
    """``tc`` (n, 4) float64 coordinates of one unit -> (n, 4) with the generated
    components replaced (a new array)."""
    out = np.array(tc, np.float64)
    modes = tg.modes
    if not any(modes):
        return out
    obj = np.asarray(vertices.position, np.float64)
    mv = np.asarray(vs.modelview, np.float64)
    eye = obj @ mv.T
    cache = {}

    def normals():
        if "n" not in cache:
            cache["n"] = _eye_normals(vertices, mv, tg.normalize)
        return cache["n"]

    def refl(local=True):
        key = ("r", local)
        if key not in cache:
            cache[key] = _reflection(eye, normals(), local)
        return cache[key]

    for c, mode in enumerate(modes):
        if mode is None:
            continue
        if mode == "object_linear":
            out[:, c] = obj @ np.asarray(tg.planes[c], np.float64)
        elif mode == "eye_linear":
            out[:, c] = eye @ np.asarray(tg.planes[c], np.float64)
        elif mode == "sphere_map":
            r = refl()
            m = 2.0 * np.sqrt(r[:, 0] ** 2 + r[:, 1] ** 2 + (r[:, 2] + 1.0) ** 2)
            m = np.where(m > 0.0, m, 1.0)
            out[:, c] = r[:, c] / m + 0.5
        elif mode == "reflection_map":
            out[:, c] = refl()[:, c]
        elif mode == "normal_map":
            out[:, c] = normals()[:, c]
        elif mode == "camera_normal":
            out[:, c] = normals()[:, c] if c < 3 else 1.0
        elif mode == "camera_position":
            out[:, c] = eye[:, c] if c < 3 else 1.0
        elif mode == "camera_reflection":
            out[:, c] = refl(tg.local_viewer)[:, c] if c < 3 else 1.0
        else:
            raise ValueError(f"unknown texture-coordinate generation mode {mode!r}")
    return out
