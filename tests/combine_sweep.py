"""Generator of a glean-style texture-combine sweep (in the spirit of glean's ``texcombine``
test): every COMBINE / COMBINE4_NV function, every source, operand and scale, the legacy
modes on every base format, and random multi-unit chains (crossbar included), each on
solid-colour textures with distinct colours.

A setup renders as a small axis-aligned quad of constant colour, so rasterization plays no
part: the value of every pixel of a cell is the texture environment's result. The same
setups come out as

* trace text (:func:`trace_text`): GL calls in the trace language, one cell per setup, for
  ``tracevm.api.run`` on any backend;
* DrawCalls (:func:`drawcalls`) plus the canonical program the reference evaluates
  (``tracevm.combiner.lower_gl``), for running before/without the interpreter.

Values are bytes (k/255) throughout, so both sides start from identical inputs.
"""
from __future__ import annotations

import random
from dataclasses import dataclass, field

from tracevm.backends.gl_lower import GL as E

CELL = 4          # cell size in pixels
COLS = 32         # cells per row

BASES = ("alpha", "luminance", "luminance_alpha", "intensity", "rgb", "rgba")
INTERNAL = {"alpha": "GL_ALPHA8", "luminance": "GL_LUMINANCE8",
            "luminance_alpha": "GL_LUMINANCE8_ALPHA8", "intensity": "GL_INTENSITY8",
            "rgb": "GL_RGB8", "rgba": "GL_RGBA8"}

RGB_FUNCS = ("GL_REPLACE", "GL_MODULATE", "GL_ADD", "GL_ADD_SIGNED", "GL_INTERPOLATE",
             "GL_SUBTRACT", "GL_DOT3_RGB", "GL_DOT3_RGBA", "GL_DOT3_RGB_EXT", "GL_DOT3_RGBA_EXT",
             "GL_MODULATE_ADD_ATI", "GL_MODULATE_SIGNED_ADD_ATI", "GL_MODULATE_SUBTRACT_ATI")
ALPHA_FUNCS = ("GL_REPLACE", "GL_MODULATE", "GL_ADD", "GL_ADD_SIGNED", "GL_INTERPOLATE",
               "GL_SUBTRACT", "GL_MODULATE_ADD_ATI", "GL_MODULATE_SIGNED_ADD_ATI",
               "GL_MODULATE_SUBTRACT_ATI")
LEGACY = ("GL_REPLACE", "GL_MODULATE", "GL_DECAL", "GL_BLEND", "GL_ADD")
SOURCES = ("GL_TEXTURE", "GL_CONSTANT", "GL_PRIMARY_COLOR", "GL_PREVIOUS", "GL_ZERO", "GL_ONE")
SOURCES4 = ("GL_TEXTURE", "GL_CONSTANT", "GL_PRIMARY_COLOR", "GL_PREVIOUS", "GL_ZERO")
RGB_OPERANDS = ("GL_SRC_COLOR", "GL_ONE_MINUS_SRC_COLOR", "GL_SRC_ALPHA", "GL_ONE_MINUS_SRC_ALPHA")
ALPHA_OPERANDS = ("GL_SRC_ALPHA", "GL_ONE_MINUS_SRC_ALPHA")
SCALES = (1.0, 2.0, 4.0)
# byte values with the edges and the 0.5 bias neighbourhood well represented
_BYTES = (0, 255, 128, 127, 64, 192, 1, 254) + tuple(range(3, 253, 7))


@dataclass
class UnitSetup:
    base: str
    texel: tuple            # (r, g, b, a) bytes uploaded as GL_RGBA / GL_UNSIGNED_BYTE
    env: dict               # canonical pname name -> enum int | float scale | colour bytes
    const: tuple = (0, 0, 0, 0)


@dataclass
class Setup:
    label: str
    primary: tuple
    units: list = field(default_factory=list)   # index = GL unit; None = disabled


def _color(rng) -> tuple:
    return tuple(rng.choice(_BYTES) for _ in range(4))


def _full_env(mode: str) -> dict:
    """Every combine pname at its GL 1.5 / ARB_texture_env_combine / NV_combine4 initial
    value, so a setup's state never leaks from the one before."""
    env = {"GL_TEXTURE_ENV_MODE": E[mode],
           "GL_COMBINE_RGB": E["GL_MODULATE"], "GL_COMBINE_ALPHA": E["GL_MODULATE"],
           "GL_SOURCE0_RGB": E["GL_TEXTURE"], "GL_SOURCE1_RGB": E["GL_PREVIOUS"],
           "GL_SOURCE2_RGB": E["GL_CONSTANT"],
           "GL_SOURCE0_ALPHA": E["GL_TEXTURE"], "GL_SOURCE1_ALPHA": E["GL_PREVIOUS"],
           "GL_SOURCE2_ALPHA": E["GL_CONSTANT"],
           "GL_OPERAND0_RGB": E["GL_SRC_COLOR"], "GL_OPERAND1_RGB": E["GL_SRC_COLOR"],
           "GL_OPERAND2_RGB": E["GL_SRC_ALPHA"],
           "GL_OPERAND0_ALPHA": E["GL_SRC_ALPHA"], "GL_OPERAND1_ALPHA": E["GL_SRC_ALPHA"],
           "GL_OPERAND2_ALPHA": E["GL_SRC_ALPHA"],
           "GL_RGB_SCALE": 1.0, "GL_ALPHA_SCALE": 1.0}
    if mode == "GL_COMBINE4_NV":
        env.update({"GL_SOURCE3_RGB_NV": E["GL_ZERO"], "GL_SOURCE3_ALPHA_NV": E["GL_ZERO"],
                    "GL_OPERAND3_RGB_NV": E["GL_ONE_MINUS_SRC_COLOR"],
                    "GL_OPERAND3_ALPHA_NV": E["GL_ONE_MINUS_SRC_ALPHA"]})
    return env


def _combine_unit(rng, nunits, rgb_func=None, alpha_func=None, rscale=None, ascale=None,
                  fixed=None, crossbar=True, base=None) -> UnitSetup:
    env = _full_env("GL_COMBINE")
    env["GL_COMBINE_RGB"] = E[rgb_func or rng.choice(RGB_FUNCS)]
    env["GL_COMBINE_ALPHA"] = E[alpha_func or rng.choice(ALPHA_FUNCS)]
    srcs = list(SOURCES) + ([f"GL_TEXTURE{k}" for k in range(nunits)] if crossbar else [])
    for i in range(3):
        env[f"GL_SOURCE{i}_RGB"] = E[rng.choice(srcs)]
        env[f"GL_OPERAND{i}_RGB"] = E[rng.choice(RGB_OPERANDS)]
        env[f"GL_SOURCE{i}_ALPHA"] = E[rng.choice(srcs)]
        env[f"GL_OPERAND{i}_ALPHA"] = E[rng.choice(ALPHA_OPERANDS)]
    env["GL_RGB_SCALE"] = rscale or rng.choice(SCALES)
    env["GL_ALPHA_SCALE"] = ascale or rng.choice(SCALES)
    env.update(fixed or {})
    return UnitSetup(base or rng.choice(("rgba", "rgba", "rgb") + BASES), _color(rng), env, _color(rng))


def _combine4_unit(rng, nunits, signed_rgb, signed_alpha) -> UnitSetup:
    env = _full_env("GL_COMBINE4_NV")
    env["GL_COMBINE_RGB"] = E["GL_ADD_SIGNED" if signed_rgb else "GL_ADD"]
    env["GL_COMBINE_ALPHA"] = E["GL_ADD_SIGNED" if signed_alpha else "GL_ADD"]
    srcs = list(SOURCES4) + [f"GL_TEXTURE{k}" for k in range(nunits)]
    for i in range(4):
        nv = "_NV" if i == 3 else ""
        env[f"GL_SOURCE{i}_RGB{nv}"] = E[rng.choice(srcs)]
        env[f"GL_OPERAND{i}_RGB{nv}"] = E[rng.choice(RGB_OPERANDS)]
        env[f"GL_SOURCE{i}_ALPHA{nv}"] = E[rng.choice(srcs)]
        env[f"GL_OPERAND{i}_ALPHA{nv}"] = E[rng.choice(ALPHA_OPERANDS)]
    env["GL_RGB_SCALE"] = rng.choice(SCALES)
    env["GL_ALPHA_SCALE"] = rng.choice(SCALES)
    return UnitSetup(rng.choice(("rgba", "rgb", "intensity")), _color(rng), env, _color(rng))


def _legacy_unit(rng, mode, base) -> UnitSetup:
    env = _full_env("GL_COMBINE")
    env["GL_TEXTURE_ENV_MODE"] = E[mode]
    return UnitSetup(base, _color(rng), env, _color(rng))


def setups(seed: int = 1998, n_random: int = 160) -> list:
    """The sweep: a list of :class:`Setup` (deterministic for a seed)."""
    rng = random.Random(seed)
    out = []
    # 1. every RGB function x every scale (single unit; the other unit sometimes present as
    #    crossbar source), 3 random source/operand draws each
    for f in RGB_FUNCS:
        for s in SCALES:
            for rep in range(3):
                nunits = 1 + (rep == 2)
                u0 = _combine_unit(rng, nunits, rgb_func=f, rscale=s)
                units = [u0] + ([_combine_unit(rng, 2)] if nunits == 2 else [])
                out.append(Setup(f"rgb {f} x{s:g} #{rep}", _color(rng), units))
    # 2. every alpha function x every scale
    for f in ALPHA_FUNCS:
        for s in SCALES:
            for rep in range(2):
                u0 = _combine_unit(rng, 1, alpha_func=f, ascale=s, crossbar=False)
                out.append(Setup(f"alpha {f} x{s:g} #{rep}", _color(rng), [u0]))
    # 3. every source x operand in every argument slot, RGB and alpha, under 3-argument
    #    functions so every slot is read
    three = ("GL_INTERPOLATE", "GL_MODULATE_ADD_ATI", "GL_MODULATE_SIGNED_ADD_ATI",
             "GL_MODULATE_SUBTRACT_ATI")
    for slot in range(3):
        for src in SOURCES + ("GL_TEXTURE1",):
            for opnd in RGB_OPERANDS:
                fixed = {f"GL_SOURCE{slot}_RGB": E[src], f"GL_OPERAND{slot}_RGB": E[opnd]}
                u0 = _combine_unit(rng, 2, rgb_func=rng.choice(three), fixed=fixed)
                out.append(Setup(f"rgb arg{slot} {src} {opnd}", _color(rng), [u0, _combine_unit(rng, 2)]))
            for opnd in ALPHA_OPERANDS:
                fixed = {f"GL_SOURCE{slot}_ALPHA": E[src], f"GL_OPERAND{slot}_ALPHA": E[opnd]}
                u0 = _combine_unit(rng, 2, alpha_func=rng.choice(three), fixed=fixed)
                out.append(Setup(f"alpha arg{slot} {src} {opnd}", _color(rng), [u0, _combine_unit(rng, 2)]))
    # 4. the legacy modes on every base format, on unit 0 and after a combine unit
    for mode in LEGACY:
        for base in BASES:
            out.append(Setup(f"legacy {mode} {base}", _color(rng), [_legacy_unit(rng, mode, base)]))
            out.append(Setup(f"legacy {mode} {base} on unit 1", _color(rng),
                             [_combine_unit(rng, 1, crossbar=False), _legacy_unit(rng, mode, base)]))
    # 5. COMBINE4_NV: ADD and ADD_SIGNED in both groups
    for sr in (False, True):
        for sa in (False, True):
            for rep in range(4):
                nunits = 1 + rep % 2
                units = [_combine4_unit(rng, nunits, sr, sa)]
                if nunits == 2:
                    units.append(_combine_unit(rng, 2))
                out.append(Setup(f"combine4 {'signed' if sr else 'add'}/{'signed' if sa else 'add'} #{rep}",
                                 _color(rng), units))
    # 6. random chains of 2-4 units, any mode, crossbar anywhere, a disabled unit sometimes
    for rep in range(n_random):
        nunits = rng.choice((2, 3, 4))
        units = []
        for k in range(nunits):
            r = rng.random()
            if r < 0.15:
                units.append(_legacy_unit(rng, rng.choice(LEGACY), rng.choice(BASES)))
            elif r < 0.25:
                units.append(_combine4_unit(rng, nunits, rng.random() < 0.5, rng.random() < 0.5))
            elif r < 0.30 and k > 0:
                units.append(None)   # disabled: passes its input on (GL 1.5 §3.8.15)
            else:
                units.append(_combine_unit(rng, nunits))
        out.append(Setup(f"chain{nunits} #{rep}", _color(rng), units))
    for st in out:
        _only_enabled_crossbar(st)
    return out


def _only_enabled_crossbar(st: Setup) -> None:
    """Point crossbar sources at enabled units only. Reading a disabled unit is undefined
    in GL 1.4+ core and pass-through in ARB_texture_env_crossbar; Mesa 22 reads (0,0,0,0)
    instead (see test_gl_crosscheck.test_crossbar_disabled_unit_disagreement), so the
    agreement sweep stays inside the defined behaviour."""
    for u in st.units:
        if u is None:
            continue
        for key, value in list(u.env.items()):
            if "SOURCE" in key and E["GL_TEXTURE0"] <= value < E["GL_TEXTURE0"] + 32:
                k = value - E["GL_TEXTURE0"]
                if k >= len(st.units) or st.units[k] is None:
                    u.env[key] = E["GL_TEXTURE"]


def grid_size(n: int) -> tuple:
    rows = (n + COLS - 1) // COLS
    return COLS * CELL, rows * CELL


def cell_origin(i: int, height: int) -> tuple:
    """Top-left pixel (x, y from the top) of setup i's cell."""
    return (i % COLS) * CELL, (i // COLS) * CELL


_INV = {v: k for k, v in E.items()}


def _name_of(value: int, prefer=()) -> str:
    for p in prefer:
        if E.get(p) == value:
            return p
    return _INV.get(value, str(value))


_COMBINE_PNAMES = ("GL_COMBINE_RGB", "GL_COMBINE_ALPHA",
                   "GL_SOURCE0_RGB", "GL_SOURCE1_RGB", "GL_SOURCE2_RGB", "GL_SOURCE3_RGB_NV",
                   "GL_OPERAND0_RGB", "GL_OPERAND1_RGB", "GL_OPERAND2_RGB", "GL_OPERAND3_RGB_NV",
                   "GL_SOURCE0_ALPHA", "GL_SOURCE1_ALPHA", "GL_SOURCE2_ALPHA", "GL_SOURCE3_ALPHA_NV",
                   "GL_OPERAND0_ALPHA", "GL_OPERAND1_ALPHA", "GL_OPERAND2_ALPHA", "GL_OPERAND3_ALPHA_NV")

# Trace prologue: one function sets a whole unit (texture + every texenv pname), so a setup
# is a few lines of trace and parsing stays fast.
_PROLOGUE = """\
void Unit(int unit, GLuint tex, GLenum ifmt, int r, int g, int b, int a, GLenum mode,
          GLenum crgb, GLenum calpha,
          GLenum s0, GLenum s1, GLenum s2, GLenum s3, GLenum o0, GLenum o1, GLenum o2, GLenum o3,
          GLenum sa0, GLenum sa1, GLenum sa2, GLenum sa3, GLenum oa0, GLenum oa1, GLenum oa2, GLenum oa3,
          float rscale, float ascale, int cr, int cg, int cb, int ca)
{
    glActiveTexture(GL_TEXTURE0 + unit);
    glBindTexture(GL_TEXTURE_2D, tex);
    glTexImage2D(GL_TEXTURE_2D, 0, ifmt, 1, 1, 0, GL_RGBA, GL_UNSIGNED_BYTE, {r, g, b, a});
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glEnable(GL_TEXTURE_2D);
    glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, mode);
    glTexEnvi(GL_TEXTURE_ENV, GL_COMBINE_RGB, crgb);
    glTexEnvi(GL_TEXTURE_ENV, GL_COMBINE_ALPHA, calpha);
    glTexEnvi(GL_TEXTURE_ENV, GL_SOURCE0_RGB, s0);
    glTexEnvi(GL_TEXTURE_ENV, GL_SOURCE1_RGB, s1);
    glTexEnvi(GL_TEXTURE_ENV, GL_SOURCE2_RGB, s2);
    glTexEnvi(GL_TEXTURE_ENV, GL_SOURCE3_RGB_NV, s3);
    glTexEnvi(GL_TEXTURE_ENV, GL_OPERAND0_RGB, o0);
    glTexEnvi(GL_TEXTURE_ENV, GL_OPERAND1_RGB, o1);
    glTexEnvi(GL_TEXTURE_ENV, GL_OPERAND2_RGB, o2);
    glTexEnvi(GL_TEXTURE_ENV, GL_OPERAND3_RGB_NV, o3);
    glTexEnvi(GL_TEXTURE_ENV, GL_SOURCE0_ALPHA, sa0);
    glTexEnvi(GL_TEXTURE_ENV, GL_SOURCE1_ALPHA, sa1);
    glTexEnvi(GL_TEXTURE_ENV, GL_SOURCE2_ALPHA, sa2);
    glTexEnvi(GL_TEXTURE_ENV, GL_SOURCE3_ALPHA_NV, sa3);
    glTexEnvi(GL_TEXTURE_ENV, GL_OPERAND0_ALPHA, oa0);
    glTexEnvi(GL_TEXTURE_ENV, GL_OPERAND1_ALPHA, oa1);
    glTexEnvi(GL_TEXTURE_ENV, GL_OPERAND2_ALPHA, oa2);
    glTexEnvi(GL_TEXTURE_ENV, GL_OPERAND3_ALPHA_NV, oa3);
    glTexEnvf(GL_TEXTURE_ENV, GL_RGB_SCALE, rscale);
    glTexEnvf(GL_TEXTURE_ENV, GL_ALPHA_SCALE, ascale);
    glTexEnvfv(GL_TEXTURE_ENV, GL_TEXTURE_ENV_COLOR, {cr / 255.0, cg / 255.0, cb / 255.0, ca / 255.0});
}

void Off(int unit)
{
    glActiveTexture(GL_TEXTURE0 + unit);
    glDisable(GL_TEXTURE_2D);
}

void Cell(int x, int y, int n, int r, int g, int b, int a)
{
    glBegin(GL_QUADS);
    glColor4ub(r, g, b, a);
    glVertex2f(x, y);
    glVertex2f(x + %(cell)d, y);
    glVertex2f(x + %(cell)d, y + %(cell)d);
    glVertex2f(x, y + %(cell)d);
    glEnd();
}
"""

_DEFAULT_ENV = _full_env("GL_COMBINE4_NV")


def trace_text(sweep: list) -> str:
    """The sweep as a GL trace: one CELL x CELL quad per setup, in a COLS-wide grid (setup
    0 at the top-left). Texture names are unique per (setup, unit). Every unit is given its
    complete texenv state (the NV pnames included) so nothing leaks between setups; the
    texture coordinates are the initial (0, 0, 0, 1), inside the 1x1 solid textures."""
    w, h = grid_size(len(sweep))
    out = [f"// texture-combine sweep: {len(sweep)} setups, {CELL}x{CELL} cells",
           _PROLOGUE % {"cell": CELL},
           f"tvRenderTarget({w}, {h});",
           f"glViewport(0, 0, {w}, {h});",
           "glMatrixMode(GL_PROJECTION);", "glLoadIdentity();",
           # y down, so cell rows run from the top like the screen
           f"glOrtho(0, {w}, {h}, 0, -1, 1);",
           "glMatrixMode(GL_MODELVIEW);", "glLoadIdentity();",
           "glClearColor(0, 0, 0, 0);", "glClear(GL_COLOR_BUFFER_BIT);"]
    name = 1
    prev_units = 0

    def nm(v):
        return _name_of(int(v), ("GL_TEXTURE", "GL_ZERO", "GL_ONE", "GL_ADD", "GL_REPLACE",
                                 "GL_MODULATE"))
    for i, st in enumerate(sweep):
        out.append(f"// {i}: {st.label}")
        for k in range(max(len(st.units), prev_units)):
            u = st.units[k] if k < len(st.units) else None
            if u is None:
                out.append(f"Off({k});")
                continue
            env = dict(_DEFAULT_ENV)
            env.update(u.env)
            args = [str(k), str(name), INTERNAL[u.base], *map(str, u.texel), nm(env["GL_TEXTURE_ENV_MODE"])]
            args += [nm(env[p]) for p in _COMBINE_PNAMES]
            args += [f"{float(env['GL_RGB_SCALE']):.1f}", f"{float(env['GL_ALPHA_SCALE']):.1f}"]
            args += [str(c) for c in u.const]
            out.append(f"Unit({', '.join(args)});")
            name += 1
        prev_units = len(st.units)
        x, y = cell_origin(i, h)
        out.append(f"Cell({x}, {y}, {len(st.units)}, {', '.join(map(str, st.primary))});")
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------ DrawCall level
def unit_texture(u: UnitSetup):
    """The Texture the GL device would build from the 1x1 GL_RGBA upload."""
    import numpy as np
    from tracevm.texture.texture import Texture, expand_gl
    rgba = (np.asarray(u.texel, np.float32) / np.float32(255.0)).reshape(4, 1, 1, 1)
    return Texture(levels=[expand_gl(u.base, rgba)], base_format=u.base, format=INTERNAL[u.base])


def unit_env(u: UnitSetup) -> dict:
    env = dict(u.env)
    env["GL_TEXTURE_ENV_COLOR"] = tuple(float(c) / 255.0 for c in u.const)
    return env


def drawcalls(sweep: list):
    """``(width, height, calls)``: the sweep as GL DrawCalls (pixel-space ortho projection,
    y down, as :func:`trace_text`) whose ``program`` is the reference lowering
    (``tracevm.combiner.lower_gl``) of the same texenv state."""
    import numpy as np
    from tracevm.combiner.lower_gl import lower_gl
    from tracevm.pipeline.drawcall import DrawCall, RasterState, TextureUnit, Vertices, VertexState

    w, h = grid_size(len(sweep))
    proj = np.array([[2.0 / w, 0, 0, -1], [0, -2.0 / h, 0, 1], [0, 0, -1, 0], [0, 0, 0, 1]])
    calls = []
    for i, st in enumerate(sweep):
        x, y = cell_origin(i, h)
        pos = np.array([(x, y, 0, 1), (x + CELL, y, 0, 1), (x + CELL, y + CELL, 0, 1), (x, y + CELL, 0, 1)], float)
        col = np.tile(np.asarray(st.primary, np.float32) / np.float32(255.0), (4, 1))
        tcs = [np.tile(np.float32([0.5, 0.5, 0, 1]), (4, 1)) for _ in range(8)]
        v = Vertices(position=pos, color=col, specular=np.zeros((4, 4), np.float32), texcoords=tcs)
        textures = [unit_texture(u) if u is not None else None for u in st.units] + [None] * (8 - len(st.units))
        envs = [unit_env(u) if u is not None else {} for u in st.units] + [{}] * (8 - len(st.units))
        units = [TextureUnit(texture=t, coord_set=k) for k, t in enumerate(textures)]
        raw = {"units": [{"target": "2d" if t is not None else None, "texture": t, "texenv": e}
                         for t, e in zip(textures, envs)], "color_sum": False}
        vs = VertexState(np.eye(4), proj, (0, 0, w, h, 0.0, 1.0), "gl", texture_projected=[True] * 8)
        prog = lower_gl(envs, textures)
        calls.append(DrawCall("quads", v, None, vs, RasterState(flat_vertex="last"), units, prog, "gl",
                              raw_state=raw, call_no=i))
    return w, h, calls
