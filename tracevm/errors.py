"""Source spans and diagnostics.

Every AST node carries a :class:`Span`; every problem found in a trace becomes a
:class:`Diagnostic` printed as ``FILE:LINE:COL: error: MESSAGE`` followed by the source
line and a caret under the column (contract §1, §6).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import difflib
from typing import Iterable, Optional


@dataclass(frozen=True)
class Span:
    """A region of a source file: 1-based line and column of its start and end."""

    file: str
    line: int
    col: int
    end_line: int = 0
    end_col: int = 0

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"


# Registry of source texts by file name, so a diagnostic can show its line without the
# caller having to carry the text around.
_SOURCES: dict[str, str] = {}


def register_source(name: str, text: str) -> None:
    """Remember ``text`` as the contents of file ``name`` for caret rendering."""
    _SOURCES[name] = text


def source_line(name: str, line: int) -> Optional[str]:
    text = _SOURCES.get(name)
    if text is None:
        return None
    lines = text.splitlines()
    if 1 <= line <= len(lines):
        return lines[line - 1]
    return None


@dataclass(frozen=True)
class Diagnostic:
    """One message about a trace. ``severity`` is ``"error"``, ``"warning"`` or ``"note"``."""

    severity: str
    message: str
    span: Optional[Span] = None
    notes: tuple = ()

    def format(self) -> str:
        """Render as ``FILE:LINE:COL: severity: message`` plus source line and caret."""
        if self.span is None:
            head = f"tracevm: {self.severity}: {self.message}"
            return head
        head = f"{self.span}: {self.severity}: {self.message}"
        out = [head]
        line = source_line(self.span.file, self.span.line)
        if line is not None:
            # Tabs are kept so the caret lines up in a terminal that expands them alike.
            shown = line.replace("\x00", " ")
            if len(shown) > 200:
                start = max(0, self.span.col - 100)
                shown = shown[start:start + 200]
                col = self.span.col - start
            else:
                col = self.span.col
            out.append(shown)
            prefix = "".join(ch if ch == "\t" else " " for ch in shown[: max(col - 1, 0)])
            width = 1
            if self.span.end_line == self.span.line and self.span.end_col > self.span.col:
                width = min(self.span.end_col - self.span.col, max(len(shown) - col + 1, 1))
            out.append(prefix + "^" + "~" * (width - 1))
        for note in self.notes:
            out.append(f"note: {note}")
        return "\n".join(out)

    def __str__(self) -> str:  # pragma: no cover - convenience
        return self.format()


class TraceError(Exception):
    """A problem that stops the trace: carries one or more diagnostics."""

    def __init__(self, diagnostics: Diagnostic | Iterable[Diagnostic]):
        if isinstance(diagnostics, Diagnostic):
            diagnostics = [diagnostics]
        self.diagnostics = list(diagnostics)
        super().__init__("\n".join(d.format() for d in self.diagnostics))


def error(message: str, span: Optional[Span] = None, notes: tuple = ()) -> TraceError:
    """Build a :class:`TraceError` holding one error diagnostic."""
    return TraceError(Diagnostic("error", message, span, notes))


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """Return ``" (did you mean 'X'?)"`` for the closest candidate, or ``""``."""
    cands = list(candidates)
    best = difflib.get_close_matches(name, cands, n=1, cutoff=0.75)
    if not best:
        upper = {c.upper(): c for c in cands}
        best = difflib.get_close_matches(name.upper(), list(upper), n=1, cutoff=0.75)
        best = [upper[b] for b in best]
    return f" (did you mean '{best[0]}'?)" if best else ""
