"""What the GL device's state groups share: enum lookups, the error type, the
translation tables from GL names to the pipeline's, and the texture-object and unit
records."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ...spec import enums
from ...spec import gl as spec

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
#: the six cube-map image targets in face order +X, -X, +Y, -Y, +Z, -Z (GL 1.5 table 3.19)
CUBE_FACES = ("GL_TEXTURE_CUBE_MAP_POSITIVE_X", "GL_TEXTURE_CUBE_MAP_NEGATIVE_X",
              "GL_TEXTURE_CUBE_MAP_POSITIVE_Y", "GL_TEXTURE_CUBE_MAP_NEGATIVE_Y",
              "GL_TEXTURE_CUBE_MAP_POSITIVE_Z", "GL_TEXTURE_CUBE_MAP_NEGATIVE_Z")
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
    "glutSwapBuffers", "glIsTexture", "glFogCoordPointer",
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
             "glEnd", "glEdgeFlag", "glFogCoordf", "glFogCoordfv"}


@dataclass
class TexObject:
    """A GL texture object: its images per level and its parameters (GL 1.5 §3.8.11)."""

    name: int
    target: Optional[str] = None
    levels: dict = field(default_factory=dict)   # level -> (rgba (4, d, h, w), base_format, fmt name)
    params: dict = field(default_factory=dict)
    faces: dict = field(default_factory=dict)    # cube maps: face 0..5 -> {level: entry}
    _cache: Optional[tuple] = None


@dataclass
class Unit:
    texenv: dict
    enables: set = field(default_factory=set)
    bindings: dict = field(default_factory=dict)   # target name -> texture name
    lod_bias: float = 0.0
    texcoord: tuple = (0.0, 0.0, 0.0, 1.0)
    bump_matrix: tuple = (1.0, 0.0, 0.0, 1.0)
    texgen: list = field(default_factory=list)     # per S, T, R, Q (device/gl/texgen.py)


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

