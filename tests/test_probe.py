"""probe: pixel-history formatting over hand-built events, and (once the API exists) the
history of real renders checked against the rendered image."""
import json

import pytest

from tracevm.tools import probe as P


def events():
    return [
        {"kind": "fragment", "draw": 12, "primary": [1.0, 0.5, 0.25, 1.0], "secondary": [0.0, 0.0, 0.0, 0.0],
         "coords": [[0.125, 0.375, 0.0]], "z": 0.5},
        {"kind": "texture", "draw": 12, "unit": 0, "coords": (0.125, 0.375, 0.0), "lod": 0.0, "level": 0,
         "filter": "nearest", "texels": [{"x": 1, "y": 3, "weight": 1.0, "value": [0.5, 0.5, 0.5, 1.0]}],
         "value": (0.5, 0.5, 0.5, 1.0)},
        {"kind": "stage", "draw": 12, "stage": 0, "origin": "D3D stage 0",
         "rgb_args": [[0.5, 0.5, 0.5], [1.0, 0.5, 0.25]], "alpha_args": [[1.0]],
         "rgb": [0.5, 0.25, 0.125], "alpha": [1.0]},
        {"kind": "alpha_test", "draw": 12, "ref": 0.5, "func": "greater", "value": 1.0, "passed": True},
        {"kind": "depth_test", "draw": 12, "z": 0.5, "stored": 1.0, "func": "lequal", "passed": True},
        {"kind": "write", "draw": 12, "rgba8": [128, 64, 32, 255], "mask": [True, True, True, True]},
        {"kind": "fragment", "draw": 20, "primary": [1.0, 1.0, 1.0, 0.5]},
        {"kind": "blend", "draw": 20, "src": [1.0, 1.0, 1.0, 0.5], "dst": [0.502, 0.251, 0.1255, 1.0],
         "src_factor": "src_alpha", "dst_factor": "one_minus_src_alpha", "result": [0.751, 0.6255, 0.5627, 0.75]},
        {"kind": "write", "draw": 20, "rgba8": [192, 160, 143, 191], "mask": [True, True, True, True]},
    ]


def report(final=(192, 160, 143, 191)):
    return P.ProbeReport("t.trace", 3, 4, 0, (8, 8), events(), final, 20,
                         {12: "DrawPrimitive", 20: "DrawPrimitive"}, {12: "t.trace:10:1", 20: "t.trace:14:1"})


def test_value_formatting():
    assert P.fmt_color([0.5, 1.0]) == "(0.5000, 1.0000) = (128, 255)"
    assert P.fmt_color([0.5]) == "0.5000 = 128" and P.fmt_color(1.0) == "1.0000 = 255"
    assert P.fmt_color([-0.25, 0.5, 0.0, 1.0]) == "(-0.2500, 0.5000, 0.0000, 1.0000)"
    assert P.fmt_field("coords", (0.125, 0.375)) == "(0.1250, 0.3750)"
    assert P.fmt_field("rgba8", [1, 2, 3, 4]) == "(1, 2, 3, 4)"
    assert P.fmt_field("primary", [1.0, 0.5, 0.25, 1.0]) == "(1.0000, 0.5000, 0.2500, 1.0000) = (255, 128, 64, 255)"
    assert P.fmt_field("z", 0.5) == "0.5000"
    assert P.parse_pixel("12,20") == (12, 20)
    with pytest.raises(ValueError):
        P.parse_pixel("12;20")


def test_text_grouped_by_draw_with_final_line():
    text = P.format_report(report())
    lines = text.splitlines()
    assert lines[0] == "pixel (3, 4) of frame 0 in t.trace (8x8): 2 draw(s) touch it"
    assert "draw #12 DrawPrimitive at t.trace:10:1:" in lines
    assert "draw #20 DrawPrimitive at t.trace:14:1:" in lines
    assert lines.index("draw #12 DrawPrimitive at t.trace:10:1:") < lines.index("draw #20 DrawPrimitive at t.trace:14:1:")
    assert "  texture unit 0: coords (0.1250, 0.3750, 0.0000), lod 0.0000, level 0, filter nearest" in lines
    assert "      filtered value: (0.5000, 0.5000, 0.5000, 1.0000) = (128, 128, 128, 255)" in lines
    assert "  stage 0 [D3D stage 0]:" in lines
    assert "      rgb args: (0.5000, 0.5000, 0.5000) = (128, 128, 128), (1.0000, 0.5000, 0.2500) = (255, 128, 64)" in lines
    assert "      rgb   = (0.5000, 0.2500, 0.1250) = (128, 64, 32)" in lines
    assert "  alpha test: 1.0000 = 255 greater 0.5000 = 128 -> passed" in lines
    assert "  depth test: z 0.5000 lequal stored 1.0000 -> passed" in lines
    assert "  blend: out = src * src_alpha + dst * one_minus_src_alpha" in lines
    assert "  write: (128, 64, 32, 255)" in lines
    assert "      primary:   (1.0000, 0.5000, 0.2500, 1.0000) = (255, 128, 64, 255)" in lines
    assert lines[-1] == "final: pixel (3, 4) = (192, 160, 143, 191) written by draw #20"


def test_final_line_variants_and_json():
    r = report(final=(0, 0, 0, 0))
    assert "later overwritten" in r.final_line()
    r2 = P.ProbeReport("t.trace", 1, 1, None, (8, 8), [], (0, 0, 0, 0), None)
    assert r2.final_line() == "final: pixel (1, 1) = (0, 0, 0, 0), not written by any draw (clear value)"
    doc = json.loads(json.dumps(report().to_json()))
    assert doc["writer"] == 20 and doc["final"] == [192, 160, 143, 191]
    assert [d["call"] for d in doc["draws"]] == [12, 20]
    assert doc["events"][2]["kind"] == "stage"


# ---------------------------------------------------------------- end to end (tracevm.api)

import argparse  # noqa: E402

import numpy as np  # noqa: E402

from test_golden import D3D_TRACE, GL_TRACE  # noqa: E402


def _run(tmp_path, text, name):
    import tracevm.api as tv
    t = tmp_path / name
    t.write_text(text)
    return str(t), tv.run(str(t))


def _u8(v):
    return int(round(min(max(v, 0.0), 1.0) * 255))


def test_probe_matches_render_d3d(tmp_path):
    path, res = _run(tmp_path, D3D_TRACE, "d.trace")
    # (2, 2) is under both draws: the textured quad, then the blended triangle
    rep = P.run_probe(path, 2, 2)
    assert rep.final == tuple(int(v) for v in res.image[2, 2])
    assert len(rep.draws) == 2 and rep.writer == rep.draws[-1]
    ev = rep.events
    kinds = [e["kind"] for e in ev]
    assert kinds.count("write") == 2 and "blend" in kinds and kinds.count("texture") == 2
    tex0 = next(e for e in ev if e["kind"] == "texture" and e["unit"] == 0)
    # texel (0, 0) of the 4x4 texture: 0x80FF0000
    assert [_u8(c) for c in tex0["value"]] == [255, 0, 0, 128]
    st = [e for e in ev if e["kind"] == "stage" and e["draw"] == rep.draws[0]]
    frag = next(e for e in ev if e["kind"] == "fragment")
    # stage 0 modulates texture by diffuse; stage 1 alpha = tex.a' + cur.a - 0.5
    assert st[0]["rgb"][0] == pytest.approx(tex0["value"][0] * frag["primary"][0], abs=1e-6)
    a1 = st[1]["alpha"][0] if isinstance(st[1]["alpha"], list) else st[1]["alpha"]
    assert a1 == pytest.approx(min(max((1 - tex0["value"][3]) + st[0]["alpha"] - 0.5, 0), 1), abs=1e-6)
    first_write = [e for e in ev if e["kind"] == "write"][0]["rgba8"]
    assert first_write == [_u8(v) for v in list(st[1]["rgb"]) + [a1]]
    blend = next(e for e in ev if e["kind"] == "blend")
    assert [_u8(v) for v in blend["dst"]] == first_write
    assert [_u8(v) for v in blend["result"]] == list(rep.final)
    text = P.format_report(rep)
    assert text.splitlines()[-1] == f"final: pixel (2, 2) = {tuple(rep.final)} written by draw #{rep.writer}"
    assert "  stage 1 [D3D stage 1]:" in text
    # a pixel the triangle does not reach is written by the quad alone
    rep2 = P.run_probe(path, 14, 14)
    assert rep2.draws == [rep.draws[0]] and rep2.final == tuple(int(v) for v in res.image[14, 14])


def test_probe_gl_frames_and_command(tmp_path, capsys):
    path, res = _run(tmp_path, GL_TRACE, "g.trace")
    assert len(res.frames) == 2
    rep0 = P.run_probe(path, 3, 12, frame=0)      # the first frame is only a clear
    assert rep0.events == [] and rep0.writer is None
    assert rep0.final == tuple(int(v) for v in res.frames[0][12, 3])
    rep = P.run_probe(path, 3, 12)                # default: the last frame
    assert rep.frame == 1 and len(rep.draws) == 2
    assert rep.final == tuple(int(v) for v in res.frames[1][12, 3])
    writes = [e for e in rep.events if e["kind"] == "write"]
    assert tuple(writes[-1]["rgba8"]) == rep.final
    p = argparse.ArgumentParser()
    P.add_probe_arguments(p)
    assert P.cmd_probe(p.parse_args([path, "--pixel", "3,12"])) == 0
    out = capsys.readouterr().out
    assert out.startswith("pixel (3, 12) of frame 1 in ")
    assert "  stage 0 [GL unit 0 (COMBINE)]:" in out and "  blend: out = src * src_alpha" in out
    assert P.cmd_probe(p.parse_args([path, "--pixel", "3,12", "--json"])) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["final"] == list(rep.final) and doc["writer"] == rep.writer
    assert P.cmd_probe(p.parse_args([path, "--pixel", "99,1"])) == 1
    assert "outside the 16x16 render target" in capsys.readouterr().err
    assert P.cmd_probe(p.parse_args([path, "--pixel", "1,1", "--frame", "5"])) == 1
    assert "frame 5 does not exist" in capsys.readouterr().err
    assert P.cmd_probe(p.parse_args([path, "--pixel", "1x1"])) == 2
    # --calls keeps only the selected draws (the writer's write stays for the final line)
    first = rep.draws[0]
    assert P.cmd_probe(p.parse_args([path, "--pixel", "3,12", "--calls", str(first), "--json"])) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {e["draw"] for e in doc["events"] if e["kind"] != "write"} == {first}
    assert doc["writer"] == rep.writer and doc["events"][-1]["kind"] == "write"
    assert P.cmd_probe(p.parse_args([path, "--pixel", "3,12", "--calls", "1-"])) == 0
    assert P.cmd_probe(p.parse_args([path, "--pixel", "3,12", "--calls", "oops"])) == 2
