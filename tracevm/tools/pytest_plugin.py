"""The tracevm pytest plugin (entry point ``pytest11: tracevm``).

* ``pytest traces/`` collects every ``*.trace`` file that has an entry in its folder's
  ``expectations.toml`` (:mod:`.golden`), one test item per expectation, named
  ``emboss_2d.trace::frame.last``. ``skip`` entries are skipped, ``broken`` ones xfail.
  A trace is rendered once for all its items.
* ``--tracevm-update`` records the renders as the new expectations (golden PNGs and
  sha256) instead of checking them, keeping the files' comments and order.
* ``--tracevm-output DIR`` is where failure images go (default ``tracevm-test-output/``
  in the invocation directory).
* The ``trace_golden`` fixture renders and checks a trace from a test function:
  ``trace_golden("traces/emboss_2d.trace")``, ``trace_golden(path, key="frame.0",
  mode="max_abs", limit=2, max_pixels=10)``.

Failures show the measured difference and the paths of obtained/expected/diff images.
Only folders pytest is given (or walks into) are collected, and the project's own
``testpaths = ["tests"]`` keeps ``traces/`` out of a plain ``pytest`` run, so the same
trace is never collected twice.
"""
from __future__ import annotations

import os
from typing import Optional

import pytest

from . import golden
from .golden import Entry, Expectations, Outcome

_EXP_KEY = pytest.StashKey[dict]()


def pytest_addoption(parser):
    group = parser.getgroup("tracevm", "tracevm golden-image traces")
    group.addoption("--tracevm-update", action="store_true", default=False,
                    help="record trace renders as the new expectations (golden PNGs, sha256)")
    group.addoption("--tracevm-output", default=None, metavar="DIR",
                    help=f"where failure images go (default {golden.DEFAULT_OUTPUT}/)")


def _cache(config) -> dict:
    if _EXP_KEY not in config.stash:
        config.stash[_EXP_KEY] = {}
    return config.stash[_EXP_KEY]


def _expectations(config, folder) -> Expectations:
    folder = os.path.abspath(str(folder))
    cache = _cache(config)
    if folder not in cache:
        cache[folder] = Expectations.load(folder)
    return cache[folder]


def _output_dir(config) -> str:
    out = config.getoption("tracevm_output", None)
    if out:
        return out
    return os.path.join(str(config.invocation_params.dir), golden.DEFAULT_OUTPUT)


def pytest_collect_file(file_path, parent):
    if file_path.suffix != ".trace":
        return None
    exp_file = file_path.parent / golden.EXPECTATIONS_NAME
    if not exp_file.is_file():
        return None
    ex = _expectations(parent.config, file_path.parent)
    if not ex.has(file_path.name):
        return None
    return TraceFile.from_parent(parent, path=file_path)


def _xdist_worker(config) -> bool:
    return hasattr(config, "workerinput")


def pytest_sessionfinish(session, exitstatus):
    config = session.config
    if not config.getoption("tracevm_update", False):
        return
    if _xdist_worker(config):
        # Under pytest-xdist every worker holds its own copy of an expectations file; if
        # each saved its copy, the last one would undo the others' edits. A worker has
        # written the golden PNGs of its own items (one item, one file) and sends its
        # expectations edits to the controller, which applies them all and writes once.
        config.workeroutput["tracevm_updates"] = [
            [ex.folder, *rec] for ex in _cache(config).values() for rec in ex.recorded]
        return
    for ex in _cache(config).values():
        ex.save()


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    """pytest-xdist, on the controller: a worker finished; apply its expectations edits
    (saved by this process's pytest_sessionfinish)."""
    for folder, trace, key, mode, digest in (getattr(node, "workeroutput", None) or {}).get(
            "tracevm_updates", []):
        _expectations(node.config, folder).set_recorded(trace, key, mode, digest)


class TraceGoldenFailure(Exception):
    """Raised by an item whose image does not match; carries the :class:`Outcome`."""

    def __init__(self, outcome: Outcome):
        super().__init__(outcome.message)
        self.outcome = outcome


def describe_failure(o: Outcome) -> str:
    """The failure text pytest shows: entry, mode, difference, image paths."""
    e = o.entry
    lines = [f"{e.name}: {o.message}"]
    tol = e.mode
    if e.mode == "max_abs":
        tol += f" (limit {e.limit:g}, max_pixels {e.max_pixels})"
    elif e.mode == "rms":
        tol += f" (limit {e.limit:g})"
    lines.append(f"mode: {tol}")
    if o.comparison is not None and o.expected is not None and not o.comparison.shape_mismatch:
        lines.append(f"difference: {o.comparison.summary()}")
    lines.append(f"golden:   {e.golden}")
    if o.report_dir:
        for n in ("obtained.png", "expected.png", "diff.png"):
            p = os.path.join(o.report_dir, n)
            if os.path.exists(p):
                lines.append(f"{n[:-4] + ':':9s} {p}")
    return "\n".join(lines)


class TraceFile(pytest.File):
    """A ``.trace`` file with expectations; its items share one render."""

    def collect(self):
        ex = _expectations(self.config, self.path.parent)
        self._images = None
        self._error: Optional[BaseException] = None
        for entry in ex.entries(self.path.name):
            item = TraceItem.from_parent(self, name=entry.key, entry=entry)
            if entry.skip is not None:
                item.add_marker(pytest.mark.skip(reason=entry.skip))
            elif entry.broken is not None:
                item.add_marker(pytest.mark.xfail(reason=f"broken: {entry.broken}", strict=False))
            yield item

    def images(self) -> dict:
        """Render once, for every non-skipped key; a trace error is re-raised per item."""
        if self._images is None and self._error is None:
            ex = _expectations(self.config, self.path.parent)
            keys = [e.key for e in ex.entries(self.path.name) if e.skip is None]
            opts = ex.options(self.path.name)
            try:
                self._images = golden.render_keys(str(self.path), keys, size=opts["size"],
                                                  backend=opts["backend"])
            except BaseException as e:  # noqa: BLE001 - re-raised in each item
                self._error = e
        if self._error is not None:
            raise self._error
        return self._images


class TraceItem(pytest.Item):
    def __init__(self, *, entry: Entry, **kw):
        super().__init__(**kw)
        self.entry = entry

    def runtest(self):
        img = self.parent.images()[self.entry.key]
        if self.config.getoption("tracevm_update", False):
            ex = _expectations(self.config, self.path.parent)
            ex.record(self.entry, img)
            return
        o = golden.check_image(self.entry, img)
        if o.failed:
            golden.write_failure_images(_output_dir(self.config), o)
            raise TraceGoldenFailure(o)

    def repr_failure(self, excinfo, style=None):
        from ..errors import TraceError

        v = excinfo.value
        if isinstance(v, TraceGoldenFailure):
            return describe_failure(v.outcome)
        if isinstance(v, TraceError):
            return "\n".join(d.format() for d in v.diagnostics)
        if isinstance(v, LookupError) and v.args:
            return f"{self.entry.name}: {v.args[0]}"
        return super().repr_failure(excinfo, style)

    def reportinfo(self):
        # The domain heads a failure report. It must not be a suffix of the node id, or
        # pytest's verbose line turns the dots of "quad.trace::frame.last" into "::"; the
        # trailing space keeps it from being one.
        return self.path, 0, f"{self.path.name}::{self.entry.key} "


@pytest.fixture
def trace_golden(request):
    """Render a trace and check it against its golden; returns the :class:`Outcome`.

    ``trace_golden(path, key="frame.last", mode=None, limit=None, max_pixels=0,
    golden=None, size=None, backend=None, alpha=True)``; ``alpha=False`` compares only what
    the screen showed (RGB). With ``mode=None`` the folder's
    expectations entry for (trace, key) is used if there is one, else ``exact`` against the
    golden PNG (``golden/<stem>.<key>.png`` beside the trace, or ``golden=``). A relative
    ``path`` is tried against the cwd, then the test file's folder. Under
    ``--tracevm-update`` the golden (and an existing entry) is rewritten instead."""
    config = request.config

    def check(path, key: str = "frame.last", mode: Optional[str] = None,
              limit: Optional[float] = None, max_pixels: int = 0,
              golden_png: Optional[str] = None, size=None, backend: Optional[str] = None,
              alpha: bool = True, **kw) -> Outcome:
        golden_png = kw.pop("golden", golden_png)
        if kw:
            raise TypeError(f"trace_golden: unknown argument(s) {', '.join(kw)}")
        golden.parse_key(key)
        p = str(path)
        if not os.path.isabs(p) and not os.path.exists(p):
            alt = os.path.join(os.path.dirname(str(request.path)), p)
            if os.path.exists(alt):
                p = alt
        folder, name = os.path.split(os.path.abspath(p))
        ex = _expectations(config, folder)
        listed = None
        if ex.has(name):
            listed = next((e for e in ex.entries(name) if e.key == key), None)
        if mode is None and listed is not None:
            entry = listed
            opts = ex.options(name)
            size = size or opts["size"]
            backend = backend or opts["backend"]
        else:
            entry = Entry(folder=folder, trace=name, key=key, mode=mode or "exact",
                          limit=limit if limit is not None else (0 if (mode or "exact") != "exact" else None),
                          max_pixels=max_pixels, alpha=alpha,
                          golden=os.path.abspath(golden_png) if golden_png else golden.golden_path(folder, name, key))
        if entry.skip is not None:
            pytest.skip(entry.skip)
        img = golden.render_keys(p, [key], size=golden.parse_size(size), backend=backend)[key]
        if config.getoption("tracevm_update", False):
            if listed is not None and entry is listed:
                changed = ex.record(entry, img)
            else:
                changed = _write_golden(entry, img)
            return Outcome(entry, "updated" if changed else "pass", obtained=img)
        if entry.mode == "exact" and not entry.sha256 and os.path.exists(entry.golden):
            from .imagecmp import load_png, pixel_sha256

            entry.sha256 = pixel_sha256(entry.view(load_png(entry.golden)))
        o = golden.check_image(entry, img)
        if entry.broken is not None:
            o = golden.apply_labels(o)
            if o.status == "xfail":
                pytest.xfail(o.message)
        if o.failed:
            golden.write_failure_images(_output_dir(config), o)
            pytest.fail(describe_failure(o), pytrace=False)
        return o

    return check


def _write_golden(entry: Entry, img) -> bool:
    from .imagecmp import load_png, pixel_sha256, save_png

    img = entry.view(img)
    digest = pixel_sha256(img)
    if os.path.exists(entry.golden):
        try:
            if pixel_sha256(load_png(entry.golden)) == digest:
                return False
        except Exception:  # unreadable: rewrite
            pass
    os.makedirs(os.path.dirname(entry.golden), exist_ok=True)
    save_png(entry.golden, img, alpha=entry.alpha)
    return True
