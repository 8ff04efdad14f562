"""Texture environments: glTexEnv per unit (GL 1.5 §3.8.13, the combine, crossbar, dot3
and ATI bump extensions) and ATI_envmap_bumpmap's parameters."""
from __future__ import annotations

from ...spec import gl as spec
from ...interp.values import ArrayValue
from .common import (E, GLError, N, _invalid_enum)


class TexEnvState:
    """The texenv and bump-parameter calls."""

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
