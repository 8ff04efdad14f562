"""The static pass: everything that can be known about a trace without running it.

Names are bound (variables, ``#define``s, functions, API constants), calls and methods
resolved against the spec, argument counts checked, and argument *kinds* checked where the
text shows them: a string where a number goes, or a constant of another family
(``D3DTA_DIFFUSE`` where a ``D3DTOP_*`` goes), including the polymorphic value of
``SetTextureStageState``/``SetRenderState``/``glTexEnv`` whose type depends on its state or
pname argument. Mixing Direct3D and OpenGL calls is an error. A trace with any error here
does not start (contract §6).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from .errors import Diagnostic, Span, did_you_mean
from .interp.interpreter import MATH_FUNCTIONS
from .spec import registry
from .spec.types import Enum, Flags, Handle, Polymorphic, Ref, Str
from .syntax import ast


@dataclass(frozen=True)
class Kind:
    """What the text shows about a value: ``"str"``, ``"num"``, ``"const"`` (with its
    family and name) or ``"unknown"`` (a variable)."""

    what: str
    family: Optional[str] = None
    name: Optional[str] = None
    value: Optional[int] = None


UNKNOWN = Kind("unknown")
NUM = Kind("num")
STR = Kind("str")

# The calls whose literal values _literal_values looks at (the others return at once).
_LITERAL_CHECKED = frozenset({
    "SetTextureStageState", "GetTextureStageState", "SetTexture", "GetTexture",
    "SetRenderState", "GetRenderState", "glTexEnvf", "glTexEnvi", "glEnable", "glDisable",
    "glIsEnabled", "glActiveTexture", "glClientActiveTexture", "glBlendFunc"})

# Families that fit any numeric slot.
_NEUTRAL = {"common", "math"}


class Checker:
    def __init__(self, program: ast.Program):
        self.program = program
        self.diags: list[Diagnostic] = []
        self.functions = {it.name: it for it in program.items if isinstance(it, ast.FunctionDef)}
        self.defines: dict[str, Optional[ast.Expr]] = {}
        self._collect_defines(program.items)
        self.global_names: set[str] = set()
        for it in program.items:
            if isinstance(it, ast.Decl):
                for d in it.declarators:
                    self.global_names.add(d.name)
        self.api: Optional[str] = None
        self.api_span: Optional[Span] = None
        self._define_stack: list[str] = []

    def _collect_defines(self, items):
        for it in items:
            if isinstance(it, ast.Define):
                self.defines[it.name] = it.value
            elif isinstance(it, ast.Block):
                self._collect_defines(it.body)
            elif isinstance(it, ast.FunctionDef):
                self._collect_defines(it.body.body)

    def err(self, msg: str, span: Span) -> None:
        self.diags.append(Diagnostic("error", msg, span))

    # ------------------------------------------------------------ walk

    def run(self) -> list[Diagnostic]:
        top: list[set] = [set()]
        for it in self.program.items:
            if isinstance(it, ast.FunctionDef):
                self.function_def(it)
            else:
                self.stmt(it, top)
        return self.diags

    def function_def(self, it: ast.FunctionDef) -> None:
        """A top-level function: its name, its parameters, its body (globals in scope)."""
        if it.name in registry.ALL_CALLABLE:
            self.err(f"'{it.name}' is an API function and cannot be redefined", it.name_span)
        scope = [set(self.global_names), {p.name for p in it.params}]
        seen = set()
        for p in it.params:
            if p.name in seen:
                self.err(f"parameter '{p.name}' appears twice", p.span)
            seen.add(p.name)
        for s in it.body.body:
            self.stmt(s, scope)

    def stmt(self, s, scopes: list) -> None:
        t = type(s)
        if t is ast.ExprStmt:
            self.expr(s.expr, scopes)
        elif t is ast.Decl:
            for d in s.declarators:
                for e in d.dims:
                    if e is not None:
                        self.expr(e, scopes)
                if d.init is not None:
                    self.expr(d.init, scopes)
                scopes[-1].add(d.name)
        elif t is ast.Block:
            inner = scopes + [set()]
            for x in s.body:
                self.stmt(x, inner)
        elif t is ast.If:
            self.expr(s.cond, scopes)
            self.stmt(s.then, scopes + [set()])
            if s.other is not None:
                self.stmt(s.other, scopes + [set()])
        elif t is ast.For:
            inner = scopes + [set()]
            if s.init is not None:
                self.stmt(s.init, inner)
            if s.cond is not None:
                self.expr(s.cond, inner)
            if s.step is not None:
                self.expr(s.step, inner)
            self.stmt(s.body, inner + [set()])
        elif t is ast.While:
            self.expr(s.cond, scopes)
            self.stmt(s.body, scopes + [set()])
        elif t is ast.Return:
            if s.value is not None:
                self.expr(s.value, scopes)
        elif t is ast.Define:
            if s.value is not None:
                self.expr(s.value, scopes)
        elif t is ast.FunctionDef:
            self.err("functions can only be defined at the top level", s.span)

    def _visible(self, scopes) -> set:
        out = set()
        for sc in scopes:
            out |= sc
        return out

    def name_kind(self, name: str, span: Span, scopes) -> Kind:
        for sc in reversed(scopes):
            if name in sc:
                return UNKNOWN
        if name in self.defines:
            e = self.defines[name]
            if e is None or name in self._define_stack:
                return UNKNOWN
            self._define_stack.append(name)
            try:
                return self.expr(e, scopes, report=False)
            finally:
                self._define_stack.pop()
        c = registry.CONSTANTS.get(name)
        if c is not None:
            return Kind("const", c.family, name, c.value) if isinstance(c.value, int) else NUM
        if name in self.functions:
            return UNKNOWN
        candidates = self._visible(scopes) | set(self.defines) | set(registry.CONSTANTS)
        self.err(f"unknown name '{name}'{did_you_mean(name, candidates)}", span)
        return UNKNOWN

    def expr(self, e, scopes, report: bool = True) -> Kind:
        if not report:
            saved = self.diags
            self.diags = []
            try:
                return self.expr(e, scopes)
            finally:
                self.diags = saved
        t = type(e)
        if t is ast.Num:
            return Kind("num", value=e.value)
        if t is ast.Str:
            return STR
        if t is ast.Name:
            return self.name_kind(e.id, e.span, scopes)
        if t is ast.Binary:
            a = self.expr(e.left, scopes)
            b = self.expr(e.right, scopes)
            if e.op in ("|", "+") and a.what == "const" and b.what == "const" and a.family == b.family:
                return Kind("const", a.family, a.name, (a.value | b.value) if e.op == "|" else a.value + b.value)
            if a.what == "str" or b.what == "str":
                self.err(f"operator '{e.op}' needs numbers, not a string", e.span)
            if e.op == "|" and a.what == "const" and b.what in ("num",):
                return Kind("const", a.family, a.name)
            return NUM if a.what != "unknown" and b.what != "unknown" else UNKNOWN
        if t is ast.Unary:
            k = self.expr(e.operand, scopes)
            if k.what == "str":
                self.err(f"operator '{e.op}' needs a number, not a string", e.span)
            return NUM if k.what != "unknown" else UNKNOWN
        if t is ast.Ternary:
            self.expr(e.cond, scopes)
            a = self.expr(e.then, scopes)
            self.expr(e.other, scopes)
            return a
        if t is ast.Assign:
            self._lvalue(e.target, scopes)
            self.expr(e.value, scopes)
            return UNKNOWN
        if t is ast.IncDec:
            self._lvalue(e.target, scopes)
            return UNKNOWN
        if t is ast.Call:
            return self.call(e, scopes)
        if t is ast.MethodCall:
            return self.method(e, scopes)
        if t is ast.Index:
            self.expr(e.base, scopes)
            self.expr(e.index, scopes)
            return UNKNOWN
        if t is ast.Member:
            self.expr(e.base, scopes)
            return UNKNOWN
        if t in (ast.AddrOf, ast.Deref):
            self.expr(e.operand, scopes)
            return UNKNOWN
        if t is ast.Cast:
            k = self.expr(e.operand, scopes)
            return k if not e.type_name.endswith("*") else UNKNOWN
        if t is ast.InitList:
            for x in e.items:
                self.expr(x, scopes)
            return UNKNOWN
        if t is ast.NumberList:      # numbers only: nothing to check
            return UNKNOWN
        return UNKNOWN

    def _lvalue(self, target, scopes) -> None:
        if isinstance(target, ast.Name):
            if target.id in self._visible(scopes):
                return
            if target.id in registry.CONSTANTS or target.id in self.defines:
                self.err(f"cannot assign to the constant '{target.id}'", target.span)
                return
            self.err(f"unknown variable '{target.id}'{did_you_mean(target.id, self._visible(scopes))}"
                     " (declare it first, e.g. 'int " + target.id + " = 0;')", target.span)
            return
        self.expr(target, scopes)

    # ------------------------------------------------------------ calls

    def _note_api(self, api: str, name: str, span: Span) -> None:
        if api not in ("gl", "d3d"):
            return
        if self.api is None:
            self.api, self.api_span = api, span
        elif self.api != api:
            first = "Direct3D" if self.api == "d3d" else "OpenGL"
            this = "Direct3D" if api == "d3d" else "OpenGL"
            self.err(f"{name} is a {this} call, but this trace drives {first} (its first {first} call "
                     f"is at line {self.api_span.line}); a trace drives one API", span)

    def call(self, e: ast.Call, scopes) -> Kind:
        kinds = [self.expr(a, scopes) for a in e.args]
        name = e.name
        if name in self.functions:
            fn = self.functions[name]
            if len(e.args) != len(fn.params):
                self.err(f"{name} takes {len(fn.params)} argument(s), {len(e.args)} given", e.span)
            return UNKNOWN
        if name in MATH_FUNCTIONS:
            n = MATH_FUNCTIONS[name]
            if len(e.args) != n:
                self.err(f"{name} takes {n} argument(s), {len(e.args)} given", e.span)
            for k, a in zip(kinds, e.args):
                if k.what == "str":
                    self.err(f"{name} needs a number, not a string", a.span)
            return NUM
        fn = registry.FUNCTIONS.get(name)
        if fn is None:
            cands = set(self.functions) | set(MATH_FUNCTIONS) | set(registry.FUNCTIONS)
            hint = did_you_mean(name, cands)
            if not hint and name in registry.METHODS:
                hint = f" ({name} is a device method: write 'pd3dDevice->{name}(...)')"
            self.err(f"unknown function '{name}'{hint}", e.name_span)
            return UNKNOWN
        self._note_api(fn.api, name, e.name_span)
        self.args(fn, e.args, kinds, e.span)
        return NUM if fn.ret is not None and not isinstance(fn.ret, Handle) else UNKNOWN

    def method(self, e: ast.MethodCall, scopes) -> Kind:
        kinds = [self.expr(a, scopes) for a in e.args]
        fn = registry.METHODS.get(e.method)
        if fn is None:
            hint = did_you_mean(e.method, registry.METHODS)
            self.err(f"unknown method '{e.method}'{hint}", e.method_span)
            return UNKNOWN
        self._note_api("d3d", f"{e.receiver}->{e.method}", e.method_span)
        if fn.window_system:
            return UNKNOWN  # e.g. Flip(NULL, DDFLIP_WAIT): the arguments are the window system's
        self.args(fn, e.args, kinds, e.span)
        return UNKNOWN

    def args(self, fn, args, kinds, span: Span) -> None:
        n = len(args)
        lo, hi = fn.min_args, fn.max_args
        if n < lo or (hi is not None and n > hi):
            want = f"{lo}" if lo == hi else (f"{lo} to {hi}" if hi is not None else f"at least {lo}")
            params = ", ".join(p.name for p in fn.params)
            self.err(f"{fn.name} takes {want} argument(s) ({params}), {n} given", span)
            return
        by_name = fn.param_index
        for i, (p, a, k) in enumerate(zip(fn.params, args, kinds)):
            t = p.type
            if isinstance(t, Polymorphic):
                ki = by_name.get(t.key)
                if ki is None:
                    continue
                kk = kinds[ki[0]]
                if kk.value is None or kk.what not in ("const", "num"):
                    continue
                case = t.cases.get(kk.value) if isinstance(kk.value, int) else None
                if case is None:
                    continue  # unknown state: the API rejects it at run time (a warning)
                self._kind_fits(fn, p, case, a, k, state=kk.name or str(kk.value))
            else:
                self._kind_fits(fn, p, t, a, k)
        self._literal_values(fn, args, kinds)

    # ------------------------------------------------------------ literal API values

    def warn(self, msg: str, span: Span) -> None:
        self.diags.append(Diagnostic("warning", msg + "; the API will reject the call when it runs", span))

    def _literal_values(self, fn, args, kinds) -> None:
        """Warn about literal values the API will reject at run time (contract §6: stage
        99, an unknown state, an enum GL does not accept for that pname); ``--strict``
        makes them errors."""
        name = fn.canonical
        if name not in _LITERAL_CHECKED:
            return
        from .spec import d3d as d3d_spec, enums, gl as gl_spec
        lit = [k.value if k.what in ("num", "const") and isinstance(k.value, (int, float)) else None
               for k in kinds]
        name = fn.canonical

        def stage_ok(i):
            v = lit[i]
            if isinstance(v, int) and not 0 <= v < d3d_spec.MAX_STAGES:
                self.warn(f"texture stage {v} is out of range (DX6/7 devices have stages "
                          f"0-{d3d_spec.MAX_STAGES - 1})", args[i].span)

        if name in ("SetTextureStageState", "GetTextureStageState"):
            stage_ok(0)
            st = lit[1]
            sd = d3d_spec.TEXTURE_STAGE_STATES.get(st) if isinstance(st, int) else None
            if isinstance(st, int) and sd is None:
                self.warn(f"{st} is not a DX6/7 texture stage state", args[1].span)
            if name == "SetTextureStageState" and sd is not None and isinstance(lit[2], int):
                self._legal(sd, lit[2], args[2].span)
        elif name in ("SetTexture", "GetTexture"):
            stage_ok(0)
        elif name in ("SetRenderState", "GetRenderState"):
            st = lit[0]
            sd = d3d_spec.RENDER_STATES.get(st) if isinstance(st, int) else None
            if isinstance(st, int) and sd is None:
                self.warn(f"{st} is not a DX6/7 render state", args[0].span)
            if name == "SetRenderState" and sd is not None and len(lit) > 1 and isinstance(lit[1], int):
                self._legal(sd, lit[1], args[1].span)
        elif name in ("glTexEnvf", "glTexEnvi") and len(lit) == 3:
            pn = lit[1]
            sd = gl_spec.TEXENV_PNAMES.get(pn) if isinstance(pn, int) else None
            if isinstance(pn, int) and sd is None:
                self.warn(f"{enums.name_of('GLenum', pn) or pn} is not a texture environment parameter",
                          args[1].span)
            if sd is not None and lit[2] is not None and sd.legal is not None:
                v = lit[2]
                if sd.name in ("GL_RGB_SCALE", "GL_ALPHA_SCALE"):
                    if float(v) not in (1.0, 2.0, 4.0):
                        self.warn(f"{sd.name} must be 1.0, 2.0 or 4.0, not {v} (GL_INVALID_VALUE)",
                                  args[2].span)
                elif float(v).is_integer() and int(v) not in sd.legal and not (
                        sd.name == "GL_TEXTURE_ENV_MODE" and enums.name_of("GLenum", int(v)) == "GL_REPLACE_EXT"):
                    shown = enums.name_of("GLenum", int(v)) or v
                    self.warn(f"{shown} is not a valid value for {sd.name} (GL_INVALID_ENUM)", args[2].span)
        elif name in ("glEnable", "glDisable", "glIsEnabled") and isinstance(lit[0], int):
            if lit[0] not in gl_spec.ENABLE_CAPS:
                self.warn(f"{enums.name_of('GLenum', lit[0]) or lit[0]} is not a capability "
                          "glEnable accepts (GL_INVALID_ENUM)", args[0].span)
        elif name in ("glActiveTexture", "glClientActiveTexture") and isinstance(lit[0], int):
            if lit[0] not in gl_spec.TEXTURE_UNITS:
                self.warn(f"{enums.name_of('GLenum', lit[0]) or lit[0]} is not one of the 8 texture "
                          "units (GL_INVALID_ENUM)", args[0].span)
        elif name == "glBlendFunc":
            for i, legal in ((0, gl_spec.BLEND_SRC_FACTORS), (1, gl_spec.BLEND_DST_FACTORS)):
                if isinstance(lit[i], int) and lit[i] not in legal:
                    self.warn(f"{enums.name_of('GLenum', lit[i]) or lit[i]} is not a valid "
                              f"{'source' if i == 0 else 'destination'} blend factor (GL_INVALID_ENUM)",
                              args[i].span)

    def _legal(self, sd, v: int, span: Span) -> None:
        from .spec.types import Enum as EnumT, Flags as FlagsT
        if sd.legal is None or not isinstance(sd.type, (EnumT, FlagsT)):
            return
        if v not in sd.legal:
            self.warn(f"{v} is not a valid value for {sd.name}", span)

    def _kind_fits(self, fn, p, t, a, k: Kind, state: Optional[str] = None) -> None:
        where = f"the value of {state}" if state else f"'{p.name}' of {fn.name}"
        if isinstance(t, Ref):
            t = t.inner
        if isinstance(t, Str):
            if k.what in ("num", "const"):
                self.err(f"{where} must be a string", a.span)
            return
        if k.what == "str":
            if type(t).__name__ == "Any_":
                return
            self.err(f"{where} must be {t.describe()}, not a string", a.span)
            return
        if isinstance(t, (Enum, Flags)) and k.what == "const":
            fam = k.family
            if fam in t.families or fam in _NEUTRAL:
                return
            if "GLenum" in t.families and fam in ("GLboolean", "GLbitfield"):
                return
            want = " or ".join(f"a {f}" for f in t.families)
            self.err(f"'{k.name}' is a {fam} constant; {where} must be {want} value", a.span)


def check_program(program: ast.Program) -> tuple[list[Diagnostic], Optional[str]]:
    """Statically check a program: (diagnostics, the API it drives or None)."""
    import sys
    c = Checker(program)
    # The parser allows expressions about 500 levels deep; walking them takes a few frames
    # per level.
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, 20000))
    try:
        diags = c.run()
    finally:
        sys.setrecursionlimit(old)
    return diags, c.api
