"""Malformed traces: every one must give a TraceError with a useful message on the line the
user has to fix -- never another exception, whatever the input."""
from __future__ import annotations

import os
import tempfile

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from tracevm.errors import TraceError
from tracevm.syntax.parser import MAX_NESTING, parse_file, parse_text


def fail(text, filename="t.trace", **kw):
    with pytest.raises(TraceError) as info:
        parse_text(text, filename, **kw)
    diags = info.value.diagnostics
    assert diags and diags[0].severity == "error"
    diags[0].format()          # renders with the registered source, caret and all
    return diags[0]


# (text, message fragment, line, column or None)
BAD = [
    # missing ';' at the end of a line: reported on that line, after its last token
    ("foo(1)\nbar(2);\n", "expected ';' after expression", 1, 7),
    ("x = 1\ny = 2;\n", "expected ';' after expression", 1, 6),
    ("pd3dDevice->SetTexture(0, t)\n\n\npd3dDevice->SetTexture(1, t);\n",
     "expected ';' after expression", 1, 29),
    ("x = 1", "expected ';' after expression", 1, 6),                   # at end of file
    ("{ f() }", "expected ';' after expression", 1, 7),                  # before the '}'
    ("DWORD a\nb = 2;\n", "expected ';'", 1, 8),
    ("for (i = 0 i < 3; i++) ;", "expected ';'", 1, 12),
    ("return 1\n}", "expected ';'", 1, 9),
    # unbalanced brackets
    ("void f() {\n  foo();\n", "unbalanced '{' opened at 1:10", 2, None),
    ("if (a) {\n  { b; }\n", "unbalanced '{' opened at 1:8", 2, None),
    ("f(1, 2\n", "unexpected end of file", 1, None),
    ("a = (1 + 2;\n", "unexpected ';'; expected ')'", 1, 11),
    ("a = 1 + 2);\n", "unmatched ')'", 1, 10),
    ("x = 1;\n}\n", "unmatched '}'", 2, 1),
    ("f(a[1);", "')' does not match '[' opened at 1:4", 1, 6),
    # unterminated comment / string: at their start
    ("x = 1;\n/* open\n comment\n", "unterminated comment", 2, 1),
    ("x = 1; /* a */ /* b", "unterminated comment", 1, 16),
    ('x = "abc;\ny = 2;\n', "unterminated string", 1, 5),
    ('tvLoadTexture("a.png);', "unterminated string", 1, 15),
    # characters
    ("x = 1;\x00\n", "invalid character '\\x00'", 1, 7),
    ("// comment with a NUL \x00\n", "invalid character '\\x00'", 1, 23),
    ("x = @;\n", "invalid character '@'", 1, 5),
    ("x = 1 $ 2;", "invalid character '$'", 1, 7),
    ("\n\n  y = `x`;", "invalid character '`'", 3, 7),
    ("x = caf\u00e9;", "invalid character '\u00e9'", 1, 8),
    ("x = 'a';\n", "character literals are not supported", 1, 5),
    ("x = 1 \\ 2;", "invalid character '\\\\'", 1, 7),
    # number literals
    ("x = 1.2.3;", "invalid number literal '1.2.3'", 1, 5),
    ("x = 0x;", "invalid suffix 'x'", 1, 5),
    ("x = 08;", "invalid digit '8' in octal constant", 1, 5),
    ("x = 1uu;", "invalid suffix 'uu'", 1, 5),
    ("x = 1e;", "exponent has no digits", 1, 5),
    ("x = 1.5q;", "invalid suffix 'q'", 1, 5),
    ("x = 12abc;", "invalid suffix 'abc'", 1, 5),
    ("x = 1e999;", "out of range", 1, 5),
    ("x = 18446744073709551616;", "too large", 1, 5),
    ("x = \"\\q\";", "unknown escape sequence '\\q'", 1, 6),
    # directives
    ("#pragma once\n", "unsupported preprocessor directive '#pragma'", 1, 1),
    ("x;\n#if 1\n", "unsupported preprocessor directive '#if'", 2, 1),
    ("#ifdef X\n", "unsupported preprocessor directive '#ifdef'", 1, 1),
    ("#define F(x) x\n", "function-like macros are not supported", 1, 10),
    ("#define\n", "expected a macro name after #define", 1, None),
    ("#define 3 4\n", "expected a macro name after #define", 1, None),
    ("#define X 1 +\n", "unexpected end of #define line; expected an expression", 1, 14),
    ("#define X 1 2\n", "unexpected '2'", 1, 13),
    ("x = 1; #define A 2\n", "must start its own line", 1, 8),
    ("#include <stdio.h>\n", "#include <...> is not supported", 1, 10),
    ("#include\n", 'expected "file" after #include', 1, None),
    ('#include "a.trace" x\n', "unexpected text after #include", 1, 20),
    ('#include ""\n', "empty file name", 1, 1),
    # statements and declarations
    ("break;\n", "'break' is not supported", 1, 1),
    ("do { } while (1);\n", "'do' is not supported", 1, 1),
    ("void f() { void g() {} }\n", "only allowed at top level", 1, 17),
    ("void f(void);\n", "expected '{' to begin the function body", 1, 13),
    ("void f(int) { }\n", "expected a name for this parameter", 1, None),
    ("int;\n", "expected a name for this declaration", 1, 4),
    ("const x = 3;\n", "expected a type name before 'x'", 1, 7),
    ("x = (Foo) y;\n", "'Foo' is not a known type name, so this is not a cast", 1, 11),
    ("p->x;\n", "unexpected ';'; expected '('", 1, 5),
    ("if (x) else y;", "unexpected 'else'", 1, 8),
    ("x = ;", "unexpected ';'; expected one of: '{', an expression", 1, 5),
    ("f(1 2);", "unexpected '2'", 1, 5),
    ("x = 1;\n) y;", "unmatched ')'", 2, 1),
    ("f(,);", "unexpected ','", 1, 3),
    ("int a[] = {1,, 2};", "unexpected ','", 1, 14),
    ("x = {1, 2}};", "unmatched '}'", 1, 11),
]


@pytest.mark.parametrize("text,fragment,line,col", BAD, ids=[b[0][:30] for b in BAD])
def test_malformed_input(text, fragment, line, col):
    d = fail(text)
    assert fragment in d.message, d.format()
    assert d.span is not None and d.span.file == "t.trace"
    assert d.span.line == line, d.format()
    if col is not None:
        assert d.span.col == col, d.format()


def test_missing_semicolon_caret_is_on_the_line_to_fix():
    d = fail("glEnable(GL_BLEND)\nglDisable(GL_BLEND);\n")
    text = d.format().splitlines()
    assert text[0] == "t.trace:1:19: error: expected ';' after expression"
    assert text[1] == "glEnable(GL_BLEND)"
    assert text[2] == " " * 18 + "^"


def test_crlf_errors_keep_their_line():
    d = fail("x = 1;\r\ny = 2\r\nz = 3;\r\n")
    assert (d.span.line, d.span.col) == (2, 6)


def test_ten_thousand_nested_parentheses():
    d = fail("x = " + "(" * 10000 + "1" + ")" * 10000 + ";")
    assert "nested too deeply" in d.message
    assert (d.span.line, d.span.col) == (1, 5 + MAX_NESTING)


def test_deeply_nested_braces_and_initializers():
    assert "nested too deeply" in fail("{" * 5000).message
    assert "nested too deeply" in fail("int a[] = " + "{" * 2000 + "1" + "}" * 2000 + ";").message


def test_long_operator_chains_are_refused_cleanly():
    # no brackets, but an AST 5,000 deep would break every later recursive pass
    d = fail("x = " + " + ".join(["a"] * 5000) + ";")
    assert "nested too deeply" in d.message and d.span.line == 1
    assert "nested too deeply" in fail("x = " + "-" * 3000 + "1;").message
    assert "nested too deeply" in fail("a" + " = a" * 3000 + ";").message
    chain = "if (a) x; " + "else if (a) x; " * 3000
    assert "nested too deeply" in fail(chain).message


def test_nesting_just_under_the_limit_parses():
    depth = 200
    prog = parse_text("x = " + "(" * depth + "1" + ")" * depth + ";")
    assert prog.items[0].expr.value.value == 1
    parse_text("x = " + " + ".join(["a"] * 200) + ";")


def test_junk_bytes(tmp_path):
    f = tmp_path / "junk.trace"
    f.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(TraceError) as info:
        parse_file(f)
    d = info.value.diagnostics[0]
    # the first byte that is not UTF-8 is 0x80, after the bytes 0x0a and 0x0d (two breaks)
    assert "invalid UTF-8 byte 0x80" in d.message and d.span.line == 3


def test_invalid_utf8_position(tmp_path):
    f = tmp_path / "latin1.trace"
    f.write_bytes(b"x = 1;\n// caf\xe9\n")
    with pytest.raises(TraceError) as info:
        parse_file(f)
    d = info.value.diagnostics[0]
    assert "invalid UTF-8 byte 0xe9" in d.message
    assert (d.span.line, d.span.col) == (2, 7)
    d.format()


def test_utf16_file_is_named_as_such(tmp_path):
    f = tmp_path / "u16.trace"
    f.write_bytes("x = 1;\n".encode("utf-16"))
    with pytest.raises(TraceError) as info:
        parse_file(f)
    d = info.value.diagnostics[0]
    assert "UTF-16" in " ".join(d.notes)


def test_empty_file_is_an_empty_program(tmp_path):
    f = tmp_path / "empty.trace"
    f.write_bytes(b"")
    prog = parse_file(f)
    assert prog.items == () and prog.files == (str(f),)
    assert parse_text("").items == ()
    assert parse_text("\ufeff").items == ()
    assert parse_text("// nothing\n/* at all */\n").items == ()


def test_missing_trace_file(tmp_path):
    with pytest.raises(TraceError) as info:
        parse_file(tmp_path / "nope.trace")
    assert "no such file" in info.value.diagnostics[0].message


def test_include_of_a_missing_file(tmp_path):
    main = tmp_path / "main.trace"
    main.write_text('x = 1;\n#include "missing.trace"\n')
    with pytest.raises(TraceError) as info:
        parse_file(main)
    d = info.value.diagnostics[0]
    assert "cannot open include file 'missing.trace'" in d.message
    assert (d.span.file, d.span.line, d.span.col) == (str(main), 2, 1)


def test_include_cycle(tmp_path):
    (tmp_path / "a.trace").write_text('#include "b.trace"\n')
    (tmp_path / "b.trace").write_text('x = 1;\n\n#include "a.trace"\n')
    with pytest.raises(TraceError) as info:
        parse_file(tmp_path / "a.trace")
    d = info.value.diagnostics[0]
    assert "#include cycle" in d.message and "a.trace -> " in d.message
    assert d.span.file == str(tmp_path / "b.trace") and d.span.line == 3


def test_self_include(tmp_path):
    (tmp_path / "self.trace").write_text('\n#include "self.trace"\n')
    with pytest.raises(TraceError) as info:
        parse_file(tmp_path / "self.trace")
    assert "#include cycle" in info.value.diagnostics[0].message
    assert info.value.diagnostics[0].span.line == 2


def test_include_depth_limit(tmp_path):
    for i in range(6):
        (tmp_path / f"f{i}.trace").write_text(f'#include "f{i + 1}.trace"\n')
    (tmp_path / "f6.trace").write_text("x = 1;\n")
    parse_text('#include "f0.trace"\n', base_dir=tmp_path)
    with pytest.raises(TraceError) as info:
        parse_text('#include "f0.trace"\n', base_dir=tmp_path, max_include_depth=4)
    assert "nested too deeply" in info.value.diagnostics[0].message


def test_errors_in_included_files_name_that_file(tmp_path):
    (tmp_path / "lib.trace").write_text("ok();\nbroken(\n")
    main = tmp_path / "main.trace"
    main.write_text('#include "lib.trace"\n')
    with pytest.raises(TraceError) as info:
        parse_file(main)
    d = info.value.diagnostics[0]
    assert d.span.file == str(tmp_path / "lib.trace") and d.span.line == 2
    assert "broken(" in d.format()


def test_include_of_a_directory(tmp_path):
    (tmp_path / "dir.trace").mkdir()
    with pytest.raises(TraceError) as info:
        parse_text('#include "dir.trace"\n', base_dir=tmp_path)
    assert "directory" in info.value.diagnostics[0].message


# ---------------------------------------------------------------- fuzzing

SAMPLE = """#define N 4
// stage setup
const float k = 0.5f;
DWORD bits = *(DWORD*)&k;
float m[N] = {1.0, 2.0, .5, 1e-3};
D3DTLVERTEX v[] = { {0, 0, 0, 1, 0xFFFFFFFFu, 0, 0, 0}, };
void Draw(int n, float w[]) {
    for (int i = 0; i < n; i++) { w[i] += (float)i * 2; }
    if (n > 2) return; else n--;
}
pd3dDevice->SetTextureStageState(0, D3DTSS_COLOROP, D3DTOP_MODULATE);
glTexEnvfv(GL_TEXTURE_ENV, GL_TEXTURE_ENV_COLOR, {0.25, 0.5, 0.75, 1.0});
while (x < 3) x = x ? x << 1 : ~x;
tvLoadTexture("bricks\\\\height.png");
"""

_FUZZ = settings(max_examples=150, deadline=None,
                 suppress_health_check=[HealthCheck.too_slow])


def _parse_only_trace_errors(text):
    try:
        parse_text(text, "fuzz.trace")
    except TraceError as exc:
        for d in exc.diagnostics:
            d.format()


def test_sample_parses():
    parse_text(SAMPLE)


@_FUZZ
@given(st.text(max_size=200))
def test_random_text(text):
    _parse_only_trace_errors(text)


@_FUZZ
@given(st.text(alphabet=st.sampled_from(list("(){}[];,=+-*/&|^!~<>?:.#\"'\\ \n\r\tax1_0xfe")),
               max_size=120))
def test_random_punctuation_soup(text):
    _parse_only_trace_errors(text)


@_FUZZ
@given(st.lists(st.tuples(st.integers(0, len(SAMPLE)), st.integers(0, 3),
                          st.text(max_size=3)), min_size=1, max_size=6))
def test_mutated_sample(edits):
    text = SAMPLE
    for pos, cut, insert in edits:
        pos = min(pos, len(text))
        text = text[:pos] + insert + text[pos + cut:]
    _parse_only_trace_errors(text)


@_FUZZ
@given(st.binary(max_size=200))
def test_random_bytes(data):
    try:
        parse_text(data, "fuzz.trace")
    except TraceError:
        pass
    fd, path = tempfile.mkstemp(suffix=".trace")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        try:
            parse_file(path)
        except TraceError:
            pass
    finally:
        os.unlink(path)


@_FUZZ
@given(st.sampled_from([
    "#include \"", "#define ", "#", "\\\n", "/*", "*/", "//", "\"", "(", ")", "{", "}", "[",
    "]", ";", ",", "*", "&", "->", ".", "0x", "1.", "e+", "DWORD", "x", "if", "else", "for",
    "while", "return", "void", "f(", "\x00", "\r", "\ufeff", "'",
]).flatmap(lambda first: st.lists(st.sampled_from([
    "#include \"a\"\n", "#define A 1\n", "DWORD", "x", "(", ")", "{", "}", ";", "*", "=",
    "1", "\n", " ", "->M(", "(Foo*)", "else", "if (", "\"s\"", ",",
]), max_size=25).map(lambda rest: first + "".join(rest))))
def test_token_soup(text):
    _parse_only_trace_errors(text)
