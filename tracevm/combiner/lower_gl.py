"""OpenGL 1.x texture environments -> the canonical :class:`CombinerProgram`.

One stage per enabled unit, in unit order; a unit whose texturing is disabled (or whose
texture is incomplete) passes its input through, so it emits no stage (GL 1.5 §3.8.15) and
PREVIOUS of the next unit is still the last enabled unit's output.

* Legacy modes REPLACE, MODULATE, DECAL, BLEND and ADD are lowered per base format exactly
  as GL 1.5 tables 3.22/3.23 (+ ARB_texture_env_add) give them (semantics.md §4.2), the way
  Mesa's ``calculate_derived_texenv`` (``main/texstate.c``) rewrites them as combine state:
  Cf is PREVIOUS, Cc is the constant. DECAL's undefined formats pass through (Mesa). A DUDV
  texture (ATI_envmap_bumpmap) reads as RGB (0,0,0), A = 1 whatever the mode (the
  evaluator applies that), so here it lowers like an RGB texture.
* COMBINE: every function, source, operand and scale of EXT/ARB_texture_env_combine, GL
  1.3, ARB_texture_env_crossbar (TEXTUREn), ATI_texture_env_combine3 (ZERO/ONE sources,
  MODULATE_{ADD,SIGNED_ADD,SUBTRACT}_ATI = Arg0*Arg2 +/- Arg1) and EXT/ARB dot3:

  ================  =================================================================
  COMBINE_RGB       result
  ================  =================================================================
  DOT3_RGB (ARB)    rgb = DOT3 * RGB_SCALE; alpha from COMBINE_ALPHA * ALPHA_SCALE
  DOT3_RGBA (ARB)   rgb = DOT3 * RGB_SCALE; alpha = DOT3 * ALPHA_SCALE (Mesa's shader
                    path, texenvprogram.c; Mesa swrast uses RGB_SCALE -- the spec is
                    ambiguous, semantics.md §4.3; we follow the shader path)
  DOT3_RGB_EXT      rgb = DOT3 unscaled; alpha from COMBINE_ALPHA * ALPHA_SCALE
  DOT3_RGBA_EXT     rgb = alpha = DOT3, neither scaled (EXT_texture_env_dot3)
  BUMP_ENVMAP_ATI   kind "bump" on this unit, target BUMP_TARGET_ATI
  ================  =================================================================

* COMBINE4_NV: ADD -> ADD4 and ADD_SIGNED -> ADD4_SIGNED over sources 0..3
  (NV_texture_env_combine4). Its other functions are undefined by the extension; they are
  evaluated as the ordinary COMBINE function on sources 0..2 (our choice).
* ATI_envmap_bumpmap: GL's BUMP_ROT_MATRIX_ATI [R00, R01, R10, R11] gives
  du' = R00*du + R01*dv, dv' = R10*du + R11*dv; the program's matrix uses D3D's naming
  (du' = m00*du + m10*dv), so it is (R00, R10, R01, R11) (semantics.md §4.6).
* Crossbar: a unit whose used source is TEXTUREk with unit k disabled (texture None)
  behaves as if blending were disabled: pass-through (ARB_texture_env_crossbar; Mesa swrast).
* Unit 0 PREVIOUS is PRIMARY (evaluator rule); ``color_sum`` sets ``specular_add``.
"""
from __future__ import annotations

from typing import Optional

from .program import (Bump, Channel, CombinerProgram, Op, Operand, OP_ARITY, Source, Stage,
                      passthrough_alpha, passthrough_channel)
from ..spec import enums as _enums
from ..spec.gl import TEXENV_PNAMES


def _v(name: str) -> int:
    """Numeric value of an API constant, from the spec (tracevm.spec.enums)."""
    return _enums.value_of(name)


GL_TEXTURE0 = _v("GL_TEXTURE0")

_MODE_REPLACE = _v("GL_REPLACE")
_MODE_REPLACE_EXT = _v("GL_REPLACE_EXT")  # Mesa texenv.c maps the EXT_texture token to REPLACE
_MODE_MODULATE = _v("GL_MODULATE")
_MODE_DECAL = _v("GL_DECAL")
_MODE_BLEND = _v("GL_BLEND")
_MODE_ADD = _v("GL_ADD")
_MODE_COMBINE = _v("GL_COMBINE")
_MODE_COMBINE4 = _v("GL_COMBINE4_NV")
_MODE_NAMES = {_MODE_REPLACE: "REPLACE", _MODE_REPLACE_EXT: "REPLACE", _MODE_MODULATE: "MODULATE",
               _MODE_DECAL: "DECAL", _MODE_BLEND: "BLEND", _MODE_ADD: "ADD",
               _MODE_COMBINE: "COMBINE", _MODE_COMBINE4: "COMBINE4_NV"}

_FUNCS = {
    _v("GL_REPLACE"): Op.REPLACE,
    _v("GL_MODULATE"): Op.MODULATE,
    _v("GL_ADD"): Op.ADD,
    _v("GL_ADD_SIGNED"): Op.ADD_SIGNED,
    _v("GL_INTERPOLATE"): Op.INTERPOLATE,
    _v("GL_SUBTRACT"): Op.SUBTRACT,
    _v("GL_MODULATE_ADD_ATI"): Op.MODULATE_ADD,
    _v("GL_MODULATE_SIGNED_ADD_ATI"): Op.MODULATE_SIGNED_ADD,
    _v("GL_MODULATE_SUBTRACT_ATI"): Op.MODULATE_SUBTRACT,
}
_DOT3_RGB = _v("GL_DOT3_RGB")
_DOT3_RGBA = _v("GL_DOT3_RGBA")
_DOT3_RGB_EXT = _v("GL_DOT3_RGB_EXT")
_DOT3_RGBA_EXT = _v("GL_DOT3_RGBA_EXT")
_BUMP_ENVMAP = _v("GL_BUMP_ENVMAP_ATI")
_ADD = _v("GL_ADD")
_ADD_SIGNED = _v("GL_ADD_SIGNED")

_SOURCES = {
    _v("GL_TEXTURE"): Source.TEXTURE,
    _v("GL_CONSTANT"): Source.CONSTANT,
    _v("GL_PRIMARY_COLOR"): Source.PRIMARY,
    _v("GL_PREVIOUS"): Source.PREVIOUS,
    _v("GL_ZERO"): Source.ZERO,
    _v("GL_ONE"): Source.ONE,
}
_SRC_COLOR = _v("GL_SRC_COLOR")
_ONE_MINUS_SRC_COLOR = _v("GL_ONE_MINUS_SRC_COLOR")
_SRC_ALPHA = _v("GL_SRC_ALPHA")
_ONE_MINUS_SRC_ALPHA = _v("GL_ONE_MINUS_SRC_ALPHA")

# Initial texenv state for dicts that omit a pname: the spec's defaults (GL 1.5 §3.8.13,
# ARB_texture_env_combine, NV_texture_env_combine4); the bump matrix is ATI_envmap_bumpmap's
# identity (a glTexBumpParameter value, not a texenv pname).
def _defaults() -> dict:
    d = {sd.name: sd.default for sd in TEXENV_PNAMES.values()}
    d["GL_BUMP_ROT_MATRIX_ATI"] = (1.0, 0.0, 0.0, 1.0)
    return d


_DEFAULTS = _defaults()


def _get(env: dict, name: str):
    v = env.get(name)
    return _DEFAULTS.get(name) if v is None else v


def _enum(env: dict, name: str) -> int:
    return int(_get(env, name))


def _src_name(i: int, group: str) -> str:
    return f"GL_SOURCE{i}_{group}" + ("_NV" if i == 3 else "")


def _opnd_name(i: int, group: str) -> str:
    return f"GL_OPERAND{i}_{group}" + ("_NV" if i == 3 else "")


class _Disabled(Exception):
    """The unit behaves as if texturing were disabled (crossbar to a disabled unit)."""


def _operand(env: dict, i: int, group: str, textures: list, unit: int) -> Operand:
    src = _enum(env, _src_name(i, group))
    opnd = _enum(env, _opnd_name(i, group))
    if GL_TEXTURE0 <= src < GL_TEXTURE0 + 32:
        k = src - GL_TEXTURE0
        if k >= len(textures) or textures[k] is None:
            raise _Disabled()
        source, n = (Source.TEXTURE, None) if k == unit else (Source.TEXTURE_N, k)
    else:
        source, n = _SOURCES.get(src, Source.PREVIOUS), None
    alpha = opnd in (_SRC_ALPHA, _ONE_MINUS_SRC_ALPHA)
    invert = opnd in (_ONE_MINUS_SRC_COLOR, _ONE_MINUS_SRC_ALPHA)
    return Operand(source, alpha=alpha, invert=invert, unit=n)


def _combine_channel(env, group, func, scale, textures, unit, four: bool) -> Channel:
    if four and func in (_ADD, _ADD_SIGNED):
        op = Op.ADD4 if func == _ADD else Op.ADD4_SIGNED
    else:
        op = _FUNCS.get(func, Op.MODULATE)
    args = tuple(_operand(env, i, group, textures, unit) for i in range(OP_ARITY[op]))
    return Channel(op, args, float(scale))


def _legacy(mode: int, fmt: str):
    """(rgb, alpha) Channels of a legacy mode for base format ``fmt`` (GL 1.5 tables
    3.22/3.23, ARB_texture_env_add), or None for DECAL's undefined formats."""
    T = Operand(Source.TEXTURE)
    Ta = Operand(Source.TEXTURE, alpha=True)
    P = Operand(Source.PREVIOUS)
    Pa = Operand(Source.PREVIOUS, alpha=True)
    C = Operand(Source.CONSTANT)
    Ca = Operand(Source.CONSTANT, alpha=True)
    keep_rgb = Channel(Op.REPLACE, (P,))
    keep_a = Channel(Op.REPLACE, (Pa,))
    if fmt in ("dudv", "dudvl"):
        fmt = "rgb"
    has_color = fmt != "alpha"
    has_alpha = fmt in ("alpha", "luminance_alpha", "intensity", "rgba")
    if mode in (_MODE_REPLACE, _MODE_REPLACE_EXT):
        return (Channel(Op.REPLACE, (T,)) if has_color else keep_rgb,
                Channel(Op.REPLACE, (Ta,)) if has_alpha else keep_a)
    if mode == _MODE_MODULATE:
        return (Channel(Op.MODULATE, (P, T)) if has_color else keep_rgb,
                Channel(Op.MODULATE, (Pa, Ta)) if has_alpha else keep_a)
    if mode == _MODE_DECAL:
        if fmt == "rgb":
            return Channel(Op.REPLACE, (T,)), keep_a
        if fmt == "rgba":
            # Cf(1-As) + Cs*As
            return Channel(Op.INTERPOLATE, (T, P, Ta)), keep_a
        return None
    if mode == _MODE_BLEND:
        rgb = Channel(Op.INTERPOLATE, (C, P, T)) if has_color else keep_rgb  # Cf(1-Cs)+Cc*Cs
        if fmt == "intensity":
            a = Channel(Op.INTERPOLATE, (Ca, Pa, Ta))  # Af(1-As)+Ac*As
        else:
            a = Channel(Op.MODULATE, (Pa, Ta)) if has_alpha else keep_a
        return rgb, a
    if mode == _MODE_ADD:
        rgb = Channel(Op.ADD, (P, T)) if has_color else keep_rgb
        if fmt == "intensity":
            a = Channel(Op.ADD, (Pa, Ta))
        else:
            a = Channel(Op.MODULATE, (Pa, Ta)) if has_alpha else keep_a
        return rgb, a
    # Unknown mode values never reach here (GL rejects them); behave as MODULATE.
    return _legacy(_MODE_MODULATE, fmt)


def lower_gl(units: list, textures: list, *, color_sum: bool = False) -> CombinerProgram:
    """Lower the 8 units' texenv state to a :class:`CombinerProgram`.

    units: 8 dicts keyed by canonical pname names ("GL_TEXTURE_ENV_MODE", "GL_COMBINE_RGB",
    "GL_SOURCE0_RGB", ..., "GL_RGB_SCALE", "GL_TEXTURE_ENV_COLOR", "GL_BUMP_TARGET_ATI",
    "GL_BUMP_ROT_MATRIX_ATI"); enum values as ints. textures: 8 entries, the unit's
    Texture or None (disabled or incomplete). color_sum: add the secondary colour at the
    end. See the module docstring for the rules and their sources.
    """
    textures = list(textures) + [None] * (8 - len(textures))
    envs = list(units) + [{}] * (8 - len(units))
    stages = []
    for u in range(8):
        tex = textures[u]
        if tex is None:
            continue  # texturing disabled on this unit: pass-through (GL 1.5 §3.8.15)
        env = envs[u] or {}
        mode = _enum(env, "GL_TEXTURE_ENV_MODE")
        origin = f"GL unit {u} ({_MODE_NAMES.get(mode, hex(mode))})"
        const = tuple(float(c) for c in _get(env, "GL_TEXTURE_ENV_COLOR"))
        if mode not in (_MODE_COMBINE, _MODE_COMBINE4):
            ch = _legacy(mode, tex.base_format)
            if ch is None:
                continue  # DECAL with an undefined format: Mesa passes the colour through
            stages.append(Stage(unit=u, rgb=ch[0], alpha=ch[1], constant=const, origin=origin))
            continue

        four = mode == _MODE_COMBINE4
        crgb = _enum(env, "GL_COMBINE_RGB")
        calpha = _enum(env, "GL_COMBINE_ALPHA")
        rscale = float(_get(env, "GL_RGB_SCALE"))
        ascale = float(_get(env, "GL_ALPHA_SCALE"))
        try:
            if crgb == _BUMP_ENVMAP and not four:
                target = _enum(env, "GL_BUMP_TARGET_ATI") - GL_TEXTURE0
                r = tuple(float(x) for x in _get(env, "GL_BUMP_ROT_MATRIX_ATI"))
                # GL [R00, R01, R10, R11] -> program (m00, m01, m10, m11) = (R00, R10, R01, R11)
                bump = Bump(target_unit=target, matrix=(r[0], r[2], r[1], r[3]))
                stages.append(Stage(unit=u, rgb=passthrough_channel(), alpha=passthrough_alpha(),
                                    constant=const, kind="bump", bump=bump, origin=origin))
                continue
            if crgb in (_DOT3_RGB, _DOT3_RGBA, _DOT3_RGB_EXT, _DOT3_RGBA_EXT):
                args = tuple(_operand(env, i, "RGB", textures, u) for i in range(2))
                ext = crgb in (_DOT3_RGB_EXT, _DOT3_RGBA_EXT)
                rgb = Channel(Op.DOT3, args, 1.0 if ext else rscale)
                if crgb == _DOT3_RGBA:
                    alpha = Channel(Op.DOT3, args, ascale)
                elif crgb == _DOT3_RGBA_EXT:
                    alpha = Channel(Op.DOT3, args, 1.0)
                else:
                    alpha = _combine_channel(env, "ALPHA", calpha, ascale, textures, u, four)
            else:
                rgb = _combine_channel(env, "RGB", crgb, rscale, textures, u, four)
                alpha = _combine_channel(env, "ALPHA", calpha, ascale, textures, u, four)
        except _Disabled:
            continue  # ARB_texture_env_crossbar: referencing a disabled unit disables blending
        stages.append(Stage(unit=u, rgb=rgb, alpha=alpha, constant=const, origin=origin))
    return CombinerProgram(stages=tuple(stages), specular_add=bool(color_sum))
