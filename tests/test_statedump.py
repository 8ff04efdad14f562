"""dump --state and diff-state: formatting over hand-built snapshots, then end to end
through tracevm.api, and every tool on every trace in traces/."""
import json
import os

import pytest

from tracevm.tools import statedump
from tracevm.tools.statedump import Snapshot


def d3d_state(alphaop="D3DTOP_ADDSIGNED"):
    stages = []
    for i in range(8):
        stages.append({
            "D3DTSS_COLOROP": ["D3DTOP_MODULATE", "D3DTOP_SELECTARG2"][i] if i < 2 else "D3DTOP_DISABLE",
            "D3DTSS_COLORARG1": "D3DTA_TEXTURE",
            "D3DTSS_ALPHAOP": ["D3DTOP_SELECTARG1", alphaop][i] if i < 2 else "D3DTOP_DISABLE",
            "D3DTSS_ALPHAARG1": "D3DTA_TEXTURE | D3DTA_COMPLEMENT" if i == 1 else "D3DTA_TEXTURE",
            "D3DTSS_BUMPENVMAT00": 0.0,
            "D3DTSS_TEXCOORDINDEX": i,
        })
    return {
        "api": "d3d",
        "stages": stages,
        "textures": ["texture #1 64x64 A8R8G8B8, 7 level(s)"] * 2 + [None] * 6,
        "render_states": {"D3DRENDERSTATE_ALPHABLENDENABLE": "TRUE",
                          "D3DRENDERSTATE_SRCBLEND": "D3DBLEND_SRCALPHA",
                          "D3DRENDERSTATE_DESTBLEND": "D3DBLEND_ZERO",
                          "D3DRENDERSTATE_TEXTUREFACTOR": "0xFFFFFFFF"},
        "transforms": {"D3DTRANSFORMSTATE_WORLD": [1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0, 0.5, 0, 0, 1.0]},
        "lights": {},
        "material": {"diffuse": [1.0, 1.0, 1.0, 1.0], "power": 0.0},
        "viewport": {"X": 0, "Y": 0, "Width": 64, "Height": 64, "MinZ": 0.0, "MaxZ": 1.0},
    }


def gl_state():
    units = []
    for i in range(8):
        units.append({"enables": ["GL_TEXTURE_2D"] if i < 2 else [], "bindings": {"GL_TEXTURE_2D": 1},
                      "texture": "GL texture 1 64x64 GL_RGBA8" if i < 2 else None,
                      "texenv": {"GL_TEXTURE_ENV_MODE": "GL_COMBINE", "GL_COMBINE_RGB": "GL_MODULATE",
                                 "GL_TEXTURE_ENV_COLOR": [0.0, 0.0, 0.0, 0.0], "GL_RGB_SCALE": 1.0}})
    return {"api": "gl", "active_texture": "GL_TEXTURE1", "units": units,
            "enables": {"GL_BLEND": True, "GL_DEPTH_TEST": False},
            "blend": {"src": "GL_SRC_ALPHA", "dst": "GL_ZERO", "color": [0.0, 0.0, 0.0, 0.0]},
            "depth": {"func": "GL_LESS", "mask": True},
            "matrices": {"GL_MODELVIEW": [1.0] + [0.0] * 4 + [1.0] + [0.0] * 4 + [1.0] + [0.0] * 4 + [1.0]},
            "error": "GL_NO_ERROR"}


def test_d3d_text():
    snap = Snapshot(call=42, name="DrawIndexedPrimitive", span="emboss.trace:40:1", frame=0, draw=0,
                    state=d3d_state(), program=["stage 0: rgb   = clamp(tex0.rgb * diffuse.rgb)"],
                    raster=["blend: out = src * src.a + dst * 0"])
    text = statedump.format_snapshot(snap)
    assert text.splitlines()[0] == "=== call 42: DrawIndexedPrimitive at emboss.trace:40:1 (draw 0, frame 0) ==="
    assert "  stage 0: rgb   = clamp(tex0.rgb * diffuse.rgb)" in text
    assert "api: d3d" in text
    assert "  stage 1:" in text and "    D3DTSS_ALPHAOP       = D3DTOP_ADDSIGNED" in text
    assert "    D3DTSS_ALPHAARG1     = D3DTA_TEXTURE | D3DTA_COMPLEMENT" in text
    # stage 2 is where the cascade ends; 3..7 are summarised
    assert "  stage 2:\n" in text and "  stage 3:\n" not in text
    assert "stages 3-7: not reached (the cascade ends at stage 2" in text
    assert "  stage 0: texture #1 64x64 A8R8G8B8, 7 level(s)" in text
    assert "  stage 2: none" in text
    assert "  D3DRENDERSTATE_SRCBLEND         = D3DBLEND_SRCALPHA" in text
    assert "  D3DTRANSFORMSTATE_WORLD:" in text and "[      0.5         0         0         1 ]" in text
    assert "  Width  = 64" in text
    full = statedump.format_snapshot(snap, all_stages=True)
    assert "  stage 7:\n" in full


def test_gl_text():
    text = "\n".join(statedump.format_state(gl_state()))
    assert "active_texture: GL_TEXTURE1" in text
    assert "  unit 1:" in text and "  unit 2:" not in text
    assert "units 2, 3, 4, 5, 6, 7: texturing disabled" in text
    assert "      GL_TEXTURE_ENV_MODE  = GL_COMBINE" in text
    assert "      GL_TEXTURE_ENV_COLOR = (0, 0, 0, 0)" in text
    assert "  GL_BLEND      = TRUE" in text
    assert "blend:" in text and "  src   = GL_SRC_ALPHA" in text


def test_json_roundtrip():
    snaps = [Snapshot(call=3, name="glEnd", frame=1, draw=0, state=gl_state(), program=["x"])]
    doc = json.loads(statedump.snapshots_json("a.trace", snaps))
    assert doc["trace"] == "a.trace"
    assert doc["snapshots"][0]["call"] == 3
    assert doc["snapshots"][0]["state"]["units"][0]["texenv"]["GL_COMBINE_RGB"] == "GL_MODULATE"


def test_flatten_and_diff():
    a, b = d3d_state(), d3d_state("D3DTOP_ADDSIGNED2X")
    b["render_states"]["D3DRENDERSTATE_DESTBLEND"] = "D3DBLEND_ONE"
    b["render_states"]["D3DRENDERSTATE_ZENABLE"] = "D3DZB_TRUE"
    d = statedump.diff_states(a, b)
    assert ("stages[1].D3DTSS_ALPHAOP", "D3DTOP_ADDSIGNED", "D3DTOP_ADDSIGNED2X") in d
    assert ("render_states.D3DRENDERSTATE_DESTBLEND", "D3DBLEND_ZERO", "D3DBLEND_ONE") in d
    assert ("render_states.D3DRENDERSTATE_ZENABLE", "<absent>", "D3DZB_TRUE") in d
    assert len(d) == 3
    assert statedump.diff_states(a, d3d_state()) == []
    # ints and floats of equal value are the same state
    c = d3d_state()
    c["stages"][0]["D3DTSS_BUMPENVMAT00"] = 0
    assert statedump.diff_states(a, c) == []


def test_diff_snapshot_lists_and_text():
    prog = ["stage 0: rgb   = clamp(tex0.rgb * diffuse.rgb)", "stage 1: alpha = clamp(tex1.a' + cur.a - 0.5)"]
    prog2 = ["stage 0: rgb   = clamp(tex0.rgb * diffuse.rgb)", "stage 1: alpha = clamp((tex1.a' + cur.a - 0.5) * 2)"]
    sa = [Snapshot(call=10, draw=0, state=d3d_state(), program=prog, span="a.trace:5:1"),
          Snapshot(call=20, draw=1, state=d3d_state(), program=prog)]
    sb = [Snapshot(call=11, draw=0, state=d3d_state("D3DTOP_ADDSIGNED2X"), program=prog2),
          Snapshot(call=21, draw=1, state=d3d_state(), program=prog),
          Snapshot(call=31, draw=2, state=d3d_state(), program=prog)]
    res = statedump.diff_snapshot_lists(sa, sb)
    assert res["extra_b"] == [31] and res["extra_a"] == []
    p0 = res["pairs"][0]
    paths = {d[0]: (d[1], d[2]) for d in p0["diffs"]}
    assert paths["combiner.stage 1: alpha"] == ("clamp(tex1.a' + cur.a - 0.5)",
                                                  "clamp((tex1.a' + cur.a - 0.5) * 2)")
    assert paths["state.stages[1].D3DTSS_ALPHAOP"] == ("D3DTOP_ADDSIGNED", "D3DTOP_ADDSIGNED2X")
    assert res["pairs"][1]["diffs"] == []
    text = statedump.format_diff(res, "a.trace", "b.trace")
    assert "draw 0: call 10 (a.trace:5:1) | call 11" in text
    assert "  state.stages[1].D3DTSS_ALPHAOP: D3DTOP_ADDSIGNED -> D3DTOP_ADDSIGNED2X" in text
    assert "draw 1: call 20 | call 21: identical" in text
    assert "only in b.trace: 1 more at calls 31" in text
    assert text.splitlines()[-1] == "1 of 2 matching snapshot(s) differ"


def test_cross_api_diff_compares_programs_in_neutral_names():
    d3d = Snapshot(call=5, draw=0, state={"api": "d3d"},
                   program=["stage 0: rgb   = clamp(tex0.rgb * diffuse.rgb)",
                            "stage 1: alpha = clamp(tex1.a' + cur.a - 0.5)"],
                   raster=["blend: out = src * src.a + dst * 0"])
    gl = Snapshot(call=9, draw=0, state={"api": "gl"},
                  program=["unit 0: rgb   = clamp(tex0.rgb * primary.rgb)",
                           "unit 1: alpha = clamp(tex1.a' + prev.a - 0.5)"],
                  raster=["blend: out = src * src.a + dst * 0"])
    res = statedump.diff_snapshot_lists([d3d], [gl])
    assert res["pairs"][0]["cross_api"] and res["pairs"][0]["diffs"] == []
    gl.raster = ["blend: out = src * src.a + dst * 1"]
    res = statedump.diff_snapshot_lists([d3d], [gl])
    assert res["pairs"][0]["diffs"] == [["raster.blend: out", "src * src.a + dst * 0", "src * src.a + dst * 1"]]


# ---------------------------------------------------------------- end to end (tracevm.api)

import argparse  # noqa: E402

from test_golden import D3D_TRACE, GL_TRACE  # noqa: E402


def _args(add, argv):
    p = argparse.ArgumentParser()
    add(p)
    return p.parse_args(argv)


def test_collect_d3d_at_draws(tmp_path):
    t = tmp_path / "a.trace"
    t.write_text(D3D_TRACE)
    snaps = statedump.collect(str(t))
    assert [s.draw for s in snaps] == [0, 1]
    assert all(s.name == "DrawPrimitive" for s in snaps)
    s0, s1 = snaps
    assert s0.state["stages"][0]["D3DTSS_COLOROP"] == "D3DTOP_MODULATE"
    assert s0.state["stages"][1]["D3DTSS_ALPHAARG1"] == "D3DTA_TEXTURE | D3DTA_COMPLEMENT"
    assert s1.state["stages"][1]["D3DTSS_COLOROP"] == "D3DTOP_DISABLE"
    assert s1.state["render_states"]["D3DRENDERSTATE_SRCBLEND"] == "D3DBLEND_SRCALPHA"
    assert "4x4 A8R8G8B8" in s0.state["textures"][0]
    assert s0.program[3] == "stage 1: alpha = clamp(tex1.a' + cur.a - 0.5)"
    assert s1.raster[0] == "blend: out = src * src.a + dst * src.a'"
    assert s0.span.endswith("a.trace:32:1")


def test_dump_state_command_text_json_and_calls(tmp_path, capsys):
    t = tmp_path / "g.trace"
    t.write_text(GL_TRACE)
    assert statedump.cmd_dump_state(_args(statedump.add_dump_state_arguments, [str(t), "--state"])) == 0
    out = capsys.readouterr().out
    assert out.count("=== call ") == 2
    assert "(draw 0, frame 1) ===" in out       # the first frame is only a clear
    assert "      GL_TEXTURE_ENV_MODE" in out and "= GL_COMBINE" in out
    assert "  unit 0: rgb   = clamp(tex0.rgb * primary.rgb)" in out
    assert "units 1, 2, 3, 4, 5, 6, 7: texturing disabled" in out
    assert statedump.cmd_dump_state(_args(statedump.add_dump_state_arguments,
                                          [str(t), "--state", "--json", "--calls", "0-3,frame"])) == 0
    doc = json.loads(capsys.readouterr().out)
    calls = [s["call"] for s in doc["snapshots"]]
    assert calls[:4] == [0, 1, 2, 3] and len(calls) == 6      # 4 calls and 2 frame ends
    assert doc["snapshots"][1]["state"]["units"][0]["bindings"]
    assert doc["snapshots"][4]["name"] == "(end of frame 0)"
    assert statedump.cmd_dump_state(_args(statedump.add_dump_state_arguments,
                                          [str(t), "--calls", "0-100/draw", "--json"])) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [s["draw"] for s in doc["snapshots"]] == [0, 1]
    assert statedump.cmd_dump_state(_args(statedump.add_dump_state_arguments, [str(t), "--calls", "x-"])) == 2
    assert "bad call set element" in capsys.readouterr().err
    bad = tmp_path / "bad.trace"
    bad.write_text("glFoo(1);\n")
    assert statedump.cmd_dump_state(_args(statedump.add_dump_state_arguments, [str(bad)])) == 1
    assert "bad.trace:1:1: error:" in capsys.readouterr().err


def test_diff_state_command(tmp_path, capsys):
    a = tmp_path / "a.trace"
    b = tmp_path / "b.trace"
    a.write_text(D3D_TRACE)
    b.write_text(D3D_TRACE.replace("D3DTSS_ALPHAOP, D3DTOP_ADDSIGNED)", "D3DTSS_ALPHAOP, D3DTOP_ADDSIGNED2X)"))
    assert statedump.cmd_diff_state(_args(statedump.add_diff_state_arguments, [str(a), str(b)])) == 0
    out = capsys.readouterr().out
    assert "  state.stages[1].D3DTSS_ALPHAOP: D3DTOP_ADDSIGNED -> D3DTOP_ADDSIGNED2X" in out
    assert "  combiner.stage 1: alpha: clamp(tex1.a' + cur.a - 0.5) -> clamp((tex1.a' + cur.a - 0.5) * 2)" in out
    # draw 1 disables stage 1: the programs agree, only the (unused) stage state differs
    lines = out.splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith("draw 1: call"))
    assert lines[i + 1] == "  state.stages[1].D3DTSS_ALPHAOP: D3DTOP_ADDSIGNED -> D3DTOP_ADDSIGNED2X"
    assert lines[i + 2] == "2 of 2 matching snapshot(s) differ"
    assert statedump.cmd_diff_state(_args(statedump.add_diff_state_arguments,
                                          [str(a), str(b), "--program-only"])) == 0
    out = capsys.readouterr().out
    assert "draw 1: call " in out and ": identical" in out
    assert out.splitlines()[-1] == "1 of 2 matching snapshot(s) differ"
    # across APIs the programs are compared in neutral names
    g = tmp_path / "g.trace"
    g.write_text(GL_TRACE)
    assert statedump.cmd_diff_state(_args(statedump.add_diff_state_arguments,
                                          [str(a), str(g), "--json"])) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["pairs"][0]["cross_api"] is True
    paths = [d[0] for d in doc["pairs"][0]["diffs"]]
    assert "combiner.stage 1: alpha" in paths and "combiner.stage 0: rgb" not in paths


# ---------------------------------------------------------------- every trace in traces/

import glob  # noqa: E402

from tracevm.tools import explain as _explain  # noqa: E402
from tracevm.tools import probe as _probe  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PROJECT_TRACES = sorted(glob.glob(os.path.join(ROOT, "traces", "*.trace")))


class _Both:
    """Forward observer calls to several observers."""

    def __init__(self, *obs):
        self.obs = obs

    def on_draw(self, *a):
        for o in self.obs:
            if hasattr(o, "on_draw"):
                o.on_draw(*a)

    def on_call(self, *a):
        for o in self.obs:
            if hasattr(o, "on_call"):
                o.on_call(*a)

    def on_frame(self, *a):
        for o in self.obs:
            if hasattr(o, "on_frame"):
                o.on_frame(*a)


@pytest.mark.parametrize("path", PROJECT_TRACES, ids=[os.path.basename(p) for p in PROJECT_TRACES])
def test_every_project_trace(path):
    """dump --state, diff-state, explain and probe on each of the project's traces, with
    their content checked against the run (numbers of draws, names, the rendered pixel)."""
    import tracevm.api as tv
    from tracevm.errors import TraceError

    col = statedump.StateCollector()
    cat = _explain.DrawCatcher()
    try:
        res = tv.run(path, size=(64, 64), observer=_Both(col, cat))
    except TraceError as e:
        pytest.fail(f"{os.path.basename(path)} does not run:\n{e}")
    snaps = col.snapshots
    assert len(snaps) == res.draw_count == len(cat.draws) > 0
    for s, (d, name) in zip(snaps, cat.draws):
        assert s.call == d.call_no and s.name == name and s.state["api"] == res.api == d.api
        # the state is symbolic: D3D stage ops / GL env modes are names, not integers
        if res.api == "d3d":
            assert all(st["D3DTSS_COLOROP"].startswith("D3DTOP_") for st in s.state["stages"])
            assert s.state["render_states"]["D3DRENDERSTATE_SRCBLEND"].startswith("D3DBLEND_")
        else:
            assert all(u["texenv"]["GL_TEXTURE_ENV_MODE"].startswith("GL_") for u in s.state["units"])
        # explain: one rgb and one alpha line per combine stage, a perturb line per bump stage
        lines = _explain.explain_draw(d)
        combine = [st for st in d.program.stages if st.kind != "bump"]
        bump = [st for st in d.program.stages if st.kind == "bump"]
        assert sum(1 for ln in lines if ": rgb   = " in ln) == len(combine)
        assert sum(1 for ln in lines if ": alpha = " in ln) == len(combine)
        assert sum(1 for ln in lines if "perturb" in ln) == len(bump)
        assert any(ln.startswith("blend:") for ln in lines) and s.program == _explain.program_lines(d.program, d.api)
    text = statedump.format_snapshots(snaps)
    assert text.count("=== call ") == len(snaps)
    # a trace compared with itself has no differences
    same = statedump.diff_snapshot_lists(snaps, snaps)
    assert all(not p["diffs"] for p in same["pairs"])
    # probe the centre pixel: its final value is the rendered one, and the writer's write
    rep = _probe.run_probe(path, 32, 32, size=(64, 64))
    assert rep.final == tuple(int(v) for v in res.image[32, 32])
    if rep.writer is not None:
        w = [e for e in rep.events if e["kind"] == "write" and e["draw"] == rep.writer][-1]
        assert tuple(w["rgba8"]) == rep.final or "overwritten" in rep.final_line()
    assert _probe.format_report(rep).splitlines()[-1] == rep.final_line()
