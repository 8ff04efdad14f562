"""The HTTP API of ``tracevm serve`` (tracevm/serve/app.py): status codes, path escapes,
request and run limits, and that each answer is what the tools' own APIs compute."""
from __future__ import annotations

import io
import json
import os
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("starlette", reason="the serve extra (starlette) is not installed")
pytest.importorskip("httpx", reason="httpx (Starlette's TestClient) is not installed")
from PIL import Image
from starlette.testclient import TestClient

import tracevm.api as tv
from tracevm.interp.interpreter import Limits
from tracevm.serve.app import ServeOptions, create_app
from tracevm.serve.workers import WorkerLimits
from tracevm.tools import imagecmp

REPO = Path(__file__).resolve().parents[1]

# Corners half a pixel out, as traces/ does: D3D samples pixel centres at integers, and an
# edge through them is a tie the drivers break differently (softpipe, docs/GL_BACKEND.md).
QUAD = """tvRenderTarget(32, 16);
D3DTLVERTEX quad[] = {
    { -0.5, -0.5, 0.5, 1.0, 0xFFFF8040, 0.0, 0.0 },
    { 31.5, -0.5, 0.5, 1.0, 0xFF4080FF, 1.0, 0.0 },
    { -0.5, 15.5, 0.5, 1.0, 0xFF40FF80, 0.0, 1.0 },
    { 31.5, 15.5, 0.5, 1.0, 0xFFFFFFFF, 1.0, 1.0 },
};
pd3dDevice->SetTextureStageState(0, D3DTSS_COLOROP, D3DTOP_SELECTARG2);
pd3dDevice->DrawPrimitive(D3DPT_TRIANGLESTRIP, D3DFVF_XYZRHW | D3DFVF_DIFFUSE | D3DFVF_TEX1, quad, 4, 0);
pd3dDevice->Present(NULL, NULL, NULL, NULL);
"""

ENDLESS = "int i = 0;\nwhile (1) { i = i + 1; }\n"


@pytest.fixture()
def folder(tmp_path):
    root = tmp_path / "served"
    (root / "sub").mkdir(parents=True)
    (root / "quad.trace").write_text(QUAD)
    (root / "sub" / "inc.trace").write_text('#include "../quad.trace"\n')
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "secret.trace").write_text("// secret\n")
    (outside / "secret.png").write_bytes(b"not a png")
    (root / "escape.trace").symlink_to(outside / "secret.trace")
    (root / "linkdir").symlink_to(outside, target_is_directory=True)
    return root


def make_client(root, **kw) -> TestClient:
    opts = ServeOptions(root=str(root), hosts=("127.0.0.1", "testserver"), **kw)
    return TestClient(create_app(opts), base_url="http://127.0.0.1")


@pytest.fixture()
def client(folder):
    with make_client(folder, limits=Limits(max_statements=200_000),
                     worker=WorkerLimits(seconds=10)) as c:
        yield c


def post(c, url, doc, **kw):
    return c.post(url, content=json.dumps(doc), headers={"Content-Type": "application/json"}, **kw)


def png(resp) -> np.ndarray:
    assert resp.status_code == 200 and resp.headers["content-type"] == "image/png"
    return np.asarray(Image.open(io.BytesIO(resp.content)).convert("RGBA"))


def test_lists_only_traces_inside_the_folder(client):
    r = client.get("/api/files")
    assert r.status_code == 200
    paths = [f["path"] for f in r.json()["files"]]
    assert paths == ["quad.trace", "sub/inc.trace"]   # no symlinked escape, no linkdir/


@pytest.mark.parametrize("bad,status", [
    ("../../etc/passwd", 403), ("/etc/passwd", 403), ("sub/../../outside/secret.trace", 403),
    ("escape.trace", 403), ("linkdir/secret.trace", 403), ("..%2f..%2fetc%2fpasswd", 403),
    ("quad.trace\x00.png", 403), ("sub\\..\\..\\x.trace", 403), ("missing.trace", 404),
    ("", 400)])
def test_path_escapes_are_refused(client, bad, status):
    r = client.get("/api/file", params={"path": bad})
    assert r.status_code == status, r.text
    assert "error" in r.json()


def test_static_files_do_not_escape(client):
    for url in ("/static/../../etc/passwd", "/static/%2e%2e/%2e%2e/etc/passwd",
                "/static/..%2f..%2fetc/passwd"):
        r = client.get(url)
        assert r.status_code == 404, url
        assert "root:" not in r.text


def test_get_and_save(client, folder):
    r = client.get("/api/file", params={"path": "quad.trace"})
    assert r.status_code == 200 and r.json()["text"] == QUAD
    new = QUAD.replace("SELECTARG2", "SELECTARG1")
    r = client.put("/api/file", content=json.dumps({"path": "quad.trace", "text": new}),
                   headers={"Content-Type": "application/json"})
    assert r.status_code == 200, r.text
    assert (folder / "quad.trace").read_text() == new
    assert not [p for p in folder.iterdir() if p.name.startswith(".")]   # no temporary left


def test_save_over_a_file_changed_on_disk_asks_first(client, folder):
    r = client.get("/api/file", params={"path": "quad.trace"})
    base = r.json()["mtime"]
    put = lambda doc: client.put("/api/file", content=json.dumps(doc),
                                 headers={"Content-Type": "application/json"})
    r = put({"path": "quad.trace", "text": "// mine\n", "base_mtime": base})
    assert r.status_code == 200
    mine = r.json()["mtime"]
    os.utime(folder / "quad.trace", (mine + 5, mine + 5))          # someone else wrote it
    r = put({"path": "quad.trace", "text": "// stale\n", "base_mtime": mine})
    assert r.status_code == 412 and "changed on disk" in r.json()["error"]
    assert (folder / "quad.trace").read_text() == "// mine\n"
    r = put({"path": "quad.trace", "text": "// forced\n", "base_mtime": mine, "force": True})
    assert r.status_code == 200 and (folder / "quad.trace").read_text() == "// forced\n"


def test_save_outside_is_refused_and_nothing_is_written(client, folder):
    secret = folder.parent / "outside" / "secret.trace"
    before = secret.read_text()
    for path in ("../outside/secret.trace", "escape.trace", "linkdir/secret.trace", "/tmp/x.trace",
                 "quad.png", "nodir/new.trace"):
        r = client.put("/api/file", content=json.dumps({"path": path, "text": "pwned"}),
                       headers={"Content-Type": "application/json"})
        assert r.status_code in (403, 404), (path, r.status_code)
    assert secret.read_text() == before
    assert not (folder / "quad.png").exists()


def test_malformed_requests(client):
    h = {"Content-Type": "application/json"}
    assert client.post("/api/render", content="{not json", headers=h).status_code == 400
    assert client.post("/api/render", content="[1, 2]", headers=h).status_code == 400
    assert client.post("/api/render", content=json.dumps({"path": "quad.trace"}), headers=h).status_code == 400
    assert client.post("/api/render", content=json.dumps({"path": "quad.trace", "text": "", "frame": "x"}),
                       headers=h).status_code == 400
    assert client.post("/api/probe", content=json.dumps({"path": "quad.trace", "text": QUAD, "x": -1, "y": 0}),
                       headers=h).status_code == 400
    assert client.post("/api/render", content=b"\xff\xfe", headers=h).status_code == 400
    r = client.post("/api/render", content=json.dumps({"path": "quad.trace", "text": QUAD}),
                    headers={"Content-Type": "text/plain"})
    assert r.status_code == 415
    assert client.get("/api/render").status_code == 405
    assert client.get("/api/nothing").status_code == 404
    assert client.get("/api/result/nope/image/frame.png").status_code == 404


def test_foreign_host_and_origin_are_refused(client):
    assert client.get("/api/info", headers={"Host": "evil.example"}).status_code == 400
    r = client.put("/api/file", content=json.dumps({"path": "quad.trace", "text": "x"}),
                   headers={"Content-Type": "application/json", "Origin": "http://evil.example"})
    assert r.status_code == 403


def test_a_50_mb_paste_is_refused_and_the_server_stays_responsive(client, folder):
    big = json.dumps({"path": "quad.trace", "text": "x" * (50 * 1024 * 1024)})
    for url in ("/api/render", "/api/check"):
        t0 = time.monotonic()
        r = client.post(url, content=big, headers={"Content-Type": "application/json"})
        assert r.status_code == 413 and "limit" in r.json()["error"]
    r = client.put("/api/file", content=big, headers={"Content-Type": "application/json"})
    assert r.status_code == 413
    assert (folder / "quad.trace").read_text() == QUAD

    def chunks():   # no Content-Length: the stream is cut at the limit
        for _ in range(60):
            yield b"x" * (1024 * 1024)
    r = client.post("/api/render", content=chunks(), headers={"Content-Type": "application/json"})
    assert r.status_code == 413
    assert client.get("/api/info").status_code == 200
    assert post(client, "/api/render", {"path": "quad.trace", "text": QUAD}).json()["ok"]


def test_render_matches_the_api(client):
    r = post(client, "/api/render", {"path": "quad.trace", "text": QUAD})
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["ok"] and doc["frames"] == 1 and doc["size"] == [32, 16]
    want = tv.run(tv.loads(QUAD)).image
    got = png(client.get(f"/api/result/{doc['result']}/image/frame.png"))
    assert np.array_equal(got, want)
    (d,) = doc["draws"]
    assert d["name"] == "DrawPrimitive" and d["line"] == 9 and d["has_image"]
    assert "D3DTSS_COLOROP" in d["state"] and "D3DTOP_SELECTARG2" in d["state"]
    assert any("stage 0: rgb   = cur.rgb" in ln for ln in d["explain"])   # COLORARG2 defaults to CURRENT
    assert d["svg"].startswith("<svg")
    assert np.array_equal(png(client.get(f"/api/result/{doc['result']}/image/draw0.png")), want)


def test_diagnostics_carry_line_and_column(client):
    typo = QUAD.replace("D3DTOP_SELECTARG2", "D3DTOP_SELECTAG2")
    for url in ("/api/check", "/api/render"):
        doc = post(client, url, {"path": "quad.trace", "text": typo}).json()
        assert not doc["ok"]
        (e,) = [d for d in doc["diagnostics"] if d["severity"] == "error"]
        assert (e["file"], e["line"], e["col"]) == ("quad.trace", 8, 53)
        assert e["end_col"] == 53 + len("D3DTOP_SELECTAG2")
        assert "did you mean 'D3DTOP_SELECTARG2'" in e["message"]


def test_include_and_host_files_stay_inside(client, folder):
    doc = post(client, "/api/render", {"path": "sub/inc.trace", "text": '#include "../quad.trace"\n'}).json()
    assert doc["ok"] and doc["draw_count"] == 1      # inside the folder: fine
    for text in ('#include "../../outside/secret.trace"\n', '#include "/etc/passwd"\n',
                 '#include "linkdir/secret.trace"\n'):
        doc = post(client, "/api/check", {"path": "quad.trace", "text": text}).json()
        assert not doc["ok"]
        assert "outside the served folder" in doc["diagnostics"][0]["message"], doc
    doc = post(client, "/api/render", {"path": "quad.trace",
                                       "text": 'TVIMAGE i = tvImage("../outside/secret.png");\n'}).json()
    assert not doc["ok"] and "outside the served folder" in doc["diagnostics"][0]["message"]


def test_the_statement_limit_stops_an_endless_loop(client):
    doc = post(client, "/api/render", {"path": "quad.trace", "text": ENDLESS}).json()
    assert not doc["ok"]
    assert "statement limit of 200,000" in doc["diagnostics"][0]["message"]
    assert doc["diagnostics"][0]["line"] == 2


def test_the_time_limit_kills_a_runaway_worker_without_stalling_the_server(folder):
    with make_client(folder, limits=Limits(max_statements=10 ** 12),
                     worker=WorkerLimits(seconds=5.0)) as c:
        out = {}

        def slow():
            out["r"] = post(c, "/api/render", {"path": "quad.trace", "text": ENDLESS})

        th = threading.Thread(target=slow)
        th.start()
        time.sleep(0.3)
        assert c.get("/api/info").status_code == 200
        quick = post(c, "/api/render", {"path": "quad.trace", "text": QUAD})
        assert quick.json()["ok"]
        assert th.is_alive() and "r" not in out    # answered while the loop still runs
        th.join(30)
        assert out["r"].status_code == 504 and "time limit" in out["r"].json()["error"]
        assert (folder / "quad.trace").read_text() == QUAD
        assert post(c, "/api/render", {"path": "quad.trace", "text": QUAD}).json()["ok"]


def test_a_newer_render_on_the_channel_supersedes_the_older(folder):
    with make_client(folder, limits=Limits(max_statements=10 ** 12),
                     worker=WorkerLimits(seconds=20.0)) as c:
        out = {}

        def first():
            out["r"] = post(c, "/api/render", {"path": "quad.trace", "text": ENDLESS, "channel": "p1"})

        th = threading.Thread(target=first)
        th.start()
        time.sleep(0.5)
        t0 = time.monotonic()
        second = post(c, "/api/render", {"path": "quad.trace", "text": QUAD, "channel": "p1"})
        th.join(20)
        assert second.status_code == 200 and second.json()["ok"]
        assert out["r"].status_code == 409        # killed at once, not at its 20 s limit
        assert time.monotonic() - t0 < 15


def test_probe_is_the_probe_tool(client):
    from tracevm.tools.probe import format_report, run_probe

    doc = post(client, "/api/probe", {"path": "quad.trace", "text": QUAD, "x": 5, "y": 3}).json()
    assert doc["ok"]
    rep = run_probe(tv.loads(QUAD, "quad.trace"), 5, 3)
    rep.trace = "quad.trace"
    assert doc["text"] == format_report(rep)
    assert "final: pixel (5, 3)" in doc["text"]
    doc = post(client, "/api/probe", {"path": "quad.trace", "text": QUAD, "x": 500, "y": 3}).json()
    assert not doc["ok"] and "outside" in doc["message"]


def test_texels_are_the_texture_levels(client):
    text = QUAD.replace("pd3dDevice->SetTextureStageState(0, D3DTSS_COLOROP, D3DTOP_SELECTARG2);",
                        "LPDIRECT3DTEXTURE2 t = tvTextureFromImage(tvBrickColorImage(16, 8, 2, 2), \"A8R8G8B8\");\n"
                        "pd3dDevice->SetTexture(0, t);")
    doc = post(client, "/api/render", {"path": "quad.trace", "text": text}).json()
    assert doc["ok"], doc
    (t,) = doc["textures"]
    assert t["levels"][0]["width"] == 16 and t["levels"][0]["height"] == 8
    r = client.get(f"/api/result/{doc['result']}/texels/0/0")
    vals = np.frombuffer(r.content, "<f4").reshape(8, 16, 4)
    pic = png(client.get(f"/api/result/{doc['result']}/texture/0/0.png"))
    assert np.array_equal(pic, (np.clip(vals, 0, 1) * 255 + 0.5).astype(np.uint8))
    assert vals.std() > 0.05                      # a real brick pattern, not a constant
    assert client.get(f"/api/result/{doc['result']}/texels/0/9").status_code == 404
    assert client.get(f"/api/result/{doc['result']}/texels/0/0?slice=3").status_code == 400


def _golden_folder(folder, sha="0" * 64):
    (folder / "expectations.toml").write_text(
        '# kept comment\n["quad.trace"]\nframe.last = { mode = "exact", sha256 = "%s" }\n' % sha)


def test_expectations_and_accept(client, folder):
    _golden_folder(folder)
    doc = post(client, "/api/expectations", {"path": "quad.trace", "text": QUAD}).json()
    (e,) = doc["entries"]
    assert e["key"] == "frame.last" and e["status"] == "fail" and e["images"] == ["obtained"]
    r = post(client, "/api/accept", {"path": "quad.trace", "key": "frame.last"})
    assert r.status_code == 400                      # no confirmation, nothing written
    assert not (folder / "golden").exists()
    r = post(client, "/api/accept", {"path": "quad.trace", "key": "frame.last", "confirm": True})
    assert r.status_code == 200 and r.json()["changed"], r.text
    want = tv.run(tv.load(folder / "quad.trace")).image
    assert np.array_equal(imagecmp.load_png(str(folder / "golden" / "quad.frame.last.png")), want)
    toml = (folder / "expectations.toml").read_text()
    assert imagecmp.pixel_sha256(want) in toml and "# kept comment" in toml
    doc = post(client, "/api/expectations", {"path": "quad.trace", "text": QUAD}).json()
    (e,) = doc["entries"]
    assert e["status"] == "pass" and e["images"] == ["expected", "obtained", "diff"]
    # an edit shows as a failure with a diff
    doc = post(client, "/api/expectations",
               {"path": "quad.trace", "text": QUAD.replace("0xFFFF8040", "0xFF000000")}).json()
    assert doc["entries"][0]["status"] == "fail"
    diff = png(client.get(f"/api/result/{doc['result']}/image/diff0.png"))
    assert (diff[..., 0] > 100).any()                # red where the pixels changed
    r = post(client, "/api/accept", {"path": "quad.trace", "key": "frame.9", "confirm": True})
    assert r.status_code == 422


def test_accept_refuses_a_golden_outside_the_folder(client, folder):
    (folder / "expectations.toml").write_text(
        '["quad.trace"]\nframe.last = { mode = "exact", golden = "../outside/stolen.png" }\n')
    r = post(client, "/api/accept", {"path": "quad.trace", "key": "frame.last", "confirm": True})
    assert r.status_code == 422 and "outside" in r.json()["message"]
    assert not (folder.parent / "outside" / "stolen.png").exists()


def test_compare_with_mesa(client):
    from tracevm.backends.gl_backend import gl_available

    ok, why = gl_available("auto")
    if not ok:
        pytest.skip(f"the gl backend is not available: {why}")
    doc = post(client, "/api/compare", {"path": "quad.trace", "text": QUAD}).json()
    assert doc["ok"], doc
    assert "result: PASS" in doc["report"]
    gl = png(client.get(f"/api/result/{doc['result']}/image/gl.png"))
    want = tv.run(tv.loads(QUAD)).image
    assert np.abs(gl.astype(int) - want.astype(int)).max() <= 2


def test_expectations_file_symlinked_outside_is_not_read(client, folder):
    outside = folder.parent / "outside" / "expectations.toml"
    outside.write_text('["quad.trace"]\nframe.last = { mode = "exact" }\n')
    (folder / "expectations.toml").symlink_to(outside)
    doc = post(client, "/api/expectations", {"path": "quad.trace", "text": QUAD}).json()
    assert not doc["ok"] and "outside the served folder" in doc["message"]
    r = post(client, "/api/accept", {"path": "quad.trace", "key": "frame.last", "confirm": True})
    assert r.status_code == 422 and outside.read_text().endswith('"exact" }\n')


def test_serve_command_line(tmp_path, monkeypatch, capsys):
    from tracevm import cli

    assert cli.main(["serve", str(tmp_path / "nope")]) == 1
    assert "no such folder" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "uvicorn", None)      # the extra not installed
    assert cli.main(["serve", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert 'pip install "tracevm[serve]"' in err and "Traceback" not in err


def test_the_memory_limit_stops_a_huge_allocation(folder):
    # an 8192x8192 target (allowed by the size limit here) needs more than the 700 MiB
    with make_client(folder, limits=Limits(max_target_size=8192),
                     worker=WorkerLimits(seconds=20, memory=700 * 1024 ** 2)) as c:
        text = QUAD.replace("tvRenderTarget(32, 16);", "tvRenderTarget(8192, 8192);")
        r = post(c, "/api/render", {"path": "quad.trace", "text": text})
        assert r.status_code in (200, 500), r.text
        doc = r.json()
        msg = doc.get("error") or " ".join(d["message"] for d in doc.get("diagnostics", [])) + doc.get("message", "")
        assert not doc.get("ok") and "memory" in msg, doc
        assert post(c, "/api/render", {"path": "quad.trace", "text": QUAD}).json()["ok"]
