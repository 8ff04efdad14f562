"""Every file a run reads, and where it reads it from.

All reads of a trace's inputs -- the trace file, its ``#include`` files, the images of
``tvLoadTexture`` and the meshes of ``tvLoadMesh`` -- go through :func:`read_bytes` (or
:func:`exists`). Inside :func:`recording` each read is logged as an absolute, normalised
path; that log is what the result cache of ``tracevm test`` hashes (a run that reads the
same bytes renders the same picture), and what ``tracevm test --dask`` ships to a worker.

A recording may carry an *overlay*: a ``{absolute path: bytes}`` map read instead of the
disk, with relative paths taken against the overlay's own ``cwd`` (the submitting
machine's). A worker of another machine then resolves every path exactly as the submitter
would, so spans and error messages name the same files. A path missing from the overlay
is logged in ``missing`` and reads as not found, so the submitter can ship it and retry.
"""
from __future__ import annotations

import contextlib
import contextvars
import hashlib
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Optional

__all__ = ["InputLog", "recording", "read_bytes", "exists", "absolute", "resolve"]


@dataclass
class InputLog:
    """The files one run read. files: ``{absolute path: sha256 of the bytes read}`` in
    first-read order, None for a file that did not exist (its absence is an input too).
    missing: paths an overlay lacked. overlay / cwd: see the module docstring."""

    overlay: Optional[dict] = None
    cwd: Optional[str] = None
    files: dict = field(default_factory=dict)
    missing: list = field(default_factory=list)

    def note(self, path: str, data: Optional[bytes]) -> None:
        if path not in self.files:
            self.files[path] = None if data is None else hashlib.sha256(data).hexdigest()


_current: contextvars.ContextVar = contextvars.ContextVar("tracevm_inputs", default=None)


@contextlib.contextmanager
def recording(overlay: Optional[dict] = None, cwd: Optional[str] = None) -> Iterator[InputLog]:
    """Log every input read inside the ``with`` block (context-local, so threads and
    concurrent runs keep separate logs)."""
    log = InputLog(overlay=overlay, cwd=cwd)
    token = _current.set(log)
    try:
        yield log
    finally:
        _current.reset(token)


def absolute(path) -> str:
    """``path`` made absolute (against the overlay's cwd inside an overlay recording) and
    normalised, without touching the file system."""
    log = _current.get()
    base = log.cwd if log is not None and log.cwd else os.getcwd()
    return os.path.normpath(os.path.join(base, os.fspath(path)))


def resolve(path) -> Path:
    """``Path.resolve`` on disk; inside an overlay, :func:`absolute` (the worker's file
    system has no say in where the submitter's files are)."""
    log = _current.get()
    if log is not None and log.overlay is not None:
        return Path(absolute(path))
    return Path(path).resolve()


def _lookup(log: InputLog, path) -> bytes:
    key = absolute(path)
    data = log.overlay.get(key)
    log.note(key, data)
    if data is None:
        if key not in log.missing:
            log.missing.append(key)
        raise FileNotFoundError(2, "No such file or directory", os.fspath(path))
    return data


def read_bytes(path) -> bytes:
    """The bytes of an input file (raises what ``Path.read_bytes`` raises)."""
    log = _current.get()
    if log is None:
        return Path(path).read_bytes()
    if log.overlay is not None:
        return _lookup(log, path)
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        log.note(absolute(path), None)
        raise
    log.note(absolute(path), data)
    return data


def exists(path) -> bool:
    """Whether an input file exists (logged as read: a file appearing changes the run)."""
    log = _current.get()
    if log is None:
        return Path(path).exists()
    if log.overlay is not None:
        try:
            _lookup(log, path)
            return True
        except FileNotFoundError:
            return False
    try:
        data = Path(path).read_bytes()
    except OSError:
        data = None
    log.note(absolute(path), data)
    return data is not None
