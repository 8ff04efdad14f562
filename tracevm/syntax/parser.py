"""The trace parser: text -> :class:`tracevm.syntax.ast.Program`.

``grammars/trace.lark`` is parsed with lark's LALR(1) parser and basic lexer. Between the
lexer and the parser two token stages run: :func:`preprocess.directive_stage` (``#define``
and ``#include`` lines) and :func:`_type_stage`, the classic C "lexer hack" that tells type
names from other identifiers (``(DWORD)x`` is a cast, ``(x) - y`` a subtraction). The lark
tree is then turned into AST nodes by :class:`_Builder`, an explicit-stack walk (no Python
recursion, so deep input cannot overflow the interpreter stack); ``#include`` items are
spliced in there.

Every problem is raised as :class:`tracevm.errors.TraceError`; no other exception escapes
:func:`parse_text` / :func:`parse_file` for any input.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from importlib import resources
import math
from pathlib import Path
import re
import threading
from typing import Optional, Union

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken
from lark.lark import PostLex

from . import ast, numlist
from ..errors import Span, TraceError, error
from .. import inputs
from .preprocess import (DEFINE_END, INCLUDE, IncludeContext, Source, directive_stage,
                         load_bytes, open_include, prepare_text)

__all__ = ["parse_text", "parse_file", "KNOWN_TYPE_WORDS", "is_type_word", "MAX_NESTING"]

# Deepest nesting accepted, counted both in brackets and in the height of the parse tree
# (so `a+a+...+a` 10,000 times is refused too). Later phases walk the AST recursively;
# this bound is what keeps them clear of Python's recursion limit.
MAX_NESTING = 500

# ------------------------------------------------------------------ type words
# The one place that decides which identifiers are type names. A type word starts a
# declaration on its own (`DWORD x;`) and makes `(WORD)x` a cast. Any other identifier
# is a type only when two identifiers stand in a row (`LPDIRECT3DDEVICE7 dev;`) or when
# followed by `*`s and `)` in parentheses (`(MYTYPE*)p`) -- see _type_stage.
KNOWN_TYPE_WORDS = frozenset("""
    int float double char short long unsigned signed void bool _Bool
    const static extern volatile register struct union enum inline
    DWORD WORD BYTE BOOL UINT INT LONG ULONG FLOAT HRESULT SHORT USHORT CHAR UCHAR DOUBLE
    VOID LPVOID LPDWORD size_t
    D3DVALUE D3DCOLOR D3DMATRIX D3DVECTOR D3DXMATRIX D3DXVECTOR2 D3DXVECTOR3 D3DXVECTOR4
    D3DXCOLOR D3DCOLORVALUE D3DRECT D3DTLVERTEX D3DLVERTEX D3DVERTEX
    D3DLIGHT7 D3DMATERIAL7 D3DVIEWPORT7 D3DLIGHT D3DMATERIAL D3DVIEWPORT D3DVIEWPORT2
    D3DTEXTUREOP D3DTEXTURESTAGESTATETYPE D3DRENDERSTATETYPE D3DPRIMITIVETYPE
    D3DTRANSFORMSTATETYPE
    LPDIRECT3DTEXTURE2 LPDIRECTDRAWSURFACE7 LPDIRECTDRAWSURFACE4
    LPDIRECT3DDEVICE3 LPDIRECT3DDEVICE7
""".split())
# OpenGL's typedefs are all `GL` + a lower-case word (GL 1.5 spec table 2.2: GLfloat,
# GLenum, GLclampf, ...); GLU's are not needed.
_GL_TYPE = re.compile(r"GL[a-z]+\Z")

# C keywords outside the subset: a clear error beats "unknown identifier 'break'" later.
UNSUPPORTED_KEYWORDS = frozenset(
    "break continue do switch case default goto sizeof typedef".split())


def is_type_word(word: str) -> bool:
    """True if ``word`` is a known C/Win32/D3D/GL type word (``DWORD``, ``GLfloat``)."""
    return word in KNOWN_TYPE_WORDS or _GL_TYPE.match(word) is not None


# ------------------------------------------------------------------ lark setup

_OPENERS = {"LPAR": ")", "LSQB": "]", "LBRACE": "}"}
_CLOSERS = {"RPAR": "(", "RSQB": "[", "RBRACE": "{"}
# Where a statement may begin: the pointer-declaration guess of _type_stage applies here.
_STMT_START = frozenset({None, "SEMICOLON", "LBRACE", "RBRACE", DEFINE_END, INCLUDE})
_DECL_FOLLOW = frozenset({"EQUAL", "SEMICOLON", "COMMA", "LSQB"})


class _ParseState:
    """Per-parse data the token stages leave for error reporting. ``line_offset``: lines
    before the parsed text in its file (a chunk of the fast front end, fastparse.py)."""

    __slots__ = ("name", "recent", "opens", "bad_closer", "line_offset")

    def __init__(self, name: str, line_offset: int = 0):
        self.name = name
        self.line_offset = line_offset
        self.bad_closer = None                 # (token, message) of an unmatched closer
        self.recent: deque = deque(maxlen=4)   # last tokens handed to the parser
        self.opens: list = []                  # unclosed bracket tokens


_tls = threading.local()


def _type_stage(stream, st: _ParseState):
    """Retype identifiers that name types as TYPENAME; check bracket balance and depth.

    C cannot be parsed without knowing which names are types (C11 6.7.8 typedef names;
    the "lexer hack" of every C front end). Rules, in order:

    * a known type word (:data:`KNOWN_TYPE_WORDS`, ``GL``+lowercase) is a TYPENAME;
    * ``( IDENT *... )`` can only be a cast, so IDENT is a TYPENAME (``*(MYDWORD*)&f``);
    * at the start of a statement ``IDENT *... IDENT`` followed by ``= ; , [`` is a pointer
      declaration (as an expression it would be a discarded product or an invalid
      assignment), so the first IDENT is a TYPENAME.

    Identifiers after ``.`` and ``->`` are member/method names and never retyped."""
    it = iter(stream)
    buf: deque = deque()

    def have(n: int) -> bool:
        while len(buf) < n:
            t = next(it, None)
            if t is None:
                return False
            buf.append(t)
        return True

    def stars_then(i: int) -> int:
        """Index after a run of STAR tokens starting at buf[i] (i if none)."""
        while have(i + 1) and buf[i].type == "STAR":
            i += 1
        return i

    prev_type = None
    opens = st.opens
    recent = st.recent
    name = st.name
    while True:
        if buf:
            tok = buf.popleft()
        else:
            tok = next(it, None)
            if tok is None:
                return
        kind = tok.type
        if kind == "IDENT" and prev_type not in ("DOT", "ARROW"):
            word = tok.value
            if word in UNSUPPORTED_KEYWORDS:
                raise error(f"'{word}' is not supported in traces (the trace language is a "
                            "C subset without it)", _tok_span(tok, name))
            retype = is_type_word(word)
            if not retype and prev_type == "LPAR":
                end = stars_then(0)
                retype = end > 0 and have(end + 1) and buf[end].type == "RPAR"
            elif not retype and prev_type in _STMT_START:
                end = stars_then(0)
                retype = (end > 0 and have(end + 2) and buf[end].type == "IDENT"
                          and buf[end + 1].type in _DECL_FOLLOW)
            if retype:
                tok = Token.new_borrow_pos("TYPENAME", word, tok)
        elif (kind in _RUN_START and opens and opens[-1].type == "LBRACE"
              and prev_type in ("LBRACE", "COMMA")):
            run = _number_run(tok, buf, have)
            if run is not None:
                tok = run
        elif kind in _OPENERS:
            if len(opens) >= MAX_NESTING:
                what = "braces" if kind == "LBRACE" else "expression"
                raise error(f"{what} nested too deeply (more than {MAX_NESTING} levels)",
                            _tok_span(tok, name))
            opens.append(tok)
        elif kind in _CLOSERS:
            # A closer without its opener: the grammar is bracket-balanced, so the parser
            # is bound to stop at this very token; the message is kept for that moment
            # (a missing ';' on an earlier line still takes precedence there).
            if not opens:
                st.bad_closer = (tok, f"unmatched '{tok.value}'")
            elif opens[-1].value != _CLOSERS[kind]:
                top = opens[-1]
                st.bad_closer = (tok, f"'{tok.value}' does not match '{top.value}' opened "
                                      f"at {top.line}:{top.column}; expected "
                                      f"'{_OPENERS[top.type]}'")
            else:
                opens.pop()
        recent.append(tok)
        prev_type = tok.type
        yield tok


_RUN_START = frozenset({"NUMBER", "MINUS", "PLUS"})
_RUN_END = frozenset({"COMMA", "RBRACE"})


def _number_run(first: Token, buf: deque, have) -> Optional[Token]:
    """Collect ``[sign] NUMBER (, [sign] NUMBER)*`` brace-initializer elements.

    Called with ``first`` just after ``{`` or ``,`` inside braces; each element must be
    followed by ``,`` or ``}`` (anything else -- ``1 + 2``, ``f(x)`` -- is left to the
    grammar). In braces that are a block such a sequence cannot be valid anyway, so the
    parser still reports it. Returns a NUMBER_RUN token whose ``value`` is the list of
    ``(sign_token_or_None, number_token)``, or None when ``first`` starts no element."""
    elements = []

    def at(k):
        return first if k < 0 else (buf[k] if have(k + 1) else None)

    i = -1                       # index of the element's first token; -1 is `first`
    while True:
        t = at(i)
        sign = None
        if t is not None and t.type in ("MINUS", "PLUS"):
            sign = t
            i += 1
            t = at(i)
        if t is None or t.type != "NUMBER":
            break
        after = at(i + 1)
        if after is None or after.type not in _RUN_END:
            break
        elements.append((sign, t))
        if after.type == "RBRACE":
            break
        i += 2                   # past the number and its comma
    if not elements:
        return None
    # consume the tokens of the run from the buffer (all but `first`), commas included,
    # but not the separator/closer after the last element
    last = elements[-1][1]
    if last is not first:
        while buf.popleft() is not last:
            pass
    start = elements[0][0] or elements[0][1]
    run = Token("NUMBER_RUN", "", start.start_pos, start.line, start.column,
                last.end_line, last.end_column, last.end_pos)
    run.value = elements
    return run


class _PostLex(PostLex):
    # The error-marker and directive terminals are used by no grammar rule; lark keeps
    # them in the lexer only when the post-lexer asks for them.
    always_accept = ("HASH", "BACKSLASH_NL", "COMMENT_START", "QUOTE")

    def process(self, stream):
        st = _tls.state
        if st.line_offset:
            stream = _shift_lines(stream, st.line_offset)
        return _type_stage(directive_stage(stream, st.name), st)


def _shift_lines(stream, offset: int):
    """Move every token down by ``offset`` lines: a chunk's tokens get the line numbers
    they have in the whole file (columns are unchanged: chunks are whole lines)."""
    for tok in stream:
        tok.line += offset
        tok.end_line += offset
        yield tok


_LARK: Optional[Lark] = None
_LARK_LOCK = threading.Lock()


def grammar_text() -> str:
    """The text of ``trace.lark``: from the installed ``tracevm.grammars`` package, or from
    the work tree's top-level ``grammars/`` directory."""
    try:
        return resources.files("tracevm.grammars").joinpath("trace.lark").read_text("utf-8")
    except (ImportError, OSError, TypeError, ValueError):
        return (Path(__file__).resolve().parents[2] / "grammars" / "trace.lark").read_text(
            "utf-8")


def _table_cache(grammar: str) -> Optional[Path]:
    """Where the LALR tables of this grammar are kept between runs: the user's cache
    directory (``$XDG_CACHE_HOME/tracevm``, else ``~/.cache/tracevm``), named by lark's
    version and the grammar's hash; None when that directory cannot be written."""
    import hashlib
    import lark
    import os
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    d = Path(base) / "tracevm"
    try:
        d.mkdir(parents=True, exist_ok=True)
        if not os.access(d, os.W_OK):
            return None
    except OSError:
        return None
    digest = hashlib.sha256(grammar.encode("utf-8")).hexdigest()[:16]
    return d / f"trace-grammar-{lark.__version__}-{digest}.lark"


def get_lark() -> Lark:
    """The module's LALR parser. Building its tables takes longer than everything else a
    small trace needs, so they are built once and kept (:func:`_table_cache`; lark checks
    the grammar and options it was made from when it reads the file back). A new file is
    written under a temporary name and moved into place, so a process starting meanwhile
    never reads half a file."""
    global _LARK
    if _LARK is None:
        with _LARK_LOCK:
            if _LARK is None:
                g = grammar_text()
                opts = dict(parser="lalr", lexer="basic", propagate_positions=True,
                            maybe_placeholders=False, postlex=_PostLex())
                path = _table_cache(g)
                if path is not None and path.is_file():
                    _LARK = Lark(g, cache=str(path), **opts)
                elif path is not None:
                    import os
                    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
                    try:
                        _LARK = Lark(g, cache=str(tmp), **opts)
                        os.replace(tmp, path)
                    except OSError:
                        _LARK = _LARK or Lark(g, **opts)
                    finally:
                        if tmp.exists():
                            tmp.unlink()
                else:
                    _LARK = Lark(g, **opts)
    return _LARK


# ------------------------------------------------------------------ error messages

_TERMINAL_TEXT = {
    "IDENT": "identifier", "NUMBER": "number", "STRING": "string",
    "TYPENAME": "type name", "COMPOUND_ASSIGN": "compound assignment", "NUMBER_RUN": "number",
    "DEFINE": "'#define'", "DEFINE_NAME": "macro name", "DEFINE_END": "end of line",
    "INCLUDE": "'#include'", "$END": "end of file",
}
# Tokens that continue an expression; when several are expected they are listed as
# "operator" rather than one by one.
_OPERATORS = frozenset("""OROR ANDAND PIPE CARET AMP EQEQ NOTEQ LT LE GT GE SHL SHR PLUS
    MINUS STAR SLASH PERCENT QMARK EQUAL COMPOUND_ASSIGN INC DEC LSQB DOT""".split())
# Order of the expected list: closers and separators first (the usual fix), then the rest.
_FIRST = ["SEMICOLON", "RPAR", "RSQB", "RBRACE", "COMMA", "COLON", "LBRACE", "LPAR",
          "IDENT", "NUMBER", "STRING"]
_OPERAND_START = frozenset({"IDENT", "NUMBER", "STRING", "TYPENAME", "LPAR"})
# Tokens that can end an expression.
_ENDS_EXPRESSION = frozenset("IDENT NUMBER STRING RPAR RSQB INC DEC".split())
# Tokens that can start an expression; listed as "expression" when all are expected.
_EXPR_START = frozenset("IDENT NUMBER NUMBER_RUN STRING LPAR MINUS PLUS BANG TILDE AMP STAR INC DEC"
                        .split())


def _tok_span(tok: Token, name: str) -> Span:
    return Span(name, tok.line, tok.column, tok.end_line, tok.end_column)


def _after_span(tok: Token, name: str) -> Span:
    return Span(name, tok.end_line, tok.end_column, tok.end_line, tok.end_column + 1)


def _terminal_text(term: str) -> str:
    if term in _TERMINAL_TEXT:
        return _TERMINAL_TEXT[term]
    try:
        pattern = get_lark().get_terminal(term).pattern
    except KeyError:
        return term.lower()
    if pattern.type == "str":
        return f"'{pattern.value}'"
    return term.lower()


def _expected_text(accepts: set) -> str:
    terms = set(accepts)
    expression = operator = False
    if {"IDENT", "NUMBER", "STRING", "LPAR"} <= terms:
        terms -= _EXPR_START
        expression = True
    if len(terms & _OPERATORS) > 2:
        terms -= _OPERATORS
        operator = True
    order = {t: i for i, t in enumerate(_FIRST)}
    names = []
    for t in sorted(terms, key=lambda t: (order.get(t, len(order)), _terminal_text(t))):
        text = _terminal_text(t)
        if text not in names:
            names.append(text)
    if expression:
        names.append("an expression")
    if operator:
        names.append("operator")
    if len(names) > 10:
        names = names[:10] + ["..."]
    if not names:
        return ""
    if len(names) == 1:
        return f"expected {names[0]}"
    return "expected one of: " + ", ".join(names)


def _shown_token(tok: Token) -> str:
    if tok.type == "$END":
        return "end of file"
    if tok.type == DEFINE_END:
        return "end of #define line"
    if tok.type == INCLUDE:
        return "'#include'"
    if tok.type == "NUMBER_RUN":
        return f"'{tok.value[0][1]}'"
    text = str(tok.value)
    if len(text) > 32:
        text = text[:29] + "..."
    return f"'{text}'"


def _token_error(exc: UnexpectedToken, st: _ParseState) -> TraceError:
    name = st.name
    tok = exc.token
    try:
        accepts = set(exc.accepts or ())
    except Exception:  # the parser copy used to probe can fail on odd states
        accepts = set()
    if not accepts:
        accepts = set(exc.expected or ())
    recent = [t for t in st.recent if t is not tok]
    prev = recent[-1] if recent else None
    at_end = tok.type == "$END"
    if at_end or tok.line is None:
        where = _after_span(prev, name) if prev is not None else Span(name, 1, 1, 1, 2)
    else:
        where = _tok_span(tok, name)

    if (not at_end and tok.type in _OPERAND_START and len(recent) >= 3
            and [t.type for t in recent[-3:]] == ["LPAR", "IDENT", "RPAR"]
            and recent[-1].line == tok.line):
        # `(Foo) x` where Foo is not a known type: C reads `(Foo)` as an expression.
        word = recent[-2].value
        return error(f"unexpected {_shown_token(tok)} after '({word})': '{word}' is not a "
                     "known type name, so this is not a cast", where,
                     (f"known type names: C types, Win32/D3D typedefs such as DWORD and "
                      f"D3DCOLOR, GL typedefs GLfloat, GLenum, ...; write '({word}*)' "
                      f"for a pointer cast to any type",))
    # A missing ';': one would be accepted here and we are not at the start of a
    # statement (where ';' is the empty statement and a number could start one).
    line_break = prev is not None and (at_end or tok.line > prev.end_line)
    missing_semicolon = "SEMICOLON" in accepts and "NUMBER" not in accepts
    if st.bad_closer is not None and st.bad_closer[0] is tok and not (
            missing_semicolon and line_break):
        return error(st.bad_closer[1], where)
    if missing_semicolon:
        msg = ("expected ';' after expression" if prev is not None
               and prev.type in _ENDS_EXPRESSION else "expected ';'")
        if line_break:
            # The statement ended on an earlier line: the fix belongs there.
            where = _after_span(prev, name)
        return error(msg, where)
    if at_end:
        if st.opens:
            top = st.opens[-1]
            return error(f"unexpected end of file; unbalanced '{top.value}' opened at "
                         f"{top.line}:{top.column}", where)
        expected = _expected_text(accepts)
        return error("unexpected end of file" + (f"; {expected}" if expected else ""), where)
    if tok.type == "SEMICOLON" and accepts == {"LBRACE"}:
        return error("expected '{' to begin the function body (declarations of functions "
                     "without a body are not supported)", where)
    expected = _expected_text(accepts)
    return error(f"unexpected {_shown_token(tok)}" + (f"; {expected}" if expected else ""),
                 where)


def _char_error(exc: UnexpectedCharacters, text: str, name: str) -> TraceError:
    pos = exc.pos_in_stream
    ch = text[pos] if pos is not None and 0 <= pos < len(text) else ""
    span = Span(name, exc.line, exc.column, exc.line, exc.column + 1)
    if ch == "'":
        return error("character literals are not supported; use the character's number",
                     span)
    if ch == "":
        return error("invalid input", span)
    return error(f"invalid character {ch!r}", span)


def _lark_parse(src: Source, line_offset: int = 0) -> Tree:
    st = _ParseState(src.name, line_offset)
    old = getattr(_tls, "state", None)
    _tls.state = st
    try:
        return get_lark().parse(src.text)
    except UnexpectedCharacters as exc:
        exc.line += line_offset
        raise _char_error(exc, src.text, src.name) from None
    except UnexpectedToken as exc:
        raise _token_error(exc, st) from None
    except UnexpectedInput as exc:  # pragma: no cover - other lark input errors
        line = getattr(exc, "line", 1) or 1
        col = getattr(exc, "column", 1) or 1
        raise error("syntax error", Span(src.name, line, col, line, col + 1)) from None
    finally:
        _tls.state = old


# ------------------------------------------------------------------ literals

_HEX_INT = re.compile(r"0[xX]([0-9a-fA-F]+)([A-Za-z]*)\Z")
_DEC_INT = re.compile(r"([0-9]+)([A-Za-z]*)\Z")
_FLOAT = re.compile(r"((?:[0-9]*\.[0-9]+|[0-9]+\.)(?:[eE][+-]?[0-9]+)?"
                    r"|[0-9]+[eE][+-]?[0-9]+)([A-Za-z]*)\Z")
# C11 6.4.4.1: u, l, ll in either order, u/U and l/L any case, but ll not lL.
_INT_SUFFIX = re.compile(r"(?:[uU](?:ll|LL|[lL])?|(?:ll|LL|[lL])[uU]?)?\Z")
_FLOAT_SUFFIX = re.compile(r"[fFlL]?\Z")


def _clip(text: str, limit: int = 40) -> str:
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _int_in_range(value: int, text: str, span: Span) -> int:
    # C11 6.4.4.1p6: a constant no integer type can hold is an error; the widest type of
    # the era's compilers is the 64-bit unsigned one.
    if value >= 1 << 64:
        raise error(f"integer constant '{_clip(text)}' is too large", span)
    return value


# The two commonest forms, decided by one expression each before the general rules below
# (the same values: a plain decimal float is float(text), a plain decimal integer int(text)).
_PLAIN_FLOAT = re.compile(r"(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\Z")
_PLAIN_INT = re.compile(r"(?:[1-9][0-9]{0,17}|0)\Z")


def parse_number(text: str, span: Span) -> Union[int, float]:
    """The value of a C number literal (C11 6.4.4.1 integers, 6.4.4.2 floats)."""
    if _PLAIN_INT.match(text):
        return int(text)
    if _PLAIN_FLOAT.match(text):
        value = float(text)
        if not math.isinf(value):
            return value
    m = _HEX_INT.match(text)
    if m:
        if not _INT_SUFFIX.match(m.group(2)):
            raise error(f"invalid suffix '{m.group(2)}' on integer constant '{_clip(text)}'", span)
        return _int_in_range(int(m.group(1), 16), text, span)
    m = _DEC_INT.match(text)
    if m:
        digits, suffix = m.groups()
        if suffix[:1] in ("e", "E"):
            raise error(f"invalid number literal '{_clip(text)}': exponent has no digits", span)
        if not _INT_SUFFIX.match(suffix):
            raise error(f"invalid suffix '{suffix}' on integer constant '{_clip(text)}'", span)
        if len(digits) > 1 and digits[0] == "0":
            # A leading 0 makes an octal constant (C11 6.4.4.1), as period C code meant it.
            bad = next((d for d in digits if d in "89"), None)
            if bad is not None:
                raise error(f"invalid digit '{bad}' in octal constant '{_clip(text)}'", span)
            base = 8
        else:
            base = 10
        if len(digits.lstrip("0")) > 25:   # also keeps int() clear of its digit limit
            return _int_in_range(1 << 64, text, span)
        return _int_in_range(int(digits, base), text, span)
    m = _FLOAT.match(text)
    if m:
        core, suffix = m.groups()
        if not _FLOAT_SUFFIX.match(suffix):
            raise error(f"invalid suffix '{suffix}' on floating constant '{_clip(text)}'", span)
        value = float(core)
        if math.isinf(value):
            raise error(f"floating constant '{_clip(text)}' is out of range", span)
        return value
    raise error(f"invalid number literal '{_clip(text)}'", span)


_SIMPLE_ESCAPES = {"n": "\n", "t": "\t", "r": "\r", "\\": "\\", '"': '"', "'": "'",
                   "?": "?", "a": "\a", "b": "\b", "f": "\f", "v": "\v"}
_ESCAPE = re.compile(r"\\(?:([0-7]{1,3})|x([0-9a-fA-F]+)|u([0-9a-fA-F]{4})"
                     r"|U([0-9a-fA-F]{8})|(.))")


def unescape_string(tok: Token, name: str) -> str:
    """The value of one string literal token (C11 6.4.4.4 escapes)."""
    body = tok.value[1:-1]
    if "\\" not in body:
        return body
    out = []
    last = 0
    for m in _ESCAPE.finditer(body):
        out.append(body[last:m.start()])
        last = m.end()
        octal, hexa, u4, u8, other = m.groups()
        col = tok.column + 1 + m.start()
        if octal is not None:
            out.append(chr(int(octal, 8)))
        elif hexa is not None or u4 is not None or u8 is not None:
            code = int(hexa or u4 or u8, 16)
            if code > 0x10FFFF or 0xD800 <= code <= 0xDFFF:
                raise error(f"escape sequence '{m.group(0)}' is out of range",
                            Span(name, tok.line, col, tok.line, col + len(m.group(0))))
            out.append(chr(code))
        elif other in _SIMPLE_ESCAPES:
            out.append(_SIMPLE_ESCAPES[other])
        else:
            raise error(f"unknown escape sequence '\\{other}' (write '\\\\' for a backslash)",
                        Span(name, tok.line, col, tok.line, col + 2))
    out.append(body[last:])
    return "".join(out)


# ------------------------------------------------------------------ tree -> AST


@dataclass
class _Words:
    """The words of a decl_head (type words, possibly ending with the declared name)."""

    tokens: list


@dataclass
class _TypedName:
    words: list          # type-word tokens
    stars: int
    name: Optional[Token]
    span: Span


@dataclass
class _Dim:
    expr: Optional[ast.Expr]


@dataclass
class _Param:
    typed: _TypedName
    is_array: bool
    span: Span


@dataclass
class _ForHead:
    init: Optional[ast.Node]
    cond: Optional[ast.Expr]
    step: Optional[ast.Expr]


@dataclass
class _Included:
    items: list


def _type_string(words: list, stars: int, keep_const: bool) -> str:
    kept = [w.value for w in words if keep_const or w.value != "const"]
    return " ".join(kept) + "*" * stars


class _Builder:
    """Turns one file's lark tree into AST items; handles its ``#include`` lines."""

    def __init__(self, src: Source, ctx: IncludeContext, full: bool = False):
        self.src = src
        self.name = src.name
        self.ctx = ctx
        self.full = full        # include files through the reference parser too
        self.big_lists: dict = {}   # (line, column) of a '{' -> its values (fastparse)

    # -------------------------------------------------------------- walk
    def build(self, root: Tree) -> list:
        """Post-order walk with an explicit stack; returns the file's items."""
        stack = [(root, iter(root.children), [], [0])]
        while True:
            tree, children, values, height = stack[-1]
            for child in children:
                if isinstance(child, Tree):
                    stack.append((child, iter(child.children), [], [0]))
                    break
                values.append(child)
            else:
                stack.pop()
                h = height[0] + 1
                meta = tree.meta
                if h > MAX_NESTING:
                    raise error(f"expression nested too deeply (more than {MAX_NESTING} "
                                "levels)", self._span(meta))
                value = getattr(self, "_" + tree.data)(meta, values)
                if not stack:
                    return value
                parent = stack[-1]
                parent[2].append(value)
                if h > parent[3][0]:
                    parent[3][0] = h

    def _span(self, meta) -> Span:
        if getattr(meta, "empty", True):
            return Span(self.name, 1, 1, 1, 1)
        return Span(self.name, meta.line, meta.column, meta.end_line, meta.end_column)

    def _tspan(self, tok: Token) -> Span:
        return _tok_span(tok, self.name)

    # -------------------------------------------------------------- items
    def _items(self, values: list, top_level: bool) -> list:
        items = []
        for v in values:
            if isinstance(v, _Included):
                new = v.items
            else:
                new = [v]
            for item in new:
                if not top_level and isinstance(item, ast.FunctionDef):
                    raise error("function definitions are only allowed at top level",
                                item.name_span)
            items.extend(new)
        return items

    def _start(self, meta, values):
        return self._items(values, top_level=True)

    def _block(self, meta, values):
        return ast.Block(self._span(meta), tuple(self._items(values, top_level=False)))

    def _define_stmt(self, meta, values):
        name_tok = values[1]
        value = values[2] if len(values) == 4 else None
        return ast.Define(self._span(meta), name_tok.value, value)

    def _include_stmt(self, meta, values):
        tok = values[0]
        span = self._tspan(tok)
        src = open_include(self.ctx, self.src, tok.value, span)
        self.ctx.note_file(src.name)
        parse = _parse_source_full if self.full else _parse_source
        return _Included(parse(src, self.ctx))

    # -------------------------------------------------------------- declarations
    def _decl_head(self, meta, values):
        if isinstance(values[0], _Words):
            return _Words(values[0].tokens + values[1:])
        return _Words(list(values))

    def _typed_name(self, meta, values):
        words = values[0].tokens
        stars = sum(1 for v in values[1:] if isinstance(v, Token) and v.type == "STAR")
        if stars:
            name = values[-1]
            type_words = list(words)
        elif words[-1].type == "IDENT":
            name = words[-1]
            type_words = list(words[:-1])
        else:
            name = None
            type_words = list(words)
        seq = list(words) + ([name] if stars else [])
        for before, word in zip(seq, seq[1:]):
            # `DWORD a` then `b = 2;` on the next line would otherwise read as one
            # declaration of type "DWORD a": a word on a new line after an identifier
            # is taken as a missing ';'.
            if word.line > before.end_line and before.type == "IDENT":
                raise error("expected ';'", _after_span(before, self.name))
        return _TypedName(type_words, stars, name, self._span(meta))

    def _type_check(self, typed: _TypedName, what: str):
        if typed.name is None:
            last = typed.words[-1]
            raise error(f"expected a name for this {what} after type '{last.value}'",
                        _after_span(last, self.name))
        if not [w for w in typed.words if w.value != "const"]:
            raise error(f"expected a type name before '{typed.name.value}'",
                        self._tspan(typed.name))

    def _make_declarator(self, meta, name_tok, stars, values):
        dims = tuple(v.expr for v in values if isinstance(v, _Dim))
        inits = [v for v in values if not isinstance(v, (_Dim, Token))]
        init = inits[0] if inits else None
        end = self._span(meta)
        span = Span(self.name, name_tok.line, name_tok.column, end.end_line, end.end_col)
        return ast.Declarator(span, name_tok.value, dims, init, pointer=stars > 0)

    def _first_declarator(self, meta, values):
        typed = values[0]
        self._type_check(typed, "declaration")
        rest = [v for v in values[1:] if not (isinstance(v, Token) and v.type == "EQUAL")]
        return typed, self._make_declarator(meta, typed.name, typed.stars, rest)

    def _declarator(self, meta, values):
        stars = sum(1 for v in values if isinstance(v, Token) and v.type == "STAR")
        name_tok = next(v for v in values if isinstance(v, Token) and v.type == "IDENT")
        rest = [v for v in values if not isinstance(v, Token)]
        return self._make_declarator(meta, name_tok, stars, rest)

    def _declaration(self, meta, values):
        typed, first = values[0]
        decls = (first,) + tuple(values[1:])
        const = any(w.value == "const" for w in typed.words)
        return ast.Decl(self._span(meta), _type_string(typed.words, typed.stars, False),
                        decls, const=const)

    def _dim(self, meta, values):
        return _Dim(values[0] if values else None)

    def _init_list(self, meta, values):
        big = self.big_lists.get((meta.line, meta.column)) if self.big_lists else None
        if big is not None:
            # the fast front end read this list's text itself (numlist.parse_body) and
            # handed the parser a placeholder of the same length
            return ast.NumberList(self._span(meta), big)
        if len(values) == 1 and isinstance(values[0], Token) and values[0].type == "NUMBER_RUN":
            arr = numlist.values_of_run(
                [(-v if sign is not None and sign.value == "-" else v)
                 for sign, v in ((sg, parse_number(num.value, self._tspan(num)))
                                 for sg, num in values[0].value)])
            if arr is not None:
                return ast.NumberList(self._span(meta), arr)
        out = []
        for v in values:
            if isinstance(v, Token) and v.type == "NUMBER_RUN":
                for sign, num in v.value:
                    node = ast.Num(self._tspan(num), parse_number(num.value, self._tspan(num)),
                                   num.value)
                    if sign is not None:
                        node = ast.Unary(Span(self.name, sign.line, sign.column, num.end_line,
                                              num.end_column), sign.value, node)
                    out.append(node)
            else:
                out.append(v)
        return ast.InitList(self._span(meta), tuple(out))

    # -------------------------------------------------------------- functions
    def _param(self, meta, values):
        return _Param(values[0], any(isinstance(v, _Dim) for v in values[1:]),
                      self._span(meta))

    def _params(self, meta, values):
        return list(values)

    def _function_def(self, meta, values):
        typed = values[0]
        self._type_check(typed, "function")
        params = values[1] if len(values) == 3 else []
        body = values[-1]
        if (len(params) == 1 and params[0].typed.name is None and not params[0].is_array
                and params[0].typed.stars == 0
                and [w.value for w in params[0].typed.words] == ["void"]):
            params = []          # `Name(void)`: no parameters (C11 6.7.6.3)
        out = []
        for p in params:
            self._type_check(p.typed, "parameter")
            out.append(ast.Param(p.span, _type_string(p.typed.words, p.typed.stars, True),
                                 p.typed.name.value, p.is_array))
        return ast.FunctionDef(self._span(meta), _type_string(typed.words, typed.stars, True),
                               typed.name.value, tuple(out), body, self._tspan(typed.name))

    # -------------------------------------------------------------- statements
    def _expr_stmt(self, meta, values):
        return ast.ExprStmt(self._span(meta), values[0])

    def _empty_stmt(self, meta, values):
        return ast.Empty(self._span(meta))

    def _return_stmt(self, meta, values):
        return ast.Return(self._span(meta), values[0] if values else None)

    def _if_head(self, meta, values):
        return values[0]

    _while_head = _if_head

    def _if_stmt(self, meta, values):
        other = values[2] if len(values) == 3 else None
        return ast.If(self._span(meta), values[0], values[1], other)

    def _while_stmt(self, meta, values):
        return ast.While(self._span(meta), values[0], values[1])

    def _for_init(self, meta, values):
        if not values:
            return None
        if isinstance(values[0], ast.Decl):
            return values[0]
        return ast.ExprStmt(self._span(meta), values[0])

    def _for_cond(self, meta, values):
        return values[0] if values else None

    _for_step = _for_cond

    def _for_head(self, meta, values):
        return _ForHead(*values)

    def _for_stmt(self, meta, values):
        head = values[0]
        return ast.For(self._span(meta), head.init, head.cond, head.step, values[1])

    # -------------------------------------------------------------- expressions
    def _assign(self, meta, values):
        target, op, value = values
        return ast.Assign(self._span(meta), op.value, target, value)

    def _ternary(self, meta, values):
        return ast.Ternary(self._span(meta), *values)

    def _binary(self, meta, values):
        left, op, right = values
        return ast.Binary(self._span(meta), op.value, left, right)

    def _type_spec(self, meta, values):
        words = values[0].tokens
        stars = sum(1 for v in values[1:] if isinstance(v, Token))
        return _type_string(words, stars, True)

    def _cast(self, meta, values):
        return ast.Cast(self._span(meta), values[0], values[1])

    def _unary(self, meta, values):
        op, operand = values
        span = self._span(meta)
        if op.value == "&":
            return ast.AddrOf(span, operand)
        if op.value == "*":
            return ast.Deref(span, operand)
        return ast.Unary(span, op.value, operand)

    def _prefix_incdec(self, meta, values):
        return ast.IncDec(self._span(meta), values[0].value, values[1], True)

    def _postfix_incdec(self, meta, values):
        return ast.IncDec(self._span(meta), values[1].value, values[0], False)

    def _index(self, meta, values):
        return ast.Index(self._span(meta), values[0], values[1])

    def _member(self, meta, values):
        return ast.Member(self._span(meta), values[0], values[1].value)

    def _args(self, meta, values):
        return tuple(values)

    def _call(self, meta, values):
        name = values[0]
        args = values[1] if len(values) > 1 else ()
        return ast.Call(self._span(meta), name.value, args, self._tspan(name))

    def _method_call(self, meta, values):
        receiver, method = values[0], values[1]
        args = values[2] if len(values) > 2 else ()
        return ast.MethodCall(self._span(meta), receiver.value, method.value, args,
                              self._tspan(method))

    def _name(self, meta, values):
        return ast.Name(self._span(meta), values[0].value)

    def _number(self, meta, values):
        tok = values[0]
        return ast.Num(self._span(meta), parse_number(tok.value, self._tspan(tok)), tok.value)

    def _string(self, meta, values):
        return ast.Str(self._span(meta), "".join(unescape_string(t, self.name) for t in values))


# ------------------------------------------------------------------ entry points


def _parse_source(src: Source, ctx: IncludeContext) -> list:
    """Parse one source (and, through the builder, what it includes) into items, with the
    fast front end (:mod:`tracevm.syntax.fastparse`)."""
    from .fastparse import iter_items
    return list(iter_items(src, ctx))


def _parse_source_full(src: Source, ctx: IncludeContext) -> list:
    """The reference: the whole source through the LALR parser, then the builder (what
    :mod:`fastparse` must agree with; tests/test_fastparse.py)."""
    ctx.chain.append(src.path)
    ctx.chain_names.append(src.name)
    try:
        tree = _lark_parse(src)
        return _Builder(src, ctx, full=True).build(tree)
    finally:
        ctx.chain.pop()
        ctx.chain_names.pop()


class BuildError(Exception):
    """A :class:`TraceError` raised while building a chunk's nodes (after its syntax was
    accepted): the fast front end reports it only if the rest of the file has no syntax
    error, as the whole-file parser would."""

    def __init__(self, error: TraceError):
        super().__init__(str(error))
        self.error = error


def parse_chunk(src: Source, ctx: IncludeContext, line_offset: int,
                big_lists: Optional[dict] = None) -> list:
    """The items of ``src.text``, a run of whole items whose first line is line
    ``line_offset + 1`` of the file ``src.name``. Syntax errors raise
    :class:`TraceError`; errors of the build (literals, includes) :class:`BuildError`.
    ``big_lists``: (line, column) of a ``{`` whose number list the caller replaced by a
    placeholder of the same length -> the list's values."""
    tree = _lark_parse(src, line_offset)
    try:
        b = _Builder(src, ctx)
        if big_lists:
            b.big_lists = big_lists
        return b.build(tree)
    except TraceError as exc:
        raise BuildError(exc) from None


def syntax_only(src: Source, line_offset: int) -> None:
    """Parse ``src`` (a chunk, as :func:`parse_chunk`) for its syntax errors only."""
    _lark_parse(src, line_offset)


def _program(src: Source, ctx: IncludeContext, full: bool = False) -> ast.Program:
    ctx.note_file(src.name)
    items = (_parse_source_full if full else _parse_source)(src, ctx)
    lines = src.text.split("\n")
    span = Span(src.name, 1, 1, len(lines), len(lines[-1]) + 1)
    return ast.Program(span, tuple(items), tuple(ctx.files))


def parse_text(text: str, filename: str = "<string>", *, base_dir: Path | None = None,
               max_include_depth: int = 32, full: bool = False) -> ast.Program:
    """Parse trace ``text`` named ``filename``; ``#include`` resolves against ``base_dir``
    (default: the directory of ``filename``, or the current directory for ``<...>``).
    ``full``: through the whole-file LALR parser only (the reference the fast front end is
    tested against) instead of :mod:`fastparse`."""
    filename = str(filename)
    if base_dir is None:
        base_dir = Path.cwd() if filename.startswith("<") else Path(filename).parent
    if isinstance(text, (bytes, bytearray)):
        text = load_bytes(bytes(text), filename)
    else:
        text = prepare_text(str(text), filename)
    src = Source(filename, text, Path(base_dir), None)
    return _program(src, IncludeContext(max_depth=max_include_depth), full)


def parse_text_full(text, filename: str = "<string>", **kw) -> ast.Program:
    """:func:`parse_text` with ``full=True``."""
    return parse_text(text, filename, full=True, **kw)


def parse_file(path: str | Path) -> ast.Program:
    """Read and parse the trace file ``path``."""
    src = read_source(path)
    return _program(src, IncludeContext())


def read_source(path: str | Path, max_size: Optional[int] = None) -> Source:
    """The trace file ``path`` as a :class:`Source` (decoded and registered for carets);
    a file that cannot be read, or is larger than ``max_size`` bytes, is a
    :class:`TraceError`."""
    name = str(path)
    p = Path(path)
    if max_size is not None:
        try:
            size = p.stat().st_size
        except OSError:
            size = 0
        if size > max_size:
            raise error(f"{name}: the trace is {size / 2**20:,.0f} MiB, more than the "
                        f"{max_size / 2**20:,.0f} MiB a run reads (its text is held while it "
                        f"runs); raise the limit with --max-trace-size")
    try:
        data = inputs.read_bytes(p)
        resolved = inputs.resolve(p)
    except FileNotFoundError:
        raise error(f"cannot open trace file '{name}': no such file") from None
    except IsADirectoryError:
        raise error(f"cannot open trace file '{name}': it is a directory") from None
    except (OSError, ValueError, RuntimeError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise error(f"cannot open trace file '{name}': {reason}") from None
    text = load_bytes(data, name)
    return Source(name, text, resolved.parent, resolved)
