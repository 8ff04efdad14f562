"""The OpenGL 1.x device with the multitexture and combiner extensions of the era (contract §4).

State machine: texture units with their texenv state (defaults from the spec, including
OPERAND2_RGB = SRC_ALPHA), active and client-active unit, texture objects, matrix stacks,
lighting, display lists (COMPILE and COMPILE_AND_EXECUTE), client arrays, and the sticky
error: an invalid enum or value leaves the state untouched, sets the error that
``glGetError`` returns and warns at the call (GL 1.5 §2.5).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..combiner.lower_gl import lower_gl
from ..interp.values import ArrayValue, Ref, deref, flatten
from ..pipeline.drawcall import (DrawCall, GLLight, GLMaterial, Lighting, RasterState,
                                 TextureUnit, Vertices, VertexState)
from ..spec import enums
from ..spec import gl as spec
from ..texture.texture import Texture, expand_gl, generate_mipmaps
from .base import Device

E = enums.value_of


def N(value) -> Optional[str]:
    """Canonical GL enum name of a value."""
    return enums.name_of("GLenum", value)


class GLError(Exception):
    """Raised inside a handler to record a GL error (the call then has no effect)."""

    def __init__(self, code: str, message: str):
        self.code = code
        self.message = message


def _invalid_enum(what: str, value) -> GLError:
    name = N(value) if isinstance(value, int) else None
    shown = name or (f"0x{value:X}" if isinstance(value, int) else repr(value))
    return GLError("GL_INVALID_ENUM", f"{shown} is not a valid {what}")


_PRIM = {"GL_POINTS": "points", "GL_LINES": "lines", "GL_LINE_LOOP": "line_loop",
         "GL_LINE_STRIP": "line_strip", "GL_TRIANGLES": "triangles",
         "GL_TRIANGLE_STRIP": "triangle_strip", "GL_TRIANGLE_FAN": "triangle_fan",
         "GL_QUADS": "quads", "GL_QUAD_STRIP": "quad_strip", "GL_POLYGON": "polygon"}
_FUNC = {"GL_NEVER": "never", "GL_LESS": "less", "GL_EQUAL": "equal", "GL_LEQUAL": "lequal",
         "GL_GREATER": "greater", "GL_NOTEQUAL": "notequal", "GL_GEQUAL": "gequal",
         "GL_ALWAYS": "always"}
_BLEND = {"GL_ZERO": "zero", "GL_ONE": "one", "GL_SRC_COLOR": "src_color",
          "GL_ONE_MINUS_SRC_COLOR": "one_minus_src_color", "GL_SRC_ALPHA": "src_alpha",
          "GL_ONE_MINUS_SRC_ALPHA": "one_minus_src_alpha", "GL_DST_ALPHA": "dst_alpha",
          "GL_ONE_MINUS_DST_ALPHA": "one_minus_dst_alpha", "GL_DST_COLOR": "dst_color",
          "GL_ONE_MINUS_DST_COLOR": "one_minus_dst_color",
          "GL_SRC_ALPHA_SATURATE": "src_alpha_saturate", "GL_CONSTANT_COLOR": "constant_color",
          "GL_ONE_MINUS_CONSTANT_COLOR": "one_minus_constant_color",
          "GL_CONSTANT_ALPHA": "constant_alpha", "GL_ONE_MINUS_CONSTANT_ALPHA": "one_minus_constant_alpha"}
_WRAP = {"GL_REPEAT": "wrap", "GL_CLAMP": "clamp", "GL_CLAMP_TO_EDGE": "clamp_to_edge",
         "GL_CLAMP_TO_BORDER": "border", "GL_MIRRORED_REPEAT": "mirror"}
_MIN = {"GL_NEAREST": ("nearest", "none"), "GL_LINEAR": ("linear", "none"),
        "GL_NEAREST_MIPMAP_NEAREST": ("nearest", "nearest"),
        "GL_LINEAR_MIPMAP_NEAREST": ("linear", "nearest"),
        "GL_NEAREST_MIPMAP_LINEAR": ("nearest", "linear"),
        "GL_LINEAR_MIPMAP_LINEAR": ("linear", "linear")}
# Pixel formats: how each maps its components onto R, G, B, A (GL 1.5 table 3.15).
_PIXFMT = {"GL_RGBA": "RGBA", "GL_RGB": "RGB", "GL_BGRA": "BGRA", "GL_BGR": "BGR",
           "GL_ALPHA": "A", "GL_LUMINANCE": "L", "GL_LUMINANCE_ALPHA": "LA", "GL_RED": "R",
           "GL_GREEN": "G", "GL_BLUE": "B", "GL_DUDV_ATI": "DUDV", "GL_INTENSITY": "L"}
_TARGETS = ("GL_TEXTURE_1D", "GL_TEXTURE_2D", "GL_TEXTURE_3D", "GL_TEXTURE_CUBE_MAP")
# Matrix stack depths of the reference implementation (GL 1.5 table 6.19 minimums).
_STACK_DEPTH = {"GL_MODELVIEW": 32, "GL_PROJECTION": 4, "GL_TEXTURE": 4}

# Calls that are executed immediately, never compiled into a display list
# (GL 1.5 §5.4; semantics.md §5.1).
_NOT_COMPILED = {
    "glGenLists", "glDeleteLists", "glIsList", "glNewList", "glEndList", "glPixelStorei",
    "glGenTextures", "glDeleteTextures", "glFlush", "glFinish", "glGetError", "glGetIntegerv",
    "glGetFloatv", "glGetTexEnvfv", "glGetTexEnviv", "glGetTexBumpParameterfvATI",
    "glGetTexBumpParameterivATI", "glIsEnabled", "glVertexPointer", "glNormalPointer",
    "glColorPointer", "glTexCoordPointer", "glSecondaryColorPointer", "glEnableClientState",
    "glDisableClientState", "glClientActiveTexture", "glReadPixels", "SwapBuffers",
    "glutSwapBuffers", "glIsTexture",
}
# Calls allowed between glBegin and glEnd (GL 1.5 §2.6.3).
_IN_BEGIN = {"glVertex2f", "glVertex3f", "glVertex4f", "glVertex2fv", "glVertex3fv", "glVertex4fv",
             "glVertex2d", "glVertex3d", "glVertex2i", "glVertex3i",
             "glColor3f", "glColor4f", "glColor3ub", "glColor4ub", "glColor3fv", "glColor4fv",
             "glColor3ubv", "glColor4ubv", "glColor3d", "glColor4d", "glNormal3f", "glNormal3fv",
             "glNormal3d", "glTexCoord1f", "glTexCoord2f", "glTexCoord3f", "glTexCoord4f",
             "glTexCoord2fv", "glTexCoord3fv", "glTexCoord4fv", "glTexCoord2d",
             "glMultiTexCoord1f", "glMultiTexCoord2f", "glMultiTexCoord3f", "glMultiTexCoord4f",
             "glMultiTexCoord1fv", "glMultiTexCoord2fv", "glMultiTexCoord3fv", "glMultiTexCoord4fv",
             "glSecondaryColor3f", "glSecondaryColor3fv", "glSecondaryColor3ub", "glMaterialf",
             "glMaterialfv", "glMateriali", "glMaterialiv", "glCallList", "glArrayElement",
             "glEnd", "glEdgeFlag"}


@dataclass
class TexObject:
    """A GL texture object: its images per level and its parameters (GL 1.5 §3.8.11)."""

    name: int
    target: Optional[str] = None
    levels: dict = field(default_factory=dict)   # level -> (rgba (4, d, h, w), base_format, fmt name)
    params: dict = field(default_factory=dict)
    _cache: Optional[tuple] = None


@dataclass
class Unit:
    texenv: dict
    enables: set = field(default_factory=set)
    bindings: dict = field(default_factory=dict)   # target name -> texture name
    lod_bias: float = 0.0
    texcoord: tuple = (0.0, 0.0, 0.0, 1.0)
    bump_matrix: tuple = (1.0, 0.0, 0.0, 1.0)


@dataclass
class ClientArray:
    size: int
    type: int
    stride: int
    data: object


def _store_precision(rgba: np.ndarray, base: str, ifmt_name) -> np.ndarray:
    """Texels as the texture stores them: unsigned formats hold 8 bits per component (the
    RGBA8-class storage Mesa and the hardware of the era chose for the unsized and 8-bit
    formats), 12- and 16-bit sized formats 16 bits; round to nearest (GL 1.5 §2.14.9,
    conversion to fixed point). Signed du/dv data stays as converted."""
    if base == "dudv":
        return rgba.astype(np.float32)
    bits = 16 if ifmt_name and (ifmt_name.endswith("12") or ifmt_name.endswith("16")) else 8
    scale = float((1 << bits) - 1)
    return (np.floor(np.clip(rgba, 0.0, 1.0) * scale + 0.5) / scale).astype(np.float32)


def _names(table: dict) -> set:
    """The canonical names of a spec table's rows."""
    return {sd.name for sd in table.values()}


def _texenv_defaults() -> dict:
    return {sd.name: sd.default for sd in spec.TEXENV_PNAMES.values()}


def _identity():
    return np.eye(4)


class GLDevice(Device):
    api = "gl"

    def __init__(self, backend, **kw):
        self.error = "GL_NO_ERROR"
        self.units = [Unit(texenv=_texenv_defaults()) for _ in range(8)]
        self.active = 0
        self.client_active = 0
        self.textures: dict[int, TexObject] = {}
        self.default_textures = {t: TexObject(0, t) for t in _TARGETS}
        self.next_texture = 1
        self.stacks = {"GL_MODELVIEW": [_identity()], "GL_PROJECTION": [_identity()]}
        self.tex_stacks = [[_identity()] for _ in range(8)]
        self.matrix_mode = "GL_MODELVIEW"
        self.color = (1.0, 1.0, 1.0, 1.0)
        self.secondary = (0.0, 0.0, 0.0, 1.0)
        self.normal = (0.0, 0.0, 1.0)
        self.begin: Optional[str] = None
        self.immediate: list = []
        self._vertex_materials: Optional[list] = None
        self.enables = {"GL_DITHER": True}
        self.blend = ("GL_ONE", "GL_ZERO")
        self.blend_color = (0.0, 0.0, 0.0, 0.0)
        self.alpha_func = ("GL_ALWAYS", 0.0)
        self.depth_func = "GL_LESS"
        self.depth_mask = True
        self.color_mask = (True, True, True, True)
        self.cull_face = "GL_BACK"
        self.front_face = "GL_CCW"
        self.shade_model = "GL_SMOOTH"
        self.polygon_mode = "GL_FILL"
        self.clear_color = (0.0, 0.0, 0.0, 0.0)
        self.clear_depth = 1.0
        self.depth_range = (0.0, 1.0)
        self.scissor = None
        self.line_width = 1.0
        self.point_size = 1.0
        self.lights = [GLLight() for _ in range(8)]
        # LIGHT0's diffuse and specular default to white (GL 1.5 table 2.10).
        self.lights[0].diffuse = (1.0, 1.0, 1.0, 1.0)
        self.lights[0].specular = (1.0, 1.0, 1.0, 1.0)
        self.materials = {"front": GLMaterial(), "back": GLMaterial()}
        self.light_model = {"ambient": (0.2, 0.2, 0.2, 1.0), "local_viewer": False,
                            "two_side": False, "separate_specular": False}
        self.color_material = ("GL_FRONT_AND_BACK", "GL_AMBIENT_AND_DIFFUSE")
        self.lists: dict[int, list] = {}
        self.list_names: set[int] = set()
        self.compiling: Optional[tuple] = None   # (name, mode, recorded calls)
        self.list_depth = 0
        self.arrays: dict[str, ClientArray] = {}
        self.tex_arrays: list = [None] * 8
        self.client_enabled: set = set()
        self.tex_client_enabled: set = set()
        self.unpack_alignment = 4
        super().__init__(backend, **kw)
        self.on_resize()

    def on_resize(self) -> None:
        self.viewport = (0, 0, self.width, self.height)

    # ------------------------------------------------------------ dispatch

    def invoke(self, fn, args: list):
        name = fn.canonical
        if self.compiling is not None and name not in _NOT_COMPILED:
            lname, mode, rec = self.compiling
            rec.append((fn, self._capture(fn, args)))
            if mode == "GL_COMPILE":
                return None
        if self.begin is not None and name not in _IN_BEGIN:
            return self._record_error(GLError("GL_INVALID_OPERATION", f"{fn.name} is not allowed between glBegin and glEnd"))
        try:
            return super().invoke(fn, args)
        except GLError as e:
            return self._record_error(e, fn.name)

    def _record_error(self, e: GLError, call: str = "") -> int:
        if self.error == "GL_NO_ERROR":
            self.error = e.code  # GL keeps the first error until glGetError (GL 1.5 §2.5)
        self.warn(f"{e.code}: {e.message}; the call has no effect")
        return 0

    def _capture(self, fn, args):
        """Arguments as compiled into a display list: values, not references; vertex
        arrays are dereferenced when the command is recorded (GL 1.5 §5.4)."""
        out = []
        for a in args:
            v = deref(a)
            if isinstance(v, ArrayValue):
                v = ArrayValue(list(flatten(v)))
            out.append(v)
        return out

    # ------------------------------------------------------------ value helpers

    def _enum(self, v, what: str, allowed=None) -> str:
        v = self.int_(v, what)
        # One GLenum value has several names (0 is GL_ZERO, GL_POINTS and GL_NO_ERROR; 1 is
        # GL_ONE and GL_LINES): take the spelling this parameter accepts (enums.name_of).
        name = enums.name_of("GLenum", v, prefer=allowed) if allowed is not None else N(v)
        if name is None or (allowed is not None and name not in allowed):
            raise _invalid_enum(what, v)
        return name

    def _target_unit(self, v) -> int:
        v = self.int_(v, "texture unit")
        base = E("GL_TEXTURE0")
        if not base <= v < base + 8:
            raise _invalid_enum("texture unit (this implementation has 8)", v)
        return v - base

    def _texture_for(self, unit: Unit, target: str) -> TexObject:
        name = unit.bindings.get(target, 0)
        if name == 0:
            return self.default_textures[target]
        return self.textures[name]

    # ------------------------------------------------------------ errors, flush

    def glGetError(self):
        e = self.error
        self.error = "GL_NO_ERROR"
        return E(e)

    def glFlush(self):
        return None

    def glFinish(self):
        return None

    def glHint(self, target, mode):
        return None

    def glPixelStorei(self, pname, param):
        name = self._enum(pname, "pixel-store parameter",
                          {"GL_UNPACK_ALIGNMENT", "GL_PACK_ALIGNMENT", "GL_UNPACK_ROW_LENGTH",
                           "GL_PACK_ROW_LENGTH", "GL_UNPACK_SKIP_ROWS", "GL_UNPACK_SKIP_PIXELS"})
        p = self.int_(param, "param")
        if name.endswith("ALIGNMENT"):
            if p not in (1, 2, 4, 8):
                raise GLError("GL_INVALID_VALUE", f"{name} must be 1, 2, 4 or 8")
            # Brace-list pixels carry one number per component, so row padding never
            # applies; the value is validated and kept for glGet.
            self.unpack_alignment = p
        return None

    def SwapBuffers(self):
        self.present()

    def glutSwapBuffers(self):
        self.present()

    # ------------------------------------------------------------ enables

    def _set_cap(self, cap, on: bool):
        name = self._enum(cap, "capability")
        if E(name) not in spec.ENABLE_CAPS:
            raise _invalid_enum("capability for glEnable/glDisable", E(name))
        if name in _TARGETS:
            u = self.units[self.active]
            (u.enables.add if on else u.enables.discard)(name)
        else:
            self.enables[name] = on

    def glEnable(self, cap):
        self._set_cap(cap, True)

    def glDisable(self, cap):
        self._set_cap(cap, False)

    def glIsEnabled(self, cap):
        name = self._enum(cap, "capability")
        if name in _TARGETS:
            return 1 if name in self.units[self.active].enables else 0
        return 1 if self.enables.get(name) else 0

    # ------------------------------------------------------------ simple raster state

    def glBlendFunc(self, s, d):
        s = self._enum(s, "source blend factor", set(_BLEND))
        d = self._enum(d, "destination blend factor", set(_BLEND) - {"GL_SRC_ALPHA_SATURATE"})
        self.blend = (s, d)

    def glBlendColor(self, r, g, b, a):
        self.blend_color = tuple(min(max(self.num(x), 0.0), 1.0) for x in (r, g, b, a))

    def glAlphaFunc(self, func, ref):
        f = self._enum(func, "alpha function", set(_FUNC))
        self.alpha_func = (f, min(max(self.num(ref), 0.0), 1.0))

    def glDepthFunc(self, func):
        self.depth_func = self._enum(func, "depth function", set(_FUNC))

    def glDepthMask(self, flag):
        self.depth_mask = bool(self.int_(flag))

    def glDepthRange(self, n, f):
        self.depth_range = (min(max(self.num(n), 0.0), 1.0), min(max(self.num(f), 0.0), 1.0))

    def glColorMask(self, r, g, b, a):
        self.color_mask = tuple(bool(self.int_(x)) for x in (r, g, b, a))

    def glCullFace(self, mode):
        self.cull_face = self._enum(mode, "cull face", {"GL_FRONT", "GL_BACK", "GL_FRONT_AND_BACK"})

    def glFrontFace(self, mode):
        self.front_face = self._enum(mode, "front face", {"GL_CW", "GL_CCW"})

    def glShadeModel(self, mode):
        self.shade_model = self._enum(mode, "shade model", {"GL_FLAT", "GL_SMOOTH"})

    def glPolygonMode(self, face, mode):
        self._enum(face, "face", {"GL_FRONT", "GL_BACK", "GL_FRONT_AND_BACK"})
        self.polygon_mode = self._enum(mode, "polygon mode", {"GL_POINT", "GL_LINE", "GL_FILL"})

    def glLineWidth(self, w):
        w = self.num(w)
        if w <= 0:
            raise GLError("GL_INVALID_VALUE", "line width must be positive")
        self.line_width = w

    def glPointSize(self, s):
        s = self.num(s)
        if s <= 0:
            raise GLError("GL_INVALID_VALUE", "point size must be positive")
        self.point_size = s

    def glClearColor(self, r, g, b, a):
        self.clear_color = tuple(min(max(self.num(x), 0.0), 1.0) for x in (r, g, b, a))

    def glClearDepth(self, d):
        self.clear_depth = min(max(self.num(d), 0.0), 1.0)

    def glScissor(self, x, y, w, h):
        w, h = self.int_(w), self.int_(h)
        if w < 0 or h < 0:
            raise GLError("GL_INVALID_VALUE", "scissor width and height must not be negative")
        self.scissor = (self.int_(x), self.int_(y), w, h)

    def glClear(self, mask):
        mask = self.int_(mask, "mask")
        known = E("GL_COLOR_BUFFER_BIT") | E("GL_DEPTH_BUFFER_BIT") | E("GL_STENCIL_BUFFER_BIT") | E("GL_ACCUM_BUFFER_BIT")
        if mask & ~known:
            raise GLError("GL_INVALID_VALUE", f"0x{mask:X} holds bits glClear does not know")
        col = self.clear_color if mask & E("GL_COLOR_BUFFER_BIT") else None
        dep = self.clear_depth if mask & E("GL_DEPTH_BUFFER_BIT") else None
        if col is None and dep is None:
            return
        rect = None
        if self.enables.get("GL_SCISSOR_TEST") and self.scissor is not None:
            x, y, w, h = self.scissor
            # window y (up) -> screen rows (down)
            rect = (x, self.height - (y + h), x + w, self.height - y)
        self.backend.clear(col, dep, rect)

    def glViewport(self, x, y, w, h):
        w, h = self.int_(w), self.int_(h)
        if w < 0 or h < 0:
            raise GLError("GL_INVALID_VALUE", "viewport width and height must not be negative")
        self.viewport = (self.int_(x), self.int_(y), w, h)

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
                               tuple(u.texcoord for u in self.units)))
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
        mats = None
        if self._vertex_materials is not None:
            vm = np.array(self._vertex_materials, dtype=np.float64)   # (n, side, prop, 4)
            mats = {side: dict(zip(("ambient", "diffuse", "specular", "emission"),
                                   (vm[:, k, j] for j in range(4))))
                    for k, side in enumerate(("front", "back"))}
            self._vertex_materials = None
        self._draw(prim, Vertices(position=pos, color=col, specular=sec, texcoords=tcs,
                                  normal=nrm, has_color=True, has_specular=True, has_normal=True,
                                  materials=mats),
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

    def _client_state(self, array, on: bool):
        name = self._enum(array, "client array", {"GL_VERTEX_ARRAY", "GL_NORMAL_ARRAY", "GL_COLOR_ARRAY",
                                                  "GL_TEXTURE_COORD_ARRAY", "GL_SECONDARY_COLOR_ARRAY"})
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

    def _arrays_vertices(self, idx: np.ndarray) -> Optional[Vertices]:
        if "GL_VERTEX_ARRAY" not in self.client_enabled or "vertex" not in self.arrays:
            return None
        n = len(idx)
        p = self._gather(self.arrays["vertex"], idx)
        pos = np.zeros((n, 4))
        pos[:, 3] = 1.0
        pos[:, :p.shape[1]] = p
        if "GL_COLOR_ARRAY" in self.client_enabled and "color" in self.arrays:
            ca = self.arrays["color"]
            c = self._gather(ca, idx)
            if ca.type == "GL_UNSIGNED_BYTE":
                c = c / 255.0
            col = np.ones((n, 4), np.float32)
            col[:, :c.shape[1]] = c
        else:
            col = np.tile(np.array(self.color, np.float32), (n, 1))
        if "GL_SECONDARY_COLOR_ARRAY" in self.client_enabled and "secondary" in self.arrays:
            ca = self.arrays["secondary"]
            c = self._gather(ca, idx)
            if ca.type == "GL_UNSIGNED_BYTE":
                c = c / 255.0
            sec = np.ones((n, 4), np.float32)
            sec[:, :3] = c[:, :3]
        else:
            sec = np.tile(np.array(self.secondary, np.float32), (n, 1))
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
        return Vertices(position=pos, color=col.astype(np.float32), specular=sec.astype(np.float32),
                        texcoords=tcs, normal=nrm, has_color=True, has_specular=True, has_normal=True)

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
                               tuple(v.normal[0]), tuple(tuple(t[0]) for t in v.texcoords)))

    # ------------------------------------------------------------ textures

    def glGenTextures(self, n, out):
        n = self.int_(n, "n")
        if n < 0:
            raise GLError("GL_INVALID_VALUE", "n must not be negative")
        names = []
        for _ in range(n):
            while self.next_texture in self.textures:
                self.next_texture += 1
            names.append(self.next_texture)
            self.textures[self.next_texture] = TexObject(self.next_texture)
            self.next_texture += 1
        if isinstance(out, Ref) and n == 1:
            out.set(names[0])
        elif isinstance(deref(out), ArrayValue):
            arr = deref(out)
            if len(arr) < n:
                raise self.fail(f"the array for {n} texture names holds {len(arr)}")
            for i, nm in enumerate(names):
                arr.set(i, nm)
        elif isinstance(out, Ref):
            out.set(ArrayValue(names))
        else:
            raise self.fail("glGenTextures needs &variable or an array for the names")

    def glDeleteTextures(self, n, names):
        n = self.int_(n, "n")
        v = deref(names)
        vals = [int(x) for x in flatten(v)][:n] if isinstance(v, ArrayValue) else [self.int_(v)]
        for nm in vals:
            if nm in self.textures:
                del self.textures[nm]
                for u in self.units:
                    for t, b in list(u.bindings.items()):
                        if b == nm:
                            u.bindings[t] = 0

    def glIsTexture(self, name):
        return 1 if self.int_(name) in self.textures and self.textures[self.int_(name)].target else 0

    def glBindTexture(self, target, name):
        t = self._enum(target, "texture target", set(_TARGETS))
        nm = self.int_(name, "texture")
        if nm != 0:
            obj = self.textures.get(nm)
            if obj is None:
                # Names glGenTextures never returned bind as GL 1.x allows: create the object.
                obj = self.textures[nm] = TexObject(nm)
            if obj.target is None:
                obj.target = t
            elif obj.target != t:
                raise GLError("GL_INVALID_OPERATION", f"texture {nm} is a {obj.target} texture, not {t}")
        self.units[self.active].bindings[t] = nm

    def _texparam_target(self, target) -> TexObject:
        t = self._enum(target, "texture target", set(_TARGETS))
        return self._texture_for(self.units[self.active], t)

    def _texparam(self, target, pname, values: list):
        obj = self._texparam_target(target)
        name = self._enum(pname, "texture parameter", set(spec.TEXPARAM_BY_NAME))
        sd = spec.TEXPARAM_BY_NAME[name]
        legal = sd.legal
        if name == "GL_TEXTURE_BORDER_COLOR":
            if len(values) < 4:
                raise self.fail("GL_TEXTURE_BORDER_COLOR needs 4 values")
            obj.params[sd.name] = tuple(min(max(float(v), 0.0), 1.0) for v in values[:4])
        elif legal is not None:
            v = int(values[0])
            if v not in legal:
                raise _invalid_enum(f"value for {name}", v)
            obj.params[sd.name] = v
        else:
            v = float(values[0])
            if name in ("GL_TEXTURE_BASE_LEVEL", "GL_TEXTURE_MAX_LEVEL") and v < 0:
                raise GLError("GL_INVALID_VALUE", f"{name} must not be negative")
            obj.params[sd.name] = v
        obj._cache = None

    def glTexParameteri(self, target, pname, param):
        self._texparam(target, pname, [self.num(param)])

    glTexParameterf = glTexParameteri

    def glTexParameteriv(self, target, pname, params):
        self._texparam(target, pname, self.floats(params))

    def glTexParameterfv(self, target, pname, params):
        self._texparam(target, pname, self.floats(params))

    def _pixels_to_rgba(self, pixels, width, height, depth, fmt: str, type_: str, signed_ok: bool):
        """Client pixels -> (4, d, h, w) R, G, B, A floats (GL 1.5 §3.6.4 conversion,
        table 3.15 component assignment); rows bottom to top as given."""
        comps = _PIXFMT[fmt]
        nc = {"RGBA": 4, "BGRA": 4, "RGB": 3, "BGR": 3, "LA": 2, "DUDV": 2}.get(comps, 1)
        p = deref(pixels)
        count = width * height * depth
        if isinstance(p, (int, float)) and p == 0 or p is None:
            raw = np.zeros((count, nc))
            from_image = False
        elif hasattr(p, "rgba"):
            img = p.gl_components(comps) if hasattr(p, "gl_components") else None
            raw = img
            if raw.shape[0] != count:
                raise GLError("GL_INVALID_VALUE", f"the image holds {raw.shape[0]} pixels, the call says {width}x{height}"
                              + (f"x{depth}" if depth > 1 else ""))
            from_image = True
        elif isinstance(p, ArrayValue):
            flat = p.to_numpy(np.float64)
            if len(flat) != count * nc:
                raise GLError("GL_INVALID_VALUE", f"pixels holds {len(flat)} values; {width}x{height}"
                              + (f"x{depth}" if depth > 1 else "") + f" {fmt} needs {count * nc}")
            raw = flat.reshape(count, nc)
            from_image = False
        else:
            raise self.fail("pixels must be a brace list, an array, NULL or tvImage(...)")
        if not from_image:
            if type_ == "GL_UNSIGNED_BYTE":
                raw = raw / 255.0
            elif type_ == "GL_BYTE":
                raw = (2 * raw + 1) / 255.0  # GL 1.5 table 2.9: signed byte -> [-1, 1]
            elif type_ == "GL_UNSIGNED_SHORT":
                raw = raw / 65535.0
            elif type_ == "GL_SHORT":
                raw = (2 * raw + 1) / 65535.0
            elif type_ == "GL_FLOAT":
                raw = raw.astype(np.float64)
        if not signed_ok:
            raw = np.clip(raw, 0.0, 1.0)
        n = count
        r = np.zeros(n)
        g = np.zeros(n)
        b = np.zeros(n)
        a = np.ones(n)
        if comps == "RGBA":
            r, g, b, a = raw.T
        elif comps == "BGRA":
            b, g, r, a = raw.T
        elif comps == "RGB":
            r, g, b = raw.T
        elif comps == "BGR":
            b, g, r = raw.T
        elif comps == "A":
            a = raw[:, 0]
        elif comps == "L":
            r = g = b = raw[:, 0]
        elif comps == "LA":
            r = g = b = raw[:, 0]
            a = raw[:, 1]
        elif comps == "R":
            r = raw[:, 0]
        elif comps == "G":
            g = raw[:, 0]
        elif comps == "B":
            b = raw[:, 0]
        elif comps == "DUDV":
            r, g = raw.T
        rgba = np.stack([r, g, b, a]).reshape(4, depth, height, width)
        return rgba

    def _tex_image(self, target_names, dims, target, level, internalformat, width, height, depth,
                   border, fmt, type_, pixels):
        t = self._enum(target, "texture target", target_names)
        level = self.int_(level, "level")
        ifmt = self.int_(internalformat, "internalformat")
        base = spec.INTERNAL_FORMATS.get(ifmt)
        if base is None:
            raise _invalid_enum("internal format", ifmt)
        fmt_name = self._enum(fmt, "pixel format", set(_PIXFMT))
        type_name = self._enum(type_, "pixel type", {"GL_UNSIGNED_BYTE", "GL_BYTE", "GL_FLOAT",
                                                     "GL_UNSIGNED_SHORT", "GL_SHORT"})
        w, h, d = self.int_(width), self.int_(height), self.int_(depth)
        if self.int_(border) != 0:
            raise GLError("GL_INVALID_VALUE", "texture borders are not supported (border must be 0)")
        limit = self.limits.max_texture3d_size if dims == 3 else self.limits.max_texture_size
        if max(w, h, d) > limit:
            raise self.fail(f"texture size {w}x{h}" + (f"x{d}" if dims == 3 else "") +
                            f" exceeds the limit of {limit} (raise it with "
                            f"{'--max-texture3d-size' if dims == 3 else '--max-texture-size'})")
        if level < 0 or w < 0 or h < 0 or d < 0:
            raise GLError("GL_INVALID_VALUE", "level and sizes must not be negative")
        for s in (w, h, d):
            if s & (s - 1):
                # GL 1.x needs power-of-two sizes (GL 1.5 §3.8.1).
                raise GLError("GL_INVALID_VALUE", f"{s} is not a power of two (GL 1.x textures)")
        if (base == "dudv") != (fmt_name == "GL_DUDV_ATI"):
            raise GLError("GL_INVALID_OPERATION", "GL_DUDV_ATI data goes with a DUDV internal format")
        rgba = self._pixels_to_rgba(pixels, w, h, d, fmt_name, type_name, signed_ok=base == "dudv")
        obj = self._texture_for(self.units[self.active], t)
        obj.target = obj.target or t
        obj.levels[level] = (_store_precision(rgba, base, N(ifmt)), base, N(ifmt) or str(ifmt))
        if level == 0 and obj.params.get("GL_GENERATE_MIPMAP"):
            obj.levels = {0: obj.levels[0]}
        obj._cache = None

    def glTexImage2D(self, target, level, internalformat, width, height, border, fmt, type_, pixels):
        self._tex_image({"GL_TEXTURE_2D"}, 2, target, level, internalformat, width, height, 1,
                        border, fmt, type_, pixels)

    def glTexImage3D(self, target, level, internalformat, width, height, depth, border, fmt, type_, pixels):
        self._tex_image({"GL_TEXTURE_3D"}, 3, target, level, internalformat, width, height, depth,
                        border, fmt, type_, pixels)

    def glTexSubImage2D(self, target, level, x, y, width, height, fmt, type_, pixels):
        t = self._enum(target, "texture target", {"GL_TEXTURE_2D"})
        obj = self._texture_for(self.units[self.active], t)
        level = self.int_(level)
        if level not in obj.levels:
            raise GLError("GL_INVALID_OPERATION", f"level {level} has no image to update")
        rgba, base, fname = obj.levels[level]
        x, y, w, h = self.int_(x), self.int_(y), self.int_(width), self.int_(height)
        if x < 0 or y < 0 or x + w > rgba.shape[3] or y + h > rgba.shape[2]:
            raise GLError("GL_INVALID_VALUE", "the sub-image lies outside the texture")
        sub = self._pixels_to_rgba(pixels, w, h, 1, self._enum(fmt, "pixel format", set(_PIXFMT)),
                                   self._enum(type_, "pixel type", {"GL_UNSIGNED_BYTE", "GL_BYTE", "GL_FLOAT"}),
                                   signed_ok=base == "dudv")
        rgba = rgba.copy()
        rgba[:, :, y:y + h, x:x + w] = sub
        obj.levels[level] = (rgba, base, fname)
        obj._cache = None

    def _param(self, obj: TexObject, name: str):
        if name in obj.params:
            return obj.params[name]
        return spec.TEXPARAM_BY_NAME[name].default

    def _resolve_texture(self, obj: TexObject) -> Optional[Texture]:
        """The Texture of a complete object, or None (GL 1.5 §3.8.10 completeness)."""
        if obj._cache is not None:
            return obj._cache[0]
        tex = None
        if 0 in obj.levels:
            rgba0, base, fname = obj.levels[0]
            minf = N(self._param(obj, "GL_TEXTURE_MIN_FILTER"))
            mipmapped = _MIN.get(minf, ("linear", "none"))[1] != "none"
            if obj.params.get("GL_GENERATE_MIPMAP") and len(obj.levels) == 1:
                chain = generate_mipmaps(rgba0)
            else:
                chain = [rgba0]
                c = rgba0
                while max(c.shape[1:]) > 1:
                    nxt = obj.levels.get(len(chain))
                    want = tuple(max(s // 2, 1) for s in c.shape[1:])
                    if nxt is None or nxt[0].shape[1:] != want or nxt[1] != base:
                        break
                    chain.append(nxt[0])
                    c = nxt[0]
                complete = max(c.shape[1:]) == 1
                if mipmapped and not complete:
                    obj._cache = (None,)
                    return None
            levels = [expand_gl(base, lv) for lv in chain]
            tex = Texture(levels=levels, base_format=base, target="3d" if obj.target == "GL_TEXTURE_3D" else "2d",
                          format=fname, name=f"GL texture {obj.name}")
        obj._cache = (tex,)
        return tex

    # ------------------------------------------------------------ texenv

    def _texenv(self, target, pname, values: list, integer: bool):
        t = self._enum(target, "texenv target", {"GL_TEXTURE_ENV", "GL_TEXTURE_FILTER_CONTROL"})
        unit = self.units[self.active]
        p = self.int_(pname, "pname")
        if t == "GL_TEXTURE_FILTER_CONTROL":
            if N(p) != "GL_TEXTURE_LOD_BIAS":
                raise _invalid_enum("pname for GL_TEXTURE_FILTER_CONTROL", p)
            unit.lod_bias = float(values[0])
            return
        sd = spec.TEXENV_PNAMES.get(p)
        if sd is None or sd.name == "GL_TEXTURE_LOD_BIAS":
            raise _invalid_enum("texture environment parameter", p)
        if sd.name == "GL_TEXTURE_ENV_COLOR":
            if len(values) < 4:
                raise self.fail("GL_TEXTURE_ENV_COLOR needs 4 values")
            vals = values[:4]
            if integer:
                vals = [v / 2147483647.0 for v in vals]  # GL signed-int -> float mapping
            unit.texenv[sd.name] = tuple(min(max(float(v), 0.0), 1.0) for v in vals)
            return
        v = values[0]
        if sd.name in ("GL_RGB_SCALE", "GL_ALPHA_SCALE"):
            if float(v) not in (1.0, 2.0, 4.0):
                raise GLError("GL_INVALID_VALUE", f"{sd.name} must be 1.0, 2.0 or 4.0, not {v}")
            unit.texenv[sd.name] = float(v)
            return
        iv = int(v)
        if sd.name == "GL_TEXTURE_ENV_MODE" and N(iv) == "GL_REPLACE_EXT":
            iv = E("GL_REPLACE")  # Mesa accepts EXT_texture's REPLACE_EXT as REPLACE (texenv.c)
        if sd.legal is not None and iv not in sd.legal:
            raise _invalid_enum(f"value for {sd.name}", iv)
        unit.texenv[sd.name] = iv

    def glTexEnvf(self, target, pname, param):
        self._texenv(target, pname, [self.num(param)], False)

    def glTexEnvi(self, target, pname, param):
        self._texenv(target, pname, [self.num(param)], False)

    def glTexEnvfv(self, target, pname, params):
        self._texenv(target, pname, self.floats(params), False)

    def glTexEnviv(self, target, pname, params):
        self._texenv(target, pname, self.floats(params), True)

    def _get_texenv(self, target, pname, out, integer: bool):
        self._enum(target, "texenv target", {"GL_TEXTURE_ENV"})
        sd = spec.TEXENV_PNAMES.get(self.int_(pname))
        if sd is None:
            raise _invalid_enum("texture environment parameter", self.int_(pname))
        v = self.units[self.active].texenv[sd.name]
        if isinstance(v, tuple):
            vals = [int(round(x * 2147483647)) if integer else float(x) for x in v]
            self.out(out, ArrayValue(vals))
        else:
            self.out(out, int(v) if integer else float(v))

    def glGetTexEnvfv(self, target, pname, out):
        self._get_texenv(target, pname, out, False)

    def glGetTexEnviv(self, target, pname, out):
        self._get_texenv(target, pname, out, True)

    def glTexBumpParameterfvATI(self, pname, params):
        name = self._enum(pname, "bump parameter", {"GL_BUMP_ROT_MATRIX_ATI"})
        vals = self.floats(params, 4)
        self.units[self.active].bump_matrix = tuple(vals[:4])

    glTexBumpParameterivATI = glTexBumpParameterfvATI

    def glGetTexBumpParameterfvATI(self, pname, out):
        name = self._enum(pname, "bump parameter", {"GL_BUMP_ROT_MATRIX_ATI", "GL_BUMP_ROT_MATRIX_SIZE_ATI",
                                                    "GL_BUMP_NUM_TEX_UNITS_ATI", "GL_BUMP_TEX_UNITS_ATI"})
        if name == "GL_BUMP_ROT_MATRIX_ATI":
            self.out(out, ArrayValue(list(self.units[self.active].bump_matrix)))
        elif name == "GL_BUMP_ROT_MATRIX_SIZE_ATI":
            self.out(out, 4)
        elif name == "GL_BUMP_NUM_TEX_UNITS_ATI":
            self.out(out, 8)
        else:
            self.out(out, ArrayValue([E("GL_TEXTURE0") + i for i in range(8)]))

    glGetTexBumpParameterivATI = glGetTexBumpParameterfvATI

    def glGetIntegerv(self, pname, out):
        name = self._enum(pname, "query")
        vals = {
            "GL_MAX_TEXTURE_UNITS": 8, "GL_ACTIVE_TEXTURE": E("GL_TEXTURE0") + self.active,
            "GL_CLIENT_ACTIVE_TEXTURE": E("GL_TEXTURE0") + self.client_active,
            "GL_MAX_TEXTURE_SIZE": self.limits.max_texture_size,
            "GL_MATRIX_MODE": E(self.matrix_mode), "GL_VIEWPORT": list(self.viewport),
            "GL_UNPACK_ALIGNMENT": self.unpack_alignment,
        }
        if name not in vals:
            raise _invalid_enum("query for glGetIntegerv", E(name))
        v = vals[name]
        self.out(out, ArrayValue(v) if isinstance(v, list) else v)

    glGetFloatv = glGetIntegerv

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

    # ------------------------------------------------------------ drawing

    def _unit_state(self, i: int):
        u = self.units[i]
        # Priority among enabled targets: cube map > 3D > 2D > 1D (GL 1.5 §3.8.15).
        for t in ("GL_TEXTURE_CUBE_MAP", "GL_TEXTURE_3D", "GL_TEXTURE_2D", "GL_TEXTURE_1D"):
            if t in u.enables:
                if t in ("GL_TEXTURE_CUBE_MAP", "GL_TEXTURE_1D"):
                    self.warn(f"unit {i}: {t} is not modelled; the unit is treated as disabled")
                    return None, None, None
                obj = self._texture_for(u, t)
                return t, obj, self._resolve_texture(obj)
        return None, None, None

    def _texture_unit(self, i: int, obj: TexObject, tex: Texture) -> TextureUnit:
        u = self.units[i]
        minf, mipf = _MIN.get(N(self._param(obj, "GL_TEXTURE_MIN_FILTER")), ("linear", "none"))
        magf = "nearest" if N(self._param(obj, "GL_TEXTURE_MAG_FILTER")) == "GL_NEAREST" else "linear"
        wrap = tuple(_WRAP.get(N(self._param(obj, p)), "wrap")
                     for p in ("GL_TEXTURE_WRAP_S", "GL_TEXTURE_WRAP_T", "GL_TEXTURE_WRAP_R"))
        return TextureUnit(texture=tex, target=tex.target, coord_set=i, min_filter=minf,
                           mag_filter=magf, mip_filter=mipf, address=wrap,
                           border_color=tuple(self._param(obj, "GL_TEXTURE_BORDER_COLOR")),
                           lod_bias=u.lod_bias + float(self._param(obj, "GL_TEXTURE_LOD_BIAS")),
                           base_level=int(self._param(obj, "GL_TEXTURE_BASE_LEVEL")),
                           max_level=int(self._param(obj, "GL_TEXTURE_MAX_LEVEL")))

    def _draw(self, prim: str, verts: Vertices, indices):
        for cap, what in spec.UNMODELLED_CAPS.items():
            if self.enables.get(cap):
                self._warn_once(cap, f"tracevm does not model {what}; {cap} is enabled at "
                                     f"this draw and ignored")
        if self.enables.get("GL_CULL_FACE") and self.cull_face == "GL_FRONT_AND_BACK" and prim in (
                "GL_TRIANGLES", "GL_TRIANGLE_STRIP", "GL_TRIANGLE_FAN", "GL_QUADS", "GL_QUAD_STRIP", "GL_POLYGON"):
            return  # every polygon is culled
        units, textures, raw_units = [], [], []
        for i in range(8):
            target, obj, tex = self._unit_state(i)
            if tex is not None:
                units.append(self._texture_unit(i, obj, tex))
            else:
                units.append(TextureUnit(texture=None, coord_set=i))
            textures.append(tex)
            raw_units.append({"target": None if tex is None else target[11:].lower(),
                              "texture": tex, "texenv": dict(self.units[i].texenv),
                              "bump_rot_matrix": self.units[i].bump_matrix,
                              "lod_bias": self.units[i].lod_bias})
        texenv = []
        for i in range(8):
            te = dict(self.units[i].texenv)
            te["GL_BUMP_ROT_MATRIX_ATI"] = self.units[i].bump_matrix
            texenv.append(te)
        lit = bool(self.enables.get("GL_LIGHTING"))
        sep = lit and self.light_model["separate_specular"]
        color_sum = bool(self.enables.get("GL_COLOR_SUM")) or sep
        program = lower_gl(texenv, textures, color_sum=color_sum)
        lighting = Lighting(api="gl", enabled=False)
        if lit:
            cm = None
            if self.enables.get("GL_COLOR_MATERIAL"):
                cm = self.color_material[1][3:]
            lighting = Lighting(
                api="gl", enabled=True,
                lights=[self.lights[i] for i in range(8) if self.enables.get(f"GL_LIGHT{i}")],
                material=self.materials["front"], back_material=self.materials["back"],
                ambient=self.light_model["ambient"], specular=True,
                local_viewer=self.light_model["local_viewer"], two_side=self.light_model["two_side"],
                separate_specular=sep, color_material=cm,
                normalize=bool(self.enables.get("GL_NORMALIZE") or self.enables.get("GL_RESCALE_NORMAL")))
        tex_m = []
        for i in range(8):
            m = self.tex_stacks[i][-1]
            tex_m.append(None if np.array_equal(m, np.eye(4)) else m.copy())
        x, y, w, h = self.viewport
        vs = VertexState(modelview=self.stacks["GL_MODELVIEW"][-1].copy(),
                         projection=self.stacks["GL_PROJECTION"][-1].copy(),
                         viewport=(x, y, w, h, self.depth_range[0], self.depth_range[1]), api="gl",
                         texture_matrices=tex_m, texture_projected=[True] * 8, lighting=lighting,
                         scissor_box=self.scissor if self.enables.get("GL_SCISSOR_TEST") else None)
        cull = "none"
        if self.enables.get("GL_CULL_FACE"):
            # GL decides facing by the winding in window coordinates (y up) -- the winding as
            # the picture shows it; RasterState.cull names that same on-screen winding.
            front_screen = "ccw" if self.front_face == "GL_CCW" else "cw"
            back_screen = "ccw" if front_screen == "cw" else "cw"
            cull = back_screen if self.cull_face == "GL_BACK" else front_screen
        src, dst = self.blend
        af, aref = self.alpha_func
        raster = RasterState(
            cull=cull, shade="flat" if self.shade_model == "GL_FLAT" else "gouraud", flat_vertex="last",
            fill={"GL_FILL": "solid", "GL_LINE": "wireframe", "GL_POINT": "point"}[self.polygon_mode],
            depth_test=bool(self.enables.get("GL_DEPTH_TEST")), depth_func=_FUNC[self.depth_func],
            depth_write=self.depth_mask, alpha_test=bool(self.enables.get("GL_ALPHA_TEST")),
            alpha_func=_FUNC[af], alpha_ref=aref, blend=bool(self.enables.get("GL_BLEND")),
            src_blend=_BLEND[src], dst_blend=_BLEND[dst], blend_color=self.blend_color,
            color_mask=self.color_mask, line_width=self.line_width, point_size=self.point_size,
            front_face="ccw" if self.front_face == "GL_CCW" else "cw")
        call = DrawCall(primitive=_PRIM[prim], vertices=verts, indices=indices, vertex_state=vs,
                        raster=raster, units=units, program=program, api="gl",
                        raw_state={"units": raw_units, "color_sum": color_sum})
        self.submit(call)

    # ------------------------------------------------------------ dumps

    def state_snapshot(self) -> dict:
        units = []
        for i, u in enumerate(self.units):
            te = {}
            for sd in spec.TEXENV_PNAMES.values():
                v = u.texenv.get(sd.name)
                if isinstance(v, tuple) or isinstance(v, float):
                    te[sd.name] = list(v) if isinstance(v, tuple) else v
                else:
                    te[sd.name] = N(v) or v
            target, obj, tex = self._unit_state(i) if u.enables else (None, None, None)
            units.append({"enables": sorted(u.enables), "bindings": {k: v for k, v in sorted(u.bindings.items())},
                          "texture": None if tex is None else f"{tex.name} {tex.describe()}",
                          "texenv": te, "lod_bias": u.lod_bias, "bump_rot_matrix": list(u.bump_matrix)})
        return {
            "api": "gl",
            "active_texture": f"GL_TEXTURE{self.active}",
            "client_active_texture": f"GL_TEXTURE{self.client_active}",
            "units": units,
            "enables": {k: v for k, v in sorted(self.enables.items())},
            "blend": {"src": self.blend[0], "dst": self.blend[1], "color": list(self.blend_color)},
            "alpha_test": {"func": self.alpha_func[0], "ref": self.alpha_func[1]},
            "depth": {"func": self.depth_func, "mask": self.depth_mask, "range": list(self.depth_range)},
            "cull": {"face": self.cull_face, "front": self.front_face},
            "shade_model": self.shade_model,
            "viewport": list(self.viewport),
            "matrices": {"GL_MODELVIEW": [float(x) for x in self.stacks["GL_MODELVIEW"][-1].T.reshape(-1)],
                         "GL_PROJECTION": [float(x) for x in self.stacks["GL_PROJECTION"][-1].T.reshape(-1)]},
            "lights": [dict(vars(self.lights[i]), index=i) for i in range(8) if self.enables.get(f"GL_LIGHT{i}")],
            "light_model": dict(self.light_model),
            "error": self.error,
        }
