"""The static pass (tracevm.check) through tracevm.api.check: what it rejects, what it
accepts, where it points, and that it leaves run-time matters to run (contract §1, §6)."""
from __future__ import annotations

import pytest

import tracevm.api as tv


def errors(src: str):
    return [d for d in tv.check(tv.loads(src, "c.trace")) if d.severity == "error"]


def one(src: str):
    errs = errors(src)
    assert len(errs) == 1, [d.format() for d in errs]
    return errs[0]


@pytest.mark.parametrize("src", [
    "",
    "// only a comment\n",
    "pd3dDevice->SetTextureStageState(0, D3DTSS_COLOROP, D3DTOP_MODULATE);",
    "pd3dDevice->SetTextureStageState(0, D3DTSS_COLORARG1, D3DTA_TEXTURE | D3DTA_COMPLEMENT);",
    "pd3dDevice->SetTextureStageState(0, D3DTSS_COLOROP, 4);",                 # numbers and names mix
    "DWORD op = D3DTOP_ADD; pd3dDevice->SetTextureStageState(0, D3DTSS_COLOROP, op);",
    "pd3dDevice->SetRenderState(D3DRS_ALPHABLENDENABLE, TRUE);",                # the DX8 alias
    "pd3dDevice->SetTextureStageState(0, D3DTSS_BUMPENVMAT00, 0.5f);",          # float state, float value
    "lpDDSPrimary->Flip(NULL, DDFLIP_WAIT);",                                   # window-system arguments
    "glTexEnvf(GL_TEXTURE_ENV, GL_COMBINE_RGB_ARB, GL_DOT3_RGB_ARB);",
    "glTexEnvi(GL_TEXTURE_ENV, GL_COMBINE_RGB_EXT, GL_DOT3_RGB_EXT);",
    "glTexEnvfv(GL_TEXTURE_ENV, GL_TEXTURE_ENV_COLOR, {0.25, 0.5, 0.75, 1.0});",
    "glEnable(GL_BLEND);\nint x = Later();\nint Later(void) { return 1; }",   # called before defined
    "#define SCALE 2.0\nglTexEnvf(GL_TEXTURE_ENV, GL_RGB_SCALE, SCALE);",
])
def test_accepts(src):
    assert errors(src) == []


def test_check_does_not_run_anything():
    # an endless loop, a division by zero and a missing image are run's errors
    assert errors('int i = 0;\nwhile (1) { i = i / 0; }\nLPDIRECT3DTEXTURE2 t = tvLoadTexture("none.png");') == []


def test_wrong_family_for_a_state_value():
    d = one("pd3dDevice->SetTextureStageState(1, D3DTSS_ALPHAOP,\n    D3DTA_TEXTURE);")
    assert (d.span.line, d.span.col) == (2, 5) and "D3DTOP" in d.message


def test_wrong_family_for_an_argument_slot():
    d = one("pd3dDevice->SetTextureStageState(0, D3DTOP_MODULATE, D3DTOP_MODULATE);")
    assert "D3DTOP_MODULATE" in d.message and d.span.col == 37


def test_string_where_a_number_goes():
    d = one('glTexEnvf(GL_TEXTURE_ENV, GL_RGB_SCALE, "2.0");')
    assert "string" in d.message and d.span.col == 41
    d = one('int x = "abc" * 2;')
    assert "string" in d.message


def test_argument_counts():
    assert "takes 2 argument" in one("glBlendFunc(GL_ONE);").message
    assert "takes" in one("pd3dDevice->BeginScene(1);").message
    assert "Twice takes 1 argument(s), 2 given" in one("int Twice(int x) { return 2 * x; }\nint y = Twice(1, 2);").message
    assert "sin takes 1" in one("float s = sin(1.0, 2.0);").message


def test_unknown_names_suggest_the_closest():
    d = one("glEnable(GL_TEXTURE_2);")
    assert "did you mean 'GL_TEXTURE_2D'" in d.message
    d = one("glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_COMBIEN_ARB);")
    assert "did you mean 'GL_COMBINE_ARB'" in d.message
    d = one("int counter = 0;\ncountr = 2;")
    assert "unknown variable 'countr'" in d.message and "did you mean 'counter'" in d.message


def test_device_method_called_as_a_function_gets_a_hint():
    d = one("SetTextureStageState(0, D3DTSS_COLOROP, D3DTOP_MODULATE);")
    assert "SetTextureStageState" in d.message and ("->" in d.message or "did you mean" in d.message)


def test_mixing_apis_names_the_first_call():
    d = one("pd3dDevice->BeginScene();\n\nglEnable(GL_BLEND);")
    assert d.span.line == 3 and "line 1" in d.message


def test_api_of_a_trace():
    assert tv.loads("glFlush();", "a").api == "gl"
    assert tv.loads("pd3dDevice->BeginScene();", "a").api == "d3d"
    assert tv.loads("int x = 1;", "a").api is None


def test_redefining_an_api_function_and_duplicate_parameters():
    assert "cannot be redefined" in one("void glEnable(int cap) { }").message
    assert "appears twice" in one("int F(int a, int a) { return a; }").message


def test_assignment_to_a_constant_or_define():
    assert "constant 'GL_BLEND'" in one("GL_BLEND = 1;").message
    assert "constant 'N'" in one("#define N 4\nN = 5;").message


def test_every_error_is_reported_not_just_the_first():
    errs = errors("glEnable(GL_BLND);\nglDisable(GL_TEXTRE_2D);\nglFoo();")
    assert [d.span.line for d in errs] == [1, 2, 3]


def test_texture_format_may_be_a_name():
    # contract §3: FORMAT is a string or name; the D3DFMT_ prefix is optional
    assert errors('LPDIRECT3DTEXTURE2 t = tvCreateTexture(1, 1, D3DFMT_A8R8G8B8, { 0xFFFFFFFF });') == []
    assert errors('LPDIRECT3DTEXTURE2 t = tvCreateTexture(1, 1, A8R8G8B8, { 0xFFFFFFFF });') == []
    import tracevm.api as tv
    for fmt in ("D3DFMT_V8U8", "V8U8", '"V8U8"', '"D3DFMT_V8U8"'):
        r = tv.run(tv.loads(f"LPDIRECT3DTEXTURE2 t = tvCreateTexture(1, 1, {fmt}, {{ 0x7F81 }});"))
        assert not r.warnings


def _warnings(text: str) -> list:
    import tracevm.api as tv
    return [d for d in tv.check(tv.loads(text)) if d.severity == "warning"]


@pytest.mark.parametrize("text, fragment, col", [
    ("pd3dDevice->SetTextureStageState(99, D3DTSS_COLOROP, D3DTOP_MODULATE);", "stage 99 is out of range", 34),
    ("pd3dDevice->SetTextureStageState(0, 77, 1);", "77 is not a DX6/7 texture stage state", 37),
    ("pd3dDevice->SetTextureStageState(0, D3DTSS_COLOROP, 99);", "99 is not a valid value for D3DTSS_COLOROP", 53),
    ("pd3dDevice->SetTexture(8, NULL);", "stage 8 is out of range", 24),
    ("pd3dDevice->SetRenderState(D3DRENDERSTATE_ZFUNC, 42);", "42 is not a valid value for D3DRENDERSTATE_ZFUNC", 50),
    ("glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_LINEAR);", "GL_LINEAR is not a valid value for GL_TEXTURE_ENV_MODE", 48),
    ("glTexEnvf(GL_TEXTURE_ENV, GL_RGB_SCALE, 3.0);", "GL_RGB_SCALE must be 1.0, 2.0 or 4.0", 41),
    ("glTexEnvi(GL_TEXTURE_ENV, GL_COMBINE_ALPHA, GL_DOT3_RGB);", "GL_DOT3_RGB is not a valid value for GL_COMBINE_ALPHA", 45),
    ("glEnable(GL_TEXTURE_ENV);", "GL_TEXTURE_ENV is not a capability", 10),
    ("glActiveTexture(GL_TEXTURE9);", "GL_TEXTURE9 is not one of the 8 texture units", 17),
    ("glBlendFunc(GL_ONE, GL_SRC_ALPHA_SATURATE);", "not a valid destination blend factor", 21),
])
def test_literal_api_values_warn_statically(text, fragment, col):
    ws = _warnings(text)
    assert len(ws) == 1 and fragment in ws[0].message, [w.message for w in ws]
    assert (ws[0].span.line, ws[0].span.col) == (1, col)
    assert not errors(text)


@pytest.mark.parametrize("text", [
    "pd3dDevice->SetTextureStageState(7, D3DTSS_COLORARG1, D3DTA_TEXTURE | D3DTA_COMPLEMENT);",
    "pd3dDevice->SetTextureStageState(0, D3DTSS_BUMPENVMAT00, 0x3E800000);",
    "glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_REPLACE_EXT);",
    "glTexEnvf(GL_TEXTURE_ENV, GL_RGB_SCALE, 4.0);",
    "glTexEnvi(GL_TEXTURE_ENV, GL_SOURCE0_RGB, GL_TEXTURE7);",
    "int s = 99; pd3dDevice->SetTextureStageState(s, D3DTSS_COLOROP, D3DTOP_MODULATE);",
])
def test_valid_or_unknowable_values_do_not_warn(text):
    assert _warnings(text) == []
