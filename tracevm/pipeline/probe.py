"""Pixel history: everything the pipeline did to one pixel.

A :class:`PixelProbe` is handed to :func:`tracevm.pipeline.render.draw`. For each batch of
fragments being shaded the rasterizer sets :attr:`PixelProbe.index` to the position of the
probed pixel's fragment in that batch (or None), so texturing and the combiner can record
their intermediate values with ``probe.record("texture", ...)`` / ``probe.record("stage",
...)``. The rasterizer and output merger record, in order: "fragment", "combiner_output",
"alpha_test", "depth_test", "blend", "write". When no probe is given nothing is recorded
and the hot path does no extra work.
"""
from __future__ import annotations

from typing import Optional

import numpy as np


def _plain(v):
    """numpy scalars/arrays -> Python floats/lists, so events print and compare simply."""
    if isinstance(v, np.ndarray):
        return [_plain(x) for x in v.tolist()] if v.ndim else v.item()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (list, tuple)):
        return type(v)(_plain(x) for x in v)
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


class PixelProbe:
    """History of screen pixel (x, y), top-left origin.

    events: list of dicts ``{"kind": ..., "draw": call_no, ...}`` in pipeline order.
    index: position of this pixel's fragment in the batch being shaded, or None.
    """

    def __init__(self, x: int, y: int):
        self.x = int(x)
        self.y = int(y)
        self.index: Optional[int] = None
        self.draw: int = 0
        self.events: list = []

    def record(self, kind: str, **data) -> None:
        ev = {"kind": kind, "draw": self.draw}
        for k, v in data.items():
            ev[k] = _plain(v)
        self.events.append(ev)

    # -- convenience queries --------------------------------------------------------------
    def of_kind(self, kind: str) -> list:
        return [e for e in self.events if e["kind"] == kind]

    def last_writer(self) -> Optional[int]:
        """call_no of the draw that last wrote the pixel's colour, or None."""
        w = self.of_kind("write")
        return w[-1]["draw"] if w else None

    def clear(self) -> None:
        self.events.clear()
        self.index = None
