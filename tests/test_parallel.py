"""``tracevm test -j N``, the result cache, ``--dask`` (a real LocalCluster) and the pytest
plugin under pytest-xdist: the same pass/fail, output, report and exit status as a serial
run, over the generated suite with deliberate failures (tests/golden_suite.py) and the
project's traces."""
from __future__ import annotations

import io
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from golden_suite import EXPECTED, make_suite
from tracevm import inputs
from tracevm.tools import imagecmp, resultcache, testrun, workers

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def norm(text: str) -> str:
    """Output with the timings and the cache count taken out."""
    text = re.sub(r"\((\d+\.\d+ s|cached)\)", "(T)", text)
    text = re.sub(r" in \d+\.\d+ s", " in T", text)
    text = re.sub(r"report: rep\d/", "report: rep/", text)
    return re.sub(r" \(\d+ of \d+ trace\(s\) from the cache\)", "", text)


def statuses(run) -> dict:
    return {o.entry.name: o.status for o in run.outcomes}


def report_files(out: str) -> dict:
    """{relative path: pixels or normalised text} of a report folder."""
    got = {}
    for d, _, names in os.walk(out):
        for n in names:
            p = os.path.join(d, n)
            rel = os.path.relpath(p, out)
            got[rel] = imagecmp.load_png(p).tobytes() if n.endswith(".png") else norm(open(p).read())
    return got


@pytest.fixture
def suite(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return make_suite(tmp_path)


def run_suite(path, **kw):
    out = io.StringIO()
    run = testrun.run_tests([path], stream=out, tty=False, **kw)
    return run, out.getvalue()


def test_jobs_2_same_as_serial(suite):
    serial, s_out = run_suite(suite, jobs=1, output="rep1")
    assert statuses(serial) == EXPECTED, s_out
    par, p_out = run_suite(suite, jobs=2, output="rep2")
    assert statuses(par) == EXPECTED
    assert norm(p_out) == norm(s_out)
    assert [o.entry.name for o in par.outcomes] == [o.entry.name for o in serial.outcomes]
    assert [o.message for o in par.outcomes] == [o.message for o in serial.outcomes]
    r1, r2 = report_files("rep1"), report_files("rep2")
    assert r1 == r2 and "index.html" in r1
    assert sorted(k for k in r1 if k.endswith(".png")) == [
        "solid_1.frame.last/diff.png", "solid_1.frame.last/expected.png",
        "solid_1.frame.last/obtained.png", "solid_2.frame.last/diff.png",
        "solid_2.frame.last/expected.png", "solid_2.frame.last/obtained.png"]
    # the renders arrived from worker processes, and their CPU time was counted
    assert par.rendered == serial.rendered == 9 and par.cpu_seconds > 0


def test_jobs_2_same_as_serial_over_the_project_traces(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    proj = os.path.join(ROOT, "traces")
    serial, s_out = run_suite(proj, jobs=1, output="rep1", keep_images=True)
    par, p_out = run_suite(proj, jobs=2, output="rep2", keep_images=True)
    assert serial.ok and par.ok and statuses(par) == statuses(serial)
    assert norm(p_out) == norm(s_out)
    r1 = report_files("rep1")
    assert r1 == report_files("rep2") and len([k for k in r1 if k.endswith(".png")]) >= 3 * 30


def test_cli_jobs_exit_status_and_bad_option(suite):
    def cli(*args):
        return subprocess.run([sys.executable, "-m", "tracevm", "test", *args],
                              capture_output=True, text=True)

    a, b = cli(suite, "-j", "1", "--no-cache"), cli(suite, "-j", "2", "--no-cache")
    assert a.returncode == b.returncode == 1
    assert norm(a.stdout) == norm(b.stdout) and "2 failed, 2 errors" in a.stdout
    bad = cli(suite, "-j", "0")
    assert bad.returncode == 2 and "-j needs at least 1" in bad.stderr and "Traceback" not in bad.stderr
    ok = cli(os.path.join(suite, "nested"), "-j", "2")
    assert ok.returncode == 0 and "1 passed" in ok.stdout


def test_progress_counts_out_of_order_finishes():
    t = io.StringIO()
    p = testrun.Progress(3, t, tty=True)
    p.advance()
    p.advance()
    assert t.getvalue().endswith("2/3 ")
    p.finish_trace("FAIL    a.trace (0.01 s)", ["frame.last: FAIL x"], important=True, counted=True)
    out = t.getvalue()
    assert "FAIL    a.trace" in out and out.rstrip().endswith("2/3")


def test_in_order_releases_in_submission_order():
    seen = []
    got = list(workers.in_order(iter([(2, "c"), (0, "a"), (3, "d"), (1, "b")]), [0, 1, 2, 3],
                                on_any=lambda i, r: seen.append(i)))
    assert got == [(0, "a"), (1, "b"), (2, "c"), (3, "d")] and seen == [2, 0, 3, 1]


def test_cache_hits_and_what_invalidates(suite):
    first, out1 = run_suite(suite, jobs=1, cache_dir=".cache")
    assert first.cached == 0 and "(0 of 9 trace(s) from the cache)" in out1
    again, out2 = run_suite(suite, jobs=1, cache_dir=".cache")
    # trace errors are not cached: bad_syntax and short render again
    assert again.cached == 7 and again.rendered == 2 and "(7 of 9 trace(s) from the cache)" in out2
    assert statuses(again) == EXPECTED and norm(out2) == norm(out1)
    assert out2.count("(cached)") == 7

    # an #include file, a loaded image, the trace itself: each invalidates what reads it
    with open(os.path.join(suite, "common.inc"), "a") as f:
        f.write("// a comment changes the bytes\n")
    r, _ = run_suite(suite, cache_dir=".cache")
    assert r.cached == 1  # only nested/deep_0, which includes nested/common.inc
    run_suite(suite, cache_dir=".cache")
    from golden_suite import checker_png
    checker_png(os.path.join(suite, "tex", "checker.png"), c0=(0, 255, 0, 255))
    r, out = run_suite(suite, cache_dir=".cache")
    assert r.cached == 6 and statuses(r)["suite/textured.trace::frame.last"] == "fail"

    # the expectations entry and golden are checked afresh on a cached render
    r, out = run_suite(suite, cache_dir=".cache", update=True)
    assert statuses(r)["suite/textured.trace::frame.last"] == "updated" and r.cached == 7
    r, out = run_suite(suite, cache_dir=".cache")
    assert r.cached == 7 and statuses(r)["suite/textured.trace::frame.last"] == "pass"

    # --no-cache renders everything; another tracevm (source hash) misses everything
    r, _ = run_suite(suite, cache_dir=".cache", use_cache=False)
    assert r.cached == 0 and r.rendered == 9
    old = resultcache._source_hash
    try:
        resultcache._source_hash = old + " changed"
        r, _ = run_suite(suite, cache_dir=".cache")
        assert r.cached == 0
    finally:
        resultcache._source_hash = old
    # a cached render of a run with other options is not used (--size)
    r, _ = run_suite(suite, cache_dir=".cache", size=(8, 8))
    assert r.cached == 0


def test_cache_covers_the_numpy_backend_only():
    c = resultcache.ResultCache("x")
    assert c.cacheable(workers.RenderSpec("a.trace", ("frame.last",)))
    assert not c.cacheable(workers.RenderSpec("a.trace", ("frame.last",), backend="gl"))
    assert "tracevm " in resultcache.tracevm_fingerprint()


def test_render_from_an_overlay_reads_no_disk(tmp_path, monkeypatch):
    # What a Dask worker does: the files exist only as shipped bytes, under paths of a
    # machine this one is not; names in messages are the submitter's.
    monkeypatch.chdir(tmp_path)
    make_suite(tmp_path)
    base = str(tmp_path / "suite")
    monkeypatch.chdir(ROOT)
    far = "/nonexistent-submitter/home"
    files = {}
    for rel in ("textured.trace", "common.inc", "tex/checker.png"):
        with open(os.path.join(base, rel), "rb") as f:
            files[os.path.join(far, "suite", rel)] = f.read()
    spec = workers.RenderSpec("suite/textured.trace", ("frame.last",))
    res = workers.render(spec, overlay=files, cwd=far)
    assert res.error is None and res.missing == []
    want = imagecmp.load_png(os.path.join(base, "golden", "textured.frame.last.png"))
    assert np.array_equal(res.images["frame.last"], want)
    assert set(res.files) == set(files)
    # a file the shipment lacks: the worker says which, and the error names it as here
    del files[os.path.join(far, "suite", "tex/checker.png")]
    res = workers.render(spec, overlay=files, cwd=far)
    assert res.missing == [os.path.join(far, "suite", "tex", "checker.png")]
    assert "suite/textured.trace:4:" in res.error and "image file not found: suite/tex/checker.png" in res.error
    assert inputs.absolute("x") == os.path.join(os.getcwd(), "x")


def test_dask_localcluster_same_as_serial(suite):
    distributed = pytest.importorskip("distributed", reason="the dask extra (tracevm[dask]) is not installed")
    serial, s_out = run_suite(suite, jobs=1, output="rep1")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        d, d_out = run_suite(suite, dask=client, output="rep2")
        # both worker processes took part
        assert len(client.scheduler_info()["workers"]) == 2
        # the project's own traces, by scheduler address
        proj = os.path.join(ROOT, "traces")
        p_ser, p_out = run_suite(proj, jobs=1, output="rep3")
        p_d, pd_out = run_suite(proj, dask=cluster.scheduler_address, output="rep4")
    assert statuses(d) == EXPECTED and norm(d_out) == norm(s_out)
    assert report_files("rep1") == report_files("rep2")
    assert p_ser.ok and p_d.ok and statuses(p_d) == statuses(p_ser) and norm(pd_out) == norm(p_out)


def test_dask_without_the_extra_is_a_clear_error(suite, monkeypatch):
    import builtins
    real = builtins.__import__

    def no_dask(name, *a, **k):
        if name == "distributed" or name.startswith("distributed."):
            raise ImportError("no dask here")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_dask)
    from tracevm.cli import main
    assert main(["test", suite, "--dask", "tcp://127.0.0.1:1"]) == 2


def _pytest(args, cwd):
    env = dict(os.environ)
    env.pop("PYTEST_ADDOPTS", None)
    return subprocess.run([sys.executable, "-m", "pytest",
                           "-q", "-rA", "-p", "no:cacheprovider", *args],
                          capture_output=True, text=True, cwd=cwd, env=env)


def _outcomes(text: str) -> dict:
    got = {}
    for m in re.finditer(r"^(PASSED|FAILED|ERROR|SKIPPED|XFAIL|XPASS) (\S+\.trace::\S+)", text, re.M):
        got[m.group(2)] = m.group(1)
    for m in re.finditer(r"^SKIPPED \[\d+\] (\S+\.trace)", text, re.M):
        got.setdefault(m.group(1) + "::(skip)", "SKIPPED")
    return got


def _failures(text: str) -> dict:
    """{test name: its failure section}; xdist runs items in another order, and its
    sections come in the order the items finished."""
    body = text.split("= short test summary info =")[0]
    body = re.sub(r"^\[gw\d+\] \S+ -- Python [^\n]*\n", "", body, flags=re.M)
    parts = re.split(r"^_{3,} (\S+) +_{3,}$", body, flags=re.M)
    return {parts[k]: parts[k + 1].strip().split("\n=")[0] for k in range(1, len(parts) - 1, 2)}


def test_pytest_xdist_same_results_and_update(suite):
    pytest.importorskip("xdist", reason="pytest-xdist is not installed")
    here = os.getcwd()
    serial = _pytest([suite], here)
    par = _pytest([suite, "-n", "2"], here)
    assert serial.returncode == par.returncode == 1, serial.stdout + serial.stderr
    s, p = _outcomes(serial.stdout), _outcomes(par.stdout)
    assert s == p and s["suite/solid_1.trace::frame.last"] == "FAILED", serial.stdout
    assert s["suite/textured.trace::frame.last"] == "PASSED"
    fs = _failures(serial.stdout)
    assert fs == _failures(par.stdout) and len(fs) == 4, serial.stdout
    assert "16 px differ" in fs["solid_1.trace::frame.last"]
    assert "does not match the recorded sha256" in par.stdout

    # the project's traces: the same items and outcomes under -n 2
    ps, pp = _pytest(["traces"], ROOT), _pytest(["traces", "-n", "2"], ROOT)
    assert ps.returncode == pp.returncode == 0, ps.stdout[-2000:]
    assert _outcomes(ps.stdout) == _outcomes(pp.stdout) and len(_outcomes(ps.stdout)) >= 30

    # --tracevm-update under -n 2: every worker's edits land in the one expectations file
    exp = os.path.join(suite, "expectations.toml")
    before = open(exp).read()
    upd = _pytest([suite, "-n", "2", "--tracevm-update"], here)
    after = open(exp).read()
    assert "# the generated suite" in after and after != before
    again = _pytest([suite, "-n", "2"], here)
    out = _outcomes(again.stdout)
    assert out["suite/solid_1.trace::frame.last"] == "PASSED"
    assert out["suite/solid_2.trace::frame.last"] == "PASSED", again.stdout
    # what cannot pass still does not: the trace errors
    assert out["suite/bad_syntax.trace::frame.last"] == "FAILED" and upd.returncode == 1


def test_dask_bad_address_is_a_clear_error_before_anything_is_written(suite, capsys):
    pytest.importorskip("distributed", reason="the dask extra (tracevm[dask]) is not installed")
    from tracevm.cli import main
    assert main(["test", suite, "--dask", "nonsense", "--output", "rep"]) == 2
    err = capsys.readouterr().err
    assert "bad Dask scheduler address 'nonsense'" in err and "Traceback" not in err
    assert not os.path.exists("rep")
