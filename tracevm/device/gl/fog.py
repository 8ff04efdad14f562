"""Fog state: glFog* and the current fog coordinate (GL 1.5 §3.10, EXT_fog_coord / GL 1.4).

The state lives in ``self.fog`` by canonical pname name (defaults from the spec table
``FOG_PNAMES``); ``fog_state`` turns it into the pipeline's :class:`Fog` at a draw.
"""
from __future__ import annotations

from ...pipeline.drawcall import Fog
from ...spec import gl as spec
from .common import GLError, N, _invalid_enum, _names

_MODES = {"GL_LINEAR": "linear", "GL_EXP": "exp", "GL_EXP2": "exp2"}


def fog_defaults() -> dict:
    return {sd.name: sd.default for sd in spec.FOG_PNAMES.values()}


class FogState:
    """glFog{f,i}{,v}, glFogCoord{f,fv}."""

    def _fog(self, pname, values: list, integer: bool):
        name = self._enum(pname, "fog parameter", _names(spec.FOG_PNAMES))
        sd = spec.FOG_BY_NAME[name]
        if name == "GL_FOG_COLOR":
            if len(values) < 4:
                raise self.fail("GL_FOG_COLOR needs 4 values")
            vals = values[:4]
            if integer:
                vals = [v / 2147483647.0 for v in vals]  # GL signed-int -> float mapping
            self.fog[name] = tuple(min(max(float(v), 0.0), 1.0) for v in vals)
            return
        v = values[0]
        if sd.legal is not None:
            iv = int(v)
            if iv not in sd.legal:
                raise _invalid_enum(f"value for {name}", iv)
            self.fog[name] = iv
            return
        if name == "GL_FOG_DENSITY" and float(v) < 0.0:
            raise GLError("GL_INVALID_VALUE", "GL_FOG_DENSITY must not be negative")
        self.fog[name] = float(v)

    def glFogf(self, pname, param):
        self._fog(pname, [self.num(param, "param")], integer=False)

    def glFogi(self, pname, param):
        self._fog(pname, [self.num(param, "param")], integer=False)

    def glFogfv(self, pname, params):
        self._fog(pname, self.floats(params, 1, "params"), integer=False)

    def glFogiv(self, pname, params):
        self._fog(pname, self.floats(params, 1, "params"), integer=True)

    def glFogCoordf(self, coord):
        self.fog_coord = self.num(coord, "coord")

    def glFogCoordfv(self, v):
        self.fog_coord = self.floats(v, 1, "v")[0]

    def fog_state(self) -> Fog:
        """The pipeline's Fog for a draw (disabled unless GL_FOG is enabled)."""
        if not self.enables.get("GL_FOG"):
            return Fog(enabled=False)
        f = self.fog
        src = "coord" if N(f["GL_FOG_COORD_SRC"]) == "GL_FOG_COORD" else "eye"
        return Fog(enabled=True, mode=_MODES[N(f["GL_FOG_MODE"])], start=f["GL_FOG_START"],
                   end=f["GL_FOG_END"], density=f["GL_FOG_DENSITY"],
                   color=tuple(f["GL_FOG_COLOR"][:3]), source=src)
