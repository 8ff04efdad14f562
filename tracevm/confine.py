"""Confinement of the files a trace may read to one folder (``tracevm serve``).

A process that serves a folder sets its root once (:func:`set_root`); from then on
``#include`` (syntax/preprocess.py) and the host calls that read files (``tvImage``,
``tvLoadMesh``, device/host.py) refuse any path whose real location -- symlinks resolved --
lies outside that folder. With no root set (the command line) nothing is restricted.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

_ROOT: Optional[Path] = None


def set_root(root) -> None:
    """Confine file reads of this process to ``root`` (None lifts the restriction)."""
    global _ROOT
    _ROOT = None if root is None else Path(os.path.realpath(root))


def root() -> Optional[Path]:
    return _ROOT


def outside(path) -> bool:
    """True when a root is set and ``path`` (symlinks resolved) is not inside it."""
    if _ROOT is None:
        return False
    real = Path(os.path.realpath(path))
    return real != _ROOT and _ROOT not in real.parents
