"""Worker processes for ``tracevm serve``: every job (check, render, probe, ...) runs in a
process of its own, so a runaway trace -- an endless loop, a huge allocation, a stuck
driver -- can only ever cost that process, never the server.

* Processes come from a ``forkserver`` that has imported tracevm and numpy once, so a job
  starts in milliseconds; the server's own threads and event loop are never forked.
* Each job has a wall-clock limit (the process is killed when it passes), an address-space
  limit (``RLIMIT_AS``) and CPU-time limit (``RLIMIT_CPU``), on top of the interpreter's
  statement and size limits the job passes to ``tracevm.api.run``.
* Jobs on one *channel* (a page's render, check, ... stream) supersede each other: when a
  newer job arrives the older one is killed (or dropped before it starts) and its caller
  gets :class:`Superseded`. At most ``slots`` jobs run at once; the rest wait in turn.

Like any ``forkserver`` user, a program that embeds :func:`tracevm.serve.app.create_app`
must guard its entry point with ``if __name__ == "__main__":`` (each worker imports the
main module); the ``tracevm`` command and ``python -m tracevm`` do.
"""
from __future__ import annotations

import asyncio
import multiprocessing
import os
import resource
import time
from dataclasses import dataclass
from typing import Optional


class JobError(Exception):
    """A job that did not produce a result; ``status`` is the HTTP status to answer."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status
        self.message = message


class Superseded(JobError):
    def __init__(self):
        super().__init__(409, "superseded by a newer request")


@dataclass
class WorkerLimits:
    """Per-job process limits. ``seconds``: wall clock; ``memory``: bytes of address space
    (0 = unlimited; the gl backend's driver maps a lot of address space, so gl jobs get
    ``gl_memory``)."""

    seconds: float = 20.0
    memory: int = 3 * 1024 ** 3
    gl_memory: int = 0


def _child(conn, root: str, name: str, kwargs: dict, memory: int, cpu_seconds: int) -> None:
    """The body of one worker process: confine, limit, run the job, send the result."""
    try:
        if memory:
            resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
        if cpu_seconds:
            resource.setrlimit(resource.RLIMIT_CPU, (cpu_seconds, cpu_seconds + 1))
        os.chdir(root)
        from .. import confine
        from . import jobs

        confine.set_root(root)
        try:
            result = jobs.JOBS[name](**kwargs)
        except MemoryError:
            result = {"ok": False, "message": "out of memory (the worker's memory limit)",
                      "diagnostics": []}
        except Exception as e:  # reported as a clear error, never a traceback to the page
            result = {"ok": False, "diagnostics": [],
                      "message": f"internal error: {type(e).__name__}: {e}"}
        conn.send(result)
    finally:
        conn.close()


class WorkerPool:
    """Runs jobs in worker processes (module docstring)."""

    def __init__(self, root: str, limits: Optional[WorkerLimits] = None, slots: int = 2):
        self.root = os.path.realpath(root)
        self.limits = limits or WorkerLimits()
        self.ctx = multiprocessing.get_context("forkserver")
        self.ctx.set_forkserver_preload(["tracevm.serve.preload"])
        self.slots: Optional[asyncio.Semaphore] = None   # made in the event loop, on first use
        self._nslots = slots
        self._latest: dict = {}      # channel -> sequence number of its newest job
        self._running: dict = {}     # channel -> process
        self._seq = 0
        self.started = 0
        self.killed = 0

    def warm_up(self) -> None:
        """Start the fork server now (it imports tracevm), not on the first request."""
        p = self.ctx.Process(target=os.getpid)
        p.start()
        p.join()

    def _slots(self) -> asyncio.Semaphore:
        if self.slots is None:
            self.slots = asyncio.Semaphore(self._nslots)
        return self.slots

    async def run(self, name: str, kwargs: dict, channel: Optional[str] = None,
                  seconds: Optional[float] = None) -> dict:
        """Run job ``name`` and return its result dict; raises :class:`JobError`
        (504 time limit, 500 the worker died, 409 superseded)."""
        self._seq += 1
        seq = self._seq
        if channel is not None:
            self._latest[channel] = seq
            old = self._running.get(channel)
            if old is not None and old.is_alive():
                old.kill()
                self.killed += 1
        async with self._slots():
            if channel is not None and self._latest.get(channel) != seq:
                raise Superseded()
            return await self._run_now(name, kwargs, channel, seq, seconds or self.limits.seconds)

    async def _run_now(self, name, kwargs, channel, seq, seconds) -> dict:
        memory = self.limits.gl_memory if name == "compare" else self.limits.memory
        recv, send = self.ctx.Pipe(duplex=False)
        proc = self.ctx.Process(target=_child, args=(send, self.root, name, kwargs, memory,
                                                     int(seconds) + 2), daemon=True)
        proc.start()
        send.close()
        self.started += 1
        if channel is not None:
            self._running[channel] = proc
            if self._latest.get(channel) != seq:   # superseded while it was starting
                proc.kill()
        t0 = time.monotonic()
        try:
            try:
                result = await asyncio.wait_for(asyncio.to_thread(_receive, recv), seconds)
            except asyncio.TimeoutError:
                raise JobError(504, f"stopped after {seconds:g} s (the worker's time limit); "
                                    f"an endless loop?") from None
            except EOFError:
                if channel is not None and self._latest.get(channel) != seq:
                    raise Superseded() from None
                raise JobError(500, _death(proc, time.monotonic() - t0, seconds)) from None
            return result
        except asyncio.CancelledError:
            raise
        finally:
            if proc.is_alive():
                proc.kill()
                self.killed += 1
            await asyncio.to_thread(proc.join, 5)
            recv.close()
            if channel is not None and self._running.get(channel) is proc:
                del self._running[channel]

    def close(self) -> None:
        for p in list(self._running.values()):
            if p.is_alive():
                p.kill()
        self._running.clear()


def _receive(conn):
    return conn.recv()


def _death(proc, elapsed: float, seconds: float) -> str:
    proc.join(1)
    code = proc.exitcode
    if code is not None and code < 0:
        import signal

        sig = signal.Signals(-code).name
        if sig == "SIGXCPU":
            return f"stopped after {seconds:g} s of CPU time (the worker's time limit)"
        return f"the worker was stopped by {sig} after {elapsed:.1f} s (a memory limit?)"
    return f"the worker ended without a result (exit status {code})"
