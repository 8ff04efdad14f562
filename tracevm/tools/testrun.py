"""The ``tracevm test`` runner: discovery, rendering (here, on ``-j N`` worker processes or
on a Dask cluster), the result cache, checking, ``--update``, output and the report.

Whatever renders, the rest happens here, in the order the traces were discovered: each
trace's renders (fresh or from the cache, :mod:`.resultcache`) are checked against its
expectations, failure images written, its line printed, and ``--update`` recorded, so
``-j 2`` and ``--dask`` print, report and exit exactly as a serial run does.
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import time
from dataclasses import dataclass, field
from typing import Optional

from . import workers
from .golden import (DEFAULT_OUTPUT, ExpectationsError, Job, Outcome, _rel, apply_labels,
                     check_image, discover, parse_size, add_run_options, write_failure_images)
from .resultcache import DEFAULT_DIR as DEFAULT_CACHE_DIR, ResultCache
from .workers import RenderResult, RenderSpec


# ---------------------------------------------------------------- progress


class Progress:
    """A progress bar on a terminal (traces done, and calls of the running trace when
    one renders at a time); otherwise one plain line per trace. Always a one-line
    summary at the end."""

    def __init__(self, total: int, stream=None, tty: Optional[bool] = None, quiet: bool = False):
        self.stream = stream or sys.stdout
        self.total = total
        self.done = 0
        self.tty = self.stream.isatty() if tty is None else tty
        self.quiet = quiet
        self.current = ""
        self._last = 0.0
        self._width = 0

    def _bar(self, calls: Optional[int] = None) -> None:
        cols = shutil.get_terminal_size((80, 20)).columns
        n = 24
        filled = int(n * self.done / self.total) if self.total else n
        extra = f" {calls} calls" if calls else ""
        line = f"[{'#' * filled}{'.' * (n - filled)}] {self.done}/{self.total} {self.current}{extra}"
        line = line[: max(cols - 1, 10)]
        pad = max(self._width - len(line), 0)
        self.stream.write("\r" + line + " " * pad)
        self.stream.flush()
        self._width = len(line)

    def _clear(self) -> None:
        if self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self._width = 0

    def start(self, name: str) -> None:
        self.current = name
        if self.tty and not self.quiet:
            self._bar()

    def calls(self, n: int) -> None:
        """Called by the observer; redraws at most 10 times a second."""
        if not self.tty or self.quiet:
            return
        now = time.monotonic()
        if now - self._last >= 0.1:
            self._last = now
            self._bar(n)

    def advance(self) -> None:
        """One more trace finished (in any order: workers finish when they finish)."""
        self.done += 1
        if self.tty and not self.quiet:
            self._bar()

    def finish_trace(self, line: str, details=(), important: bool = False,
                     counted: bool = False) -> None:
        """Print a trace's result. ``counted``: :meth:`advance` already counted it."""
        if not counted:
            self.done += 1
        if self.tty:
            self._clear()
            if important:
                self._lines(line, details)
            if not self.quiet:
                self._bar()
        elif important or not self.quiet:
            self._lines(line, details)
        self.stream.flush()

    def _lines(self, line, details) -> None:
        self.stream.write(line + "\n")
        for d in details:
            for k, part in enumerate(d.splitlines() or [""]):
                self.stream.write(("    " if k == 0 else "        ") + part + "\n")

    def summary(self, line: str) -> None:
        if self.tty:
            self._clear()
        self.stream.write(line + "\n")
        self.stream.flush()


# ---------------------------------------------------------------- the runner


@dataclass
class TestRun:
    """Everything one ``tracevm test`` invocation produced. rendered / cached: traces
    rendered by this run and taken from the result cache; cpu_seconds: the renders' CPU
    time, summed over the workers."""

    outcomes: list = field(default_factory=list)
    unlisted: list = field(default_factory=list)
    problems: list = field(default_factory=list)
    report: Optional[str] = None
    seconds: float = 0.0
    rendered: int = 0
    cached: Optional[int] = None  # None: the cache was off
    cpu_seconds: float = 0.0

    def counts(self) -> dict:
        c: dict = {}
        for o in self.outcomes:
            c[o.status] = c.get(o.status, 0) + 1
        return c

    @property
    def ok(self) -> bool:
        return not self.problems and not any(o.failed for o in self.outcomes)

    def summary_line(self) -> str:
        c = self.counts()
        parts = []
        for status, word in (("pass", "passed"), ("updated", "updated"), ("fail", "failed"),
                             ("error", "errors"), ("skip", "skipped"),
                             ("xfail", "broken (expected failure)"),
                             ("xpass", "broken but passing")):
            if c.get(status):
                parts.append(f"{c[status]} {word}")
        if self.problems:
            parts.append(f"{len(self.problems)} problem(s)")
        if not parts:
            parts.append("nothing to test")
        s = f"tracevm test: {', '.join(parts)} in {self.seconds:.2f} s"
        if self.cached is not None and self.cached + self.rendered:
            s += f" ({self.cached} of {self.cached + self.rendered} trace(s) from the cache)"
        if self.unlisted:
            s += f" ({len(self.unlisted)} trace(s) without expectations not run)"
        return s


_STATUS_WORD = {"pass": "PASS", "fail": "FAIL", "error": "ERROR", "skip": "SKIP",
                "xfail": "XFAIL", "xpass": "XPASS", "updated": "UPDATED"}


@dataclass
class _Plan:
    """A job before rendering: outcomes known already (skips, a missing file) and the
    render it needs (None: nothing to render)."""

    job: Job
    name: str
    early: list
    runnable: list
    spec: Optional[RenderSpec]


def _plan(job: Job, backend, size, precision) -> _Plan:
    ex = job.expectations
    path = os.path.join(ex.folder, job.trace)
    name = _rel(path)
    runnable = [e for e in job.entries if e.skip is None]
    early = [Outcome(e, "skip", e.skip) for e in job.entries if e.skip is not None]
    if not runnable:
        return _Plan(job, name, early, [], None)
    if not os.path.isfile(path):
        early += [apply_labels(Outcome(e, "error", f"trace file {_rel(path)} not found"))
                  for e in runnable]
        return _Plan(job, name, early, [], None)
    opts = ex.options(job.trace)
    # The path as the user sees it (relative to the cwd when below it): messages and spans
    # then read the same from a worker as from a serial run.
    spec = RenderSpec(path=name, keys=tuple(e.key for e in runnable), size=size or opts["size"],
                      backend=backend or opts["backend"], precision=precision)
    return _Plan(job, name, early, runnable, spec)


def _check(plan: _Plan, res: RenderResult, update: bool) -> list:
    outs = list(plan.early)
    if plan.spec is None:
        return outs
    if res.error is not None:
        return outs + [apply_labels(Outcome(en, "error", res.error)) for en in plan.runnable]
    ex = plan.job.expectations
    for en in plan.runnable:
        img = res.images[en.key]
        if update and en.broken is None:
            changed = ex.record(en, img)
            outs.append(Outcome(en, "updated" if changed else "pass",
                                "recorded" if changed else "", obtained=img))
            continue
        outs.append(apply_labels(check_image(en, img)))
    return outs


def run_tests(paths, update: bool = False, add_missing: bool = False,
              output: str = DEFAULT_OUTPUT, backend: Optional[str] = None,
              size=None, stream=None, tty: Optional[bool] = None,
              quiet: bool = False, keep_images: bool = False,
              precision: Optional[str] = None, jobs: int = 1,
              cache_dir: Optional[str] = None, use_cache: bool = True,
              dask: Optional[str] = None) -> TestRun:
    """Run every expectation under ``paths``; write failure images and ``index.html``
    under ``output``. With ``update``, record the renders as the new expectations
    (skip/broken entries are left alone) and rewrite the expectation files in place.

    jobs: worker processes (1: render in this process). cache_dir: the result cache
    (None: no cache); ``use_cache=False`` re-renders everything but still records.
    dask: a scheduler address (``tcp://host:8786``) or a ``distributed.Client``."""
    from . import report

    t0 = time.monotonic()
    run = TestRun()
    found, run.unlisted, run.problems = discover(paths, add_missing=add_missing and update)
    prog = Progress(len(found), stream, tty, quiet)
    for p in run.problems:
        prog.summary(f"tracevm test: error: {p}")
    plans = [_plan(j, backend, size, precision) for j in found]
    cache = ResultCache(cache_dir) if cache_dir else None
    ready: dict = {}
    todo: list = []
    for i, pl in enumerate(plans):
        if pl.spec is None:
            ready[i] = None
            continue
        hit = cache.lookup(pl.spec) if cache is not None and use_cache else None
        if hit is not None:
            ready[i] = hit
        else:
            todo.append(i)
    run.cached = len([r for r in ready.values() if r is not None]) if cache is not None else None
    serial = dask is None and (jobs <= 1 or len(todo) <= 1)
    own_client = None
    if dask is not None and todo and not hasattr(dask, "submit"):
        # Connect before anything is printed or written: an unreachable scheduler is an
        # error of the whole run, not of the traces after the cached ones.
        from .dask_runner import connect

        dask = own_client = connect(dask)

    def rendered():
        yield from ready.items()
        specs = [plans[i].spec for i in todo]
        if dask is not None:
            from .dask_runner import run_dask

            hints = [cache.files_of(s) if cache is not None else [] for s in specs]
            source = run_dask(specs, dask, hints)
        else:
            source = workers.run_local(specs, jobs if not serial else 1, prog.calls,
                                       on_start=lambda k: prog.start(plans[todo[k]].name))
        for k, res in source:
            yield todo[k], res

    touched = {}
    for i, res in workers.in_order(rendered(), list(range(len(plans))),
                                   on_any=None if serial else lambda i, r: prog.advance()):
        pl = plans[i]
        if res is not None and not res.cached:
            run.rendered += 1
            run.cpu_seconds += res.cpu_seconds
            if cache is not None:
                cache.store(pl.spec, res)
        outcomes = _check(pl, res, update)
        dt = res.seconds if res is not None else 0.0
        for o in outcomes:
            o.seconds = dt
            if o.failed or keep_images and o.obtained is not None and o.status != "skip":
                write_failure_images(output, o)
        if update:
            touched[pl.job.expectations.folder] = pl.job.expectations
        run.outcomes.extend(outcomes)
        worst = _worst(outcomes)
        details = [f"{o.entry.key}: {_STATUS_WORD[o.status]} {o.message}".rstrip()
                   for o in outcomes if o.status != "pass"]
        when = "cached" if res is not None and res.cached else f"{dt:.2f} s"
        prog.finish_trace(f"{_STATUS_WORD[worst]:7s} {pl.name} ({when})", details,
                          important=worst in ("fail", "error", "xpass"), counted=not serial)
    if own_client is not None:
        own_client.close()
    for ex in touched.values():
        ex.save()
    run.seconds = time.monotonic() - t0
    failures = [o for o in run.outcomes if o.failed]
    index = os.path.join(output, "index.html")
    if failures or (keep_images and run.outcomes) or os.path.exists(index):
        # (A stale report from an earlier failing run would contradict this one.)
        run.report = report.write_report(output, run.outcomes, run.summary_line())
    report.prune_stale(output, {o.entry.slug for o in run.outcomes if o.report_dir})
    line = run.summary_line()
    if run.report and failures:
        line += f"; report: {_rel(run.report)}"
    prog.summary(line)
    return run


def _worst(outcomes) -> str:
    order = ["error", "fail", "xpass", "updated", "xfail", "skip", "pass"]
    return min((o.status for o in outcomes), key=order.index, default="pass")


# ---------------------------------------------------------------- command line


def _jobs(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"-j needs a whole number, not {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError("-j needs at least 1")
    return n


def add_test_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``tracevm test``."""
    parser.add_argument("paths", nargs="*", default=None, metavar="PATH",
                        help="folders (with expectations.toml), trace files or "
                             "expectations.toml files (default: traces/ if it exists, else .)")
    parser.add_argument("--update", action="store_true",
                        help="record the renders as the new expectations (sha256 and golden "
                             "PNGs), keeping the files' comments and order")
    parser.add_argument("--add", action="store_true",
                        help="with --update: add a frame.last exact entry for traces that "
                             "have none")
    parser.add_argument("--output", "-O", default=DEFAULT_OUTPUT, metavar="DIR",
                        help=f"where failure images and index.html go (default {DEFAULT_OUTPUT}/)")
    parser.add_argument("--keep-images", action="store_true",
                        help="write obtained/expected/diff images for every entry, not only failures")
    parser.add_argument("-j", "--jobs", type=_jobs, default=None, metavar="N",
                        help=f"worker processes (default: the machine's cores, "
                             f"{workers.default_jobs()} here); -j 1 renders in this process")
    parser.add_argument("--no-cache", action="store_true",
                        help="re-render every trace (the fresh renders still go to the cache)")
    parser.add_argument("--cache-dir", default=DEFAULT_CACHE_DIR, metavar="DIR",
                        help=f"the result cache (default {DEFAULT_CACHE_DIR}/ in the current "
                             f"directory)")
    parser.add_argument("--dask", default=None, metavar="SCHEDULER",
                        help="render on a Dask cluster (tcp://host:8786; needs tracevm[dask])")
    add_run_options(parser)
    parser.add_argument("--quiet", "-q", action="store_true",
                        help="print only failures and the summary")


def cmd_test(args: argparse.Namespace) -> int:
    """``tracevm test``: 0 when every entry passes (skips and broken ones allowed), 1 on a
    failure or a trace/expectations error, 2 on a bad option."""
    paths = getattr(args, "paths", None) or (["traces"] if os.path.isdir("traces") else ["."])
    try:
        size = parse_size(getattr(args, "size", None))
    except ValueError as e:
        print(f"tracevm test: error: {e}", file=sys.stderr)
        return 2
    if getattr(args, "add", False) and not getattr(args, "update", False):
        print("tracevm test: error: --add needs --update", file=sys.stderr)
        return 2
    dask = getattr(args, "dask", None)
    if dask:
        from .dask_runner import DaskUnavailable, check_available

        try:
            check_available()
        except DaskUnavailable as e:
            print(f"tracevm test: error: {e}", file=sys.stderr)
            return 2
    jobs = getattr(args, "jobs", None) or workers.default_jobs()
    try:
        run = run_tests(paths, update=getattr(args, "update", False),
                        add_missing=getattr(args, "add", False),
                        output=getattr(args, "output", None) or DEFAULT_OUTPUT,
                        backend=getattr(args, "backend", None), size=size,
                        precision=getattr(args, "precision", None),
                        quiet=getattr(args, "quiet", False),
                        keep_images=getattr(args, "keep_images", False),
                        jobs=jobs, cache_dir=getattr(args, "cache_dir", None) or DEFAULT_CACHE_DIR,
                        use_cache=not getattr(args, "no_cache", False), dask=dask)
    except ExpectationsError as e:
        print(f"tracevm test: error: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        if dask:  # the scheduler cannot be reached
            print(f"tracevm test: error: cannot reach the Dask scheduler {dask}: {e}",
                  file=sys.stderr)
            return 1
        raise
    except ValueError as e:
        if dask:  # distributed's own message: "missing port number in address ..."
            print(f"tracevm test: error: bad Dask scheduler address {dask!r}: {e}", file=sys.stderr)
            return 2
        raise
    return 0 if run.ok else 1
