"""The pytest plugin, run in a fresh pytest session (pytester): trace collection from
expectations files, --tracevm-update, failure text, the trace_golden fixture.

The inner sessions disable plugin autoloading and load the plugin with ``-p``, so the
result is the same whether or not tracevm is installed (installed, its entry point would
register the plugin a second time)."""
import os

import pytest

from test_golden import D3D_TRACE, GL_TRACE

pytest_plugins = ["pytester"]

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture
def inner(pytester, monkeypatch):
    monkeypatch.setenv("PYTEST_DISABLE_PLUGIN_AUTOLOAD", "1")
    monkeypatch.setenv("PYTHONPATH", ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))

    def run(*args):
        return pytester.runpytest_inprocess("-p", "tracevm.tools.pytest_plugin", "-p", "no:cacheprovider",
                                             *args)
    return run


def make_folder(pytester):
    d = pytester.mkdir("traces")
    (d / "quad_d3d.trace").write_text(D3D_TRACE)
    (d / "quad_gl.trace").write_text(GL_TRACE)
    (d / "other.trace").write_text(D3D_TRACE)       # no entry: never collected
    (d / "expectations.toml").write_text(
        "# kept by --tracevm-update\n"
        '["quad_d3d.trace"]\n'
        'frame.last = { mode = "exact" }\n'
        '["quad_gl.trace"]\n'
        'frame.0 = { mode = "exact" }\n'
        'frame.last = { mode = "max_abs", limit = 1 }\n'
        'call.9 = { mode = "exact", skip = "not interesting" }\n')
    return d


def test_collect_update_pass_fail(pytester, inner):
    d = make_folder(pytester)
    r = inner("traces", "--collect-only", "-q")
    ids = [ln for ln in r.outlines if "::" in ln]
    assert ids == ["traces/quad_d3d.trace::frame.last", "traces/quad_gl.trace::frame.0",
                   "traces/quad_gl.trace::frame.last", "traces/quad_gl.trace::call.9"]
    r = inner("traces")
    r.assert_outcomes(failed=3, skipped=1)
    out = r.stdout.str()
    assert "no sha256 recorded" in out and "golden image" in out and "is missing" in out
    r = inner("traces", "--tracevm-update")
    r.assert_outcomes(passed=3, skipped=1)
    text = (d / "expectations.toml").read_text()
    assert text.startswith("# kept by --tracevm-update") and text.count("sha256") == 2
    assert sorted(os.listdir(d / "golden")) == ["quad_d3d.frame.last.png", "quad_gl.frame.0.png",
                                                "quad_gl.frame.last.png"]
    r = inner("traces", "-v")
    r.assert_outcomes(passed=3, skipped=1)
    r.stdout.fnmatch_lines(["*traces/quad_d3d.trace::frame.last PASSED*",
                            "*traces/quad_gl.trace::call.9 SKIPPED*not interesting*"])
    # alter a golden: the failure shows the measured difference and the image paths
    from tracevm.tools import imagecmp
    g = d / "golden" / "quad_gl.frame.last.png"
    a = imagecmp.load_png(str(g))
    a[0, 0, 2] ^= 0x80
    imagecmp.save_png(str(g), a)
    out_dir = pytester.path / "imgs"
    r = inner("traces", "--tracevm-output", str(out_dir))
    r.assert_outcomes(passed=2, failed=1, skipped=1)
    r.stdout.fnmatch_lines(["*quad_gl.trace::frame.last: 1 px over max_abs 1 (allowed 0)*",
                            "*difference: max |d| = 128 (R 0 G 0 B 128 A 0), 1 px differ*",
                            f"*obtained: {out_dir}/quad_gl.frame.last/obtained.png*",
                            f"*diff:     {out_dir}/quad_gl.frame.last/diff.png*"])
    assert sorted(os.listdir(out_dir / "quad_gl.frame.last")) == ["diff.png", "expected.png", "obtained.png"]
    inner("traces", "--tracevm-update").assert_outcomes(passed=3, skipped=1)
    inner("traces").assert_outcomes(passed=3, skipped=1)


def test_broken_trace_error_and_no_double_collection(pytester, inner):
    d = pytester.mkdir("t")
    (d / "bad.trace").write_text("glBegin(GL_TRIANGLES;\n")
    (d / "gl.trace").write_text(GL_TRACE)
    (d / "expectations.toml").write_text('["bad.trace"]\n["gl.trace"]\nbroken = "wrong on purpose"\n'
                                         'frame.last = { mode = "exact", sha256 = "00" }\n')
    r = inner("t", "t/bad.trace")        # the file twice on the command line: collected once
    r.assert_outcomes(failed=1, xfailed=1)
    r.stdout.fnmatch_lines(["*bad.trace:1:21: error: unexpected ';'*"])
    # a folder without expectations.toml is not collected at all
    e = pytester.mkdir("plain")
    (e / "x.trace").write_text(GL_TRACE)
    r = inner("plain")
    assert r.ret == pytest.ExitCode.NO_TESTS_COLLECTED


def test_trace_golden_fixture(pytester, inner):
    d = make_folder(pytester)
    pytester.makepyfile(test_fx="""
        import os
        def test_default_entry(trace_golden):
            o = trace_golden("traces/quad_d3d.trace")
            assert o.status in ("pass", "updated")

        def test_adhoc_tolerance(trace_golden):
            o = trace_golden("traces/other.trace", key="frame.last", mode="max_abs", limit=2)
            assert o.status in ("pass", "updated")

        def test_relative_to_test_file(trace_golden):
            o = trace_golden("traces/quad_gl.trace", key="frame.0")
            assert o.entry.key == "frame.0"
    """)
    r = inner("test_fx.py")
    r.assert_outcomes(failed=3)           # nothing recorded yet
    r = inner("test_fx.py", "--tracevm-update")
    r.assert_outcomes(passed=3)
    assert os.path.exists(d / "golden" / "other.frame.last.png")
    inner("test_fx.py").assert_outcomes(passed=3)
    from tracevm.tools import imagecmp
    g = d / "golden" / "other.frame.last.png"
    a = imagecmp.load_png(str(g))
    a[5:9, 5:9, 0] ^= 0x80
    imagecmp.save_png(str(g), a)
    r = inner("test_fx.py")
    r.assert_outcomes(passed=2, failed=1)
    r.stdout.fnmatch_lines(["*other.trace::frame.last: 16 px over max_abs 2*"])
