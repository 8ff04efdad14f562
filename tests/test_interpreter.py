"""Contract §2 semantics in the interpreter: C arithmetic and precedence, assignments,
references, arrays, float bits, casts, #define, functions, control flow, texture handles,
math, CRLF files and #include paths.

Pure-language behaviour runs the :class:`Interpreter` on its own (API calls recorded, not
executed) so the final variables can be read; anything that needs a device (``&tex`` out
parameters, texture handles) runs through :func:`tracevm.api.run` with an observer."""
from __future__ import annotations

import math
import struct

import numpy as np
import pytest

import tracevm.api as tv
from tracevm.check import check_program
from tracevm.device import d3dx
from tracevm.errors import TraceError
from tracevm.interp.interpreter import Interpreter, Limits
from tracevm.interp.values import ArrayValue, deref, flatten
from tracevm.spec import d3d as d3d_spec
from tracevm.spec import registry
from tracevm.spec.host import HOST_FUNCTIONS


def execute(src: str, base_dir=None, **limits):
    """Run ``src`` on a bare interpreter: (globals, recorded API calls)."""
    trace = tv.loads(src, "t.trace", base_dir=base_dir)
    errs = [d for d in tv.check(trace) if d.severity == "error"]
    assert not errs, [d.format() for d in errs]
    calls = []

    def api_call(name, args, node):
        if name in d3d_spec.D3DX_FUNCTIONS:
            return d3dx.call(name, args, node)
        calls.append((name, [deref(a) for a in args]))
        return 0

    it = Interpreter(trace.program, constants={k: c.value for k, c in registry.CONSTANTS.items()},
                     api_functions=set(registry.FUNCTIONS) - set(HOST_FUNCTIONS), api_call=api_call,
                     host_functions=set(), host_call=None, methods=set(registry.METHODS),
                     limits=Limits(**limits))
    it.run()
    return it.globals.vars, calls


def var(src: str, name: str = "r", **kw):
    g, _ = execute(src, **kw)
    v = g[name]
    return [deref(x) for x in flatten(v)] if isinstance(v, ArrayValue) else v


class Calls:
    """Observer recording every executed API call's evaluated arguments."""

    def __init__(self):
        self.calls = []

    def on_call(self, call_no, name, args, span, device):
        self.calls.append((name, [deref(a) for a in args]))

    def named(self, name):
        return [a for n, a in self.calls if n == name]


def run_calls(src: str, **kw) -> Calls:
    obs = Calls()
    tv.run(tv.loads(src, "t.trace"), size=(8, 8), observer=obs, **kw)
    return obs


# ---------------------------------------------------------------- arithmetic

@pytest.mark.parametrize("expr,want", [
    ("7 / 2", 3), ("-7 / 2", -3), ("7 / -2", -3), ("-7 / -2", 3),      # C truncates toward zero
    ("7 % 3", 1), ("-7 % 3", -1), ("7 % -3", 1), ("-7 % -3", -1),      # sign of the dividend
    ("7.0 / 2", 3.5), ("7 / 2.0", 3.5), ("1 / 4 * 4", 0),
])
def test_c_integer_division_and_modulo(expr, want):
    # the division happens in the operands' types; the float declaration converts after
    r = var(f"int dummy = 0; float r = {expr};")
    assert r == want and type(r) is float


def test_declared_numeric_types_convert_like_c():
    # `float x = 1;` holds 1.0, so x / 2 is 0.5, as period code expects; int truncates
    assert var("float x = 1; float r = x / 2;") == 0.5
    assert var("int i = 7.9; int r = i;") == 7
    assert var("float Half(float v) { return v / 2; } float r = Half(1);") == 0.5
    assert var("float a[2]; a[0] = 3; float r = a[0] / 2;") == 1.5
    assert var("float x = 0; x = 3; float r = x / 2;") == 1.5
    assert var("DWORD d = -1; DWORD r = d;") == 0xFFFFFFFF
    assert var("BYTE b = 300; int r = b;") == 300 & 0xFF
    # unknown and record types: the value decides
    assert var("D3DVALUE_LIKE x = 1; int r = x / 2;") == 0


@pytest.mark.parametrize("expr,want", [
    ("1 + 2 * 3", 7), ("(1 + 2) * 3", 9), ("10 - 4 - 3", 3), ("2 * 3 % 4", 2),
    ("1 << 2 + 1", 8),                 # + binds tighter than <<
    ("6 & 3 == 3", 0),                 # == binds tighter than &  (6 & 1)
    ("1 | 2 ^ 3 & 5", 1 | (2 ^ (3 & 5))),
    ("1 || 0 && 0", 1),                # && before ||
    ("1 < 2 == 1", 1), ("3 > 2 > 1", 0),
    ("-2 * -3", 6), ("!0 + 1", 2), ("~0 & 0xFF", 0xFF), ("- - 4", 4),
    ("0 ? 1 : 2 ? 3 : 4", 3),          # ?: is right-associative
    ("1 ? 5 : 1 / 0", 5),              # the untaken branch is not evaluated
    ("0 && 1 / 0", 0), ("1 || 1 / 0", 1),   # short circuit
])
def test_precedence(expr, want):
    assert var(f"int r = {expr};") == want


def test_shifts_and_bit_operations_on_dwords():
    g, _ = execute("DWORD a = 0xFF000000; DWORD b = a >> 24; DWORD c = 1 << 31; DWORD d = a | 0x00FF00FF;")
    assert (g["b"], g["c"], g["d"]) == (0xFF, 0x80000000, 0xFFFF00FF)


def test_compound_assignment():
    src = """int a = 10; a += 5; int b = 10; b -= 3; int c = 6; c *= 7; int d = 17; d /= 5;
             int e = 17; e %= 5; int f = 1; f <<= 4; int g = 256; g >>= 2; int h = 0xF0; h &= 0x3C;
             int i = 0xF0; i |= 0x0F; int j = 0xFF; j ^= 0x0F; float k = 1.0; k /= 4;"""
    g, _ = execute(src)
    assert [g[n] for n in "abcdefghijk"] == [15, 7, 42, 3, 2, 16, 64, 0x30, 0xFF, 0xF0, 0.25]


def test_increment_and_decrement():
    g, _ = execute("int i = 5; int a = i++; int b = i; int c = ++i; int d = i--; int e = --i;")
    assert (g["a"], g["b"], g["c"], g["d"], g["e"], g["i"]) == (5, 6, 7, 7, 5, 5)
    g, _ = execute("int v[3] = {1, 2, 3}; v[1]++; ++v[2]; int x = v[0]--;")
    assert [deref(x) for x in flatten(g["v"])] == [0, 3, 4] and g["x"] == 1


# ---------------------------------------------------------------- references and arrays

def test_address_of_name_is_an_out_parameter():
    obs = run_calls("GLuint tex = 0; glGenTextures(1, &tex); glBindTexture(GL_TEXTURE_2D, tex);")
    (bind,) = obs.named("glBindTexture")
    assert bind[1] != 0                # glGenTextures wrote into tex
    (gen,) = obs.named("glGenTextures")


def test_address_of_array_element():
    obs = run_calls("GLuint names[3] = {0, 0, 0}; glGenTextures(1, &names[1]); glGenTextures(1, &names[2]);"
                    "glBindTexture(GL_TEXTURE_2D, names[0]); glBindTexture(GL_TEXTURE_2D, names[1]);"
                    "glBindTexture(GL_TEXTURE_2D, names[2]);")
    binds = [b[1] for b in obs.named("glBindTexture")]
    assert binds[0] == 0 and binds[1] != 0 and binds[2] != 0 and binds[1] != binds[2]


def test_whole_array_out_parameter():
    obs = run_calls("GLuint names[2]; glGenTextures(2, names); glBindTexture(GL_TEXTURE_2D, names[1]);")
    assert obs.named("glBindTexture")[0][1] != 0


def test_reference_through_a_user_function():
    g, _ = execute("void Bump(int *p) { *p = *p + 1; } int n = 1; Bump(&n); Bump(&n);")
    assert g["n"] == 3


def test_arrays_filled_in_loops():
    src = """float ramp[8]; int i;
             for (i = 0; i < 8; i++) { ramp[i] = i * 0.5; }
             int grid[2][3]; int x; int y;
             for (y = 0; y < 2; y++) for (x = 0; x < 3; x++) grid[y][x] = y * 10 + x;"""
    g, _ = execute(src)
    assert [deref(v) for v in flatten(g["ramp"])] == [i * 0.5 for i in range(8)]
    assert [deref(v) for v in flatten(g["grid"])] == [0, 1, 2, 10, 11, 12]


def test_arrays_are_passed_by_reference():
    g, _ = execute("void Fill(float a[], int n, float v) { int i; for (i = 0; i < n; i++) a[i] = v; }"
                   "float buf[4]; Fill(buf, 4, 2.5);")
    assert [deref(v) for v in flatten(g["buf"])] == [2.5] * 4


def test_nested_brace_initializers_with_trailing_comma():
    g, _ = execute("float m[][2] = { {1, 2}, {3, 4}, }; float a = m[1][0];")
    assert g["a"] == 3 and len(g["m"]) == 2


def test_index_out_of_range_is_an_error_at_the_index():
    with pytest.raises(TraceError) as ei:
        execute("int a[2] = {1, 2};\nint b = a[2];")
    d = ei.value.diagnostics[0]
    assert d.span.line == 2 and "out of range" in d.message


# ---------------------------------------------------------------- float bits and casts

@pytest.mark.parametrize("f", [1.0, -1.0, 0.5, 0.25, -0.125, 0.0, 3.0e-3])
def test_float_bits(f):
    want = struct.unpack("<I", struct.pack("<f", f))[0]
    g, _ = execute(f"float f = {f!r}; DWORD a = *(DWORD*)&f; DWORD b = F2DW(f); DWORD c = F2DW({f!r}f);")
    assert g["a"] == want and g["b"] == want and g["c"] == want
    back = var(f"DWORD d = {want}; float r = *(float*)&d;")
    assert back == pytest.approx(struct.unpack("<f", struct.pack("<I", want))[0])


def test_float_bits_reach_the_device_as_the_float():
    obs = run_calls("float s = 0.5f;\n"
                    "pd3dDevice->SetTextureStageState(0, D3DTSS_BUMPENVLSCALE, *(DWORD*)&s);\n"
                    "pd3dDevice->SetTextureStageState(0, D3DTSS_BUMPENVMAT00, F2DW(-0.25f));\n")
    args = obs.named("SetTextureStageState")
    assert args[0][2] == 0x3F000000 and args[1][2] == struct.unpack("<I", struct.pack("<f", -0.25))[0]


@pytest.mark.parametrize("expr,want", [
    ("(int)3.7", 3), ("(int)-3.7", -3), ("(BYTE)300", 44), ("(DWORD)-1", 0xFFFFFFFF),
    ("(WORD)0x12345", 0x2345), ("(short)0x18000", -0x8000), ("(char)200", -56),
    ("(float)3 / 2", 1.5), ("(int)(7 / 2.0)", 3), ("(unsigned int)-2", 0xFFFFFFFE),
    ("(GLubyte)255", 255), ("(double)1", 1.0), ("(D3DVALUE)2", 2.0),
])
def test_casts(expr, want):
    r = var(f"RESULT r = {expr};")   # a type name tracevm does not know: the value decides
    assert r == want and type(r) is type(want)


# ---------------------------------------------------------------- #define, functions

def test_define_constants_and_expressions():
    g, _ = execute("#define RINGS 8\n#define SEGS (RINGS * 2)\n#define SCALE 0.5f\n"
                   "int n = SEGS + 1; float s = SCALE * RINGS; float a[RINGS];\n")
    assert g["n"] == 17 and g["s"] == 4.0 and len(g["a"]) == 8


def test_define_of_an_api_constant():
    g, _ = execute("#define BUMP_STAGE_0 1\n#define MY_OP D3DTOP_ADDSIGNED\nint a = BUMP_STAGE_0; int b = MY_OP;\n")
    assert g["a"] == 1 and g["b"] == registry.CONSTANTS["D3DTOP_ADDSIGNED"].value


def test_functions_called_before_their_definition_with_return_values():
    g, _ = execute("""
        float r = Half(Twice(5)) + Three();
        int Twice(int x) { return x * 2; }
        float Half(float x) { return x / 2; }
        int Three(void) { return 3; }
    """)
    assert g["r"] == 8.0


def test_recursion():
    g, _ = execute("int Fact(int n) { if (n <= 1) return 1; return n * Fact(n - 1); }\n"
                   "int Fib(int n) { return n < 2 ? n : Fib(n - 1) + Fib(n - 2); }\n"
                   "int a = Fact(10); int b = Fib(15);")
    assert g["a"] == 3628800 and g["b"] == 610


def test_void_function_returns_early_and_globals_are_visible():
    g, _ = execute("int count = 0;\nvoid Tick(int n) { if (n > 2) return; count += n; }\n"
                   "Tick(1); Tick(2); Tick(3);")
    assert g["count"] == 3


def test_function_parameters_are_local_copies():
    g, _ = execute("int x = 1; void F(int x) { x = 99; } F(x);")
    assert g["x"] == 1


def test_call_depth_limit_and_flag():
    src = "int Depth(int n) { if (n == 0) return 0; return 1 + Depth(n - 1); }\nint r = Depth(50);"
    with pytest.raises(TraceError) as ei:
        execute(src, max_call_depth=20)
    assert ei.value.diagnostics[0].span.line == 1 and "--max-call-depth" in ei.value.diagnostics[0].message
    assert var(src, max_call_depth=60) == 50


def test_statement_limit_and_flag():
    src = "int i = 0;\nwhile (i < 1000) {\n  i++;\n}\nint r = i;"
    with pytest.raises(TraceError) as ei:
        execute(src, max_statements=500)
    d = ei.value.diagnostics[0]
    assert d.span.line == 2 and "--max-statements" in d.message      # the while, not its body
    assert var(src, max_statements=5000) == 1000


@pytest.mark.parametrize("src, line, col", [
    # the runaway loop is named at its own statement, whichever body statement crossed
    ("int x = 0;\nfor (;;)\n{\n  x = x + 1;\n}\n", 2, 1),
    ("int x = 0;\nwhile (1) {\n  if (x > 3) { x = 0; }\n  x = x + 1;\n}\n", 2, 1),
    # the innermost loop running: the inner one here
    ("int x = 0;\nfor (int i = 0; i < 3; i++) {\n  while (x >= 0) {\n    x++;\n  }\n}\n", 3, 3),
    # a loop inside a function: still the loop
    ("void Spin() {\n  for (;;) { }\n}\nSpin();\n", 2, 3),
    # recursion without a loop, stopped by the statement limit: the call that went deepest
    ("int F(int n)\n{\n  int k = n;\n  return F(n + 1);\n}\nF(0);\n", 4, 10),
])
def test_statement_limit_names_the_loop(src, line, col):
    with pytest.raises(TraceError) as ei:
        execute(src, max_statements=200, max_call_depth=10_000)
    d = ei.value.diagnostics[0]
    assert "statement limit of 200" in d.message
    assert (d.span.line, d.span.col) == (line, col), d.format()


# ---------------------------------------------------------------- control flow, scopes

def test_bare_blocks_scope_their_declarations():
    g, _ = execute("int x = 1; int y = 0; { int x = 2; y = x; } int z = x;")
    assert (g["x"], g["y"], g["z"]) == (1, 2, 1)


def test_bare_block_after_a_call_like_the_gl_listing():
    g, calls = execute("glNewList(1, GL_COMPILE);\n{\nglTexEnvf(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_MODULATE);\n}\nglEndList();")
    assert [c[0] for c in calls] == ["glNewList", "glTexEnvf", "glEndList"]


def test_if_else_chains():
    src = "int Classify(int v) { if (v < 0) return -1; else if (v == 0) return 0; else return 1; }\n" \
          "int a = Classify(-5); int b = Classify(0); int c = Classify(7); int d = 0; if (0) d = 1; else d = 2;"
    g, _ = execute(src)
    assert (g["a"], g["b"], g["c"], g["d"]) == (-1, 0, 1, 2)


def test_for_and_while_loops():
    g, _ = execute("int s = 0; int i; for (i = 1; i <= 10; i++) s += i;\n"
                   "int t = 0; for (int j = 0; j < 3; j++) { t += j; }\n"
                   "int n = 100; int steps = 0; while (n > 1) { n = n % 2 == 0 ? n / 2 : 3 * n + 1; steps++; }")
    assert g["s"] == 55 and g["t"] == 3 and g["steps"] == 25


def test_loop_issues_api_calls_each_iteration():
    _, calls = execute("int i; for (i = 0; i < 4; i++) glActiveTextureARB(GL_TEXTURE0_ARB + i);")
    base = registry.CONSTANTS["GL_TEXTURE0_ARB"].value
    assert [c[1][0] for c in calls] == [base, base + 1, base + 2, base + 3]


def test_top_level_return_ends_the_trace():
    g, calls = execute("glEnable(GL_BLEND);\nreturn;\nglDisable(GL_BLEND);")
    assert [c[0] for c in calls] == ["glEnable"]


def test_division_by_zero_is_a_run_time_error():
    with pytest.raises(TraceError) as ei:
        execute("int z = 0;\nint r = 5 %\n z;")
    assert "division by zero" in ei.value.diagnostics[0].message and ei.value.diagnostics[0].span.line == 3


# ---------------------------------------------------------------- texture handles

def test_texture_handle_compares_unequal_to_null_once_created():
    src = """LPDIRECT3DTEXTURE2 pTexture = NULL;
             if (pTexture == NULL) pd3dDevice->SetRenderState(D3DRENDERSTATE_DITHERENABLE, TRUE);
             pTexture = tvCreateTexture(1, 1, "A8R8G8B8", { 0xFF00FF00 });
             if (pTexture != NULL) { pd3dDevice->SetTexture(0, pTexture); }
             if (!pTexture) pd3dDevice->SetRenderState(D3DRENDERSTATE_DITHERENABLE, FALSE);
             if (pTexture == 0) pd3dDevice->SetRenderState(D3DRENDERSTATE_DITHERENABLE, FALSE);"""
    obs = run_calls(src)
    assert [a[1] for a in obs.named("SetRenderState")] == [1]
    assert len(obs.named("SetTexture")) == 1


# ---------------------------------------------------------------- math

@pytest.mark.parametrize("expr,want", [
    ("sin(M_PI / 2)", 1.0), ("cos(0.0)", 1.0), ("tan(M_PI / 4)", 1.0), ("sqrt(16.0)", 4.0),
    ("fabs(-2.5)", 2.5), ("pow(2.0, 10.0)", 1024.0), ("floor(-1.5)", -2.0), ("floor(2.7)", 2.0),
    ("fmod(7.5, 2.0)", 1.5), ("fmod(-7.5, 2.0)", -1.5), ("D3DX_PI", math.pi), ("M_PI", math.pi),
    ("sqrt(2) * sqrt(2)", 2.0), ("sin(D3DX_PI / 6) * 2", 1.0),
])
def test_math_functions_and_constants(expr, want):
    assert var(f"float r = {expr};") == pytest.approx(want, abs=1e-12)


def test_math_domain_error_is_a_diagnostic():
    with pytest.raises(TraceError) as ei:
        execute("float r = sqrt(-1.0);")
    assert "sqrt" in ei.value.diagnostics[0].message


# ---------------------------------------------------------------- files

def test_crlf_file_runs_and_reports_the_right_line(tmp_path):
    p = tmp_path / "crlf.trace"
    p.write_bytes(b"int a = 1;\r\nint b = a + 1;\r\n// note\r\nint c = b * 3;\r\n")
    trace = tv.load(p)
    assert not tv.check(trace)
    p.write_bytes(b"\xef\xbb\xbfint a = 1;\r\nint b = a + 1;\r\nint c = b / 0;\r\n")
    with pytest.raises(TraceError) as ei:
        tv.run(tv.load(p), size=(4, 4))
    d = ei.value.diagnostics[0]
    assert d.span.line == 3 and d.span.col == 13
    assert d.format().splitlines()[1] == "int c = b / 0;"


def test_include_is_relative_to_the_including_file(tmp_path):
    (tmp_path / "lib" / "deeper").mkdir(parents=True)
    (tmp_path / "lib" / "setup.trace").write_text('#include "deeper/consts.trace"\nint fromSetup = DEPTH + 1;\n')
    (tmp_path / "lib" / "deeper" / "consts.trace").write_text("#define DEPTH 41\n")
    (tmp_path / "main.trace").write_text('#include "lib/setup.trace"\nint r = fromSetup;\n')
    trace = tv.load(tmp_path / "main.trace")
    assert not tv.check(trace)
    g, _ = execute((tmp_path / "main.trace").read_text(), base_dir=tmp_path)
    assert g["r"] == 42


def test_error_inside_an_included_file_names_that_file(tmp_path):
    (tmp_path / "inc").mkdir()
    (tmp_path / "inc" / "bad.trace").write_text("int ok = 1;\nint bad = ok / 0;\n")
    (tmp_path / "main.trace").write_text('int first = 0;\n#include "inc/bad.trace"\n')
    with pytest.raises(TraceError) as ei:
        tv.run(tv.load(tmp_path / "main.trace"), size=(4, 4))
    span = ei.value.diagnostics[0].span
    assert span.file.endswith("bad.trace") and span.line == 2
    assert ei.value.diagnostics[0].format().splitlines()[1] == "int bad = ok / 0;"
