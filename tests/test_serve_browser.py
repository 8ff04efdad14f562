"""End-to-end tests of the ``tracevm serve`` page in a real browser: Debian's Chromium,
headless, driven by Playwright (no browser download: it is pointed at the installed one).

They start ``python -m tracevm serve`` on a copy of some traces and use the page as a person
would: open a trace and see its picture, type a typo and see the diagnostic mark, fix it
and see the picture change, click a pixel and read its history, scrub the draws, hover a
texture, accept a golden, keep an unsaved edit over a reload and save it. What the page
shows is checked against the tools' own Python APIs. Set TRACEVM_SCREENSHOT=FILE.png to
keep the screenshot the README shows (docs/workbench.png)."""
from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("starlette", reason="the serve extra (starlette, uvicorn) is not installed")
pytest.importorskip("uvicorn", reason="the serve extra (starlette, uvicorn) is not installed")
sync_api = pytest.importorskip("playwright.sync_api",
                               reason="playwright is not installed (pip install playwright)")

import tracevm.api as tv
from tracevm.tools import imagecmp

REPO = Path(__file__).resolve().parents[1]
CHROMIUM = os.environ.get("TRACEVM_CHROMIUM", "/usr/bin/chromium")
if not os.access(CHROMIUM, os.X_OK):
    pytest.skip(f"no Chromium at {CHROMIUM} (apt-get install chromium, or set TRACEVM_CHROMIUM)",
                allow_module_level=True)

TIMEOUT = 30_000   # ms: generous, the machine is shared


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    root = tmp_path_factory.mktemp("serve") / "traces"
    root.mkdir()
    for name in ("emboss_2d.trace", "emboss_sphere_d3d.trace"):
        shutil.copy(REPO / "traces" / name, root / name)
    shutil.copy(REPO / "traces" / "emboss_2d.trace", root / "accept.trace")
    shutil.copy(REPO / "traces" / "emboss_2d.trace", root / "draft.trace")
    (root / "expectations.toml").write_text(
        '# golden entries for the browser test\n'
        '["accept.trace"]\nframe.last = { mode = "exact", sha256 = "%s" }\n' % ("0" * 64))
    log = open(root.parent / "serve.log", "w+")
    proc = subprocess.Popen([sys.executable, "-m", "tracevm", "serve", str(root), "--port", "0",
                             "--max-statements", "300000"],
                            stdout=subprocess.PIPE, stderr=log, text=True)
    line = proc.stdout.readline()
    m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
    if not m:
        proc.kill()
        log.seek(0)
        pytest.fail(f"tracevm serve did not start: {line!r} {log.read()}")
    yield root, m.group(0)
    proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
    log.close()


@pytest.fixture(scope="module")
def browser():
    try:
        pw = sync_api.sync_playwright().start()
    except Exception as e:   # e.g. Playwright's driver cannot run here
        pytest.skip(f"Playwright does not start: {e}")
    try:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
    except Exception as e:   # a broken or unlaunchable browser: skip, saying why
        pw.stop()
        pytest.skip(f"Chromium at {CHROMIUM} does not start: {e}")
    yield b
    b.close()
    pw.stop()


@pytest.fixture()
def page(browser, served):
    ctx = browser.new_context(viewport={"width": 1480, "height": 900})
    pg = ctx.new_page()
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.set_default_timeout(TIMEOUT)
    yield pg
    ctx.close()
    assert not errors, errors


PICTURE_CURRENT = ("S.render !== null && S.render.sourceText === $('code').value && "
                   "($('picture').dataset.src || '').includes(S.render.result)")


def open_trace(page, url, name):
    page.goto(f"{url}#{name}")
    page.wait_for_function("typeof S !== 'undefined' && S.path === %r && %s" % (name, PICTURE_CURRENT))


def renders(page) -> int:
    return page.evaluate("S.renders")


def wait_render_after(page, n):
    page.wait_for_function(f"S.renders > {n} && !S.ctl.render.pending && {PICTURE_CURRENT}")


def shown_image(page) -> np.ndarray:
    """The PNG the picture canvas shows, fetched by the browser's own URL."""
    from PIL import Image

    src = page.eval_on_selector("#picture", "c => new URL(c.dataset.src, location.href).href")
    body = page.request.get(src).body()
    return np.asarray(Image.open(io.BytesIO(body)).convert("RGBA"))


def canvas_pixel(page, x, y) -> list:
    return page.evaluate(f"Array.from(S.pictureData.data.slice(({y} * S.pictureData.width + {x}) * 4, "
                         f"({y} * S.pictureData.width + {x}) * 4 + 4))")


def at_element(box, w, h, x, y):
    """A point over element pixel (x, y) of a w x h picture shown in ``box``, on whole CSS
    pixels (mouse events carry integer client coordinates), and the pixel the page maps that
    point to: ``((dx, dy) relative to the box, (px, py))``."""
    X = round(box["x"] + (x + 0.5) * box["width"] / w)
    Y = round(box["y"] + (y + 0.5) * box["height"] / h)
    px = int((X - box["x"]) / box["width"] * w)
    py = int((Y - box["y"]) / box["height"] * h)
    return (X - box["x"], Y - box["y"]), (px, py)


def replace_in_editor(page, old, new):
    """Select ``old`` in the editor and type ``new`` over it, key by key."""
    start = page.evaluate(f"$('code').value.indexOf({old!r})")
    assert start >= 0 and page.evaluate(f"$('code').value.indexOf({old!r}, {start + 1})") < 0
    page.evaluate(f"(() => {{ const t = $('code'); t.focus(); t.setSelectionRange({start}, {start + len(old)}); }})()")
    page.keyboard.type(new)


def test_open_typo_fix_probe(page, served):
    root, url = served
    open_trace(page, url, "emboss_2d.trace")
    want = tv.run(tv.load(root / "emboss_2d.trace")).image
    assert np.array_equal(shown_image(page), want)
    assert canvas_pixel(page, 300, 100) == list(want[100, 300])
    assert page.inner_text("#diagnostics").strip() == "no diagnostics"

    # a typo: the checker's mark appears under it, at its line
    n = renders(page)
    replace_in_editor(page, "COLOROP, D3DTOP_ADDSIGNED", "COLOROP, D3DTOP_ADDSIGNDE")
    mark = page.wait_for_selector("#highlight .diag.error")
    assert mark.inner_text() == "D3DTOP_ADDSIGNDE"
    diag = page.inner_text("#diagnostics")
    assert "emboss_2d.trace:66:53: error: unknown name 'D3DTOP_ADDSIGNDE' (did you mean 'D3DTOP_ADDSIGNED'?)" in diag
    assert page.inner_text("#gutter .err") == "66"
    page.wait_for_selector("#picture-box.stale")           # the picture says it is old
    assert page.is_visible("#dirty")

    # the fix (a different op): the mark goes, the picture changes to the new render
    n = renders(page)
    replace_in_editor(page, "COLOROP, D3DTOP_ADDSIGNDE", "COLOROP, D3DTOP_SUBTRACT")
    wait_render_after(page, n)
    assert page.query_selector("#highlight .diag") is None
    text = page.input_value("#code")
    new = tv.run(tv.loads(text, "emboss_2d.trace", base_dir=root)).image
    assert not np.array_equal(new, want)
    assert np.array_equal(shown_image(page), new)
    assert not page.is_visible("#stale")

    # click a pixel: its history, as `tracevm probe` prints it
    from tracevm.tools.probe import format_report, run_probe

    box = page.query_selector("#picture").bounding_box()
    w, h = page.evaluate("[$('picture').width, $('picture').height]")
    (cx, cy), (px, py) = at_element(box, w, h, 300, 100)
    page.click("#picture", position={"x": cx, "y": cy})
    page.wait_for_function("$('history').textContent.includes('final: pixel')")
    rep = run_probe(tv.loads(text, "emboss_2d.trace", base_dir=root), px, py)
    rep.trace = "emboss_2d.trace"
    assert page.inner_text("#history").strip() == format_report(rep).strip()
    page.hover("#picture", position={"x": cx, "y": cy})
    assert page.inner_text("#pixel-readout").startswith(f"({px}, {py}) = ({', '.join(str(v) for v in new[py, px])})")


def test_scrub_draws_state_combiner_textures(page, served):
    root, url = served
    open_trace(page, url, "emboss_2d.trace")
    draws = page.evaluate("S.render.draws.map(d => [d.call, d.name])")
    assert len(draws) == 2 and page.eval_on_selector("#scrub", "s => s.max") == "2"
    from tracevm.tools.golden import render_keys

    trace = tv.load(root / "emboss_2d.trace")
    after = render_keys(trace, [f"call.{c}" for c, _ in draws])
    for k, (call, name) in enumerate(draws):
        page.eval_on_selector("#scrub", f"s => {{ s.value = '{k}'; s.dispatchEvent(new Event('input')); }}")
        page.wait_for_function(f"$('picture').dataset.src.endsWith('/draw{k}.png') && S.pictureData")
        assert page.inner_text("#draw-label").startswith(f"after draw {k + 1}/2: call {call} {name}")
        assert np.array_equal(shown_image(page), after[f"call.{call}"])
        page.click("#tabs button[data-tab=state]")
        assert page.inner_text("#state").startswith(f"=== call {call}: {name}")
        page.click("#tabs button[data-tab=combiner]")
        assert "stage 0: rgb" in page.inner_text("#equations")
        page.wait_for_function("document.querySelector('#dataflow img') && document.querySelector('#dataflow img').naturalWidth > 100")
    # the first draw is the height map alone; the framebuffer after it differs from the frame
    assert not np.array_equal(after[f"call.{draws[0][0]}"], tv.run(trace).image)

    # the bound texture: hover a texel, read its value
    from tracevm.tools.explain import DrawCatcher

    catcher = DrawCatcher()
    tv.run(trace, observer=catcher)
    tex = catcher.draws[1][0].units[0].texture
    page.click("#tabs button[data-tab=textures]")
    img = page.wait_for_selector("#textures .level img")
    page.wait_for_function("document.querySelector('#textures .level img').naturalWidth > 0")
    b = img.bounding_box()
    lw, lh = tex.width, tex.height
    (cx, cy), (s, t) = at_element(b, lw, lh, 37, 21)
    img.hover(position={"x": cx, "y": cy})
    page.wait_for_function("document.querySelector('#textures .texel').textContent.includes('texel (')")
    v = tex.levels[0][:, 0, t, s]
    want = f"texel ({s}, {t}) = (" + ", ".join(f"{x:.4f}" for x in v) + ")"
    assert want in page.inner_text("#textures .texel")


def test_an_endless_loop_is_marked_and_the_page_recovers(page, served):
    root, url = served
    open_trace(page, url, "emboss_2d.trace")
    good = page.input_value("#code")
    page.fill("#code", good + "\nint spin = 0;\nwhile (1) { spin = spin + 1; }\n")
    page.wait_for_function("$('diagnostics').textContent.includes('statement limit of 300,000')")
    mark = page.wait_for_selector("#highlight .diag.error")
    assert mark.inner_text() == "while"                 # marked at the loop
    assert page.inner_text("#gutter .err") == str(good.count("\n") + 3)
    assert page.is_visible("#stale")
    n = renders(page)
    page.fill("#code", good)
    wait_render_after(page, n)
    assert np.array_equal(shown_image(page), tv.run(tv.load(root / "emboss_2d.trace")).image)
    assert (root / "emboss_2d.trace").read_text() == good  # nothing written


def test_accept_a_golden(page, served):
    root, url = served
    open_trace(page, url, "accept.trace")
    page.click("#tabs button[data-tab=golden]")
    page.wait_for_selector("#golden .badge.fail")
    assert "sha256" in page.inner_text("#golden .msg")
    page.click("#golden .accept")
    page.wait_for_selector("#confirm[open]")
    assert "accept.trace" in page.inner_text("#confirm-text")
    page.click("#confirm-cancel")                       # cancelled: nothing written
    assert not (root / "golden").exists()
    page.click("#golden .accept")
    page.click("#confirm-ok")
    page.wait_for_selector("#golden .badge.pass")
    want = tv.run(tv.load(root / "accept.trace")).image
    assert np.array_equal(imagecmp.load_png(str(root / "golden" / "accept.frame.last.png")), want)
    toml = (root / "expectations.toml").read_text()
    assert imagecmp.pixel_sha256(want) in toml and toml.startswith("# golden entries")
    # expected / obtained swipe and the difference are shown
    page.wait_for_function("[...document.querySelectorAll('#golden img')].every(i => i.naturalWidth > 0)")
    assert page.query_selector_all("#golden .swipe img") and page.query_selector("#golden img.diff")


def test_unsaved_edit_survives_reload_and_save_writes(page, served):
    root, url = served
    open_trace(page, url, "draft.trace")
    before = (root / "draft.trace").read_text()
    page.evaluate("(() => { const t = $('code'); t.focus(); t.setSelectionRange(0, 0); })()")
    page.keyboard.type("// an unsaved note\n")
    assert page.is_visible("#dirty")
    page.reload()
    page.wait_for_function("typeof S !== 'undefined' && S.render !== null && S.path === 'draft.trace'")
    assert page.input_value("#code").startswith("// an unsaved note\n")
    assert page.is_visible("#restored") and page.is_visible("#dirty")
    assert (root / "draft.trace").read_text() == before      # not written by a reload
    page.keyboard.press("Control+s")
    page.wait_for_function("$('status').textContent.startsWith('saved')")
    assert (root / "draft.trace").read_text() == "// an unsaved note\n" + before
    assert not page.is_visible("#dirty")
    page.reload()
    page.wait_for_function("typeof S !== 'undefined' && S.render !== null && S.path === 'draft.trace'")
    assert not page.is_visible("#restored")
    # someone else writes the file: saving asks before overwriting
    st = (root / "draft.trace").stat()
    os.utime(root / "draft.trace", (st.st_mtime + 5, st.st_mtime + 5))
    page.evaluate("(() => { const t = $('code'); t.focus(); t.setSelectionRange(0, 0); })()")
    page.keyboard.type("// second\n")
    page.keyboard.press("Control+s")
    page.wait_for_selector("#confirm[open]")
    assert "changed on disk" in page.inner_text("#confirm-text")
    assert page.inner_text("#confirm-ok") == "Overwrite"
    page.click("#confirm-ok")
    page.wait_for_function("$('status').textContent.startsWith('saved')")
    assert (root / "draft.trace").read_text().startswith("// second\n// an unsaved note\n")


def test_mesa_tab(page, served):
    root, url = served
    open_trace(page, url, "emboss_2d.trace")
    info = page.evaluate("S.info")
    page.click("#tabs button[data-tab=mesa]")
    if not info["gl"]:
        assert "not available" in page.inner_text("#mesa")
        pytest.skip(f"the gl backend is not available: {info['gl_why']}")
    page.wait_for_function("document.querySelectorAll('#mesa img').length === 3 && "
                           "[...document.querySelectorAll('#mesa img')].every(i => i.naturalWidth > 0)")
    report = page.inner_text("#mesa pre")
    assert "vs gl (" in report and "result: PASS" in report   # emboss_2d agrees within 2/255


def test_screenshot(page, served):
    root, url = served
    open_trace(page, url, "emboss_sphere_d3d.trace")
    box = page.query_selector("#picture").bounding_box()
    page.click("#picture", position={"x": box["width"] * 0.42, "y": box["height"] * 0.36})
    page.wait_for_function("$('history').textContent.includes('final: pixel')")
    page.evaluate("goTo(120, 1)")
    out = os.environ.get("TRACEVM_SCREENSHOT")
    shot = page.screenshot(path=out) if out else page.screenshot()
    assert shot[:8] == b"\x89PNG\r\n\x1a\n"
