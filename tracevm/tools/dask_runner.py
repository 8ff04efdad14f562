"""``tracevm test --dask SCHEDULER``: render on a Dask distributed cluster.

Each trace goes to a worker as a task with the bytes of the files it reads; the worker
renders from those bytes (:mod:`tracevm.inputs` overlay, paths resolved against this
machine's current directory, so messages name the same files) and sends the images back.
Checking, the cache, ``--update`` and the report stay here (:mod:`.testrun`).

Which files a trace reads is only certain once it has run, so the first shipment is a
guess -- the trace, the files the result cache saw it read last time, and the files its
``#include`` lines and string literals name -- and a worker that asks for a file the
shipment lacked reports it; the trace is then shipped again with that file (as long as it
exists here; a file that exists nowhere fails on the worker as it fails locally).

Workers need tracevm installed (the same version: the cache key and the pictures depend
on it) with its dependencies; nothing else, no shared file system.
"""
from __future__ import annotations

import os
import re
from typing import Iterator

from .workers import RenderResult, RenderSpec, render

_MAX_ROUNDS = 64  # every round adds a file the trace read; a trace reads few
_INCLUDE = re.compile(rb'^[ \t]*#[ \t]*include[ \t]*"([^"\n]+)"', re.M)
_STRING = re.compile(rb'"([^"\n]{1,400})"')


class DaskUnavailable(RuntimeError):
    """The ``dask`` extra is not installed."""


def check_available() -> None:
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise DaskUnavailable("--dask needs Dask distributed: pip install 'tracevm[dask]'") from None


def render_shipped(spec: RenderSpec, files: dict, cwd: str) -> RenderResult:
    """The task a worker runs: render ``spec`` from the shipped ``files``
    ({absolute path: bytes}) as if the current directory were ``cwd``."""
    return render(spec, overlay=files, cwd=cwd)


def _guess(spec: RenderSpec, hint) -> dict:
    """The first shipment: {absolute path: bytes} of the files a trace probably reads."""
    out: dict = {}

    def add(p):
        p = os.path.normpath(os.path.abspath(p))
        if p not in out and os.path.isfile(p):
            try:
                with open(p, "rb") as f:
                    out[p] = f.read()
            except OSError:
                pass

    add(spec.path)
    for p in hint:
        add(p)
    # Names written in the trace text: #include files (which may include more: their
    # own lines are scanned too) and string literals that name files beside the trace.
    queue = [os.path.abspath(spec.path)]
    seen = set()
    while queue:
        p = os.path.normpath(queue.pop())
        if p in seen or p not in out:
            continue
        seen.add(p)
        base = os.path.dirname(p)
        for m in _INCLUDE.finditer(out[p]):
            q = os.path.join(base, m.group(1).decode("utf-8", "replace"))
            add(q)
            queue.append(q)
        for m in _STRING.finditer(out[p]):
            name = m.group(1).decode("utf-8", "replace")
            if "." in name:
                add(os.path.join(base, name))
    return out


def connect(address):
    """A ``distributed.Client`` of the scheduler at ``address`` (raises OSError when it
    cannot be reached within 20 s, ValueError for a malformed address)."""
    check_available()
    from distributed import Client

    return Client(address, timeout="20s")


def _client(address):
    if hasattr(address, "submit"):
        return address, False
    return connect(address), True


def run_dask(specs: list, address, hints: list) -> Iterator[tuple]:
    """Render ``specs`` on the cluster at ``address`` (or a ``distributed.Client``);
    yields ``(index, RenderResult)`` as they finish. ``hints[k]``: files spec k read
    before (from the result cache), shipped up front."""
    if not specs:
        return
    check_available()
    from distributed import as_completed

    client, own = _client(address)
    cwd = os.getcwd()
    try:
        shipped = {}
        futures = {}
        for k, spec in enumerate(specs):
            shipped[k] = _guess(spec, hints[k] if k < len(hints) else [])
            futures[client.submit(render_shipped, spec, shipped[k], cwd, pure=False)] = (k, 0)
        ac = as_completed(list(futures))
        for fut in ac:
            k, rounds = futures.pop(fut)
            try:
                res = fut.result()
            except Exception as e:  # the worker died or could not run the task
                yield k, RenderResult(error=f"tracevm: error: the Dask task rendering this "
                                            f"trace failed: {type(e).__name__}: {e}")
                continue
            more = {}
            for p in res.missing:
                if p not in shipped[k] and os.path.isfile(p):
                    try:
                        with open(p, "rb") as f:
                            more[p] = f.read()
                    except OSError:
                        pass
            if more and rounds < _MAX_ROUNDS:
                shipped[k].update(more)
                nf = client.submit(render_shipped, specs[k], shipped[k], cwd, pure=False)
                futures[nf] = (k, rounds + 1)
                ac.add(nf)
                continue
            res.missing = []
            yield k, res
    finally:
        if own:
            client.close()
