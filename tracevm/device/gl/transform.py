"""Transform and lighting: the matrix stacks and their operations (GL 1.5 §2.11), lights,
materials, the light model and colour material (GL 1.5 §2.14)."""
from __future__ import annotations

import math

import numpy as np

from ...spec import gl as spec
from .common import (E, GLError, N, _STACK_DEPTH, _identity, _invalid_enum, _names)


class TransformState:
    """The matrix and lighting calls."""

    # ------------------------------------------------------------ matrices

    def _stack(self) -> list:
        if self.matrix_mode == "GL_TEXTURE":
            return self.tex_stacks[self.active]
        return self.stacks[self.matrix_mode]

    def _set_top(self, m):
        self._stack()[-1] = m

    def _mult(self, m):
        st = self._stack()
        st[-1] = st[-1] @ m

    def glMatrixMode(self, mode):
        self.matrix_mode = self._enum(mode, "matrix mode", {"GL_MODELVIEW", "GL_PROJECTION", "GL_TEXTURE"})

    def glLoadIdentity(self):
        self._set_top(_identity())

    def _matrix_arg(self, m):
        vals = self.floats(m, 16, "matrix")
        return np.array(vals[:16], dtype=np.float64).reshape(4, 4).T  # column-major storage

    def glLoadMatrixf(self, m):
        self._set_top(self._matrix_arg(m))

    glLoadMatrixd = glLoadMatrixf

    def glMultMatrixf(self, m):
        self._mult(self._matrix_arg(m))

    glMultMatrixd = glMultMatrixf

    def glLoadTransposeMatrixf(self, m):
        self._set_top(self._matrix_arg(m).T)

    def glMultTransposeMatrixf(self, m):
        self._mult(self._matrix_arg(m).T)

    def glPushMatrix(self):
        st = self._stack()
        if len(st) >= _STACK_DEPTH[self.matrix_mode]:
            raise GLError("GL_STACK_OVERFLOW", f"the {self.matrix_mode} stack is full")
        st.append(st[-1].copy())

    def glPopMatrix(self):
        st = self._stack()
        if len(st) <= 1:
            raise GLError("GL_STACK_UNDERFLOW", f"the {self.matrix_mode} stack has one matrix")
        st.pop()

    def glTranslatef(self, x, y, z):
        m = _identity()
        m[:3, 3] = [self.num(x), self.num(y), self.num(z)]
        self._mult(m)

    glTranslated = glTranslatef

    def glScalef(self, x, y, z):
        self._mult(np.diag([self.num(x), self.num(y), self.num(z), 1.0]))

    glScaled = glScalef

    def glRotatef(self, angle, x, y, z):
        a = math.radians(self.num(angle))
        v = np.array([self.num(x), self.num(y), self.num(z)])
        n = np.linalg.norm(v)
        if n == 0:
            return
        x, y, z = v / n
        c, s = math.cos(a), math.sin(a)
        m = _identity()
        # GL 1.5 §2.11.2 rotation matrix
        m[:3, :3] = [[x * x * (1 - c) + c, x * y * (1 - c) - z * s, x * z * (1 - c) + y * s],
                     [y * x * (1 - c) + z * s, y * y * (1 - c) + c, y * z * (1 - c) - x * s],
                     [x * z * (1 - c) - y * s, y * z * (1 - c) + x * s, z * z * (1 - c) + c]]
        self._mult(m)

    glRotated = glRotatef

    def glOrtho(self, l, r, b, t, n, f):
        l, r, b, t, n, f = (self.num(v) for v in (l, r, b, t, n, f))
        if l == r or b == t or n == f:
            raise GLError("GL_INVALID_VALUE", "glOrtho needs left != right, bottom != top, near != far")
        m = _identity()
        m[0, 0], m[1, 1], m[2, 2] = 2 / (r - l), 2 / (t - b), -2 / (f - n)
        m[:3, 3] = [-(r + l) / (r - l), -(t + b) / (t - b), -(f + n) / (f - n)]
        self._mult(m)

    def gluOrtho2D(self, l, r, b, t):
        self.glOrtho(l, r, b, t, -1.0, 1.0)

    def glFrustum(self, l, r, b, t, n, f):
        l, r, b, t, n, f = (self.num(v) for v in (l, r, b, t, n, f))
        if n <= 0 or f <= 0 or l == r or b == t or n == f:
            raise GLError("GL_INVALID_VALUE", "glFrustum needs 0 < near, 0 < far, left != right, bottom != top")
        m = np.zeros((4, 4))
        m[0, 0], m[1, 1] = 2 * n / (r - l), 2 * n / (t - b)
        m[0, 2], m[1, 2] = (r + l) / (r - l), (t + b) / (t - b)
        m[2, 2], m[2, 3] = -(f + n) / (f - n), -2 * f * n / (f - n)
        m[3, 2] = -1.0
        self._mult(m)

    def gluPerspective(self, fovy, aspect, n, f):
        fovy, aspect, n, f = (self.num(v) for v in (fovy, aspect, n, f))
        t = n * math.tan(math.radians(fovy) / 2)
        self.glFrustum(-t * aspect, t * aspect, -t, t, n, f)

    def gluLookAt(self, ex, ey, ez, cx, cy, cz, ux, uy, uz):
        eye = np.array([self.num(ex), self.num(ey), self.num(ez)])
        ctr = np.array([self.num(cx), self.num(cy), self.num(cz)])
        up = np.array([self.num(ux), self.num(uy), self.num(uz)])
        f = ctr - eye
        f = f / np.linalg.norm(f)
        s = np.cross(f, up / np.linalg.norm(up))
        s = s / np.linalg.norm(s)
        u = np.cross(s, f)
        m = _identity()
        m[0, :3], m[1, :3], m[2, :3] = s, u, -f
        t = _identity()
        t[:3, 3] = -eye
        self._mult(m @ t)

    # ------------------------------------------------------------ lighting

    def _light_index(self, light) -> int:
        v = self.int_(light, "light")
        base = E("GL_LIGHT0")
        if not base <= v < base + 8:
            raise _invalid_enum("light", v)
        return v - base

    def _light(self, light, pname, values, integer):
        i = self._light_index(light)
        name = self._enum(pname, "light parameter", _names(spec.LIGHT_PNAMES))
        L = self.lights[i]
        mv = self.stacks["GL_MODELVIEW"][-1]
        if name in ("GL_AMBIENT", "GL_DIFFUSE", "GL_SPECULAR"):
            vals = values[:4]
            if integer:
                vals = [v / 2147483647.0 for v in vals]
            setattr(L, name[3:].lower(), tuple(float(v) for v in vals))
        elif name == "GL_POSITION":
            # Positions are transformed by the modelview matrix when specified (GL 1.5 §2.14.1).
            p = mv @ np.array(values[:4], dtype=np.float64)
            L.position = tuple(p)
        elif name == "GL_SPOT_DIRECTION":
            d = mv[:3, :3] @ np.array(values[:3], dtype=np.float64)
            L.spot_direction = tuple(d)
        elif name == "GL_SPOT_EXPONENT":
            if not 0 <= values[0] <= 128:
                raise GLError("GL_INVALID_VALUE", "GL_SPOT_EXPONENT must be in [0, 128]")
            L.spot_exponent = float(values[0])
        elif name == "GL_SPOT_CUTOFF":
            if not (0 <= values[0] <= 90 or values[0] == 180):
                raise GLError("GL_INVALID_VALUE", "GL_SPOT_CUTOFF must be in [0, 90] or 180")
            L.spot_cutoff = float(values[0])
        else:
            if values[0] < 0:
                raise GLError("GL_INVALID_VALUE", f"{name} must not be negative")
            att = list(L.attenuation)
            att[["GL_CONSTANT_ATTENUATION", "GL_LINEAR_ATTENUATION", "GL_QUADRATIC_ATTENUATION"].index(name)] = float(values[0])
            L.attenuation = tuple(att)

    def glLightf(self, light, pname, param):
        self._light(light, pname, [self.num(param)], False)

    glLighti = glLightf

    def glLightfv(self, light, pname, params):
        self._light(light, pname, self.floats(params), False)

    def glLightiv(self, light, pname, params):
        self._light(light, pname, self.floats(params), True)

    def _material(self, face, pname, values, integer):
        f = self._enum(face, "face", {"GL_FRONT", "GL_BACK", "GL_FRONT_AND_BACK"})
        name = self._enum(pname, "material parameter", _names(spec.MATERIAL_PNAMES))
        if self.begin is not None and self.immediate:
            self._material_in_begin(name)
        faces = ["front", "back"] if f == "GL_FRONT_AND_BACK" else [f[3:].lower()]
        for fc in faces:
            m = self.materials[fc]
            if name == "GL_SHININESS":
                if not 0 <= values[0] <= 128:
                    raise GLError("GL_INVALID_VALUE", "GL_SHININESS must be in [0, 128]")
                m.shininess = float(values[0])
                continue
            vals = values[:4]
            if integer:
                vals = [v / 2147483647.0 for v in vals]
            vals = tuple(float(v) for v in vals)
            if name == "GL_AMBIENT_AND_DIFFUSE":
                m.ambient = m.diffuse = vals
            elif name in ("GL_AMBIENT", "GL_DIFFUSE", "GL_SPECULAR", "GL_EMISSION"):
                setattr(m, name[3:].lower(), vals)

    def glMaterialf(self, face, pname, param):
        self._material(face, pname, [self.num(param)], False)

    glMateriali = glMaterialf

    def glMaterialfv(self, face, pname, params):
        self._material(face, pname, self.floats(params), False)

    def _material_snapshot(self) -> tuple:
        def rgba(v):
            v = tuple(float(x) for x in v)[:4]
            return v + (0.0, 0.0, 0.0, 1.0)[len(v):]
        return tuple((rgba(m.ambient), rgba(m.diffuse), rgba(m.specular), rgba(m.emission))
                     for m in (self.materials["front"], self.materials["back"]))

    def _material_in_begin(self, name: str) -> None:
        # GL 1.5 §2.7 allows glMaterial between glBegin and glEnd: it changes the material
        # of the vertices that follow. From the first such change on, every vertex of the
        # primitive carries its material colours (the ones before it, the old material).
        if self._vertex_materials is None:
            self._vertex_materials = [self._material_snapshot()] * len(self.immediate)
        if name == "GL_SHININESS":
            self._warn_once("shininess-in-begin", "GL_SHININESS changed between glBegin and "
                            "glEnd: tracevm uses the exponent in force at glEnd for the whole "
                            "primitive")

    def glMaterialiv(self, face, pname, params):
        self._material(face, pname, self.floats(params), True)

    def _light_model(self, pname, values, integer):
        name = self._enum(pname, "light model parameter", _names(spec.LIGHT_MODEL_PNAMES))
        if name == "GL_LIGHT_MODEL_AMBIENT":
            vals = values[:4]
            if integer:
                vals = [v / 2147483647.0 for v in vals]
            self.light_model["ambient"] = tuple(float(v) for v in vals)
        elif name == "GL_LIGHT_MODEL_LOCAL_VIEWER":
            self.light_model["local_viewer"] = bool(values[0])
        elif name == "GL_LIGHT_MODEL_TWO_SIDE":
            self.light_model["two_side"] = bool(values[0])
        elif name == "GL_LIGHT_MODEL_COLOR_CONTROL":
            v = N(int(values[0]))
            if v not in ("GL_SINGLE_COLOR", "GL_SEPARATE_SPECULAR_COLOR"):
                raise _invalid_enum("value for GL_LIGHT_MODEL_COLOR_CONTROL", int(values[0]))
            self.light_model["separate_specular"] = v == "GL_SEPARATE_SPECULAR_COLOR"

    def glLightModelf(self, pname, param):
        self._light_model(pname, [self.num(param)], False)

    glLightModeli = glLightModelf

    def glLightModelfv(self, pname, params):
        self._light_model(pname, self.floats(params), False)

    def glLightModeliv(self, pname, params):
        self._light_model(pname, self.floats(params), True)

    def glColorMaterial(self, face, mode):
        f = self._enum(face, "face", {"GL_FRONT", "GL_BACK", "GL_FRONT_AND_BACK"})
        m = self._enum(mode, "color material mode", {"GL_EMISSION", "GL_AMBIENT", "GL_DIFFUSE",
                                                     "GL_SPECULAR", "GL_AMBIENT_AND_DIFFUSE"})
        self.color_material = (f, m)
