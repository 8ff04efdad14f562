"""Golden tests: image comparison, expectations files (parse, validate, round-trip update),
failure images and the HTML report; end to end through tracevm.api at the bottom."""
import os
import textwrap

import numpy as np
import pytest

from tracevm.tools import golden, imagecmp, report
from tracevm.tools.golden import Entry, Expectations, ExpectationsError


def img(h=4, w=5, value=(10, 20, 30, 255)):
    a = np.zeros((h, w, 4), np.uint8)
    a[...] = value
    return a


# ---------------------------------------------------------------- imagecmp

def test_pixel_hash_covers_shape_and_alpha():
    a = img()
    assert imagecmp.pixel_sha256(a) == imagecmp.pixel_sha256(a.copy())
    b = a.copy()
    b[0, 0, 3] = 254
    assert imagecmp.pixel_sha256(a) != imagecmp.pixel_sha256(b)
    # same bytes, other shape
    assert imagecmp.pixel_sha256(img(4, 5)) != imagecmp.pixel_sha256(img(5, 4))
    import hashlib
    assert imagecmp.pixel_sha256(a) == hashlib.sha256(b"4x5x4:" + a.tobytes()).hexdigest()


def test_png_roundtrip_is_exact(tmp_path):
    rng = np.random.default_rng(1)
    a = rng.integers(0, 256, (7, 9, 4), dtype=np.uint8)
    p = str(tmp_path / "a.png")
    imagecmp.save_png(p, a)
    assert imagecmp.pixel_sha256(imagecmp.load_png(p)) == imagecmp.pixel_sha256(a)


def test_modes():
    a = img()
    b = a.copy()
    b[0, 0, 0] += 3     # one pixel off by 3 in R
    b[1, 1, 3] -= 1     # one pixel off by 1 in A (alpha is compared)
    c = imagecmp.compare(b, a, "exact")
    assert not c.ok and c.differing == 2 and c.max_abs == 3 and c.channel_max == (3, 0, 0, 1)
    assert imagecmp.compare(a, a, "exact").ok
    assert imagecmp.compare(a, None, "exact", sha256=imagecmp.pixel_sha256(a)).ok
    assert imagecmp.compare(b, a, "max_abs", limit=3).ok
    r = imagecmp.compare(b, a, "max_abs", limit=2)
    assert not r.ok and r.pixels_over == 1
    assert imagecmp.compare(b, a, "max_abs", limit=2, max_pixels=1).ok
    assert imagecmp.compare(b, a, "max_abs", limit=0, max_pixels=1).pixels_over == 2
    rms = np.sqrt((9 + 1) / a.size)
    assert imagecmp.compare(b, a, "rms", limit=0.0).rms == pytest.approx(rms)
    assert imagecmp.compare(b, a, "rms", limit=rms + 1e-9).ok
    assert not imagecmp.compare(b, a, "rms", limit=rms * 0.99).ok
    s = imagecmp.compare(img(4, 5), img(5, 5), "max_abs", limit=255)
    assert not s.ok and s.shape_mismatch and "size differs" in s.message


def test_diff_image():
    a = img(value=(200, 200, 200, 255))
    b = a.copy()
    b[2, 3] = (0, 0, 0, 255)
    b[0, 0, 1] = 201
    d = imagecmp.diff_image(b, a, limit=1)
    assert d.shape == a.shape and (d[..., 3] == 255).all()
    assert d[2, 3, 0] == 128 + (200 * 127) // 255 and d[2, 3, 1] == 0   # red, by size
    assert tuple(d[0, 0, :3]) == (160, 110, 0)               # within the limit: amber
    assert d[1, 1, 0] == d[1, 1, 1] == d[1, 1, 2] < 80       # same: dim grey
    e = imagecmp.diff_image(img(4, 5), img(4, 6))
    assert e.shape == (4, 6, 4) and tuple(e[0, 5, :3]) == (255, 0, 255)


# ---------------------------------------------------------------- expectations

SAMPLE = textwrap.dedent('''\
    # expectations for the sample folder; this comment must survive --update
    ["a.trace"]
    frame.last = { mode = "exact", sha256 = "00" }   # trailing comment
    call.7 = { mode = "max_abs", limit = 2, max_pixels = 10 }

    ["b.trace"]
    size = "32x16"
    [ "b.trace".frame.0 ]
    mode = "rms"
    limit = 0.5

    ["c.trace"]
    skip = "needs a texture file"

    ["d.trace"]
    broken = "wrong blend"
    frame.last = { mode = "exact" }
''')


def test_parse_entries_and_options(tmp_path):
    ex = Expectations(str(tmp_path), SAMPLE)
    assert ex.traces() == ["a.trace", "b.trace", "c.trace", "d.trace"]
    a = ex.entries("a.trace")
    assert [(e.key, e.mode) for e in a] == [("frame.last", "exact"), ("call.7", "max_abs")]
    assert a[0].sha256 == "00" and a[1].limit == 2 and a[1].max_pixels == 10
    assert a[0].golden == os.path.join(str(tmp_path), "golden", "a.frame.last.png")
    assert a[1].name.endswith("a.trace::call.7")
    b = ex.entries("b.trace")
    assert [(e.key, e.mode, e.limit) for e in b] == [("frame.0", "rms", 0.5)]
    assert ex.options("b.trace") == {"size": (32, 16), "backend": None}
    c = ex.entries("c.trace")
    assert [(e.key, e.skip) for e in c] == [("frame.last", "needs a texture file")]
    assert ex.entries("d.trace")[0].broken == "wrong blend"


@pytest.mark.parametrize("text, msg", [
    ('["a.trace"]\nframe.first = { mode = "exact" }\n', "bad expectation key"),
    ('["a.trace"]\nframe.last = { mode = "fuzzy" }\n', "mode 'fuzzy'"),
    ('["a.trace"]\nframe.last = { mode = "rms" }\n', "needs a limit"),
    ('["a.trace"]\nframe.last = { mode = "exact", tolerance = 1 }\n', "unknown key 'tolerance'"),
    ('["a.trace"]\nsize = "big"\n', "size"),
    ('["a.trace"]\nframes.last = { mode = "exact" }\n', "unknown key 'frames'"),
    ('["a.trace"\n', "expectations.toml"),
    ('["a.trace"]\nframe.last = { mode = "max_abs", limit = 1, max_pixels = -1 }\n', "max_pixels"),
])
def test_validation_errors(tmp_path, text, msg):
    with pytest.raises(ExpectationsError) as ei:
        Expectations(str(tmp_path), text)
    assert msg in str(ei.value) and "expectations.toml" in str(ei.value)


def test_record_keeps_comments_and_order(tmp_path):
    (tmp_path / "expectations.toml").write_text(SAMPLE)
    ex = Expectations.load(str(tmp_path))
    a0, a1 = ex.entries("a.trace")
    pic = img(value=(1, 2, 3, 4))
    assert ex.record(a0, pic) is True
    assert ex.record(a1, pic) is True          # writes the golden PNG only
    assert ex.record(a1, pic) is False         # unchanged the second time
    ex.add_trace("e.trace")
    ex.save()
    text = (tmp_path / "expectations.toml").read_text()
    assert text.startswith("# expectations for the sample folder; this comment must survive --update\n")
    assert "# trailing comment" in text
    assert f'sha256 = "{imagecmp.pixel_sha256(pic)}"' in text
    assert text.index('["a.trace"]') < text.index('["b.trace"]') < text.index('["c.trace"]') \
        < text.index('["d.trace"]') < text.index('"e.trace"')
    assert 'mode = "max_abs", limit = 2, max_pixels = 10' in text
    again = Expectations.load(str(tmp_path))
    assert again.entries("a.trace")[0].sha256 == imagecmp.pixel_sha256(pic)
    assert [e.key for e in again.entries("e.trace")] == ["frame.last"]
    assert (imagecmp.load_png(str(tmp_path / "golden" / "a.call.7.png")) == pic).all()


def test_check_image_rules(tmp_path):
    pic = img()
    g = str(tmp_path / "golden" / "t.frame.last.png")
    e = Entry(folder=str(tmp_path), trace="t.trace", key="frame.last", mode="exact", golden=g)
    assert golden.check_image(e, pic).status == "fail"             # nothing recorded
    e.sha256 = imagecmp.pixel_sha256(pic)
    assert golden.check_image(e, pic).status == "pass"             # hash only, no PNG
    os.makedirs(os.path.dirname(g))
    altered = pic.copy()
    altered[0, 0] = (255, 0, 0, 255)
    imagecmp.save_png(g, altered)
    o = golden.check_image(e, pic)                                  # altered golden PNG
    assert o.status == "fail" and "does not match the recorded sha256" in o.message
    assert o.comparison.differing == 1
    m = Entry(folder=str(tmp_path), trace="t.trace", key="frame.last", mode="max_abs", limit=255,
              golden=str(tmp_path / "missing.png"))
    assert "missing" in golden.check_image(m, pic).message
    m.golden = g
    assert golden.check_image(m, pic).status == "pass"
    b = Entry(folder=str(tmp_path), trace="t.trace", key="frame.last", mode="exact",
              sha256="0" * 64, broken="known", golden=g)
    assert golden.apply_labels(golden.check_image(b, pic)).status == "xfail"
    b.sha256 = imagecmp.pixel_sha256(altered)
    assert golden.apply_labels(golden.check_image(b, altered)).status == "xpass"


def test_failure_images_and_report(tmp_path):
    exp = img(value=(100, 100, 100, 255))
    got = exp.copy()
    got[1, 2] = (0, 255, 0, 255)
    e = Entry(folder=str(tmp_path), trace="x.trace", key="frame.last", mode="max_abs", limit=1,
              golden=str(tmp_path / "g.png"))
    imagecmp.save_png(e.golden, exp)
    o = golden.check_image(e, got)
    assert o.failed
    out = str(tmp_path / "out")
    d = golden.write_failure_images(out, o)
    assert sorted(os.listdir(d)) == ["diff.png", "expected.png", "obtained.png"]
    assert (imagecmp.load_png(os.path.join(d, "obtained.png")) == got).all()
    ok = golden.Outcome(Entry(folder=str(tmp_path), trace="y.trace", key="call.3"), "pass")
    path = report.write_report(out, [o, ok], "1 failed, 1 passed")
    html = open(path).read()
    assert "x.trace::frame.last" in html and "y.trace::call.3" in html
    assert 'src="x.frame.last/obtained.png"' in html and 'src="x.frame.last/expected.png"' in html
    assert 'src="x.frame.last/diff.png"' in html
    assert "1 px over max_abs 1" in html and "1 failed, 1 passed" in html
    # a stale failure folder from an earlier run is removed, a user's folder is not
    os.makedirs(os.path.join(out, "old.frame.last"))
    imagecmp.save_png(os.path.join(out, "old.frame.last", "diff.png"), exp)
    os.makedirs(os.path.join(out, "mine"))
    open(os.path.join(out, "mine", "notes.txt"), "w").close()
    report.prune_stale(out, {"x.frame.last"})
    assert sorted(os.listdir(out)) == ["index.html", "mine", "x.frame.last"]


def test_discover(tmp_path):
    (tmp_path / "expectations.toml").write_text('["a.trace"]\n["gone.trace"]\n')
    (tmp_path / "a.trace").write_text("")
    (tmp_path / "b.trace").write_text("")
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "expectations.toml").write_text('["s.trace"]\n')
    (sub / "s.trace").write_text("")
    (tmp_path / "golden").mkdir()
    (tmp_path / "golden" / "expectations.toml").write_text('["never.trace"]\n')
    jobs, unlisted, problems = golden.discover([str(tmp_path)])
    assert [j.trace for j in jobs] == ["a.trace", "gone.trace", "s.trace"]
    assert [os.path.basename(u) for u in unlisted] == ["b.trace"]
    assert problems == []
    jobs, _, problems = golden.discover([str(tmp_path / "b.trace"), str(tmp_path / "nope")])
    assert jobs == [] and len(problems) == 2 and "no entry" in problems[0]
    jobs, _, _ = golden.discover([str(tmp_path / "b.trace")], add_missing=True)
    assert [j.trace for j in jobs] == ["b.trace"] and jobs[0].expectations.dirty
    jobs, _, _ = golden.discover([str(sub / "expectations.toml")])
    assert [j.trace for j in jobs] == ["s.trace"]


def test_progress_plain_and_tty():
    import io
    s = io.StringIO()
    p = golden.Progress(2, s, tty=False)
    p.start("a.trace")
    p.calls(100)
    p.finish_trace("PASS    a.trace (0.01 s)")
    p.finish_trace("FAIL    b.trace (0.01 s)", ["frame.last: FAIL x"], important=True)
    p.summary("tracevm test: 1 passed, 1 failed in 0.02 s")
    assert s.getvalue().splitlines() == ["PASS    a.trace (0.01 s)", "FAIL    b.trace (0.01 s)",
                                         "    frame.last: FAIL x", "tracevm test: 1 passed, 1 failed in 0.02 s"]
    t = io.StringIO()
    p = golden.Progress(2, t, tty=True)
    p.start("a.trace")
    p.finish_trace("PASS    a.trace (0.01 s)")
    p.summary("done")
    out = t.getvalue()
    assert "\r[" in out and "1/2" in out and "PASS    a.trace" not in out and out.endswith("done\n")


# ---------------------------------------------------------------- end to end (tracevm.api)

#: a small D3D trace: two stages (the seed's emboss arrangement), two draws, blending
D3D_TRACE = """\
tvRenderTarget(16, 16);
DWORD texels[16] = { 0x80FF0000, 0x8000FF00, 0x800000FF, 0x80FFFFFF,
                     0x40FF0000, 0x4000FF00, 0x400000FF, 0x40FFFFFF,
                     0xC0FF0000, 0xC000FF00, 0xC00000FF, 0xC0FFFFFF,
                     0xFFFF0000, 0xFF00FF00, 0xFF0000FF, 0xFFFFFFFF };
LPDIRECT3DTEXTURE2 t = tvCreateTexture(4, 4, "A8R8G8B8", texels);
D3DTLVERTEX quad[] = {
  { 0, 0, 0.5, 1, 0xFFFFFFFF, 0, 0 },
  { 16, 0, 0.5, 1, 0xFF808080, 1, 0 },
  { 0, 16, 0.5, 1, 0xFFFFFFFF, 0, 1 },
  { 16, 16, 0.5, 1, 0xFF808080, 1, 1 },
};
D3DTLVERTEX tri[] = {
  { 0, 0, 0.25, 1, 0x80FFFF00, 0, 0 },
  { 12, 0, 0.25, 1, 0x80FFFF00, 1, 0 },
  { 0, 12, 0.25, 1, 0x80FFFF00, 0, 1 },
};
pd3dDevice->Clear(0, NULL, D3DCLEAR_TARGET, 0xFF000040, 1.0, 0);
pd3dDevice->BeginScene();
pd3dDevice->SetTexture(0, t);
pd3dDevice->SetTexture(1, t);
pd3dDevice->SetTextureStageState(0, D3DTSS_COLOROP, D3DTOP_MODULATE);
pd3dDevice->SetTextureStageState(0, D3DTSS_COLORARG1, D3DTA_TEXTURE);
pd3dDevice->SetTextureStageState(0, D3DTSS_COLORARG2, D3DTA_DIFFUSE);
pd3dDevice->SetTextureStageState(0, D3DTSS_ALPHAOP, D3DTOP_SELECTARG1);
pd3dDevice->SetTextureStageState(0, D3DTSS_ALPHAARG1, D3DTA_TEXTURE);
pd3dDevice->SetTextureStageState(1, D3DTSS_COLOROP, D3DTOP_SELECTARG2);
pd3dDevice->SetTextureStageState(1, D3DTSS_COLORARG2, D3DTA_CURRENT);
pd3dDevice->SetTextureStageState(1, D3DTSS_ALPHAOP, D3DTOP_ADDSIGNED);
pd3dDevice->SetTextureStageState(1, D3DTSS_ALPHAARG1, D3DTA_TEXTURE | D3DTA_COMPLEMENT);
pd3dDevice->SetTextureStageState(1, D3DTSS_ALPHAARG2, D3DTA_CURRENT);
pd3dDevice->DrawPrimitive(D3DPT_TRIANGLESTRIP, D3DFVF_XYZRHW | D3DFVF_DIFFUSE | D3DFVF_TEX1, quad, 4, 0);
pd3dDevice->SetTextureStageState(0, D3DTSS_COLOROP, D3DTOP_SELECTARG1);
pd3dDevice->SetTextureStageState(0, D3DTSS_COLORARG1, D3DTA_DIFFUSE);
pd3dDevice->SetTextureStageState(0, D3DTSS_ALPHAARG1, D3DTA_DIFFUSE);
pd3dDevice->SetTextureStageState(1, D3DTSS_COLOROP, D3DTOP_DISABLE);
pd3dDevice->SetRenderState(D3DRENDERSTATE_ALPHABLENDENABLE, TRUE);
pd3dDevice->SetRenderState(D3DRENDERSTATE_SRCBLEND, D3DBLEND_SRCALPHA);
pd3dDevice->SetRenderState(D3DRENDERSTATE_DESTBLEND, D3DBLEND_INVSRCALPHA);
pd3dDevice->DrawPrimitive(D3DPT_TRIANGLELIST, D3DFVF_XYZRHW | D3DFVF_DIFFUSE | D3DFVF_TEX1, tri, 3, 0);
pd3dDevice->EndScene();
pd3dDevice->Present(NULL, NULL, NULL, NULL);
"""

#: a small GL trace: COMBINE modulate on unit 0, then a blended untextured triangle; two frames
GL_TRACE = """\
tvRenderTarget(16, 16);
GLuint tex;
glGenTextures(1, &tex);
glBindTexture(GL_TEXTURE_2D, tex);
glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA, 2, 2, 0, GL_RGBA, GL_UNSIGNED_BYTE,
             { 255, 0, 0, 128,   0, 255, 0, 64,
               0, 0, 255, 192,   255, 255, 255, 255 });
glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
glMatrixMode(GL_PROJECTION);
glLoadIdentity();
glOrtho(0, 1, 0, 1, -1, 1);
glMatrixMode(GL_MODELVIEW);
glLoadIdentity();
glClearColor(0.0, 0.0, 0.25, 1.0);
glClear(GL_COLOR_BUFFER_BIT);
SwapBuffers();
glClear(GL_COLOR_BUFFER_BIT);
glActiveTexture(GL_TEXTURE0);
glEnable(GL_TEXTURE_2D);
glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_COMBINE);
glTexEnvi(GL_TEXTURE_ENV, GL_COMBINE_RGB, GL_MODULATE);
glTexEnvi(GL_TEXTURE_ENV, GL_SOURCE0_RGB, GL_TEXTURE);
glTexEnvi(GL_TEXTURE_ENV, GL_SOURCE1_RGB, GL_PRIMARY_COLOR);
glTexEnvi(GL_TEXTURE_ENV, GL_COMBINE_ALPHA, GL_REPLACE);
glTexEnvi(GL_TEXTURE_ENV, GL_SOURCE0_ALPHA, GL_TEXTURE);
glBegin(GL_QUADS);
glColor4f(1.0, 0.5, 1.0, 1.0);
glTexCoord2f(0, 0); glVertex2f(0, 0);
glTexCoord2f(1, 0); glVertex2f(1, 0);
glTexCoord2f(1, 1); glVertex2f(1, 1);
glTexCoord2f(0, 1); glVertex2f(0, 1);
glEnd();
glEnable(GL_BLEND);
glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
glDisable(GL_TEXTURE_2D);
glBegin(GL_TRIANGLES);
glColor4f(1.0, 1.0, 0.0, 0.5);
glVertex2f(0, 0); glVertex2f(0.75, 0); glVertex2f(0, 0.75);
glEnd();
SwapBuffers();
"""


def write_traces(folder):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "quad_d3d.trace").write_text(D3D_TRACE)
    (folder / "quad_gl.trace").write_text(GL_TRACE)
    return folder


def test_run_update_pass_alter_fail_restore(tmp_path, monkeypatch):
    import io
    import tracevm.api as tv

    monkeypatch.chdir(tmp_path)
    folder = write_traces(tmp_path / "traces")
    (folder / "expectations.toml").write_text(
        '# golden images of the tool tests\n'
        '["quad_gl.trace"]\n'
        'frame.0 = { mode = "exact" }\n'
        'frame.last = { mode = "max_abs", limit = 1 }   # tolerance kept by --update\n'
        'call.29 = { mode = "rms", limit = 0.5 }\n')
    out = io.StringIO()
    run = golden.run_tests([str(folder)], update=True, add_missing=True, stream=out, tty=False)
    assert run.ok, out.getvalue()
    assert run.counts() == {"updated": 4}
    text = (folder / "expectations.toml").read_text()
    assert text.startswith("# golden images of the tool tests\n") and "# tolerance kept" in text
    assert '["quad_d3d.trace"]' in text and text.count("sha256") == 2
    assert sorted(os.listdir(folder / "golden")) == [
        "quad_d3d.frame.last.png", "quad_gl.call.29.png", "quad_gl.frame.0.png", "quad_gl.frame.last.png"]
    # the goldens are the renders
    r = tv.run(str(folder / "quad_gl.trace"))
    assert (imagecmp.load_png(str(folder / "golden" / "quad_gl.frame.last.png")) == r.image).all()
    assert (imagecmp.load_png(str(folder / "golden" / "quad_gl.frame.0.png")) == r.frames[0]).all()
    assert not (imagecmp.load_png(str(folder / "golden" / "quad_gl.call.29.png")) == r.image).all()

    out = io.StringIO()
    run = golden.run_tests([str(folder)], stream=out, tty=False)
    assert run.ok and run.counts() == {"pass": 4}, out.getvalue()
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("PASS    traces/quad_gl.trace (") and lines[1].startswith("PASS    traces/quad_d3d")
    assert lines[-1].startswith("tracevm test: 4 passed in ")
    assert not (tmp_path / golden.DEFAULT_OUTPUT).exists()

    # alter one golden of each kind: exact (its PNG) and max_abs (3 levels on many pixels)
    g = folder / "golden" / "quad_d3d.frame.last.png"
    a = imagecmp.load_png(str(g))
    a[0:4, 0:4, 0] ^= 0x40
    imagecmp.save_png(str(g), a)
    g2 = folder / "golden" / "quad_gl.frame.last.png"
    b = imagecmp.load_png(str(g2))
    b[8:, :, 1] = np.clip(b[8:, :, 1].astype(int) + 3, 0, 255).astype(np.uint8)
    imagecmp.save_png(str(g2), b)
    out = io.StringIO()
    run = golden.run_tests([str(folder)], stream=out, tty=False)
    assert not run.ok and run.counts() == {"fail": 2, "pass": 2}
    s = out.getvalue()
    assert "FAIL    traces/quad_d3d.trace" in s and "does not match the recorded sha256" in s
    assert "px over max_abs 1 (allowed 0)" in s and "report: tracevm-test-output/index.html" in s
    rep = tmp_path / golden.DEFAULT_OUTPUT
    for slug in ("quad_d3d.frame.last", "quad_gl.frame.last"):
        assert sorted(os.listdir(rep / slug)) == ["diff.png", "expected.png", "obtained.png"]
    assert (imagecmp.load_png(str(rep / "quad_d3d.frame.last" / "expected.png")) == a).all()
    d = imagecmp.load_png(str(rep / "quad_d3d.frame.last" / "diff.png"))
    assert (d[0:4, 0:4, 0] > 128).all() and (d[0:4, 0:4, 1] == 0).all() and (d[8:, 8:, 0] < 128).all()
    html = (rep / "index.html").read_text()
    assert "quad_d3d.trace::frame.last" in html and "quad_gl.trace::frame.last" in html
    assert html.count("<figure>") >= 6

    # cmd_test: exit 1 now; --update restores; then exit 0 and the stale report is gone
    import argparse
    p = argparse.ArgumentParser()
    golden.add_test_arguments(p)
    assert golden.cmd_test(p.parse_args([str(folder), "-q"])) == 1
    assert golden.cmd_test(p.parse_args([str(folder), "--update", "-q"])) == 0
    assert golden.cmd_test(p.parse_args([str(folder)])) == 0
    assert not (rep / "quad_d3d.frame.last").exists()
    assert "0 failed" not in (rep / "index.html").read_text()  # rewritten as a passing report
    assert "4 passed" in (rep / "index.html").read_text()


def test_labels_errors_and_bad_keys(tmp_path, monkeypatch):
    import io

    monkeypatch.chdir(tmp_path)
    folder = write_traces(tmp_path / "t")
    (folder / "bad.trace").write_text("glBegin(GL_TRIANGLES;\n")
    (folder / "expectations.toml").write_text(
        '["quad_d3d.trace"]\nskip = "not today"\n'
        '["quad_gl.trace"]\nbroken = "known bad"\nframe.last = { mode = "exact", sha256 = "ab" }\n'
        'frame.9 = { mode = "exact", sha256 = "ab" }\n'
        '["bad.trace"]\n'
        '["missing.trace"]\n')
    out = io.StringIO()
    run = golden.run_tests([str(folder)], stream=out, tty=False)
    c = run.counts()
    assert c == {"skip": 1, "xfail": 2, "error": 2}, out.getvalue()
    s = out.getvalue()
    assert "bad.trace:1:" in s and "error" in s           # the parser's diagnostic, with position
    assert "missing.trace not found" in s
    assert "frame.9: the trace presents 2 frame(s)" in s
    assert not run.ok


def test_alpha_key_says_what_is_compared(tmp_path):
    """``alpha = true`` (and a file that does not say) compares RGBA, as before;
    ``alpha = false`` compares what the screen showed: an alpha-only change passes, the
    golden PNG is RGB, and a new trace added with --update says ``alpha = false``."""
    text = ('["rgba.trace"]\nalpha = true\nframe.last = { mode = "exact" }\n'
            '["rgb.trace"]\nalpha = false\nframe.last = { mode = "exact" }\n'
            '["old.trace"]\nframe.last = { mode = "exact" }\n'
            '["mixed.trace"]\nalpha = false\nframe.0 = { mode = "exact", alpha = true }\n'
            'frame.1 = { mode = "max_abs", limit = 0 }\n')
    (tmp_path / "expectations.toml").write_text(text)
    ex = Expectations.load(str(tmp_path))
    assert [e.alpha for e in ex.entries("rgba.trace")] == [True]
    assert [e.alpha for e in ex.entries("rgb.trace")] == [False]
    assert [e.alpha for e in ex.entries("old.trace")] == [True]
    assert [e.alpha for e in ex.entries("mixed.trace")] == [True, False]
    pic = img(value=(10, 20, 30, 64))
    other_alpha = img(value=(10, 20, 30, 200))
    for name in ("rgba.trace", "rgb.trace", "old.trace"):
        e = ex.entries(name)[0]
        ex.record(e, pic)
        ok = golden.check_image(e, other_alpha).status
        assert ok == ("pass" if name == "rgb.trace" else "fail"), name
        assert golden.check_image(e, pic).status == "pass"
        assert golden.check_image(e, img(value=(11, 20, 30, 64))).status == "fail"
    from PIL import Image
    assert Image.open(ex.entries("rgb.trace")[0].golden).mode == "RGB"
    assert Image.open(ex.entries("rgba.trace")[0].golden).mode == "RGBA"
    m = ex.entries("mixed.trace")[1]                  # max_abs, RGB only
    ex.record(m, pic)
    assert golden.check_image(m, other_alpha).status == "pass"
    ex.add_trace("new.trace")
    ex.save()
    assert '["new.trace"]\nalpha = false\n' in (tmp_path / "expectations.toml").read_text()
    with pytest.raises(ExpectationsError, match="alpha must be true or false"):
        Expectations(str(tmp_path), '["a.trace"]\nalpha = "no"\n')
