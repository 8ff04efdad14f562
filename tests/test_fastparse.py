"""The fast front end (tracevm/syntax/fastparse.py) against the whole-file LALR parser:
identical ASTs (every node, every span) and identical diagnostics, on every trace in
traces/, the malformed corpus, the grammar tests' snippets and a generated corpus that
mixes fast call lines with everything the fast path must hand over (declarations, loops,
functions, directives, comments, casts, strings with escapes) and with errors of every
phase (syntax, literal, include) in random places."""
from __future__ import annotations

import random
from pathlib import Path

import pytest

from tracevm.errors import TraceError
from tracevm.syntax import fastparse
from tracevm.syntax.parser import parse_text, parse_text_full

ROOT = Path(__file__).resolve().parent.parent
TRACES = sorted((ROOT / "traces").glob("*.trace"))
MALFORMED = sorted((ROOT / "tests" / "corpus" / "malformed").glob("*.trace"))


def outcome(fn, data, name, base_dir):
    """The parse result as something comparable: the items and files, or the diagnostics."""
    try:
        prog = fn(data, name, base_dir=base_dir)
    except TraceError as e:
        return ("error", tuple(d.format() for d in e.diagnostics))
    return ("ok", prog.items, prog.files, prog.span)


def same(data, name="t.trace", base_dir=None):
    a = outcome(parse_text, data, name, base_dir)
    b = outcome(parse_text_full, data, name, base_dir)
    assert a == b
    return a


@pytest.mark.parametrize("path", TRACES + MALFORMED, ids=lambda p: p.name)
def test_corpus_files_parse_identically(path):
    same(path.read_bytes(), str(path), path.parent)


def test_seed_traces_use_the_fast_path():
    # most lines of the gallery traces are call lines: the fast path must take them
    text = (ROOT / "traces" / "emboss_sphere_gl.trace").read_text()
    fast = sum(1 for ln in text.splitlines() if fastparse.fast_statement(ln, "t", 1) is not None)
    calls = sum(1 for ln in text.splitlines() if ln.strip().startswith("gl") and ln.rstrip().endswith(";"))
    assert fast >= 0.8 * calls


FAST_SHAPES = [
    "glEnable(GL_TEXTURE_2D);",
    "  glTexEnvi(GL_TEXTURE_ENV, GL_COMBINE_RGB_EXT, GL_MODULATE);   // a comment",
    "pd3dDevice->SetTextureStageState(0, D3DTSS_COLORARG1, D3DTA_TEXTURE | D3DTA_COMPLEMENT);",
    "pd3dDevice -> SetRenderState( D3DRENDERSTATE_ZENABLE , FALSE ) ;",
    "glColor4f(-0.5, +1.0f, 1e-3, .5);",
    "glVertex3f(1.0, -2.5e+2, 0x10);",
    "glGenTextures(1, &tex);",
    "tvLoad(\"file with spaces, and commas.npz\", \"a\");",
    "glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT | 0x100);",
    "SwapBuffers();",
    "glScalef(-x, - y, 3);",
]
SLOW_SHAPES = [
    "int i = 0;",
    "GLuint tex;",
    "float v[] = { 1, -2, 3.5, 0x10 };",
    "for (int k = 0; k < 2; k++) {\n    glVertex2f(k, 1);\n}",
    "if (i > 1)\n    glEnd();\nelse\n    glBegin(GL_QUADS);",
    "if (i) glFlush(); else glFinish();",
    "while (i < 3)\n  i++;",
    "void F(int a)\n{\n  glVertex2f(a, a);\n}",
    "F(2);",
    "#define N 4",
    "#define LONG 1 + \\\n   2",
    "/* a block comment\n   glEnable(GL_BLEND);  still in the comment\n*/",
    "pd3dDevice->SetTextureStageState(0, D3DTSS_BUMPENVMAT00, *(DWORD*)&f);",
    "tvTexture(tvImage(\"a.png\"));",
    "tvLabel(\"tab\\there\");",
    "tvLabel(\"a\" \"b\");",
    "glVertex2f(v[0], v[1]);",
    "i = i + 1;",
    ";",
    "{ glFlush(); }",
    "// only a comment",
    "",
]
BAD_SHAPES = [
    "glEnable(GL_TEXTURE_2D)",          # missing ';' (the next line says where)
    "glColor3f(1.0, 2.0,);",
    "glColor3f(1.0 2.0);",
    "glVertex2f(08, 1);",               # invalid octal digit: a literal error
    "glVertex2f(1.0.0, 1);",            # bad literal
    "glColor3f((1.0, 2.0);",
    "}",
    "else glFlush();",
    "int = 3;",
    "#pragma once",
    "glFoo(\"unterminated);",
    "sizeof(x);",
    "DWORD(3);",
    "if(1);",
    "glVertex2f(1e, 1);",
    "#include \"no_such_file.trace\"",
    "glEnable(GL_TEXTURE_2D); #define X 1",
    "glFlush(); \\",
    "x /* open comment",
]


def _corpus(seed: int, n: int, with_errors: bool) -> str:
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        r = rng.random()
        if with_errors and r < 0.04:
            out.append(rng.choice(BAD_SHAPES))
        elif r < 0.7:
            out.append(rng.choice(FAST_SHAPES))
        else:
            out.append(rng.choice(SLOW_SHAPES))
    return "\n".join(out) + rng.choice(["", "\n", "\n\n"])


@pytest.mark.parametrize("seed", range(40))
def test_generated_corpus_without_errors(seed):
    kind, *rest = same(_corpus(seed, 80, with_errors=False))
    assert kind in ("ok", "error")      # a random mix may still be ill-formed (else), same either way


@pytest.mark.parametrize("seed", range(120))
def test_generated_corpus_with_errors(seed, tmp_path):
    same(_corpus(1000 + seed, 60, with_errors=True), str(tmp_path / "t.trace"), tmp_path)


@pytest.mark.parametrize("bad", BAD_SHAPES)
@pytest.mark.parametrize("where", ["first", "middle", "last"])
def test_each_error_in_each_place(bad, where, tmp_path):
    body = [FAST_SHAPES[i % len(FAST_SHAPES)] for i in range(30)]
    body += ["int q = 1;", "for (;;) {", "  glFlush();", "}"]
    body += [FAST_SHAPES[i % len(FAST_SHAPES)] for i in range(30)]
    pos = {"first": 0, "middle": 31, "last": len(body)}[where]
    body.insert(pos, bad)
    same("\n".join(body), str(tmp_path / "t.trace"), tmp_path)


def test_a_syntax_error_later_wins_over_an_earlier_literal_error():
    text = "glVertex2f(08, 1);\n" + "glFlush();\n" * 200 + "glColor3f(1.0 2.0);\n"
    kind, diags = same(text)
    assert kind == "error" and "t.trace:202:" in diags[0]


def test_includes_parse_identically(tmp_path):
    (tmp_path / "inc.trace").write_text("glEnable(GL_BLEND);\nint w = 2;\nglFlush();\n")
    (tmp_path / "bad.trace").write_text("glFlush();\nglColor3f(1.0 2.0);\n")
    main = "glFinish();\n#include \"inc.trace\"\nglVertex2f(w, w);\n"
    kind, items, files, _ = same(main, str(tmp_path / "m.trace"), tmp_path)
    assert kind == "ok" and len(files) == 2
    # an include's error is a build error of the includer: a later syntax error wins
    same("#include \"bad.trace\"\nglFlush();\n", str(tmp_path / "m.trace"), tmp_path)
    same("#include \"bad.trace\"\nglFlush()\n", str(tmp_path / "m.trace"), tmp_path)
