"""``tracevm dump`` round trip: the dump of a trace is itself a trace that parses, passes
``check``, and running it reaches the same final ``state_snapshot()`` and the same image as
the original -- for the seed-listing traces, small D3D and GL traces with loops, functions,
display lists, textures and host-made meshes, and every trace in ``traces/``."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tracevm.api as tv
from tracevm.tools.calldump import CallDumper

from test_devices import SEED_D3D_TRACE, SEED_GL_TRACE

REPO = Path(__file__).resolve().parent.parent
SIZE = (32, 32)

D3D_SMALL = """// loops, a function, textures, a host mesh, transforms and a float stage state
#define STEPS 3
DWORD Shade(int i) { return 0xFF000000 | (i * 60) << 16 | 0x40; }
LPDIRECT3DTEXTURE2 pChecker = tvCreateTexture(2, 2, "A8R8G8B8", { 0xFFFFFFFF, 0xFF000000, 0xFF000000, 0xFFFFFFFF });
LPDIRECT3DTEXTURE2 pDuDv = tvCreateTexture(2, 2, "V8U8", { 0x0010, 0x00F0, 0x1000, 0xF000 });
TVMESH grid = tvGrid(3, 3, 1.5);
float verts[] = tvMeshVertices(grid, D3DFVF_XYZ | D3DFVF_NORMAL | D3DFVF_TEX1);
WORD idx[] = tvMeshIndices(grid);
D3DMATRIX view;
D3DXMatrixTranslation(&view, 0.0f, 0.0f, 2.5f);
pd3dDevice->SetTransform(D3DTRANSFORMSTATE_VIEW, &view);
D3DMATRIX proj;
D3DXMatrixPerspectiveFovLH(&proj, D3DX_PI / 3, 1.0f, 0.5f, 10.0f);
pd3dDevice->SetTransform(D3DTRANSFORMSTATE_PROJECTION, &proj);
pd3dDevice->SetRenderState(D3DRENDERSTATE_LIGHTING, FALSE);
pd3dDevice->SetRenderState(D3DRENDERSTATE_CULLMODE, D3DCULL_NONE);
float scale = 0.5f;
pd3dDevice->SetTextureStageState(1, D3DTSS_BUMPENVLSCALE, *(DWORD*)&scale);
pd3dDevice->SetTextureStageState(1, D3DTSS_BUMPENVMAT00, F2DW(0.25f));
pd3dDevice->Clear(0, NULL, D3DCLEAR_TARGET | D3DCLEAR_ZBUFFER, 0x00102030, 1.0f, 0);
pd3dDevice->BeginScene();
pd3dDevice->SetTexture(0, pChecker);
pd3dDevice->SetTextureStageState(0, D3DTSS_COLOROP, D3DTOP_MODULATE2X);
pd3dDevice->SetTextureStageState(0, D3DTSS_COLORARG2, D3DTA_TFACTOR);
for (int i = 0; i < STEPS; i++) {
    pd3dDevice->SetRenderState(D3DRENDERSTATE_TEXTUREFACTOR, Shade(i));
    pd3dDevice->DrawIndexedPrimitive(D3DPT_TRIANGLELIST, D3DFVF_XYZ | D3DFVF_NORMAL | D3DFVF_TEX1,
                                     verts, tvMeshVertexCount(grid), idx, tvMeshIndexCount(grid), 0);
}
D3DTLVERTEX tri[] = {
    {  2.0,  2.0, 0.1, 1.0, 0xFFFF8000, 0.0, 0.0 },
    { 30.0,  4.0, 0.1, 1.0, 0xFF00FF80, 1.0, 0.0 },
    { 10.0, 28.0, 0.1, 1.0, 0x800080FF, 0.0, 1.0 },
};
pd3dDevice->SetRenderState(D3DRENDERSTATE_ALPHABLENDENABLE, TRUE);
pd3dDevice->SetRenderState(D3DRENDERSTATE_SRCBLEND, D3DBLEND_SRCALPHA);
pd3dDevice->SetRenderState(D3DRENDERSTATE_DESTBLEND, D3DBLEND_INVSRCALPHA);
pd3dDevice->DrawPrimitive(D3DPT_TRIANGLELIST, D3DFVF_XYZRHW | D3DFVF_DIFFUSE | D3DFVF_TEX1, tri, 3, 0);
pd3dDevice->EndScene();
pd3dDevice->Present();
"""

GL_SMALL = """// display lists (compile, compile-and-execute, nested), textures, a mesh, matrices
#define LIST_ENV 1
#define LIST_ALL 2
GLuint tex[2];
glGenTextures(2, tex);
glBindTexture(GL_TEXTURE_2D, tex[0]);
glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA, 2, 2, 0, GL_RGBA, GL_UNSIGNED_BYTE,
             { 255, 0, 0, 255,  0, 255, 0, 255,  0, 0, 255, 255,  255, 255, 255, 128 });
glBindTexture(GL_TEXTURE_2D, tex[1]);
glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
glTexImage2D(GL_TEXTURE_2D, 0, GL_LUMINANCE, 2, 1, 0, GL_LUMINANCE, GL_UNSIGNED_BYTE, { 64, 192 });
void Quad(float z)
{
    glBegin(GL_QUADS);
    glMultiTexCoord2fARB(GL_TEXTURE0_ARB, 0.0, 0.0); glMultiTexCoord2fARB(GL_TEXTURE1_ARB, 0.0, 0.0); glVertex3f(-0.8, -0.8, z);
    glMultiTexCoord2fARB(GL_TEXTURE0_ARB, 1.0, 0.0); glMultiTexCoord2fARB(GL_TEXTURE1_ARB, 1.0, 0.0); glVertex3f(0.8, -0.8, z);
    glMultiTexCoord2fARB(GL_TEXTURE0_ARB, 1.0, 1.0); glMultiTexCoord2fARB(GL_TEXTURE1_ARB, 1.0, 1.0); glVertex3f(0.8, 0.8, z);
    glMultiTexCoord2fARB(GL_TEXTURE0_ARB, 0.0, 1.0); glMultiTexCoord2fARB(GL_TEXTURE1_ARB, 0.0, 1.0); glVertex3f(-0.8, 0.8, z);
    glEnd();
}
glNewList(LIST_ENV, GL_COMPILE);
glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_COMBINE_ARB);
glTexEnvi(GL_TEXTURE_ENV, GL_COMBINE_RGB_ARB, GL_ADD_SIGNED_ARB);
glTexEnvf(GL_TEXTURE_ENV, GL_RGB_SCALE_ARB, 2.0);
glEndList();
glNewList(LIST_ALL, GL_COMPILE_AND_EXECUTE);
{
glActiveTextureARB(GL_TEXTURE0_ARB);
glEnable(GL_TEXTURE_2D);
glBindTexture(GL_TEXTURE_2D, tex[0]);
glActiveTextureARB(GL_TEXTURE1_ARB);
glEnable(GL_TEXTURE_2D);
glBindTexture(GL_TEXTURE_2D, tex[1]);
glCallList(LIST_ENV);
}
glEndList();
glMatrixMode(GL_PROJECTION);
glLoadIdentity();
glOrtho(-1.0, 1.0, -1.0, 1.0, -1.0, 1.0);
glMatrixMode(GL_MODELVIEW);
glClearColor(0.1, 0.2, 0.3, 0.0);
glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
for (int i = 0; i < 2; i++) {
    glPushMatrix();
    glRotatef(i * 30.0, 0.0, 0.0, 1.0);
    Quad(-0.5 + i * 0.2);
    glPopMatrix();
}
SwapBuffers();
glActiveTextureARB(GL_TEXTURE1_ARB);
glDisable(GL_TEXTURE_2D);
TVMESH ball = tvSphere(4, 6, 0.5);
glEnableClientState(GL_VERTEX_ARRAY);
glVertexPointer(3, GL_FLOAT, 0, tvMeshPositions(ball));
glColor4f(1.0, 0.5, 0.25, 1.0);
glDrawElements(GL_TRIANGLES, tvMeshIndexCount(ball), GL_UNSIGNED_INT, tvMeshIndices(ball));
glBegin(GL_LINES);
glVertex2f(-1.0, -0.9);
glVertex2f(1.0, -0.9);
glEnd();
glBegin(GL_POINTS);
glVertex2f(0.0, 0.95);
glEnd();
"""


class Dumper(CallDumper):
    """The dump observer, also keeping the device for its final state."""

    device = None

    def on_call(self, call_no, name, args, span, device):
        self.device = device
        super().on_call(call_no, name, args, span, device)


class DeviceOnly:
    device = None

    def on_call(self, call_no, name, args, span, device):
        self.device = device


def _cases():
    out = [("seed_d3d", SEED_D3D_TRACE, None), ("seed_gl", SEED_GL_TRACE, None),
           ("d3d_small", D3D_SMALL, None), ("gl_small", GL_SMALL, None)]
    for p in sorted((REPO / "traces").glob("*.trace")):
        out.append((f"traces/{p.name}", p.read_text(encoding="utf-8-sig"), p.parent))
    return out


CASES = _cases()


def _snapshot_equal(a, b):
    """Deep equality; floats to 1e-9 (the dump prints them with repr, which round-trips)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), (set(a) ^ set(b))
        for k in a:
            _snapshot_equal(a[k], b[k])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _snapshot_equal(x, y)
    elif isinstance(a, float) or isinstance(b, float):
        assert a == pytest.approx(b, abs=1e-9)
    elif isinstance(a, str) and isinstance(b, str) and a.startswith(("texture #", "GL texture", "_")):
        # texture descriptions carry their creation number, which the dump renumbers
        assert a.split(" ", 2)[-1] == b.split(" ", 2)[-1]
    else:
        assert a == b


@pytest.mark.parametrize("name,text,base", CASES, ids=[c[0] for c in CASES])
def test_dump_round_trip(name, text, base):
    trace = tv.loads(text, name, base_dir=base)
    assert [d for d in tv.check(trace) if d.severity == "error"] == []
    dumper = Dumper(api_name=trace.api)
    first = tv.run(trace, size=SIZE, observer=dumper)
    dump = dumper.text()
    assert dump.count("\n") > 3

    again = tv.loads(dump, f"{name}.dump", base_dir=base)
    diags = tv.check(again)
    assert [d.format() for d in diags if d.severity == "error"] == []
    assert again.api == trace.api
    obs = DeviceOnly()
    second = tv.run(again, size=SIZE, observer=obs)

    assert second.draw_count == first.draw_count
    assert len(second.frames) == len(first.frames)
    np.testing.assert_array_equal(second.image, first.image)
    for a, b in zip(first.frames, second.frames):
        np.testing.assert_array_equal(a, b)
    _snapshot_equal(dumper.device.state_snapshot(), obs.device.state_snapshot())
    assert len(second.warnings) == len(first.warnings)


def test_traces_directory_is_covered():
    assert any(c[0].startswith("traces/") for c in CASES), "traces/ holds no trace yet"


def test_cli_dump_output_is_a_trace(tmp_path):
    (tmp_path / "g.trace").write_text(GL_SMALL)
    env = dict(os.environ, PYTHONPATH=str(REPO))
    r = subprocess.run([sys.executable, "-m", "tracevm", "dump", "g.trace", "--size", "16x16"], cwd=tmp_path,
                       env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    (tmp_path / "d.trace").write_text(r.stdout)
    r2 = subprocess.run([sys.executable, "-m", "tracevm", "check", "d.trace"], cwd=tmp_path, env=env,
                        capture_output=True, text=True, timeout=120)
    assert r2.returncode == 0, r2.stderr
    assert "glCallList(LIST_ENV)" not in r.stdout and "glCallList(1);" in r.stdout
