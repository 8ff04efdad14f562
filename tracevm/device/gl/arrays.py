"""Vertex specification: current attributes, glBegin/glEnd, client arrays and the draws
they issue (GL 1.5 §2.6-2.8), and display lists (GL 1.5 §5.4)."""
from __future__ import annotations

from typing import Optional

import numpy as np

from ...interp.values import ArrayValue, deref
from ...pipeline.drawcall import Vertices
from .common import (ClientArray, GLError, _PRIM)


class ArrayState:
    """Current attributes, immediate mode, vertex arrays and display lists."""

    # ------------------------------------------------------------ current vertex attributes

    def _color(self, vals, scale=1.0):
        c = [float(v) / scale for v in vals]
        if len(c) == 3:
            c.append(1.0)
        return tuple(c)

    def glColor3f(self, r, g, b):
        self.color = self._color([self.num(r), self.num(g), self.num(b)])

    glColor3d = glColor3f

    def glColor4f(self, r, g, b, a):
        self.color = self._color([self.num(r), self.num(g), self.num(b), self.num(a)])

    glColor4d = glColor4f

    def glColor3ub(self, r, g, b):
        self.color = self._color([self.int_(r) & 255, self.int_(g) & 255, self.int_(b) & 255], 255.0)

    def glColor4ub(self, r, g, b, a):
        self.color = self._color([self.int_(x) & 255 for x in (r, g, b, a)], 255.0)

    def glColor3fv(self, v):
        self.color = self._color(self.floats(v, 3)[:3])

    def glColor4fv(self, v):
        self.color = self._color(self.floats(v, 4)[:4])

    def glColor3ubv(self, v):
        self.color = self._color([int(x) & 255 for x in self.floats(v, 3)[:3]], 255.0)

    def glColor4ubv(self, v):
        self.color = self._color([int(x) & 255 for x in self.floats(v, 4)[:4]], 255.0)

    def glSecondaryColor3f(self, r, g, b):
        self.secondary = (self.num(r), self.num(g), self.num(b), 1.0)

    def glSecondaryColor3fv(self, v):
        self.secondary = tuple(self.floats(v, 3)[:3]) + (1.0,)

    def glSecondaryColor3ub(self, r, g, b):
        self.secondary = tuple((self.int_(x) & 255) / 255.0 for x in (r, g, b)) + (1.0,)

    def glNormal3f(self, x, y, z):
        self.normal = (self.num(x), self.num(y), self.num(z))

    glNormal3d = glNormal3f

    def glNormal3fv(self, v):
        self.normal = tuple(self.floats(v, 3)[:3])

    def _texcoord(self, unit: int, vals):
        tc = [0.0, 0.0, 0.0, 1.0]
        tc[:len(vals)] = vals
        self.units[unit].texcoord = tuple(tc)

    def glTexCoord1f(self, s):
        self._texcoord(0, [self.num(s)])

    def glTexCoord2f(self, s, t):
        self._texcoord(0, [self.num(s), self.num(t)])

    glTexCoord2d = glTexCoord2f

    def glTexCoord3f(self, s, t, r):
        self._texcoord(0, [self.num(s), self.num(t), self.num(r)])

    def glTexCoord4f(self, s, t, r, q):
        self._texcoord(0, [self.num(s), self.num(t), self.num(r), self.num(q)])

    def glTexCoord2fv(self, v):
        self._texcoord(0, self.floats(v, 2)[:2])

    def glTexCoord3fv(self, v):
        self._texcoord(0, self.floats(v, 3)[:3])

    def glTexCoord4fv(self, v):
        self._texcoord(0, self.floats(v, 4)[:4])

    def _mtc_unit(self, target):
        try:
            return self._target_unit(target)
        except GLError:
            # An invalid MultiTexCoord target is undefined in GL 1.3, not an error: ignore it.
            self.warn(f"glMultiTexCoord: {deref(target)!r} is not a texture unit; ignored")
            return None

    def _mtc(self, target, vals):
        u = self._mtc_unit(target)
        if u is not None:
            self._texcoord(u, vals)

    def glMultiTexCoord1f(self, target, s):
        self._mtc(target, [self.num(s)])

    def glMultiTexCoord2f(self, target, s, t):
        self._mtc(target, [self.num(s), self.num(t)])

    def glMultiTexCoord3f(self, target, s, t, r):
        self._mtc(target, [self.num(s), self.num(t), self.num(r)])

    def glMultiTexCoord4f(self, target, s, t, r, q):
        self._mtc(target, [self.num(s), self.num(t), self.num(r), self.num(q)])

    def glMultiTexCoord1fv(self, target, v):
        self._mtc(target, self.floats(v, 1)[:1])

    def glMultiTexCoord2fv(self, target, v):
        self._mtc(target, self.floats(v, 2)[:2])

    def glMultiTexCoord3fv(self, target, v):
        self._mtc(target, self.floats(v, 3)[:3])

    def glMultiTexCoord4fv(self, target, v):
        self._mtc(target, self.floats(v, 4)[:4])

    def glActiveTexture(self, unit):
        self.active = self._target_unit(unit)

    def glClientActiveTexture(self, unit):
        self.client_active = self._target_unit(unit)

    # ------------------------------------------------------------ immediate mode

    def glBegin(self, mode):
        if self.begin is not None:
            raise GLError("GL_INVALID_OPERATION", "glBegin inside glBegin/glEnd")
        self.begin = self._enum(mode, "primitive mode", set(_PRIM))
        self.immediate = []
        self._vertex_materials = None

    def _emit(self, pos):
        p = [0.0, 0.0, 0.0, 1.0]
        p[:len(pos)] = pos
        self.immediate.append((tuple(p), self.color, self.secondary, self.normal,
                               tuple(u.texcoord for u in self.units), self.fog_coord))
        if self._vertex_materials is not None:
            self._vertex_materials.append(self._material_snapshot())

    def _vertex(self, vals):
        if self.begin is None:
            # A vertex outside glBegin/glEnd is undefined (GL 1.5 §2.6.3): ignore it.
            self.warn("glVertex outside glBegin/glEnd is ignored")
            return
        self._emit(vals)

    def glVertex2f(self, x, y):
        self._vertex([self.num(x), self.num(y)])

    glVertex2d = glVertex2f
    glVertex2i = glVertex2f

    def glVertex3f(self, x, y, z):
        self._vertex([self.num(x), self.num(y), self.num(z)])

    glVertex3d = glVertex3f
    glVertex3i = glVertex3f

    def glVertex4f(self, x, y, z, w):
        self._vertex([self.num(x), self.num(y), self.num(z), self.num(w)])

    def glVertex2fv(self, v):
        self._vertex(self.floats(v, 2)[:2])

    def glVertex3fv(self, v):
        self._vertex(self.floats(v, 3)[:3])

    def glVertex4fv(self, v):
        self._vertex(self.floats(v, 4)[:4])

    def glEdgeFlag(self, flag):
        return None

    def glEnd(self):
        if self.begin is None:
            raise GLError("GL_INVALID_OPERATION", "glEnd without glBegin")
        prim = self.begin
        verts = self.immediate
        self.begin = None
        self.immediate = []
        if not verts:
            return
        n = len(verts)
        pos = np.array([v[0] for v in verts], dtype=np.float64)
        col = np.array([v[1] for v in verts], dtype=np.float32)
        sec = np.array([v[2] for v in verts], dtype=np.float32)
        nrm = np.array([v[3] for v in verts], dtype=np.float64)
        tcs = [np.array([v[4][u] for v in verts], dtype=np.float32) for u in range(8)]
        fogc = np.array([v[5] for v in verts], dtype=np.float64)
        mats = None
        if self._vertex_materials is not None:
            vm = np.array(self._vertex_materials, dtype=np.float64)   # (n, side, prop, 4)
            mats = {side: dict(zip(("ambient", "diffuse", "specular", "emission"),
                                   (vm[:, k, j] for j in range(4))))
                    for k, side in enumerate(("front", "back"))}
            self._vertex_materials = None
        self._draw(prim, Vertices(position=pos, color=col, specular=sec, texcoords=tcs,
                                  normal=nrm, has_color=True, has_specular=True, has_normal=True,
                                  fog_coord=fogc, materials=mats),
                   None)

    # ------------------------------------------------------------ vertex arrays

    def _pointer(self, key, size, type_, stride, data, sizes=(2, 3, 4)):
        size = self.int_(size, "size")
        if size not in sizes:
            raise GLError("GL_INVALID_VALUE", f"size {size} is not allowed here")
        t = self._enum(type_, "array type", {"GL_FLOAT", "GL_DOUBLE", "GL_INT", "GL_SHORT",
                                             "GL_UNSIGNED_BYTE", "GL_BYTE", "GL_UNSIGNED_SHORT",
                                             "GL_UNSIGNED_INT"})
        stride = self.int_(stride, "stride")
        if stride < 0:
            raise GLError("GL_INVALID_VALUE", "stride must not be negative")
        arr = deref(data)
        if not isinstance(arr, ArrayValue):
            raise self.fail("the array pointer must be an array variable")
        ca = ClientArray(size, t, stride, arr)
        if key == "tex":
            self.tex_arrays[self.client_active] = ca
        else:
            self.arrays[key] = ca

    def glVertexPointer(self, size, type_, stride, data):
        self._pointer("vertex", size, type_, stride, data)

    def glNormalPointer(self, type_, stride, data):
        self._pointer("normal", 3, type_, stride, data, (3,))

    def glColorPointer(self, size, type_, stride, data):
        self._pointer("color", size, type_, stride, data, (3, 4))

    def glSecondaryColorPointer(self, size, type_, stride, data):
        self._pointer("secondary", size, type_, stride, data, (3,))

    def glTexCoordPointer(self, size, type_, stride, data):
        self._pointer("tex", size, type_, stride, data, (1, 2, 3, 4))

    def glFogCoordPointer(self, type_, stride, data):
        # EXT_fog_coord: FLOAT or DOUBLE only
        if self._enum(type_, "fog coordinate type") not in ("GL_FLOAT", "GL_DOUBLE"):
            raise GLError("GL_INVALID_ENUM", "glFogCoordPointer takes GL_FLOAT or GL_DOUBLE")
        self._pointer("fog", 1, type_, stride, data, (1,))

    def _client_state(self, array, on: bool):
        name = self._enum(array, "client array", {"GL_VERTEX_ARRAY", "GL_NORMAL_ARRAY", "GL_COLOR_ARRAY",
                                                  "GL_TEXTURE_COORD_ARRAY", "GL_SECONDARY_COLOR_ARRAY",
                                                  "GL_FOG_COORD_ARRAY"})
        if name == "GL_TEXTURE_COORD_ARRAY":
            (self.tex_client_enabled.add if on else self.tex_client_enabled.discard)(self.client_active)
        else:
            (self.client_enabled.add if on else self.client_enabled.discard)(name)

    def glEnableClientState(self, array):
        self._client_state(array, True)

    def glDisableClientState(self, array):
        self._client_state(array, False)

    _TYPE_BYTES = {"GL_FLOAT": 4, "GL_DOUBLE": 8, "GL_INT": 4, "GL_UNSIGNED_INT": 4,
                   "GL_SHORT": 2, "GL_UNSIGNED_SHORT": 2, "GL_BYTE": 1, "GL_UNSIGNED_BYTE": 1}

    def _gather(self, ca: ClientArray, idx: np.ndarray) -> np.ndarray:
        """Rows ``idx`` of a client array as (len(idx), size) floats; the byte stride is
        converted to elements of the array's type."""
        data = ca.data.items if isinstance(ca.data.items, np.ndarray) else ca.data.to_numpy(np.float64)
        if isinstance(data, np.ndarray) and data.ndim == 2 and ca.stride == 0 and data.shape[1] == ca.size:
            flat = None
            rows = data
        else:
            flat = np.asarray(data, dtype=np.float64).reshape(-1)
            step = ca.stride // self._TYPE_BYTES[ca.type] if ca.stride else ca.size
            if step < ca.size:
                raise self.fail("the array stride is smaller than one element")
            need = (int(idx.max()) if len(idx) else 0) * step + ca.size
            if need > len(flat):
                raise self.fail(f"the client array holds {len(flat)} values; this draw reads {need}")
            cols = np.arange(ca.size)
            return flat[idx[:, None] * step + cols[None, :]]
        if len(idx) and idx.max() >= len(rows):
            raise self.fail("an index is outside the client array")
        return np.asarray(rows, dtype=np.float64)[idx]

    def _color_array(self, cap: str, key: str, idx: np.ndarray, current, channels: int) -> np.ndarray:
        """(n, 4) float32 colours of the vertices ``idx`` from the enabled array ``key``
        (unsigned bytes normalised, at most ``channels`` of them taken; the rest 1), or the
        current colour for every vertex when the array is off."""
        n = len(idx)
        if cap in self.client_enabled and key in self.arrays:
            ca = self.arrays[key]
            c = self._gather(ca, idx)
            if ca.type == "GL_UNSIGNED_BYTE":
                c = c / 255.0
            out = np.ones((n, 4), np.float32)
            k = min(c.shape[1], channels)
            out[:, :k] = c[:, :k]
            return out
        return np.tile(np.array(current, np.float32), (n, 1))

    def _arrays_vertices(self, idx: np.ndarray) -> Optional[Vertices]:
        if "GL_VERTEX_ARRAY" not in self.client_enabled or "vertex" not in self.arrays:
            return None
        n = len(idx)
        p = self._gather(self.arrays["vertex"], idx)
        pos = np.zeros((n, 4))
        pos[:, 3] = 1.0
        pos[:, :p.shape[1]] = p
        col = self._color_array("GL_COLOR_ARRAY", "color", idx, self.color, 4)
        sec = self._color_array("GL_SECONDARY_COLOR_ARRAY", "secondary", idx, self.secondary, 3)
        if "GL_NORMAL_ARRAY" in self.client_enabled and "normal" in self.arrays:
            nrm = self._gather(self.arrays["normal"], idx)
        else:
            nrm = np.tile(np.array(self.normal), (n, 1))
        tcs = []
        for u in range(8):
            ca = self.tex_arrays[u]
            if u in self.tex_client_enabled and ca is not None:
                t = self._gather(ca, idx)
                tc = np.zeros((n, 4), np.float32)
                tc[:, 3] = 1.0
                tc[:, :t.shape[1]] = t
            else:
                tc = np.tile(np.array(self.units[u].texcoord, np.float32), (n, 1))
            tcs.append(tc)
        if "GL_FOG_COORD_ARRAY" in self.client_enabled and "fog" in self.arrays:
            fogc = self._gather(self.arrays["fog"], idx)[:, 0].astype(np.float64)
        else:
            fogc = np.full(n, float(self.fog_coord))
        return Vertices(position=pos, color=col.astype(np.float32), specular=sec.astype(np.float32),
                        texcoords=tcs, normal=nrm, has_color=True, has_specular=True, has_normal=True,
                        fog_coord=fogc)

    def glDrawArrays(self, mode, first, count):
        prim = self._enum(mode, "primitive mode", set(_PRIM))
        first, count = self.int_(first), self.int_(count)
        if count < 0 or first < 0:
            raise GLError("GL_INVALID_VALUE", "first and count must not be negative")
        if count == 0:
            return
        v = self._arrays_vertices(np.arange(first, first + count))
        if v is not None:
            self._draw(prim, v, None)

    def glDrawElements(self, mode, count, type_, indices):
        prim = self._enum(mode, "primitive mode", set(_PRIM))
        count = self.int_(count)
        self._enum(type_, "index type", {"GL_UNSIGNED_BYTE", "GL_UNSIGNED_SHORT", "GL_UNSIGNED_INT"})
        if count < 0:
            raise GLError("GL_INVALID_VALUE", "count must not be negative")
        arr = deref(indices)
        if not isinstance(arr, ArrayValue):
            raise self.fail("glDrawElements needs an index array")
        idx = arr.to_numpy(np.int64)
        if len(idx) < count:
            raise self.fail(f"the index array holds {len(idx)} indices; count is {count}")
        idx = idx[:count]
        if count == 0:
            return
        uniq, inv = np.unique(idx, return_inverse=True)
        v = self._arrays_vertices(uniq)
        if v is not None:
            self._draw(prim, v, inv.astype(np.int64))

    def glArrayElement(self, i):
        v = self._arrays_vertices(np.array([self.int_(i)]))
        if v is None:
            return
        if self.begin is None:
            self.warn("glArrayElement outside glBegin/glEnd is ignored")
            return
        self.immediate.append((tuple(v.position[0]), tuple(v.color[0]), tuple(v.specular[0]),
                               tuple(v.normal[0]), tuple(tuple(t[0]) for t in v.texcoords),
                               float(v.fog_coord[0])))

    # ------------------------------------------------------------ display lists

    def glGenLists(self, rng):
        rng = self.int_(rng, "range")
        if rng < 0:
            raise GLError("GL_INVALID_VALUE", "range must not be negative")
        if rng == 0:
            return 0
        first = 1
        while any(first + k in self.list_names for k in range(rng)):
            first += 1
        for k in range(rng):
            self.list_names.add(first + k)
        return first

    def glNewList(self, name, mode):
        n = self.int_(name, "list")
        m = self._enum(mode, "list mode", {"GL_COMPILE", "GL_COMPILE_AND_EXECUTE"})
        if n == 0:
            raise GLError("GL_INVALID_VALUE", "list name 0")
        if self.compiling is not None:
            raise GLError("GL_INVALID_OPERATION", "glNewList inside glNewList")
        self.compiling = (n, m, [])

    def glEndList(self):
        if self.compiling is None:
            raise GLError("GL_INVALID_OPERATION", "glEndList without glNewList")
        n, m, rec = self.compiling
        self.compiling = None
        # The list is bound to its name only now, replacing the old contents (GL 1.5 §5.4).
        self.lists[n] = rec
        self.list_names.add(n)

    def glCallList(self, name):
        n = self.int_(name, "list")
        if n == 0:
            raise GLError("GL_INVALID_VALUE", "list name 0")
        rec = self.lists.get(n)
        if rec is None:
            return  # an undefined list has no effect
        if self.list_depth >= 64:  # MAX_LIST_NESTING (Mesa uses 64)
            return
        self.list_depth += 1
        try:
            for fn, args in rec:
                self.dispatch(fn, args)
        finally:
            self.list_depth -= 1

    def glDeleteLists(self, first, rng):
        first, rng = self.int_(first), self.int_(rng)
        if rng < 0:
            raise GLError("GL_INVALID_VALUE", "range must not be negative")
        for k in range(first, first + rng):
            self.lists.pop(k, None)
            self.list_names.discard(k)

    def glIsList(self, name):
        return 1 if self.int_(name) in self.lists else 0
