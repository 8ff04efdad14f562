"""D3DX-style matrix helpers (application-side math, not device calls).

Every matrix is D3D's: 16 numbers, row-major, row-vector convention (``v' = v * M``), so
``D3DXMatrixMultiply(&out, &a, &b)`` applies ``a`` first. Formulas as documented for
D3DX8/9 (left-handed, depth in [0, 1])."""
from __future__ import annotations

import math

import numpy as np

from ..errors import error
from ..interp.values import ArrayValue, Ref, bits_float, deref, flatten, float_bits


def _vec(v, node, what):
    vals = [float(deref(x)) for x in flatten(deref(v))] if isinstance(deref(v), ArrayValue) else None
    if vals is None or len(vals) < 3:
        raise error(f"{what} must be a 3-component vector (a brace list or array)", node.span)
    return np.array(vals[:3])


def _mat(v, node, what="matrix"):
    d = deref(v)
    vals = [float(deref(x)) for x in flatten(d)] if isinstance(d, ArrayValue) else None
    if vals is None or len(vals) < 16:
        raise error(f"{what} must be a 16-number matrix (run D3DXMatrixIdentity on it first?)", node.span)
    return np.array(vals[:16]).reshape(4, 4)


def _store(out, m: np.ndarray, node):
    arr = ArrayValue([float(x) for x in m.reshape(-1)])
    if isinstance(out, Ref):
        cur = out.get()
        if isinstance(cur, ArrayValue) and len(cur) >= 16 and not hasattr(cur.items, "shape"):
            for i, x in enumerate(arr.items):
                cur.set(i, x)
        else:
            out.set(arr)
    elif isinstance(out, ArrayValue):
        if len(out) < 16:
            raise error("the output matrix array needs 16 elements", node.span)
        for i, x in enumerate(arr.items):
            out.set(i, x)
    else:
        raise error("the output matrix must be passed as &m", node.span)
    return out


def call(name: str, args: list, node):
    """Run a D3DX helper. Returns the out-parameter (as D3DX returns its pOut)."""
    num = lambda v: float(deref(v))  # noqa: E731
    if name == "F2DW":
        return float_bits(num(args[0]))
    out = args[0]
    if name == "D3DXMatrixIdentity":
        m = np.eye(4)
    elif name == "D3DXMatrixTranslation":
        m = np.eye(4)
        m[3, :3] = [num(args[1]), num(args[2]), num(args[3])]
    elif name == "D3DXMatrixScaling":
        m = np.diag([num(args[1]), num(args[2]), num(args[3]), 1.0])
    elif name in ("D3DXMatrixRotationX", "D3DXMatrixRotationY", "D3DXMatrixRotationZ"):
        a = num(args[1])
        c, s = math.cos(a), math.sin(a)
        m = np.eye(4)
        if name.endswith("X"):
            m[1, 1], m[1, 2], m[2, 1], m[2, 2] = c, s, -s, c
        elif name.endswith("Y"):
            m[0, 0], m[0, 2], m[2, 0], m[2, 2] = c, -s, s, c
        else:
            m[0, 0], m[0, 1], m[1, 0], m[1, 1] = c, s, -s, c
    elif name == "D3DXMatrixPerspectiveFovLH":
        fovy, aspect, zn, zf = (num(a) for a in args[1:5])
        if aspect == 0 or zf == zn or math.tan(fovy / 2) == 0:
            raise error("D3DXMatrixPerspectiveFovLH: degenerate parameters", node.span)
        ys = 1.0 / math.tan(fovy / 2)
        m = np.zeros((4, 4))
        m[0, 0], m[1, 1] = ys / aspect, ys
        m[2, 2], m[2, 3] = zf / (zf - zn), 1.0
        m[3, 2] = -zn * zf / (zf - zn)
    elif name == "D3DXMatrixLookAtLH":
        eye, at, up = (_vec(args[i], node, w) for i, w in ((1, "eye"), (2, "at"), (3, "up")))
        z = at - eye
        if np.linalg.norm(z) == 0:
            raise error("D3DXMatrixLookAtLH: eye and at are the same point", node.span)
        z /= np.linalg.norm(z)
        x = np.cross(up, z)
        if np.linalg.norm(x) == 0:
            raise error("D3DXMatrixLookAtLH: up is parallel to the view direction", node.span)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        m = np.eye(4)
        m[:3, 0], m[:3, 1], m[:3, 2] = x, y, z
        m[3, :3] = [-x @ eye, -y @ eye, -z @ eye]
    elif name == "D3DXMatrixMultiply":
        m = _mat(args[1], node, "a") @ _mat(args[2], node, "b")
    elif name == "D3DXMatrixTranspose":
        m = _mat(args[1], node).T
    elif name == "D3DXMatrixInverse":
        a = _mat(args[2], node)
        det = float(np.linalg.det(a))
        if isinstance(args[1], Ref):
            args[1].set(det)
        if det == 0:
            return 0  # D3DX returns NULL for a singular matrix
        m = np.linalg.inv(a)
    else:  # pragma: no cover - the spec lists exactly the helpers above
        raise error(f"{name} is not implemented", node.span)
    return _store(out, m, node)
