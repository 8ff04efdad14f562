"""Call sets: which executed calls a tool looks at.

The syntax follows apitrace's ``--calls=CALLSET`` (apitrace README, "Call sets"), over
tracevm's call numbers (every executed API call counted from 0, loops and display-list
replays included):

=================  ================================================================
``10``             call 10
``1,2,4`` / ``"1 2 4"``  a list (commas or whitespace)
``0-100``          calls 0 to 100 inclusive
``0-100/2``        every second call from 0: 0, 2, 4, ... 100
``5-``             call 5 and everything after it
``*``              every call
``0-1000/draw``    the draw calls among calls 0..1000 (``/draw`` works on any range, ``*/draw``)
``draw``           every draw call
``frame``          every call that ends a frame (Present, Flip, SwapBuffers, tvPresent)
``0-500/frame``    the frame ends among calls 0..500
``@file.txt``      read the set from a file, same syntax; ``#`` starts a comment
=================  ================================================================

A call is a *draw* if the device handed the pipeline a DrawCall for it (the observer's
``on_draw``), or, when only the name is known, if its name is one of :data:`DRAW_NAMES`.
"""
from __future__ import annotations

from dataclasses import dataclass
import os
import re
from typing import Iterable, Optional

#: calls that end a frame (contract §1/§3/§4/§5)
FRAME_END_NAMES = frozenset({"Present", "Flip", "SwapBuffers", "glutSwapBuffers", "tvPresent"})

#: calls that draw (D3D device methods and GL entry points; glCallList may draw too but is
#: decided by the observer's on_draw)
DRAW_NAMES = frozenset({
    "DrawPrimitive", "DrawIndexedPrimitive", "DrawPrimitiveVB", "DrawIndexedPrimitiveVB",
    "glEnd", "glDrawArrays", "glDrawElements", "glDrawRangeElements", "glArrayElement",
})

_KINDS = ("draw", "frame")


class CallSetError(ValueError):
    """A malformed call set; the message names the offending part."""


@dataclass(frozen=True)
class CallRange:
    """``start..stop`` inclusive (``stop`` None = open), every ``step``-th call, optionally
    only calls of ``kind`` (``"draw"`` or ``"frame"``)."""

    start: int = 0
    stop: Optional[int] = None
    step: int = 1
    kind: Optional[str] = None

    def contains(self, call_no: int, kinds: frozenset = frozenset()) -> bool:
        if call_no < self.start or (self.stop is not None and call_no > self.stop):
            return False
        if (call_no - self.start) % self.step:
            return False
        return self.kind is None or self.kind in kinds


class CallSet:
    """A union of :class:`CallRange`. ``CallSet.parse("0-100/draw")``; ``cs.contains(12,
    kinds={"draw"})``. An empty call set (``CallSet([])``) contains nothing."""

    def __init__(self, ranges: Iterable[CallRange], text: str = ""):
        self.ranges = tuple(ranges)
        self.text = text

    def __repr__(self) -> str:
        return f"CallSet({self.text!r})"

    @classmethod
    def all(cls) -> "CallSet":
        return cls([CallRange()], "*")

    @classmethod
    def parse(cls, text: str, base_dir: str = ".", _depth: int = 0) -> "CallSet":
        """Parse a call set. ``@file`` paths are relative to ``base_dir``."""
        if _depth > 8:
            raise CallSetError("call set files nest too deeply")
        ranges: list = []
        for tok in re.split(r"[,\s;]+", text.strip()):
            if not tok:
                continue
            if tok.startswith("@"):
                path = os.path.join(base_dir, tok[1:])
                try:
                    with open(path, encoding="utf-8") as f:
                        body = "\n".join(line.split("#", 1)[0] for line in f)
                except OSError as e:
                    raise CallSetError(f"cannot read call set file {path!r}: {e.strerror}") from None
                ranges.extend(cls.parse(body, os.path.dirname(path) or ".", _depth + 1).ranges)
                continue
            ranges.append(_parse_range(tok))
        return cls(ranges, text.strip())

    def contains(self, call_no: int, kinds: Iterable[str] = ()) -> bool:
        """True if call ``call_no`` is selected; ``kinds`` says what the call is
        (``{"draw"}``, ``{"frame"}`` or empty)."""
        k = frozenset(kinds)
        return any(r.contains(call_no, k) for r in self.ranges)

    def __contains__(self, call_no: int) -> bool:
        return self.contains(call_no)

    def contains_call(self, call_no: int, name: str, is_draw: Optional[bool] = None) -> bool:
        """Like :meth:`contains`, deciding the kinds from the call's name (and ``is_draw``
        when the caller knows better than the name, e.g. a glCallList that drew)."""
        return self.contains(call_no, call_kinds(name, is_draw))

    def selects_frame_end(self, call_no: int) -> bool:
        """True if a ``frame`` range (``frame``, ``N-M/frame``) selects the frame that ends
        at ``call_no``. Frame ends come from the observer's ``on_frame``, since a
        ``tvPresent`` is a host call and never reaches ``on_call``."""
        return any(r.kind == "frame" and r.contains(call_no, frozenset({"frame"}))
                   for r in self.ranges)

    @property
    def last(self) -> Optional[int]:
        """The largest call number the set can select (None if open-ended)."""
        stops = [r.stop for r in self.ranges]
        if not stops or any(s is None for s in stops):
            return None
        return max(stops)


def call_kinds(name: str, is_draw: Optional[bool] = None) -> frozenset:
    """The kinds of a call by its name: ``{"draw"}``, ``{"frame"}`` or empty."""
    base = name.rsplit("->", 1)[-1]
    kinds = set()
    if is_draw if is_draw is not None else base in DRAW_NAMES:
        kinds.add("draw")
    if base in FRAME_END_NAMES:
        kinds.add("frame")
    return frozenset(kinds)


_RANGE = re.compile(r"^(?:(\*)|(\d+)(?:(-)(\d*))?)(?:/(\w+))?$")


def _parse_range(tok: str) -> CallRange:
    if tok in _KINDS:
        return CallRange(kind=tok)
    m = _RANGE.match(tok)
    if not m:
        raise CallSetError(f"bad call set element {tok!r} (expected N, N-M, N-M/STEP, "
                           f"N-M/draw, N-M/frame, *, draw, frame or @file)")
    star, start, dash, stop, freq = m.groups()
    lo = 0 if star else int(start)
    if star:
        hi = None
    elif dash:
        hi = int(stop) if stop else None
    else:
        hi = lo
    if hi is not None and hi < lo:
        raise CallSetError(f"bad call range {tok!r}: {hi} is before {lo}")
    step, kind = 1, None
    if freq is not None:
        if freq.isdigit():
            step = int(freq)
            if step < 1:
                raise CallSetError(f"bad call range {tok!r}: step must be at least 1")
        elif freq in _KINDS:
            kind = freq
        else:
            raise CallSetError(f"bad call range {tok!r}: unknown frequency {freq!r} "
                               f"(a number, 'draw' or 'frame')")
    return CallRange(lo, hi, step, kind)


class SnapshotWriter:
    """Observer for ``run --snapshot CALLSET DIR``: writes the colour buffer after every
    selected call as ``DIR/call_NNNNNN.png`` (apitrace's dump-images names images by call
    number too), and each frame a ``frame`` range selects as ``DIR/frame_NNNN.png``:
    opaque RGB, as the screen showed it, or RGBA with ``alpha``. ``written`` lists the
    paths in order."""

    def __init__(self, callset: CallSet, out_dir: str, alpha: bool = False):
        self.callset = callset
        self.alpha = alpha
        self.out_dir = out_dir
        self.written: list = []
        self._draw_call: Optional[int] = None
        os.makedirs(out_dir, exist_ok=True)

    def _save(self, name, img):
        from ..output import write_image  # local: keeps the call-set parser import-light

        path = os.path.join(self.out_dir, name)
        write_image(path, img, alpha=self.alpha)
        self.written.append(path)

    def on_draw(self, call_no, draw, device):
        self._draw_call = call_no

    def on_frame(self, frame_no, call_no, image):
        if self.callset.selects_frame_end(call_no):
            self._save(f"frame_{frame_no:04d}.png", image)

    def on_call(self, call_no, name, args, span, device):
        is_draw = self._draw_call == call_no or None
        # frame ranges are served by on_frame (tvPresent never comes through here)
        kinds = call_kinds(name, is_draw) - {"frame"}
        if self.callset.contains(call_no, kinds):
            self._save(f"call_{call_no:06d}.png", device.backend.read())
