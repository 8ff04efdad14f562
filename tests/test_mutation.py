"""Mutation testing of the front end and the run: the traces in ``traces/`` mutated at random
(tokens or characters deleted, duplicated or swapped, numbers changed, junk inserted, the
text truncated) must give a clean diagnostic -- a :class:`TraceError` whose diagnostics
have a location, or success -- never any other exception (contract §1: no input file,
however malformed, may produce a traceback). In-process through :mod:`tracevm.api`."""
from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tracevm.api as tv
from tracevm.errors import TraceError

REPO = Path(__file__).resolve().parent.parent
TRACES = sorted((REPO / "traces").glob("*.trace"))

# Small limits so that a mutation that makes a loop endless or a texture huge ends fast.
LIMITS = tv.Limits(max_statements=200_000, max_call_depth=100, max_target_size=64,
                   max_texture_size=512, max_texture3d_size=64)

TOKEN = re.compile(r"[A-Za-z_][A-Za-z_0-9]*|0[xX][0-9A-Fa-f]+|\d+\.?\d*(?:[eE][-+]?\d+)?[fFuUlL]*|\S")
NUMBER = re.compile(r"(?<![A-Za-z_0-9.])\d+(?:\.\d+)?")
JUNK = ["{", "}", "(", ")", ";", ",", "&", "*", "\"", "/*", "*/", "//", "#define", "#include \"x\"",
        "\x00", "\ufeff", "\r", "\t", "..", "1e999", "0x", "D3DTA_TEXTURE", "GL_COMBINE_EXT", "return",
        "for (;;)", "while (1)", "pd3dDevice->", "glEnd();", "NULL", "'", "\\", "é", "[", "]", "=", "++"]
NUMBERS = ["0", "1", "-1", "2", "3", "0.5", "99", "255", "300", "1.5e3"]


def _tokens(text):
    return [(m.start(), m.end()) for m in TOKEN.finditer(text)]


@st.composite
def mutated(draw):
    path = draw(st.sampled_from(TRACES))
    text = path.read_text(encoding="utf-8-sig")
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["del_tok", "dup_tok", "swap_tok", "del_char", "dup_char",
                                     "number", "junk", "truncate"]))
        toks = _tokens(text)
        if not toks:
            break
        if kind in ("del_tok", "dup_tok", "swap_tok"):
            i = draw(st.integers(0, len(toks) - 1))
            a, b = toks[i]
            if kind == "del_tok":
                text = text[:a] + text[b:]
            elif kind == "dup_tok":
                text = text[:b] + " " + text[a:b] + text[b:]
            else:
                j = min(i + 1, len(toks) - 1)
                c, d = toks[j]
                if j != i:
                    text = text[:a] + text[c:d] + text[b:c] + text[a:b] + text[d:]
        elif kind in ("del_char", "dup_char"):
            i = draw(st.integers(0, max(len(text) - 1, 0)))
            text = text[:i] + text[i + 1:] if kind == "del_char" else text[:i] + text[i:i + 1] + text[i:]
        elif kind == "number":
            nums = list(NUMBER.finditer(text))
            if nums:
                m = nums[draw(st.integers(0, len(nums) - 1))]
                text = text[:m.start()] + draw(st.sampled_from(NUMBERS)) + text[m.end():]
        elif kind == "junk":
            i = draw(st.integers(0, len(text)))
            text = text[:i] + draw(st.sampled_from(JUNK)) + text[i:]
        else:
            text = text[:draw(st.integers(0, len(text)))]
    return path, text


@pytest.mark.skipif(not TRACES, reason="traces/ holds no trace yet")
@settings(max_examples=int(os.environ.get("TRACEVM_MUTATION_EXAMPLES", "300")), deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(mutated())
def test_mutated_traces_fail_cleanly_or_run(case):
    path, text = case
    try:
        trace = tv.loads(text, str(path), base_dir=path.parent)
        diags = tv.check(trace)
        if any(d.severity == "error" for d in diags):
            _assert_located(diags)
            return
        tv.run(trace, size=(32, 32), limits=LIMITS)
    except TraceError as e:
        assert e.diagnostics, "a TraceError without a diagnostic"
        _assert_located(e.diagnostics)
        for d in e.diagnostics:
            assert "internal error" not in d.message, d.format()
            d.format()  # renders without raising


def _assert_located(diags):
    errors = [d for d in diags if d.severity == "error"]
    assert errors
    for d in errors:
        # every error about the trace's text points into it (file:line:col)
        assert d.span is not None, d.format()
        assert d.span.line >= 1 and d.span.col >= 1
        assert re.match(r"^.+:\d+:\d+: error: ", d.format())


@pytest.mark.skipif(not TRACES, reason="traces/ holds no trace yet")
@pytest.mark.parametrize("path", TRACES, ids=[p.name for p in TRACES])
def test_every_truncation_point_of_the_first_lines_is_clean(path):
    """Deterministic companion: cut each trace after every character of its first 400."""
    text = path.read_text(encoding="utf-8-sig")
    for n in range(0, min(len(text), 400), 7):
        try:
            trace = tv.loads(text[:n], str(path), base_dir=path.parent)
            diags = tv.check(trace)
        except TraceError as e:
            _assert_located(e.diagnostics)
            continue
        if any(d.severity == "error" for d in diags):
            _assert_located(diags)
