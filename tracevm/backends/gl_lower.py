"""Canonical combiner program -> OpenGL texture-environment state, for D3D draws on the gl
backend.

This is the job Wine's fixed-function code does for Direct3D on GL combiners
(``dlls/wined3d/state.c``, ``set_tex_op``): D3D stage k runs on GL texture unit k with
``TEXTURE_ENV_MODE = COMBINE`` (or ``COMBINE4_NV``), its arguments become SOURCEn/OPERANDn,
and the ops GL 1.3 lacks use ATI_texture_env_combine3 or NV_texture_env_combine4. Unlike
Wine we start from :class:`tracevm.combiner.program.CombinerProgram`, where the D3D ops are
already reduced to the canonical ops (ADDSMOOTH, BLEND*ALPHA, MODULATEALPHA_ADDCOLOR, ...
arrive as MODULATE_ADD / INTERPOLATE with the right operands), so each canonical op has
one GL form. Anything GL's texture environment cannot express raises
:class:`GLLowerError` naming the stage and the missing feature.

Enum values are those of Khronos ``glext.h`` / Mesa ``gl.h`` (semantics.md §4.1, §4.7).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

from ..combiner.program import CombinerProgram, Op, Operand, Source, Stage

# ----------------------------------------------------------------- enum values (glext.h)
GL = {
    "GL_ZERO": 0x0000, "GL_ONE": 0x0001,
    "GL_ADD": 0x0104,
    "GL_SRC_COLOR": 0x0300, "GL_ONE_MINUS_SRC_COLOR": 0x0301,
    "GL_SRC_ALPHA": 0x0302, "GL_ONE_MINUS_SRC_ALPHA": 0x0303,
    "GL_BLEND": 0x0BE2, "GL_ALPHA_SCALE": 0x0D1C,
    "GL_TEXTURE": 0x1702, "GL_REPLACE": 0x1E01, "GL_REPLACE_EXT": 0x8062,
    "GL_MODULATE": 0x2100, "GL_DECAL": 0x2101,
    "GL_TEXTURE_ENV_MODE": 0x2200, "GL_TEXTURE_ENV_COLOR": 0x2201, "GL_TEXTURE_ENV": 0x2300,
    "GL_TEXTURE0": 0x84C0, "GL_SUBTRACT": 0x84E7,
    "GL_TEXTURE_FILTER_CONTROL": 0x8500, "GL_TEXTURE_LOD_BIAS": 0x8501,
    "GL_COMBINE4_NV": 0x8503,
    "GL_COMBINE": 0x8570, "GL_COMBINE_RGB": 0x8571, "GL_COMBINE_ALPHA": 0x8572,
    "GL_RGB_SCALE": 0x8573, "GL_ADD_SIGNED": 0x8574, "GL_INTERPOLATE": 0x8575,
    "GL_CONSTANT": 0x8576, "GL_PRIMARY_COLOR": 0x8577, "GL_PREVIOUS": 0x8578,
    "GL_SOURCE0_RGB": 0x8580, "GL_SOURCE1_RGB": 0x8581, "GL_SOURCE2_RGB": 0x8582,
    "GL_SOURCE3_RGB_NV": 0x8583,
    "GL_SOURCE0_ALPHA": 0x8588, "GL_SOURCE1_ALPHA": 0x8589, "GL_SOURCE2_ALPHA": 0x858A,
    "GL_SOURCE3_ALPHA_NV": 0x858B,
    "GL_OPERAND0_RGB": 0x8590, "GL_OPERAND1_RGB": 0x8591, "GL_OPERAND2_RGB": 0x8592,
    "GL_OPERAND3_RGB_NV": 0x8593,
    "GL_OPERAND0_ALPHA": 0x8598, "GL_OPERAND1_ALPHA": 0x8599, "GL_OPERAND2_ALPHA": 0x859A,
    "GL_OPERAND3_ALPHA_NV": 0x859B,
    "GL_DOT3_RGB": 0x86AE, "GL_DOT3_RGBA": 0x86AF,
    "GL_DOT3_RGB_EXT": 0x8740, "GL_DOT3_RGBA_EXT": 0x8741,
    "GL_MODULATE_ADD_ATI": 0x8744, "GL_MODULATE_SIGNED_ADD_ATI": 0x8745,
    "GL_MODULATE_SUBTRACT_ATI": 0x8746,
    "GL_BUMP_ENVMAP_ATI": 0x877B, "GL_BUMP_TARGET_ATI": 0x877C,
}
# GL 1.5 renamed SOURCEn_* to SRCn_* (same values, semantics.md §4.7).
for _i in range(3):
    GL[f"GL_SRC{_i}_RGB"] = GL[f"GL_SOURCE{_i}_RGB"]
    GL[f"GL_SRC{_i}_ALPHA"] = GL[f"GL_SOURCE{_i}_ALPHA"]
for _i in range(1, 32):
    GL[f"GL_TEXTURE{_i}"] = GL["GL_TEXTURE0"] + _i

EXT_COMBINE = "GL_ARB_texture_env_combine"
EXT_DOT3 = "GL_ARB_texture_env_dot3"
EXT_CROSSBAR = "GL_ARB_texture_env_crossbar"
EXT_COMBINE3 = "GL_ATI_texture_env_combine3"
EXT_COMBINE4 = "GL_NV_texture_env_combine4"
EXT_BUMP = "GL_ATI_envmap_bumpmap"


class GLLowerError(Exception):
    """The combiner setup of a draw has no GL texture-environment form on this driver."""


@dataclass
class UnitEnv:
    """Texture-environment state of one GL unit: ``params`` is a list of
    ``(pname, value)`` for ``glTexEnv`` (value int, float or 4-tuple of floats).
    ``texture_unit`` is the TextureUnit index whose texture the unit must sample (None:
    the stage reads no texture of its own and the unit gets a white dummy texture, only so
    that GL evaluates its environment -- as Wine binds dummy textures to such stages)."""

    unit: int
    params: list = field(default_factory=list)
    texture_unit: Optional[int] = None
    origin: str = ""


_OP_COMBINE = {
    Op.REPLACE: "GL_REPLACE", Op.MODULATE: "GL_MODULATE", Op.ADD: "GL_ADD",
    Op.ADD_SIGNED: "GL_ADD_SIGNED", Op.SUBTRACT: "GL_SUBTRACT", Op.INTERPOLATE: "GL_INTERPOLATE",
    Op.MODULATE_ADD: "GL_MODULATE_ADD_ATI", Op.MODULATE_SIGNED_ADD: "GL_MODULATE_SIGNED_ADD_ATI",
    Op.MODULATE_SUBTRACT: "GL_MODULATE_SUBTRACT_ATI",
}
_COMBINE3_OPS = {Op.MODULATE_ADD, Op.MODULATE_SIGNED_ADD, Op.MODULATE_SUBTRACT}

_ONE = Operand(Source.ONE)
_ZERO = Operand(Source.ZERO)


def _as_combine4(op: Op, args: tuple) -> Optional[tuple]:
    """Rewrite a canonical channel as NV_texture_env_combine4's a0*a1 + a2*a3 [- 0.5]
    (NV_texture_env_combine4 spec): ``(signed, (a0, a1, a2, a3))`` or None."""
    a = args
    if op is Op.REPLACE:
        return False, (a[0], _ONE, _ZERO, _ZERO)
    if op is Op.MODULATE:
        return False, (a[0], a[1], _ZERO, _ZERO)
    if op in (Op.ADD, Op.ADD_SIGNED):
        return op is Op.ADD_SIGNED, (a[0], _ONE, a[1], _ONE)
    if op is Op.INTERPOLATE:
        inv = Operand(a[2].source, a[2].alpha, not a[2].invert, a[2].unit)
        return False, (a[0], a[2], a[1], inv)
    if op in (Op.MODULATE_ADD, Op.MODULATE_SIGNED_ADD):
        return op is Op.MODULATE_SIGNED_ADD, (a[0], a[2], a[1], _ONE)
    if op in (Op.ADD4, Op.ADD4_SIGNED):
        return op is Op.ADD4_SIGNED, tuple(a)
    return None  # SUBTRACT, MODULATE_SUBTRACT, DOT3: no sum-of-products form


class _Lowerer:
    def __init__(self, extensions, max_units: int, unit_has_texture):
        self.ext = set(extensions)
        self.max_units = max_units
        self.has_tex = unit_has_texture

    def need(self, ext: str, where: str, what: str):
        if ext not in self.ext:
            raise GLLowerError(f"{where}: {what} needs {ext}, which this OpenGL driver lacks")

    def source(self, opnd: Operand, stage: Stage, k: int, where: str, combine4: bool) -> int:
        s = opnd.source
        if s is Source.PRIMARY:
            return GL["GL_PRIMARY_COLOR"]
        if s is Source.PREVIOUS:
            return GL["GL_PREVIOUS"]
        if s is Source.CONSTANT:
            return GL["GL_CONSTANT"]
        if s in (Source.TEXTURE, Source.TEXTURE_N):
            u = stage.unit if s is Source.TEXTURE else opnd.unit
            if u is None:
                raise GLLowerError(f"{where}: reads TEXTURE but the stage has no texture unit")
            if u == k:
                return GL["GL_TEXTURE"]
            # D3D stage k samples GL unit k; reading another unit's texel is the crossbar.
            self.need(EXT_CROSSBAR, where, f"reading texture unit {u}")
            if u >= self.max_units:
                raise GLLowerError(f"{where}: texture unit {u} exceeds the driver's {self.max_units} units")
            return GL["GL_TEXTURE0"] + u
        if s is Source.ZERO:
            if not combine4:
                self.need(EXT_COMBINE3, where, "the ZERO source")
            return GL["GL_ZERO"]
        if s is Source.ONE:
            # combine4 spells one as ZERO with a ONE_MINUS operand (handled by operand()).
            if combine4:
                return GL["GL_ZERO"]
            self.need(EXT_COMBINE3, where, "the ONE source")
            return GL["GL_ONE"]
        if s is Source.SECONDARY:
            # Wine state.c: "SPECULAR is 'Secondary color' and isn't supported until base GL
            # supports it" -- no texture-env source reads the secondary colour.
            raise GLLowerError(f"{where}: D3DTA_SPECULAR (secondary colour) as a combiner argument "
                               "has no OpenGL texture-environment source")
        raise GLLowerError(f"{where}: unknown source {s}")  # pragma: no cover

    @staticmethod
    def operand(opnd: Operand, rgb: bool, combine4: bool) -> int:
        invert = opnd.invert
        if combine4 and opnd.source is Source.ONE:
            invert = not invert   # ONE == ONE_MINUS(ZERO) (NV_texture_env_combine4)
        if rgb and not opnd.alpha:
            return GL["GL_ONE_MINUS_SRC_COLOR"] if invert else GL["GL_SRC_COLOR"]
        return GL["GL_ONE_MINUS_SRC_ALPHA"] if invert else GL["GL_SRC_ALPHA"]

    @staticmethod
    def scale(value: float, where: str) -> float:
        # GL accepts exactly 1, 2 and 4 (GL 1.5 §3.8.13, INVALID_VALUE otherwise).
        if value not in (1.0, 2.0, 4.0):
            raise GLLowerError(f"{where}: scale {value} is not 1, 2 or 4")
        return float(value)

    def args_params(self, args, stage, k, where, rgb, combine4):
        out = []
        suffix = "RGB" if rgb else "ALPHA"
        for i, a in enumerate(args):
            nv = "_NV" if i == 3 else ""
            out.append((GL[f"GL_SOURCE{i}_{suffix}{nv}"], self.source(a, stage, k, where, combine4)))
            out.append((GL[f"GL_OPERAND{i}_{suffix}{nv}"], self.operand(a, rgb, combine4)))
        return out

    def stage(self, stage: Stage, k: int, where: str) -> UnitEnv:
        if stage.kind == "bump":
            if EXT_BUMP not in self.ext:
                raise GLLowerError(f"{where}: BUMPENVMAP needs {EXT_BUMP}, which this OpenGL driver lacks")
            raise GLLowerError(f"{where}: BUMPENVMAP on {EXT_BUMP} is not implemented by the gl backend")
        if getattr(stage, "texture_scale_unit", None) is not None:
            # D3DTOP_PREMODULATE scales a texel by another unit's before any operand reads it;
            # a GL texture environment only sees finished texels (Wine leaves it unimplemented).
            raise GLLowerError(f"{where}: PREMODULATE (texel x texel of unit "
                               f"{stage.texture_scale_unit}) has no GL texture-environment form")
        rgb, alpha = stage.rgb, stage.alpha
        if alpha.op is Op.DOT3 and rgb.op is not Op.DOT3:
            raise GLLowerError(f"{where}: DOTPRODUCT3 as the alpha operation alone has no GL form "
                               "(COMBINE_ALPHA takes no DOT3, ARB_texture_env_dot3)")
        needs4 = rgb.op in (Op.ADD4, Op.ADD4_SIGNED) or alpha.op in (Op.ADD4, Op.ADD4_SIGNED)
        needs3 = rgb.op in _COMBINE3_OPS or alpha.op in _COMBINE3_OPS or any(
            a.source in (Source.ZERO, Source.ONE) for a in rgb.args + alpha.args)
        if needs3 and EXT_COMBINE3 not in self.ext and EXT_COMBINE4 in self.ext:
            needs4 = True   # Wine set_tex_op: combine4 stands in for combine3 where it can
        if needs4:
            return self.stage_combine4(stage, k, where)
        self.need(EXT_COMBINE, where, "the COMBINE texture environment")
        p = [(GL["GL_TEXTURE_ENV_MODE"], GL["GL_COMBINE"])]
        dot3_rgba = False
        if rgb.op is Op.DOT3:
            self.need(EXT_DOT3, where, "DOTPRODUCT3")
            # D3DTOP_DOTPRODUCT3 replicates into alpha (Wine utils.c); DOT3_RGBA does that
            # when the alpha group computes the same product (semantics.md §3).
            dot3_rgba = alpha.op is Op.DOT3
            if dot3_rgba and (alpha.args != rgb.args and
                              [a.source for a in alpha.args] != [a.source for a in rgb.args]):
                raise GLLowerError(f"{where}: DOT3 in RGB and alpha with different arguments has no GL form")
            p.append((GL["GL_COMBINE_RGB"], GL["GL_DOT3_RGBA" if dot3_rgba else "GL_DOT3_RGB"]))
        else:
            p.append((GL["GL_COMBINE_RGB"], GL[_OP_COMBINE[rgb.op]]))
        for ch in (rgb, alpha):
            if ch.op in _COMBINE3_OPS:
                self.need(EXT_COMBINE3, where, ch.op.value.upper())
            if ch.op is Op.SUBTRACT:
                self.need(EXT_COMBINE, where, "SUBTRACT")
        p += self.args_params(rgb.args, stage, k, where, True, False)
        p.append((GL["GL_RGB_SCALE"], self.scale(rgb.scale, where)))
        if dot3_rgba:
            # Mesa swrast copies the RGB-scaled product into alpha, its shader path scales by
            # ALPHA_SCALE (semantics.md §4.3): equal scales make both agree.
            p.append((GL["GL_ALPHA_SCALE"], self.scale(rgb.scale, where)))
        else:
            p.append((GL["GL_COMBINE_ALPHA"], GL[_OP_COMBINE[alpha.op]]))
            p += self.args_params(alpha.args, stage, k, where, False, False)
            p.append((GL["GL_ALPHA_SCALE"], self.scale(alpha.scale, where)))
        return UnitEnv(k, p + self.constant(stage), self._texture_unit(stage, k), where)

    @staticmethod
    def constant(stage: Stage) -> list:
        # D3D's TEXTUREFACTOR is one register; GL's TEXTURE_ENV_COLOR is per unit, so every
        # unit gets the stage's constant (clamped to [0, 1] like glTexEnv does, GL 1.5 §3.8.13).
        return [(GL["GL_TEXTURE_ENV_COLOR"], tuple(min(max(float(c), 0.0), 1.0) for c in stage.constant))]

    def stage_combine4(self, stage: Stage, k: int, where: str) -> UnitEnv:
        self.need(EXT_COMBINE4, where, f"{stage.rgb.op.value}/{stage.alpha.op.value}")
        p = [(GL["GL_TEXTURE_ENV_MODE"], GL["GL_COMBINE4_NV"])]
        for ch, rgb in ((stage.rgb, True), (stage.alpha, False)):
            form = _as_combine4(ch.op, ch.args)
            if form is None:
                raise GLLowerError(f"{where}: {ch.op.value} cannot share a unit with a "
                                   "COMBINE4_NV channel (NV_texture_env_combine4 only sums products)")
            signed, args = form
            p.append((GL["GL_COMBINE_RGB" if rgb else "GL_COMBINE_ALPHA"],
                      GL["GL_ADD_SIGNED" if signed else "GL_ADD"]))
            p += self.args_params(args, stage, k, where, rgb, True)
            p.append((GL["GL_RGB_SCALE" if rgb else "GL_ALPHA_SCALE"], self.scale(ch.scale, where)))
        return UnitEnv(k, p + self.constant(stage), self._texture_unit(stage, k), where)

    def _texture_unit(self, stage: Stage, k: int) -> Optional[int]:
        if stage.unit is not None and self.has_tex(stage.unit):
            return stage.unit
        return None


def passthrough_env(unit: int) -> UnitEnv:
    """A unit that outputs PREVIOUS unchanged (for units enabled only so that the crossbar
    can read their texel)."""
    p = [(GL["GL_TEXTURE_ENV_MODE"], GL["GL_COMBINE"]),
         (GL["GL_COMBINE_RGB"], GL["GL_REPLACE"]),
         (GL["GL_SOURCE0_RGB"], GL["GL_PREVIOUS"]), (GL["GL_OPERAND0_RGB"], GL["GL_SRC_COLOR"]),
         (GL["GL_RGB_SCALE"], 1.0),
         (GL["GL_COMBINE_ALPHA"], GL["GL_REPLACE"]),
         (GL["GL_SOURCE0_ALPHA"], GL["GL_PREVIOUS"]), (GL["GL_OPERAND0_ALPHA"], GL["GL_SRC_ALPHA"]),
         (GL["GL_ALPHA_SCALE"], 1.0)]
    return UnitEnv(unit, p, unit, f"unit {unit} (crossbar source)")


def lower_program(program: CombinerProgram, extensions, max_units: int = 8,
                  unit_has_texture=lambda u: True, label: str = "D3D stage") -> list:
    """Lower ``program`` to a list of :class:`UnitEnv`, one per GL unit that must be
    enabled, in unit order. Raises :class:`GLLowerError` (message ``"D3D stage k: ..."``)
    when the driver cannot express a stage."""
    low = _Lowerer(extensions, max_units, unit_has_texture)
    stages = list(program.stages)
    if len(stages) > max_units:
        raise GLLowerError(f"{label} {max_units}: the program has {len(stages)} stages but the "
                           f"driver has {max_units} texture units")
    envs = []
    for k, st in enumerate(stages):
        where = f"{label} {k}"
        envs.append(low.stage(st, k, where))
    # Crossbar sources beyond the last stage: enable those units with a pass-through env so
    # that their texel exists (ARB_texture_env_crossbar: a disabled source unit would make
    # the referencing unit pass through).
    referenced = set()
    for env in envs:
        for pname, value in env.params:
            if isinstance(value, int) and GL["GL_TEXTURE0"] <= value < GL["GL_TEXTURE0"] + 32:
                referenced.add(value - GL["GL_TEXTURE0"])
    for u in sorted(referenced):
        if u >= len(envs) and unit_has_texture(u):
            while len(envs) < u:
                envs.append(passthrough_env(len(envs)))
                envs[-1].texture_unit = None
            envs.append(passthrough_env(u))
    return envs
