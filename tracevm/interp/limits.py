"""The run-time limits (contract §6), in a module of their own so that the command line
can build its options without importing the interpreter."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Limits:
    """Run-time limits (contract §6); each has a command-line flag to raise it."""

    max_statements: int = 10_000_000
    max_call_depth: int = 200
    max_target_size: int = 8192
    max_texture_size: int = 8192
    max_texture3d_size: int = 512
    #: the largest trace file read (bytes): its text is held in memory while it runs
    max_trace_size: int = 512 << 20
