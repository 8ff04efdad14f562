"""The malformed-trace corpus (tests/corpus/malformed): each file gives the outcome the
contract prescribes (TRACE_LANGUAGE.md §1, §6) when the command line runs it:

* errors -- exit 1, ``FILE:LINE:COL: error:`` at the right line, the source line and a caret
  under the column, no traceback, no output file;
* API warnings -- the trace runs (exit 0, image written) with a ``warning:`` at the call;
  ``--strict`` makes it an error (exit 1);
* the empty file -- success, a cleared 256x256 (0,0,0) PNG.

Static errors must also fail ``tracevm check``; run-time errors (limits, division by zero,
a missing image) are ``run``'s alone, so ``check`` accepts those files (contract §1).

The CLI runs as a subprocess (``python -m tracevm``); the runs are started together on a
small pool so the file stays within seconds.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

REPO = Path(__file__).resolve().parent.parent
CORPUS = REPO / "tests" / "corpus" / "malformed"


@dataclass(frozen=True)
class Expect:
    kind: str                 # "static" (check and run fail), "runtime" (run fails), "warning", "ok"
    lines: tuple = ()         # acceptable diagnostic lines (1-based)
    message: str = ""         # a substring of the message
    args: tuple = ()          # extra command-line arguments for run


# name -> what the contract says must happen
EXPECT = {
    # ---- syntax (contract §2, §6)
    "d3d_missing_semicolon": Expect("static", (3,), "expected ';'"),
    "d3d_crlf_unbalanced_paren": Expect("static", (3,), "unexpected ';'"),
    "gl_unbalanced_braces": Expect("static", (8,), "unbalanced '{' opened at 4:1"),
    "gl_unterminated_comment": Expect("static", (3,), "unterminated comment"),
    "d3d_unterminated_string": Expect("static", (2,), "unterminated string"),
    "gl_nul_byte": Expect("static", (3,), "invalid character"),
    "d3d_nested_parens": Expect("static", (3,), "nested too deeply"),
    "gl_missing_include": Expect("static", (2,), "cannot open include file 'common/bump_setup.trace'"),
    # ---- names, with "did you mean" (contract §1)
    "d3d_misspelled_enum": Expect("static", (4,), "unknown name 'D3DTOP_MODULTE' (did you mean 'D3DTOP_MODULATE'?)"),
    "gl_misspelled_enum": Expect("static", (5,), "(did you mean 'GL_SRC_COLOR'?)"),
    "d3d_misspelled_method": Expect("static", (4,), "unknown method 'SetTexure' (did you mean 'SetTexture'?)"),
    "gl_misspelled_function": Expect("static", (4,), "unknown function 'glTexEnvif' (did you mean 'glTexEnvi'?)"),
    "gl_unknown_function": Expect("static", (3,), "(did you mean 'glTranslatef'?)"),
    "gl_unknown_variable": Expect("static", (5,), "'textureNmae' (did you mean 'textureName'?)"),
    "d3d_assign_constant": Expect("static", (3,), "cannot assign to the constant 'D3DX_PI'"),
    # ---- argument counts and kinds, mixing APIs (contract §6)
    "d3d_wrong_arg_count": Expect("static", (3,), "SetTextureStageState takes 3 argument(s)"),
    "gl_wrong_arg_count": Expect("static", (3,), "gluPerspective takes 4 argument(s)"),
    "d3d_ta_in_colorop": Expect("static", (2,), "'D3DTA_CURRENT' is a D3DTA constant"),
    "d3d_string_for_number": Expect("static", (1,), "not a string"),
    "gl_mixed_d3d_call": Expect("static", (4,), "a trace drives one API"),
    # ---- run-time errors and limits (contract §6)
    "gl_division_by_zero": Expect("runtime", (4,), "division by zero"),
    "d3d_index_out_of_range": Expect("runtime", (5,), "index 4 is out of range for an array of 4"),
    # reported at the loop that ran away, not at the statement of its body that crossed it
    "d3d_endless_loop": Expect("runtime", (8,), "statement limit of 100,000",
                               ("--max-statements", "100000")),
    "gl_endless_recursion": Expect("runtime", (6,), "call depth limit of 200"),
    "gl_texture_too_big": Expect("runtime", (5,), "--max-texture-size"),
    "gl_texture3d_too_big": Expect("runtime", (4,), "--max-texture3d-size"),
    "d3d_texture_too_big": Expect("runtime", (1,), "--max-texture-size"),
    "d3d_render_target_too_big": Expect("runtime", (2,), "--max-target-size"),
    "d3d_missing_image": Expect("runtime", (2,), "textures/r128_bricks.png"),
    "d3d_wrong_texel_count": Expect("runtime", (2,), "3 texels given for a 2x2 texture"),
    # ---- API-level warnings: the call has no effect, the trace goes on (contract §6)
    "d3d_stage_99": Expect("warning", (4,), "texture stage 99 is out of range"),
    "d3d_unknown_state": Expect("warning", (3,), "unknown texture stage state 99"),
    # the traces themselves check that glGetError returns the sticky error (1 / 0 otherwise)
    "gl_invalid_texenv_enum": Expect("warning", (3,), "GL_INVALID_ENUM"),
    "gl_rgb_scale_3": Expect("warning", (4,), "GL_INVALID_VALUE"),
    # ---- the empty file is a valid trace
    "empty": Expect("ok"),
}

HEAD = re.compile(r"^(?P<file>.+?):(?P<line>\d+):(?P<col>\d+): (?P<sev>error|warning): (?P<msg>.*)$")


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("TRACEVM_DEBUG", None)
    return env


def tracevm(*args, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tracevm", *map(str, args)], cwd=cwd, env=_env(),
                          capture_output=True, text=True, timeout=120)


def test_corpus_matches_the_table():
    files = {p.stem for p in CORPUS.glob("*.trace")}
    assert files == set(EXPECT), (files ^ set(EXPECT))
    assert len(files) >= 25
    kinds = {e.kind for e in EXPECT.values()}
    assert kinds == {"static", "runtime", "warning", "ok"}
    # both APIs are represented among the errors
    assert any(n.startswith("d3d_") for n in EXPECT) and any(n.startswith("gl_") for n in EXPECT)


@dataclass
class Outcome:
    run: subprocess.CompletedProcess
    out: Path
    strict: subprocess.CompletedProcess = None
    strict_out: Path = None
    leftovers: list = field(default_factory=list)


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    """Run every corpus file (and the warnings again with --strict) on a small pool."""
    base = tmp_path_factory.mktemp("malformed")
    jobs = {}
    with ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 2)) as pool:
        for name, exp in EXPECT.items():
            d = base / name
            d.mkdir()
            trace = CORPUS / f"{name}.trace"
            jobs[name] = (d, pool.submit(tracevm, "run", trace, "-o", d / "out.png", *exp.args, cwd=d))
            if exp.kind == "warning":
                jobs[name + "#strict"] = (d, pool.submit(tracevm, "run", "--strict", trace, "-o",
                                                         d / "strict.png", cwd=d))
        static = [CORPUS / f"{n}.trace" for n, e in EXPECT.items() if e.kind == "static"]
        others = [CORPUS / f"{n}.trace" for n, e in EXPECT.items() if e.kind != "static"]
        check_bad = pool.submit(tracevm, "check", *static, cwd=base)
        check_good = pool.submit(tracevm, "check", *others, cwd=base)
        res = {}
        for name, exp in EXPECT.items():
            d, fut = jobs[name]
            o = Outcome(fut.result(), d / "out.png")
            if exp.kind == "warning":
                o.strict = jobs[name + "#strict"][1].result()
                o.strict_out = d / "strict.png"
            o.leftovers = sorted(p.name for p in d.iterdir() if p.name not in ("out.png",))
            res[name] = o
        res["#check_bad"] = check_bad.result()
        res["#check_good"] = check_good.result()
    return res


def diagnostics(stderr: str, path: Path):
    """(line, col, severity, message, source line, caret line) for each diagnostic of path."""
    lines = stderr.splitlines()
    out = []
    for i, text in enumerate(lines):
        m = HEAD.match(text)
        if m and m.group("file") == str(path):
            src = lines[i + 1] if i + 1 < len(lines) else None
            caret = lines[i + 2] if i + 2 < len(lines) else None
            out.append((int(m.group("line")), int(m.group("col")), m.group("sev"), m.group("msg"), src, caret))
    return out


def _file_line(path: Path, line: int) -> str:
    text = path.read_bytes().decode("utf-8", "replace")
    return text.splitlines()[line - 1]


def assert_diagnostic(stderr: str, path: Path, exp: Expect, severity: str):
    assert "Traceback" not in stderr, stderr
    diags = [d for d in diagnostics(stderr, path) if d[2] == severity]
    assert diags, f"no {severity} line for {path.name} in:\n{stderr}"
    line, col, _, msg, src, caret = diags[0]
    assert line in exp.lines, f"{path.name}: {severity} at line {line}, expected {exp.lines}:\n{stderr}"
    assert exp.message in msg, f"{path.name}: {msg!r} lacks {exp.message!r}"
    # the source line follows the heading (a NUL shows as a space; very long lines as a window)
    want = _file_line(path, line).replace("\x00", " ")
    assert src is not None and src in want, (src, want)
    assert caret is not None and re.fullmatch(r"[ \t]*\^~*", caret), repr(caret)
    if len(want) <= 200:
        assert src == want
        assert caret.index("^") == col - 1
        assert 1 <= col <= len(want) + 1


@pytest.mark.parametrize("name", sorted(EXPECT))
def test_corpus_run(name, outcomes):
    exp = EXPECT[name]
    o = outcomes[name]
    path = CORPUS / f"{name}.trace"
    r = o.run
    assert "Traceback" not in r.stderr, r.stderr
    if exp.kind in ("static", "runtime"):
        assert r.returncode == 1, (r.returncode, r.stderr)
        assert_diagnostic(r.stderr, path, exp, "error")
        assert not o.out.exists(), "an output file was written for a failed run"
        assert o.leftovers == [], o.leftovers
    elif exp.kind == "warning":
        assert r.returncode == 0, r.stderr
        assert_diagnostic(r.stderr, path, exp, "warning")
        assert o.out.is_file()
        # --strict: the same place, now an error, and nothing written
        s = o.strict
        assert s.returncode == 1, s.stderr
        assert_diagnostic(s.stderr, path, exp, "error")
        assert "(--strict)" in s.stderr
        assert not o.strict_out.exists()
    else:
        assert r.returncode == 0, r.stderr
        assert r.stderr == ""
        img = np.asarray(Image.open(o.out))
        assert img.shape == (256, 256, 3) and img.dtype == np.uint8
        assert not img.any(), "the empty trace must write the cleared (0,0,0) screen"


def test_check_rejects_every_static_error(outcomes):
    r = outcomes["#check_bad"]
    assert r.returncode == 1
    assert "Traceback" not in r.stderr
    for name, exp in EXPECT.items():
        if exp.kind == "static":
            assert_diagnostic(r.stderr, CORPUS / f"{name}.trace", exp, "error")


def test_check_leaves_run_time_errors_to_run(outcomes):
    # Limits, division by zero, missing files and API-level values show only when the
    # trace runs (contract §1): check accepts these files.
    r = outcomes["#check_good"]
    assert r.returncode == 0, r.stderr
    assert "error:" not in r.stderr and "Traceback" not in r.stderr
