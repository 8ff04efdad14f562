"""Runtime values of the trace language.

Numbers are Python ``int``/``float``, strings ``str``. Arrays (brace lists, ``T a[N]``) are
:class:`ArrayValue`, mutable and passed by reference like C arrays. ``&x`` and ``&a[i]``
give a :class:`Ref`. API objects (textures, meshes, images) are plain Python objects; a
texture handle compares unequal to ``NULL`` (0) once created (contract §2).
"""
from __future__ import annotations

import struct
from typing import Any, Callable

import numpy as np


# Integer-valued C type names: a cast to one of them truncates (and masks the unsigned ones).
_UNSIGNED_MASK = {
    "DWORD": 0xFFFFFFFF, "UINT": 0xFFFFFFFF, "ULONG": 0xFFFFFFFF, "unsigned": 0xFFFFFFFF,
    "unsigned int": 0xFFFFFFFF, "unsigned long": 0xFFFFFFFF, "GLuint": 0xFFFFFFFF,
    "GLenum": 0xFFFFFFFF, "GLbitfield": 0xFFFFFFFF, "D3DCOLOR": 0xFFFFFFFF,
    "WORD": 0xFFFF, "unsigned short": 0xFFFF, "GLushort": 0xFFFF,
    "BYTE": 0xFF, "unsigned char": 0xFF, "GLubyte": 0xFF, "UCHAR": 0xFF,
}
_SIGNED_INT = {"int", "long", "short", "char", "INT", "LONG", "GLint", "GLsizei", "GLshort",
               "GLbyte", "BOOL", "GLboolean", "HRESULT", "signed", "signed int", "bool"}
_FLOAT_TYPES = {"float", "double", "FLOAT", "D3DVALUE", "GLfloat", "GLdouble", "GLclampf",
                "GLclampd"}


def _base_type(type_name: str) -> str:
    t = type_name.replace("const ", "").replace("static ", "").strip()
    return t


def cast_value(type_name: str, v):
    """Apply a C value cast ``(type_name)v``; pointer and unknown types leave v alone."""
    t = _base_type(type_name)
    if t.endswith("*"):
        return v
    if not isinstance(v, (int, float)):
        return v
    if t in _FLOAT_TYPES:
        return float(v)
    if t in _UNSIGNED_MASK:
        return int(v) & _UNSIGNED_MASK[t]
    if t in _SIGNED_INT:
        iv = int(v)
        if t in ("short", "GLshort"):
            iv = ((iv + 0x8000) & 0xFFFF) - 0x8000
        elif t in ("char", "GLbyte"):
            iv = ((iv + 0x80) & 0xFF) - 0x80
        return iv
    return v


def cast_array(type_name: str, a: np.ndarray) -> np.ndarray:
    """:func:`cast_value` of every element of an int64 / float64 array, at once."""
    t = _base_type(type_name)
    if t in _FLOAT_TYPES:
        return a.astype(np.float64)
    if a.dtype.kind == "f":
        if a.size and not (np.abs(a) < 2.0 ** 62).all():
            return [cast_value(type_name, v) for v in a.tolist()]   # beyond int64: Python ints
        a = np.trunc(a).astype(np.int64)     # int(v): toward zero
    if t in _UNSIGNED_MASK:
        return a & _UNSIGNED_MASK[t]
    if t in _SIGNED_INT:
        if t in ("short", "GLshort"):
            return ((a + 0x8000) & 0xFFFF) - 0x8000
        if t in ("char", "GLbyte"):
            return ((a + 0x80) & 0xFF) - 0x80
        return a
    return a


def scalar_ctype(type_name: str):
    """The C numeric type a declaration names (``"float"``, ``"DWORD"``...), or None when
    the name is a pointer, a record or unknown: then the value decides (contract §2)."""
    t = _base_type(type_name)
    if t in _FLOAT_TYPES or t in _UNSIGNED_MASK or t in _SIGNED_INT:
        return t
    return None


class ArrayValue:
    """A C array: ``items`` is a Python list (of numbers, strings or nested ArrayValues), or
    a numpy array for bulk data made by host calls (``(n,)`` or ``(n, k)``)."""

    __slots__ = ("items", "ctype")

    def __init__(self, items, ctype=None):
        self.items = items
        self.ctype = ctype  # element type of `float a[N]`: assignments convert to it

    def __len__(self) -> int:
        return len(self.items)

    def get(self, i: int):
        v = self.items[i]
        if isinstance(self.items, np.ndarray):
            if isinstance(v, np.ndarray):
                return ArrayValue(v)
            return v.item()
        return v

    def set(self, i: int, value) -> None:
        if self.ctype is not None:
            value = cast_value(self.ctype, value)
        self.items[i] = value

    def to_numpy(self, dtype=np.float64) -> np.ndarray:
        """Flatten (nested) contents into a 1-D numpy array."""
        if isinstance(self.items, np.ndarray):
            return self.items.astype(dtype, copy=False).reshape(-1)
        return np.asarray(flatten(self), dtype=dtype)

    def __repr__(self) -> str:  # pragma: no cover - debugging aid
        return f"ArrayValue({self.items!r})"


def flatten(value) -> list:
    """All leaf values of a nested ArrayValue / list, in order."""
    out: list = []

    def rec(v):
        if isinstance(v, ArrayValue):
            if isinstance(v.items, np.ndarray):
                out.extend(v.items.reshape(-1).tolist())
            else:
                for x in v.items:
                    rec(x)
        elif isinstance(v, (list, tuple)):
            for x in v:
                rec(x)
        else:
            out.append(v)

    rec(value)
    return out


class Ref:
    """A reference to a storage location (``&name`` or ``&a[i]``)."""

    __slots__ = ("getter", "setter", "label")

    def __init__(self, getter: Callable[[], Any], setter: Callable[[Any], None], label: str):
        self.getter = getter
        self.setter = setter
        self.label = label

    def get(self):
        return self.getter()

    def set(self, value) -> None:
        self.setter(value)

    def __repr__(self) -> str:  # pragma: no cover
        return f"&{self.label}"


def deref(v):
    """The value behind a reference (or the value itself)."""
    return v.get() if isinstance(v, Ref) else v


def float_bits(f: float) -> int:
    """IEEE-754 single-precision bits of ``f`` as an unsigned 32-bit integer."""
    return struct.unpack("<I", struct.pack("<f", float(f)))[0]


def bits_float(i: int) -> float:
    """The float whose IEEE-754 single-precision bits are ``i``."""
    return struct.unpack("<f", struct.pack("<I", int(i) & 0xFFFFFFFF))[0]


def is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) or isinstance(v, bool)


def truthy(v) -> bool:
    v = deref(v)
    if isinstance(v, (int, float)):
        return v != 0
    if v is None:
        return False
    return True


def type_label(v) -> str:
    v = deref(v)
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, int):
        return "an integer"
    if isinstance(v, float):
        return "a number"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, ArrayValue):
        return "an array"
    if v is None:
        return "an uninitialized value"
    return getattr(v, "kind_label", "an object")
