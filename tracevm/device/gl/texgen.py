"""Texture-coordinate generation state: glTexGen* per unit and coordinate (GL 1.5 §2.11.4).

Each unit holds, for S, T, R and Q, the mode and the object and eye planes; the eye plane
is stored as p M^-1 with M the modelview current at the call, as GL specifies. The
TEXTURE_GEN_* enables are per unit too (the active one; GL 1.5 table 6.13)."""
from __future__ import annotations

import numpy as np

from ...pipeline.drawcall import TexGen
from ...spec import gl as spec
from .common import E, GLError, N, _invalid_enum

_MODES = {"GL_OBJECT_LINEAR": "object_linear", "GL_EYE_LINEAR": "eye_linear",
          "GL_SPHERE_MAP": "sphere_map", "GL_REFLECTION_MAP": "reflection_map",
          "GL_NORMAL_MAP": "normal_map"}
GEN_CAPS = tuple(f"GL_TEXTURE_GEN_{c}" for c in "STRQ")


def texgen_defaults() -> list:
    """Per coordinate S, T, R, Q: {"mode", "object", "eye"} (GL 1.5 table 6.13)."""
    planes = spec.TEXGEN_PNAMES[E("GL_OBJECT_PLANE")].default
    return [{"mode": E("GL_EYE_LINEAR"), "object": planes[i], "eye": planes[i]} for i in range(4)]


class TexGenState:
    """glTexGen{i,f,d}{,v}."""

    def _texgen(self, coord, pname, values: list):
        cname = self._enum(coord, "texture coordinate", set(spec.TEXGEN_COORDS))
        ci = spec.TEXGEN_COORDS.index(cname)
        pn = self._enum(pname, "texture-generation parameter",
                        {"GL_TEXTURE_GEN_MODE", "GL_OBJECT_PLANE", "GL_EYE_PLANE"})
        st = self.units[self.active].texgen[ci]
        if pn == "GL_TEXTURE_GEN_MODE":
            m = int(values[0])
            if m not in spec.TEXGEN_MODES_FOR[cname]:
                raise _invalid_enum(f"GL_TEXTURE_GEN_MODE for {cname}", m)
            st["mode"] = m
            return
        if len(values) < 4:
            raise GLError("GL_INVALID_VALUE", f"{pn} needs 4 values")
        p = np.array([float(v) for v in values[:4]])
        if pn == "GL_OBJECT_PLANE":
            st["object"] = tuple(p)
        else:
            # p' = p M^-1, M the modelview now (GL 1.5 §2.11.4, equation 2.7)
            st["eye"] = tuple(p @ np.linalg.inv(self.stacks["GL_MODELVIEW"][-1]))

    def glTexGeni(self, coord, pname, param):
        self._texgen(coord, pname, [self.num(param, "param")])

    glTexGenf = glTexGeni

    def glTexGenfv(self, coord, pname, params):
        self._texgen(coord, pname, self.floats(params, 1, "params"))

    glTexGeniv = glTexGenfv

    def texgen_state(self, i: int):
        """The pipeline's TexGen for unit ``i`` (None when no coordinate is generated)."""
        u = self.units[i]
        modes = []
        for c, cap in enumerate(GEN_CAPS):
            modes.append(_MODES[N(u.texgen[c]["mode"])] if cap in u.enables else None)
        if not any(modes):
            return None
        planes = tuple(u.texgen[c]["object" if modes[c] == "object_linear" else "eye"]
                       for c in range(4))
        return TexGen(modes=tuple(modes), planes=planes,
                      normalize=bool(self.enables.get("GL_NORMALIZE")
                                     or self.enables.get("GL_RESCALE_NORMAL")))
