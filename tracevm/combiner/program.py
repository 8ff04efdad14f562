"""The canonical combiner program: the one interface between the APIs and the pixel pipeline.

Direct3D texture stage states (:mod:`tracevm.combiner.lower_d3d`) and OpenGL texture
environments (:mod:`tracevm.combiner.lower_gl`) both lower to a :class:`CombinerProgram`:
a tuple of :class:`Stage`, evaluated in order. This mirrors Mesa's
``gl_tex_env_combine_state`` (``main/mtypes.h``), into which Mesa lowers the classic GL modes
(``texstate.c: calculate_derived_texenv``), extended with the operations D3D and the
ATI/NV extensions need.

Semantics (what :mod:`tracevm.combiner.evaluate` implements and what the scalar reference
model in ``tests/`` re-implements independently):

* Each stage reads its operands, computes ``f(args)`` per channel group, multiplies by
  ``scale`` and clamps to [0, 1] (GL 1.5 §3.8.13; Wine ``shader_glsl_ffp_fragment_op``).
  The result becomes ``PREVIOUS`` for the next stage. ``PREVIOUS`` on the first stage is
  ``PRIMARY``.
* An :class:`Operand` selects a source, takes its colour (``rgb``) or its alpha replicated
  (``alpha=True``), then optionally complements it (``1 - x``). For the alpha channel group
  the alpha component is used whatever ``alpha`` says.
* ``Op`` functions, with a0..a3 the operands (RGB as 3-vectors, alpha as scalars):

  ====================  ==============================================  ==================
  op                    f                                               origin
  ====================  ==============================================  ==================
  REPLACE               a0                                              GL / D3D SELECTARGn
  MODULATE              a0*a1                                           both
  ADD                   a0+a1                                           both
  ADD_SIGNED            a0+a1-0.5                                       both
  SUBTRACT              a0-a1                                           ARB / D3D
  INTERPOLATE           a0*a2 + a1*(1-a2)                               GL / D3D BLEND*ALPHA
  DOT3                  4*sum((a0c-0.5)*(a1c-0.5)) replicated           ARB/EXT dot3, D3D
  MODULATE_ADD          a0*a2 + a1                                      ATI combine3
  MODULATE_SIGNED_ADD   a0*a2 + a1 - 0.5                                ATI combine3
  MODULATE_SUBTRACT     a0*a2 - a1                                      ATI combine3
  ADD4                  a0*a1 + a2*a3                                   NV combine4 ADD
  ADD4_SIGNED           a0*a1 + a2*a3 - 0.5                             NV combine4
  ====================  ==============================================  ==================

  DOT3 in the alpha group computes the same dot product from the operands' RGB (this is
  how ``DOT3_RGBA`` and D3DTOP_DOTPRODUCT3 write alpha: Wine forces the alpha op to the
  colour op's dot product, ``utils.c``).
* A ``BUMP`` stage (D3DTOP_BUMPENVMAP[LUMINANCE], GL ATI_envmap_bumpmap) samples its unit's
  signed (du, dv[, l]) texture, computes ``du' = m00*du + m10*dv, dv' = m01*du + m11*dv``
  (Wine's GLSL/ARB/ATI orientation, semantics.md §2) and adds (du', dv') to the coordinates
  of ``bump.target_unit`` before that unit is sampled; with ``luminance`` the target's texel
  is multiplied by ``clamp(l*lscale + loffset)``. The bump stage itself passes PREVIOUS
  through unchanged in both channel groups.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from functools import cached_property
from typing import Optional


class Source(str, Enum):
    PRIMARY = "primary"        # iterated diffuse / primary colour (pre-texturing)
    SECONDARY = "secondary"    # iterated specular / secondary colour (D3DTA_SPECULAR)
    PREVIOUS = "previous"      # D3DTA_CURRENT / GL_PREVIOUS
    TEXTURE = "texture"        # this stage's unit (Stage.unit)
    TEXTURE_N = "texture_n"    # crossbar: unit Operand.unit
    CONSTANT = "constant"      # Stage.constant: D3D TEXTUREFACTOR / GL TEXTURE_ENV_COLOR
    ZERO = "zero"              # ATI combine3 / NV combine4
    ONE = "one"                # ATI combine3


class Op(str, Enum):
    REPLACE = "replace"
    MODULATE = "modulate"
    ADD = "add"
    ADD_SIGNED = "add_signed"
    SUBTRACT = "subtract"
    INTERPOLATE = "interpolate"
    DOT3 = "dot3"
    MODULATE_ADD = "modulate_add"
    MODULATE_SIGNED_ADD = "modulate_signed_add"
    MODULATE_SUBTRACT = "modulate_subtract"
    ADD4 = "add4"
    ADD4_SIGNED = "add4_signed"


#: number of operands each op reads
OP_ARITY = {
    Op.REPLACE: 1, Op.MODULATE: 2, Op.ADD: 2, Op.ADD_SIGNED: 2, Op.SUBTRACT: 2,
    Op.INTERPOLATE: 3, Op.DOT3: 2, Op.MODULATE_ADD: 3, Op.MODULATE_SIGNED_ADD: 3,
    Op.MODULATE_SUBTRACT: 3, Op.ADD4: 4, Op.ADD4_SIGNED: 4,
}


@dataclass(frozen=True)
class Operand:
    source: Source
    alpha: bool = False       # take the source's alpha (D3DTA_ALPHAREPLICATE, GL *_ALPHA)
    invert: bool = False      # 1 - x (D3DTA_COMPLEMENT, GL ONE_MINUS_*)
    unit: Optional[int] = None  # for Source.TEXTURE_N


@dataclass(frozen=True)
class Channel:
    """One channel group (RGB or alpha) of a stage: ``clamp(op(args) * scale)``."""

    op: Op
    args: tuple  # of Operand, len == OP_ARITY[op]
    scale: float = 1.0


@dataclass(frozen=True)
class Bump:
    """Bump-environment parameters of a BUMP stage."""

    target_unit: int
    matrix: tuple = (0.0, 0.0, 0.0, 0.0)  # (m00, m01, m10, m11), D3D naming
    luminance: bool = False
    lscale: float = 0.0
    loffset: float = 0.0


@dataclass(frozen=True)
class Stage:
    """One combiner stage. ``unit`` is the texture unit whose texel ``Source.TEXTURE``
    reads (``None`` when the stage has no texture: reading TEXTURE is then a lowering
    error, never reached). ``kind`` is ``"combine"`` or ``"bump"``.
    ``texture_scale_unit``/``premodulate`` are reserved for D3DTOP_PREMODULATE."""

    unit: Optional[int]
    rgb: Channel
    alpha: Channel
    constant: tuple = (0.0, 0.0, 0.0, 0.0)
    kind: str = "combine"
    bump: Optional[Bump] = None
    # Where the stage came from, for explain/dump: e.g. "D3D stage 1" or "GL unit 1 (COMBINE)".
    origin: str = ""
    # D3DTOP_PREMODULATE (see lower_d3d): on the stage *after* a premodulate stage,
    # ``texture_scale_unit`` names the unit whose texel multiplies this stage's TEXTURE texel
    # (all four channels) before any operand reads it. ``premodulate`` marks the
    # premodulate stage itself (informational; its channels already hold SELECTARG1).
    texture_scale_unit: Optional[int] = None
    premodulate: bool = False


@dataclass(frozen=True)
class CombinerProgram:
    """The whole texture-combine program of a draw. ``specular_add``: after the stages, add
    the secondary colour's RGB (D3DRENDERSTATE_SPECULARENABLE, GL separate specular /
    COLOR_SUM). An empty ``stages`` tuple outputs PRIMARY."""

    stages: tuple
    specular_add: bool = False

    def units_used(self) -> set:
        """Texture units any stage samples (TEXTURE, TEXTURE_N or bump)."""
        used = set()
        for st in self.stages:
            if st.kind == "bump" and st.unit is not None:
                used.add(st.unit)
                used.add(st.bump.target_unit)
            for ch in (st.rgb, st.alpha):
                for a in ch.args:
                    if a.source is Source.TEXTURE and st.unit is not None:
                        used.add(st.unit)
                    elif a.source is Source.TEXTURE_N:
                        used.add(a.unit)
            if st.texture_scale_unit is not None:
                used.add(st.texture_scale_unit)
        return used

    @cached_property
    def texel_channels(self) -> dict:
        """unit -> (r, g, b, a) bools: the channels of the unit's filtered texel that some
        operand or bump stage reads (the sampler may skip the others). An RGB-group
        operand reads R, G, B (A with ``alpha``); an alpha-group operand reads A, except
        under DOT3, which takes its operands' RGB (see the module docstring); a bump stage
        reads du, dv (and L with ``luminance``) of its own unit. A D3DTOP_PREMODULATE
        product reads the same channels of both units."""
        need: dict = {}

        def mark(u, chans):
            if u is not None:
                cur = need.setdefault(u, [False] * 4)
                for c in chans:
                    cur[c] = True

        for st in self.stages:
            if st.kind == "bump" and st.bump is not None:
                mark(st.unit, (0, 1, 2) if st.bump.luminance else (0, 1))
            for ch, is_alpha in ((st.rgb, False), (st.alpha, True)):
                for a in ch.args:
                    if a.source is Source.TEXTURE:
                        units = (st.unit, st.texture_scale_unit)
                    elif a.source is Source.TEXTURE_N:
                        units = (a.unit,)
                    else:
                        continue
                    if a.alpha or (is_alpha and ch.op is not Op.DOT3):
                        chans = (3,)
                    else:
                        chans = (0, 1, 2)
                    for u in units:
                        mark(u, chans)
        return {u: tuple(v) for u, v in need.items()}


def passthrough_channel() -> Channel:
    return Channel(Op.REPLACE, (Operand(Source.PREVIOUS),))


def passthrough_alpha() -> Channel:
    return Channel(Op.REPLACE, (Operand(Source.PREVIOUS, alpha=True),))
