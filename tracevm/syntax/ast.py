"""The trace AST: frozen dataclasses, every node with its source :class:`~tracevm.errors.Span`.

The grammar (``grammars/trace.lark``) is turned into these nodes by
:mod:`tracevm.syntax.parser`. The static checker (:mod:`tracevm.check`) and the interpreter
(:mod:`tracevm.interp.interpreter`) walk them; neither sees lark trees.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Union

from ..errors import Span


@dataclass(frozen=True)
class Node:
    span: Span


# ---------------------------------------------------------------- expressions


@dataclass(frozen=True)
class Num(Node):
    """Integer or float literal. ``text`` is the literal as written (``0x10u``, ``1.0f``)."""

    value: Union[int, float]
    text: str


@dataclass(frozen=True)
class Str(Node):
    value: str


@dataclass(frozen=True)
class Name(Node):
    """An identifier: variable, constant, ``#define`` or API constant (``D3DTOP_MODULATE``).

    ``TRUE``, ``FALSE`` and ``NULL`` are Names too; the interpreter predefines them."""

    id: str


@dataclass(frozen=True)
class Unary(Node):
    """``op`` is one of ``- + ! ~``."""

    op: str
    operand: "Expr"


@dataclass(frozen=True)
class Binary(Node):
    """``op`` is one of ``|| && | ^ & == != < <= > >= << >> + - * / %``."""

    op: str
    left: "Expr"
    right: "Expr"


@dataclass(frozen=True)
class Ternary(Node):
    cond: "Expr"
    then: "Expr"
    other: "Expr"


@dataclass(frozen=True)
class Assign(Node):
    """``target op value`` where ``op`` is ``=`` or a compound ``+= -= *= /= %= &= |= ^= <<= >>=``."""

    op: str
    target: "Expr"
    value: "Expr"


@dataclass(frozen=True)
class IncDec(Node):
    """``x++``/``x--`` (``prefix=False``) or ``++x``/``--x`` (``prefix=True``)."""

    op: str  # "++" or "--"
    target: "Expr"
    prefix: bool


@dataclass(frozen=True)
class Call(Node):
    """A plain call ``name(args)``: API function, host ``tv*`` call, math or user function."""

    name: str
    args: tuple
    name_span: Span


@dataclass(frozen=True)
class MethodCall(Node):
    """``receiver->method(args)``; the receiver needs no declaration."""

    receiver: str
    method: str
    args: tuple
    method_span: Span


@dataclass(frozen=True)
class Index(Node):
    base: "Expr"
    index: "Expr"


@dataclass(frozen=True)
class Member(Node):
    """``base.field`` (records such as ``v.x`` in prologues)."""

    base: "Expr"
    field: str


@dataclass(frozen=True)
class AddrOf(Node):
    """``&operand``: passes a variable or array element by reference."""

    operand: "Expr"


@dataclass(frozen=True)
class Deref(Node):
    """``*operand``; ``*(DWORD*)&f`` reinterprets a float's bits (see interpreter)."""

    operand: "Expr"


@dataclass(frozen=True)
class Cast(Node):
    """``(type_name)operand``. ``type_name`` includes any ``*`` (``"DWORD*"``)."""

    type_name: str
    operand: "Expr"


@dataclass(frozen=True)
class InitList(Node):
    """A brace initializer ``{a, b, {c, d}}``."""

    items: tuple


@dataclass(frozen=True, eq=False)
class NumberList(Node):
    """A brace list of many plain number literals, kept as one array (``values``: (n,)
    int64 or float64) instead of a node per element: what ``{1, 2, ...}`` holds when
    :mod:`tracevm.syntax.numlist`'s rule applies (at least 64 elements, all integers or all
    floating). Evaluates like the :class:`InitList` of the same text."""

    values: object

    def __eq__(self, other):
        return (type(other) is NumberList and self.span == other.span
                and self.values.dtype == other.values.dtype
                and self.values.shape == other.values.shape
                and bool((self.values == other.values).all()))

    __hash__ = object.__hash__


Expr = Union[Num, Str, Name, Unary, Binary, Ternary, Assign, IncDec, Call, MethodCall,
             Index, Member, AddrOf, Deref, Cast, InitList, NumberList]


# ---------------------------------------------------------------- statements


@dataclass(frozen=True)
class Declarator(Node):
    """One declared name: ``name``, ``name[]``, ``name[N]`` (``dims`` holds ``None`` or an Expr
    per bracket pair), ``*name`` (``pointer``), with optional ``init``."""

    name: str
    dims: tuple
    init: Optional[Expr]
    pointer: bool = False


@dataclass(frozen=True)
class Decl(Node):
    """``[const] TYPE a [= x], b[N] = {...};`` -- the type name documents, the value decides."""

    type_name: str
    declarators: tuple
    const: bool = False


@dataclass(frozen=True)
class ExprStmt(Node):
    expr: Expr


@dataclass(frozen=True)
class Block(Node):
    body: tuple


@dataclass(frozen=True)
class If(Node):
    cond: Expr
    then: "Stmt"
    other: Optional["Stmt"]


@dataclass(frozen=True)
class For(Node):
    """``for (init; cond; step) body``; each of init/cond/step may be ``None``.
    ``init`` is a Decl or an ExprStmt."""

    init: Optional["Stmt"]
    cond: Optional[Expr]
    step: Optional[Expr]
    body: "Stmt"


@dataclass(frozen=True)
class While(Node):
    cond: Expr
    body: "Stmt"


@dataclass(frozen=True)
class Return(Node):
    value: Optional[Expr]


@dataclass(frozen=True)
class Empty(Node):
    """A lone ``;``."""


@dataclass(frozen=True)
class Define(Node):
    """``#define NAME EXPR`` (``value`` is ``None`` for a bare ``#define NAME``)."""

    name: str
    value: Optional[Expr]


Stmt = Union[Decl, ExprStmt, Block, If, For, While, Return, Empty, Define]


# ---------------------------------------------------------------- top level


@dataclass(frozen=True)
class Param(Node):
    type_name: str
    name: str
    is_array: bool = False


@dataclass(frozen=True)
class FunctionDef(Node):
    """``TYPE Name(TYPE a, ...) { ... }`` or ``TYPE Name(void) { ... }``."""

    ret_type: str
    name: str
    params: tuple
    body: Block
    name_span: Span


@dataclass(frozen=True)
class Program(Node):
    """A whole trace after ``#include`` expansion: statements and function definitions in
    source order (``items``). ``files`` lists every file read, the main one first."""

    items: tuple
    files: tuple = ()
