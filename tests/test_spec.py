"""Checks of the declarative API spec against semantics.md and the headers it cites."""
import math

import pytest

from tracevm.spec import d3d, enums, gl
from tracevm.spec.enums import CONSTANTS, flag_names, name_of, value_of
from tracevm.spec.types import (
    Array, Bool, Color, Enum, Flags, Float, FloatBits, Function, Int, Param,
    Polymorphic, Ref, StateDef, Type,
)

# ----------------------------------------------------------------- values by family

# (name, value, family): semantics.md §1-§5 and the Wine / Khronos headers.
SPOT = [
    # D3DTSS (§1.1)
    ("D3DTSS_COLOROP", 1, "D3DTSS"), ("D3DTSS_ALPHAARG2", 6, "D3DTSS"),
    ("D3DTSS_BUMPENVMAT00", 7, "D3DTSS"), ("D3DTSS_BUMPENVMAT11", 10, "D3DTSS"),
    ("D3DTSS_TEXCOORDINDEX", 11, "D3DTSS"), ("D3DTSS_ADDRESS", 12, "D3DTSS"),
    ("D3DTSS_MIPFILTER", 18, "D3DTSS"), ("D3DTSS_BUMPENVLSCALE", 22, "D3DTSS"),
    ("D3DTSS_TEXTURETRANSFORMFLAGS", 24, "D3DTSS"),
    # D3DTOP (§1.3)
    ("D3DTOP_DISABLE", 1, "D3DTOP"), ("D3DTOP_MODULATE", 4, "D3DTOP"),
    ("D3DTOP_ADDSIGNED", 8, "D3DTOP"), ("D3DTOP_ADDSMOOTH", 11, "D3DTOP"),
    ("D3DTOP_BLENDCURRENTALPHA", 16, "D3DTOP"), ("D3DTOP_PREMODULATE", 17, "D3DTOP"),
    ("D3DTOP_MODULATEINVCOLOR_ADDALPHA", 21, "D3DTOP"), ("D3DTOP_BUMPENVMAP", 22, "D3DTOP"),
    ("D3DTOP_DOTPRODUCT3", 24, "D3DTOP"),
    # D3DTA (§1.2)
    ("D3DTA_DIFFUSE", 0, "D3DTA"), ("D3DTA_CURRENT", 1, "D3DTA"), ("D3DTA_TFACTOR", 3, "D3DTA"),
    ("D3DTA_SPECULAR", 4, "D3DTA"), ("D3DTA_COMPLEMENT", 0x10, "D3DTA"),
    ("D3DTA_ALPHAREPLICATE", 0x20, "D3DTA"), ("D3DTA_SELECTMASK", 0x0F, "D3DTA"),
    # filters: the traps (§1.1)
    ("D3DTFG_ANISOTROPIC", 5, "D3DTFG"), ("D3DTFG_POINT", 1, "D3DTFG"),
    ("D3DTFN_ANISOTROPIC", 3, "D3DTFN"), ("D3DTFP_NONE", 1, "D3DTFP"),
    ("D3DTFP_LINEAR", 3, "D3DTFP"), ("D3DTADDRESS_BORDER", 4, "D3DTADDRESS"),
    ("D3DFILTER_LINEARMIPLINEAR", 6, "D3DFILTER"), ("D3DTBLEND_ADD", 8, "D3DTBLEND"),
    ("D3DTSS_TCI_CAMERASPACEREFLECTIONVECTOR", 0x30000, "D3DTSS_TCI"),
    ("D3DTTFF_PROJECTED", 256, "D3DTTFF"),
    # render states (§1.5, d3dtypes.h)
    ("D3DRENDERSTATE_TEXTUREPERSPECTIVE", 4, "D3DRENDERSTATE"),
    ("D3DRENDERSTATE_ZENABLE", 7, "D3DRENDERSTATE"),
    ("D3DRENDERSTATE_TEXTUREMAPBLEND", 21, "D3DRENDERSTATE"),
    ("D3DRENDERSTATE_ALPHABLENDENABLE", 27, "D3DRENDERSTATE"),
    ("D3DRENDERSTATE_BLENDENABLE", 27, "D3DRENDERSTATE"),
    ("D3DRENDERSTATE_FOGDENSITY", 38, "D3DRENDERSTATE"),
    ("D3DRENDERSTATE_STENCILENABLE", 52, "D3DRENDERSTATE"),
    ("D3DRENDERSTATE_STENCILWRITEMASK", 59, "D3DRENDERSTATE"),
    ("D3DRENDERSTATE_TEXTUREFACTOR", 60, "D3DRENDERSTATE"),
    ("D3DRENDERSTATE_WRAP7", 135, "D3DRENDERSTATE"),
    ("D3DRENDERSTATE_CLIPPING", 136, "D3DRENDERSTATE"),
    ("D3DRENDERSTATE_LIGHTING", 137, "D3DRENDERSTATE"),
    ("D3DRENDERSTATE_NORMALIZENORMALS", 143, "D3DRENDERSTATE"),
    ("D3DRENDERSTATE_EMISSIVEMATERIALSOURCE", 148, "D3DRENDERSTATE"),
    ("D3DRENDERSTATE_VERTEXBLEND", 151, "D3DRENDERSTATE"),
    ("D3DRENDERSTATE_CLIPPLANEENABLE", 152, "D3DRENDERSTATE"),
    ("D3DRS_SRCBLEND", 19, "D3DRENDERSTATE"),
    ("D3DBLEND_SRCALPHASAT", 11, "D3DBLEND"), ("D3DBLEND_BOTHINVSRCALPHA", 13, "D3DBLEND"),
    ("D3DCMP_LESSEQUAL", 4, "D3DCMP"), ("D3DCULL_CCW", 3, "D3DCULL"),
    ("D3DFILL_SOLID", 3, "D3DFILL"), ("D3DSHADE_GOURAUD", 2, "D3DSHADE"),
    ("D3DZB_USEW", 2, "D3DZB"), ("D3DFOG_LINEAR", 3, "D3DFOG"), ("D3DMCS_COLOR2", 2, "D3DMCS"),
    # FVF (§1.6)
    ("D3DFVF_XYZ", 0x002, "D3DFVF"), ("D3DFVF_XYZRHW", 0x004, "D3DFVF"),
    ("D3DFVF_XYZB5", 0x00E, "D3DFVF"), ("D3DFVF_NORMAL", 0x010, "D3DFVF"),
    ("D3DFVF_DIFFUSE", 0x040, "D3DFVF"), ("D3DFVF_SPECULAR", 0x080, "D3DFVF"),
    ("D3DFVF_TEX2", 0x200, "D3DFVF"), ("D3DFVF_TEX8", 0x800, "D3DFVF"),
    ("D3DFVF_TEXCOUNT_SHIFT", 8, "D3DFVF"), ("D3DFVF_VERTEX", 0x112, "D3DFVF"),
    ("D3DFVF_LVERTEX", 0x1E2, "D3DFVF"), ("D3DFVF_TLVERTEX", 0x1C4, "D3DFVF"),
    ("D3DPT_TRIANGLELIST", 4, "D3DPT"), ("D3DPT_TRIANGLEFAN", 6, "D3DPT"),
    ("D3DDP_DONOTLIGHT", 0x10, "D3DDP"), ("D3DCLEAR_STENCIL", 4, "D3DCLEAR"),
    ("D3DTRANSFORMSTATE_PROJECTION", 3, "D3DTRANSFORMSTATE"),
    ("D3DTRANSFORMSTATE_WORLD3", 6, "D3DTRANSFORMSTATE"),
    ("D3DTRANSFORMSTATE_TEXTURE7", 23, "D3DTRANSFORMSTATE"),
    ("D3DTS_TEXTURE0", 16, "D3DTRANSFORMSTATE"),
    ("D3DLIGHT_DIRECTIONAL", 3, "D3DLIGHTTYPE"), ("D3DLIGHT_PARALLELPOINT", 4, "D3DLIGHTTYPE"),
    ("D3DWRAP_V", 2, "D3DWRAP"), ("D3DWRAPCOORD_3", 8, "D3DWRAP"),
    ("DDFLIP_WAIT", 1, "DDFLIP"), ("D3D_OK", 0, "HRESULT"),
    ("D3DERR_INVALIDCALL", 0x8876086C, "HRESULT"), ("DDERR_INVALIDPARAMS", 0x80070057, "HRESULT"),
    # GL texenv (§4.1, §4.3, §4.7)
    ("GL_TEXTURE_ENV", 0x2300, "GLenum"), ("GL_TEXTURE_ENV_MODE", 0x2200, "GLenum"),
    ("GL_TEXTURE_ENV_COLOR", 0x2201, "GLenum"), ("GL_COMBINE", 0x8570, "GLenum"),
    ("GL_COMBINE_EXT", 0x8570, "GLenum"), ("GL_COMBINE_RGB_ARB", 0x8571, "GLenum"),
    ("GL_COMBINE_ALPHA_EXT", 0x8572, "GLenum"), ("GL_RGB_SCALE", 0x8573, "GLenum"),
    ("GL_ALPHA_SCALE", 0x0D1C, "GLenum"), ("GL_ADD_SIGNED_EXT", 0x8574, "GLenum"),
    ("GL_INTERPOLATE", 0x8575, "GLenum"), ("GL_SUBTRACT_ARB", 0x84E7, "GLenum"),
    ("GL_CONSTANT_EXT", 0x8576, "GLenum"), ("GL_PRIMARY_COLOR", 0x8577, "GLenum"),
    ("GL_PREVIOUS_EXT", 0x8578, "GLenum"), ("GL_SOURCE0_RGB_EXT", 0x8580, "GLenum"),
    ("GL_SRC2_RGB", 0x8582, "GLenum"), ("GL_SOURCE1_ALPHA", 0x8589, "GLenum"),
    ("GL_OPERAND0_RGB", 0x8590, "GLenum"), ("GL_OPERAND2_ALPHA_ARB", 0x859A, "GLenum"),
    ("GL_DOT3_RGB", 0x86AE, "GLenum"), ("GL_DOT3_RGBA_ARB", 0x86AF, "GLenum"),
    ("GL_DOT3_RGB_EXT", 0x8740, "GLenum"), ("GL_DOT3_RGBA_EXT", 0x8741, "GLenum"),
    ("GL_MODULATE_ADD_ATI", 0x8744, "GLenum"), ("GL_MODULATE_SUBTRACT_ATI", 0x8746, "GLenum"),
    ("GL_COMBINE4_NV", 0x8503, "GLenum"), ("GL_SOURCE3_RGB_NV", 0x8583, "GLenum"),
    ("GL_SOURCE3_ALPHA_NV", 0x858B, "GLenum"), ("GL_OPERAND3_RGB_NV", 0x8593, "GLenum"),
    ("GL_OPERAND3_ALPHA_NV", 0x859B, "GLenum"), ("GL_BUMP_ROT_MATRIX_ATI", 0x8775, "GLenum"),
    ("GL_DUDV_ATI", 0x8779, "GLenum"), ("GL_DU8DV8_ATI", 0x877A, "GLenum"),
    ("GL_BUMP_ENVMAP_ATI", 0x877B, "GLenum"), ("GL_BUMP_TARGET_ATI", 0x877C, "GLenum"),
    ("GL_REPLACE", 0x1E01, "GLenum"), ("GL_REPLACE_EXT", 0x8062, "GLenum"),
    ("GL_TEXTURE_FILTER_CONTROL", 0x8500, "GLenum"), ("GL_TEXTURE_LOD_BIAS", 0x8501, "GLenum"),
    ("GL_TEXTURE0_ARB", 0x84C0, "GLenum"), ("GL_TEXTURE7", 0x84C7, "GLenum"),
    ("GL_TEXTURE31", 0x84DF, "GLenum"), ("GL_ACTIVE_TEXTURE_ARB", 0x84E0, "GLenum"),
    ("GL_CLIENT_ACTIVE_TEXTURE", 0x84E1, "GLenum"), ("GL_MAX_TEXTURE_UNITS", 0x84E2, "GLenum"),
    # GL state (§5)
    ("GL_POLYGON", 9, "GLenum"), ("GL_QUADS", 7, "GLenum"), ("GL_COLOR_SUM", 0x8458, "GLenum"),
    ("GL_CONSTANT_ALPHA", 0x8003, "GLenum"), ("GL_ONE_MINUS_CONSTANT_ALPHA", 0x8004, "GLenum"),
    ("GL_SRC_ALPHA_SATURATE", 0x0308, "GLenum"), ("GL_NEVER", 0x0200, "GLenum"),
    ("GL_ALWAYS", 0x0207, "GLenum"), ("GL_COMPILE", 0x1300, "GLenum"),
    ("GL_COMPILE_AND_EXECUTE", 0x1301, "GLenum"), ("GL_MAX_LIST_NESTING", 0x0B31, "GLenum"),
    ("GL_TEXTURE_COORD_ARRAY", 0x8078, "GLenum"), ("GL_GENERATE_MIPMAP", 0x8191, "GLenum"),
    ("GL_INVALID_ENUM", 0x0500, "GLenum"), ("GL_OUT_OF_MEMORY", 0x0505, "GLenum"),
    ("GL_COLOR_BUFFER_BIT", 0x4000, "GLbitfield"), ("GL_DEPTH_BUFFER_BIT", 0x100, "GLbitfield"),
    ("GL_STENCIL_BUFFER_BIT", 0x400, "GLbitfield"), ("GL_ACCUM_BUFFER_BIT", 0x200, "GLbitfield"),
    ("GL_TRUE", 1, "GLboolean"), ("GL_FALSE", 0, "GLboolean"),
    ("TRUE", 1, "common"), ("NULL", 0, "common"),
]


@pytest.mark.parametrize("name,value,family", SPOT)
def test_constant_values(name, value, family):
    c = CONSTANTS[name]
    assert c.value == value, f"{name} = {c.value:#x}, want {value:#x}"
    assert c.family == family
    assert value_of(name) == value


def test_spot_check_is_broad():
    assert len(SPOT) >= 60
    assert len({f for _, _, f in SPOT}) >= 20


def test_math_constants():
    assert value_of("M_PI") == pytest.approx(math.pi)
    assert value_of("D3DX_PI") == pytest.approx(math.pi)
    assert CONSTANTS["M_PI"].family == "math" and CONSTANTS["M_PI"].api == "common"


def test_flags_marked():
    for n in ("D3DTA_COMPLEMENT", "D3DTA_ALPHAREPLICATE", "D3DCLEAR_TARGET", "D3DDP_WAIT",
              "GL_COLOR_BUFFER_BIT", "DDFLIP_WAIT", "D3DFVF_NORMAL"):
        assert CONSTANTS[n].is_flag, n
    for n in ("D3DTA_TEXTURE", "D3DTOP_MODULATE", "GL_COMBINE", "D3DFVF_XYZ"):
        assert not CONSTANTS[n].is_flag, n


def test_api_tags():
    assert CONSTANTS["D3DTOP_ADD"].api == "d3d"
    assert CONSTANTS["GL_ADD"].api == "gl"
    assert CONSTANTS["NULL"].api == "common"


# ----------------------------------------------------------------- the traps


def test_dot3_ext_is_not_arb():
    assert value_of("GL_DOT3_RGB_EXT") == 0x8740 != value_of("GL_DOT3_RGB") == 0x86AE
    assert value_of("GL_DOT3_RGB_ARB") == value_of("GL_DOT3_RGB")
    assert "GL_DOT3_RGB_EXT" not in enums.aliases_of("GL_DOT3_RGB")
    assert name_of("GLenum", 0x8740) == "GL_DOT3_RGB_EXT"


def test_replace_ext_is_distinct():
    assert value_of("GL_REPLACE_EXT") != value_of("GL_REPLACE")


def test_no_dx8_values():
    tops = {CONSTANTS[n].value for n in enums.names_in("D3DTOP")}
    assert tops == set(range(1, 25))
    assert "D3DTOP_MULTIPLYADD" not in CONSTANTS and "D3DTOP_LERP" not in CONSTANTS
    tss = {CONSTANTS[n].value for n in enums.names_in("D3DTSS")}
    assert tss == set(range(1, 25))
    for n in ("D3DTSS_COLORARG0", "D3DTSS_ALPHAARG0", "D3DTSS_RESULTARG", "D3DTSS_ADDRESSW",
              "D3DTA_TEMP"):
        assert n not in CONSTANTS


def test_render_state_aliases_equal():
    rs = [n for n, c in CONSTANTS.items() if n.startswith("D3DRENDERSTATE_")]
    assert len(rs) > 100
    for n in rs:
        short = "D3DRS_" + n[len("D3DRENDERSTATE_"):]
        assert CONSTANTS[short].value == CONSTANTS[n].value
        assert CONSTANTS[short].family == "D3DRENDERSTATE"
    for n, c in CONSTANTS.items():
        if n.startswith("D3DTRANSFORMSTATE_"):
            assert CONSTANTS["D3DTS_" + n[len("D3DTRANSFORMSTATE_"):]].value == c.value


def test_gl_aliases_equal():
    for base in ("COMBINE", "COMBINE_RGB", "RGB_SCALE", "ADD_SIGNED", "INTERPOLATE",
                 "CONSTANT", "PRIMARY_COLOR", "PREVIOUS", "SOURCE0_RGB", "OPERAND2_ALPHA"):
        v = value_of("GL_" + base)
        assert value_of(f"GL_{base}_EXT") == v == value_of(f"GL_{base}_ARB")
    for i in range(3):
        assert value_of(f"GL_SRC{i}_RGB") == value_of(f"GL_SOURCE{i}_RGB")
        assert value_of(f"GL_SRC{i}_ALPHA") == value_of(f"GL_SOURCE{i}_ALPHA")
    for i in range(32):
        assert value_of(f"GL_TEXTURE{i}") == value_of(f"GL_TEXTURE{i}_ARB") == 0x84C0 + i
    assert "GL_ALPHA_SCALE_EXT" not in CONSTANTS  # the core enum has no suffixed form


# ----------------------------------------------------------------- canonical names


@pytest.mark.parametrize("family,value,name", [
    ("D3DRENDERSTATE", 7, "D3DRENDERSTATE_ZENABLE"),
    ("D3DRENDERSTATE", 27, "D3DRENDERSTATE_ALPHABLENDENABLE"),
    ("D3DRENDERSTATE", 36, "D3DRENDERSTATE_FOGSTART"),
    ("D3DRENDERSTATE", 128, "D3DRENDERSTATE_WRAP0"),
    ("D3DTRANSFORMSTATE", 1, "D3DTRANSFORMSTATE_WORLD"),
    ("D3DTSS", 1, "D3DTSS_COLOROP"),
    ("D3DWRAP", 1, "D3DWRAP_U"),
    ("HRESULT", 0, "D3D_OK"),
    ("GLenum", 0x8570, "GL_COMBINE"),
    ("GLenum", 0x8580, "GL_SOURCE0_RGB"),
    ("GLenum", 0x8578, "GL_PREVIOUS"),
    ("GLenum", 0x84C0, "GL_TEXTURE0"),
    ("GLenum", 0x86AE, "GL_DOT3_RGB"),
    ("GLenum", 0x8740, "GL_DOT3_RGB_EXT"),
    ("GLenum", 0x8744, "GL_MODULATE_ADD_ATI"),
    ("GLenum", 0x8503, "GL_COMBINE4_NV"),
    ("GLenum", 0x8583, "GL_SOURCE3_RGB_NV"),
    ("GLenum", 0x877B, "GL_BUMP_ENVMAP_ATI"),
    ("GLenum", 0, "GL_ZERO"),
    ("GLenum", 1, "GL_ONE"),
    ("GLboolean", 1, "GL_TRUE"),
])
def test_canonical_names(family, value, name):
    assert name_of(family, value) == name


def test_name_of_prefer_and_unknown():
    assert name_of("GLenum", 0, prefer=["GL_POINTS", "GL_LINES"]) == "GL_POINTS"
    assert name_of("GLenum", 1, prefer=gl.PRIMITIVES.values()) == "GL_LINES"
    assert name_of("GLenum", 0, prefer=["GL_NOT_A_NAME"]) == "GL_ZERO"
    assert name_of("D3DTOP", 99) is None
    assert name_of("NOFAMILY", 1) is None


def test_names_in_are_canonical_and_distinct():
    for fam in enums.families():
        names = enums.names_in(fam)
        values = [CONSTANTS[n].value for n in names]
        assert len(values) == len(set(values)), fam
        for n in names:
            assert name_of(fam, CONSTANTS[n].value) == n


def test_aliases_share_family_and_value():
    assert enums.aliases_of("GL_SRC0_RGB")[0] == "GL_SOURCE0_RGB"
    assert set(enums.aliases_of("GL_COMBINE")) == {"GL_COMBINE", "GL_COMBINE_ARB",
                                                   "GL_COMBINE_EXT"}
    for n, c in CONSTANTS.items():
        for a in enums.aliases_of(n):
            assert (CONSTANTS[a].family, CONSTANTS[a].value) == (c.family, c.value)


def test_registering_a_name_twice_with_another_value_fails():
    with pytest.raises(ValueError):
        enums._add("D3DTOP_MODULATE", 5, "D3DTOP", "d3d")
    assert value_of("D3DTOP_MODULATE") == 4


def test_masks():
    assert enums.is_mask("D3DTA_SELECTMASK") and enums.is_mask("D3DFVF_TEXCOUNT_SHIFT")
    assert enums.is_mask("D3DFVF_VERTEX") and not enums.is_mask("D3DFVF_XYZ")


def test_family_of():
    assert enums.family_of("D3DTA_TEXTURE") == "D3DTA"
    assert enums.family_of("GL_SOURCE0_RGB_EXT") == "GLenum"
    assert enums.family_of("nope") is None


# ----------------------------------------------------------------- flags


@pytest.mark.parametrize("family,value,text", [
    ("D3DTA", 0x12, "D3DTA_TEXTURE | D3DTA_COMPLEMENT"),
    ("D3DTA", 0x31, "D3DTA_CURRENT | D3DTA_COMPLEMENT | D3DTA_ALPHAREPLICATE"),
    ("D3DTA", 0x10, "D3DTA_DIFFUSE | D3DTA_COMPLEMENT"),
    ("D3DTA", 0x0, "D3DTA_DIFFUSE"),
    ("D3DTA", 0x3, "D3DTA_TFACTOR"),
    ("D3DFVF", 0x212, "D3DFVF_XYZ | D3DFVF_NORMAL | D3DFVF_TEX2"),
    ("D3DFVF", 0x1C4, "D3DFVF_XYZRHW | D3DFVF_DIFFUSE | D3DFVF_SPECULAR | D3DFVF_TEX1"),
    ("D3DFVF", 0x1E2,
     "D3DFVF_XYZ | D3DFVF_RESERVED1 | D3DFVF_DIFFUSE | D3DFVF_SPECULAR | D3DFVF_TEX1"),
    ("D3DFVF", 0x30212, "D3DFVF_XYZ | D3DFVF_NORMAL | D3DFVF_TEX2 | 0x30000"),
    ("D3DFVF", 0x0, "0"),
    ("D3DTSS_TCI", 0x10001, "D3DTSS_TCI_CAMERASPACENORMAL | 1"),
    ("D3DTSS_TCI", 0x2, "2"),
    ("D3DTSS_TCI", 0x0, "0"),
    ("D3DTTFF", 0x103, "D3DTTFF_COUNT3 | D3DTTFF_PROJECTED"),
    ("D3DTTFF", 0x0, "D3DTTFF_DISABLE"),
    ("D3DCLEAR", 0x3, "D3DCLEAR_TARGET | D3DCLEAR_ZBUFFER"),
    ("D3DCLEAR", 0x0, "0"),
    ("D3DWRAP", 0x3, "D3DWRAP_U | D3DWRAP_V"),
    ("DDFLIP", 0x02000001, "DDFLIP_WAIT | DDFLIP_INTERVAL2"),
    ("GLbitfield", 0x4100, "GL_DEPTH_BUFFER_BIT | GL_COLOR_BUFFER_BIT"),
    ("GLbitfield", 0x4001, "GL_COLOR_BUFFER_BIT | 0x1"),
    ("D3DTOP", 4, "D3DTOP_MODULATE"),
    ("D3DDP", 0x11, "D3DDP_WAIT | D3DDP_DONOTLIGHT"),
])
def test_flag_names(family, value, text):
    assert flag_names(family, value) == text


def test_flag_names_round_trip():
    """Every decomposition names constants whose OR is the value again."""
    for fam, values in [("D3DTA", d3d.TA_LEGAL), ("D3DTTFF", d3d.TTFF_LEGAL),
                        ("D3DFVF", [0x002 | 0x010 | (n << 8) for n in range(9)] +
                         [0x004 | 0x040 | 0x080 | 0x100])]:
        for v in values:
            parts = [p.strip() for p in flag_names(fam, v).split("|")]
            acc = 0
            for p in parts:
                acc |= CONSTANTS[p].value if p in CONSTANTS else int(p, 0)
            assert acc == v, (fam, hex(v), parts)


# ----------------------------------------------------------------- D3D tables


def test_every_tss_has_a_statedef_with_defaults():
    assert set(d3d.TEXTURE_STAGE_STATES) == set(range(1, 25))
    for v, sd in d3d.TEXTURE_STAGE_STATES.items():
        assert isinstance(sd, StateDef) and isinstance(sd.type, Type)
        assert sd.value == v == value_of(sd.name)
        for stage in (0, 3):
            dflt = sd.default_for(stage)
            assert dflt is not None, (sd.name, stage)
            if sd.legal is not None:
                assert dflt in sd.legal, (sd.name, stage, dflt)
        assert d3d.TSS_BY_NAME[sd.name] is sd


def test_tss_defaults_stage0_vs_others():
    t = d3d.TSS_BY_NAME
    assert t["D3DTSS_COLOROP"].default_for(0) == value_of("D3DTOP_MODULATE")
    assert t["D3DTSS_COLOROP"].default_for(3) == value_of("D3DTOP_DISABLE")
    assert t["D3DTSS_ALPHAOP"].default_for(0) == value_of("D3DTOP_SELECTARG1")
    assert t["D3DTSS_ALPHAOP"].default_for(5) == value_of("D3DTOP_DISABLE")
    assert t["D3DTSS_COLORARG1"].default_for(2) == value_of("D3DTA_TEXTURE")
    assert t["D3DTSS_ALPHAARG2"].default_for(0) == value_of("D3DTA_CURRENT")
    assert [t["D3DTSS_TEXCOORDINDEX"].default_for(i) for i in range(8)] == list(range(8))
    assert t["D3DTSS_MAGFILTER"].default_for(1) == value_of("D3DTFG_POINT")
    assert t["D3DTSS_MIPFILTER"].default_for(1) == value_of("D3DTFP_NONE") == 1
    assert t["D3DTSS_ADDRESSU"].default_for(0) == value_of("D3DTADDRESS_WRAP")
    assert t["D3DTSS_MAXANISOTROPY"].default_for(0) == 1
    assert t["D3DTSS_BUMPENVMAT00"].default_for(0) == 0.0


def test_tss_types():
    t = d3d.TSS_BY_NAME
    assert t["D3DTSS_COLOROP"].type == Enum(("D3DTOP",))
    assert t["D3DTSS_COLORARG1"].type == Flags(("D3DTA",))
    for n in ("BUMPENVMAT00", "BUMPENVMAT01", "BUMPENVMAT10", "BUMPENVMAT11",
              "BUMPENVLSCALE", "BUMPENVLOFFSET", "MIPMAPLODBIAS"):
        assert isinstance(t["D3DTSS_" + n].type, FloatBits), n
    assert t["D3DTSS_TEXCOORDINDEX"].type == Flags(("D3DTSS_TCI",))
    assert t["D3DTSS_BORDERCOLOR"].type == Color()
    assert t["D3DTSS_MINFILTER"].type == Enum(("D3DTFN",))
    assert t["D3DTSS_TEXTURETRANSFORMFLAGS"].type == Flags(("D3DTTFF",))


def test_tss_legal_sets():
    t = d3d.TSS_BY_NAME
    assert t["D3DTSS_COLOROP"].legal == frozenset(range(1, 25))
    assert 25 not in t["D3DTSS_ALPHAOP"].legal and 26 not in t["D3DTSS_ALPHAOP"].legal
    arg = t["D3DTSS_COLORARG1"].legal
    assert 0x12 in arg and 0x34 in arg and 5 not in arg and 0x40 not in arg
    assert len(arg) == 20
    assert t["D3DTSS_MAGFILTER"].legal == frozenset(range(1, 6))
    assert t["D3DTSS_MINFILTER"].legal == frozenset(range(1, 4))
    assert 0 not in t["D3DTSS_MIPFILTER"].legal
    assert 0x30007 in t["D3DTSS_TEXCOORDINDEX"].legal
    assert 8 not in t["D3DTSS_TEXCOORDINDEX"].legal


def test_render_state_table():
    rs = d3d.RENDER_STATES
    values = {c.value for n, c in CONSTANTS.items() if c.family == "D3DRENDERSTATE"}
    assert set(rs) == values
    for v, sd in rs.items():
        assert isinstance(sd.type, Type)
        assert sd.default is not None, sd.name
        if sd.legal is not None:
            assert sd.default in sd.legal, sd.name
    by = d3d.RS_BY_NAME
    expect = {
        "ZENABLE": 1, "FILLMODE": 3, "SHADEMODE": 2, "ZWRITEENABLE": 1, "ALPHATESTENABLE": 0,
        "ALPHAREF": 0, "ALPHAFUNC": 8, "SRCBLEND": 2, "DESTBLEND": 1, "CULLMODE": 3,
        "ZFUNC": 4, "DITHERENABLE": 0, "ALPHABLENDENABLE": 0, "FOGENABLE": 0,
        "SPECULARENABLE": 0, "TEXTUREFACTOR": 0xFFFFFFFF, "TEXTUREMAPBLEND": 2,
        "TEXTUREPERSPECTIVE": 1, "LIGHTING": 1, "AMBIENT": 0, "COLORVERTEX": 1,
        "LOCALVIEWER": 1, "NORMALIZENORMALS": 0, "CLIPPING": 1, "FOGEND": 1.0,
        "STENCILMASK": 0xFFFFFFFF, "DIFFUSEMATERIALSOURCE": 1, "SPECULARMATERIALSOURCE": 2,
    }
    for k, want in expect.items():
        assert by["D3DRENDERSTATE_" + k].default == want, k
        assert by["D3DRS_" + k] is by["D3DRENDERSTATE_" + k]
    for i in range(8):
        assert by[f"D3DRENDERSTATE_WRAP{i}"].default == 0
    assert by["D3DRENDERSTATE_BLENDENABLE"] is by["D3DRENDERSTATE_ALPHABLENDENABLE"]
    assert by["D3DRENDERSTATE_FOGTABLESTART"] is by["D3DRENDERSTATE_FOGSTART"]
    assert isinstance(by["D3DRENDERSTATE_FOGDENSITY"].type, FloatBits)
    assert by["D3DRENDERSTATE_ZENABLE"].type == Enum(("D3DZB",))
    assert by["D3DRENDERSTATE_SRCBLEND"].type == Enum(("D3DBLEND",))
    assert isinstance(by["D3DRENDERSTATE_FOGENABLE"].type, Bool)
    assert isinstance(by["D3DRENDERSTATE_TEXTUREFACTOR"].type, Color)
    # BOTHSRCALPHA is a SRCBLEND-only value
    assert 12 in by["D3DRENDERSTATE_SRCBLEND"].legal
    assert 12 not in by["D3DRENDERSTATE_DESTBLEND"].legal


def test_d3d_methods():
    m = d3d.METHODS
    for name in ("SetTextureStageState", "GetTextureStageState", "SetRenderState",
                 "GetRenderState", "SetTexture", "GetTexture", "Clear", "BeginScene",
                 "EndScene", "DrawPrimitive", "DrawIndexedPrimitive", "SetTransform",
                 "GetTransform", "MultiplyTransform", "SetLight", "LightEnable",
                 "SetMaterial", "SetViewport", "ValidateDevice", "Present", "Flip", "Release"):
        f = m[name]
        assert f.api == "d3d" and f.kind == "method"
    assert m["DrawIndexedPrimitive"].min_args == 7
    assert m["DrawPrimitive"].max_args == 5
    assert m["Clear"].min_args == 6
    assert m["Flip"].window_system and m["Flip"].max_args is None
    assert m["Present"].window_system
    v = m["SetTextureStageState"].params[2].type
    assert isinstance(v, Polymorphic) and v.key == "state"
    assert v.cases[value_of("D3DTSS_COLOROP")] == Enum(("D3DTOP",))
    assert isinstance(v.cases[value_of("D3DTSS_BUMPENVMAT00")], FloatBits)
    r = m["SetRenderState"].params[1].type
    assert isinstance(r.cases[value_of("D3DRENDERSTATE_FOGSTART")], FloatBits)
    assert m["SetTransform"].params[1].type == Ref(Array(Float(), 16))
    assert [p.name for p in m["DrawIndexedPrimitive"].params] == [
        "type", "fvf", "vertices", "vertexCount", "indices", "indexCount", "flags"]


def test_d3dx_functions():
    f = d3d.D3DX_FUNCTIONS
    for name in ("D3DXMatrixIdentity", "D3DXMatrixPerspectiveFovLH", "D3DXMatrixLookAtLH",
                 "D3DXMatrixRotationX", "D3DXMatrixRotationY", "D3DXMatrixRotationZ",
                 "D3DXMatrixTranslation", "D3DXMatrixScaling", "D3DXMatrixMultiply",
                 "D3DXMatrixTranspose", "D3DXMatrixInverse", "F2DW"):
        assert f[name].api == "d3d" and f[name].kind == "function"
    assert f["D3DXMatrixPerspectiveFovLH"].min_args == 5
    assert isinstance(f["D3DXMatrixIdentity"].params[0].type, Ref)
    assert f["F2DW"].ret == Int(unsigned=True)


def test_float_bits():
    assert d3d.float_bits(1.0) == 0x3F800000
    assert d3d.float_bits(-0.5) == 0xBF000000
    assert d3d.bits_float(0x3E800000) == 0.25


def test_records():
    r = d3d.RECORDS
    assert r["D3DVIEWPORT7"] == ("dwX", "dwY", "dwWidth", "dwHeight", "dvMinZ", "dvMaxZ")
    assert r["D3DLIGHT7"][:5] == ("dltType", "dcvDiffuse.r", "dcvDiffuse.g", "dcvDiffuse.b",
                                  "dcvDiffuse.a")
    assert r["D3DLIGHT7"][13:19] == ("dvPosition.x", "dvPosition.y", "dvPosition.z",
                                     "dvDirection.x", "dvDirection.y", "dvDirection.z")
    assert r["D3DLIGHT7"][-3:] == ("dvAttenuation2", "dvTheta", "dvPhi")
    assert len(r["D3DLIGHT7"]) == 26
    assert len(r["D3DMATERIAL7"]) == 17 and r["D3DMATERIAL7"][-1] == "power"
    assert r["D3DMATERIAL7"][12:16] == ("emissive.r", "emissive.g", "emissive.b", "emissive.a")
    assert r["D3DTLVERTEX"] == ("sx", "sy", "sz", "rhw", "color", "specular", "tu", "tv")
    for k in r:
        assert len(d3d.RECORD_TYPES[k]) == len(r[k])
    assert d3d.RECORD_TYPES["D3DLIGHT7"][0] == Enum(("D3DLIGHTTYPE",))
    assert d3d.RECORD_TYPES["D3DTLVERTEX"][4] == Color()


# ----------------------------------------------------------------- GL tables


def test_texenv_defaults_in_legal_sets():
    for v, sd in gl.TEXENV_PNAMES.items():
        assert sd.value == v == value_of(sd.name)
        if sd.legal is not None:
            assert sd.default in sd.legal, sd.name


def test_texenv_rows():
    t = gl.TEXENV_BY_NAME
    g = gl.gl
    assert t["GL_TEXTURE_ENV_MODE"].default == g("MODULATE")
    assert t["GL_OPERAND2_RGB"].default == g("SRC_ALPHA")
    assert t["GL_OPERAND2_RGB_EXT"] is t["GL_OPERAND2_RGB"]
    assert t["GL_OPERAND1_RGB"].default == g("SRC_COLOR")
    assert [t[f"GL_SOURCE{i}_RGB"].default for i in range(3)] == [
        g("TEXTURE"), g("PREVIOUS"), g("CONSTANT")]
    assert t["GL_SRC1_ALPHA"].default == g("PREVIOUS")
    assert t["GL_SOURCE3_RGB_NV"].default == g("ZERO")
    assert t["GL_OPERAND3_RGB_NV"].default == g("ONE_MINUS_SRC_COLOR")
    assert t["GL_OPERAND3_ALPHA_NV"].default == g("ONE_MINUS_SRC_ALPHA")
    assert t["GL_BUMP_TARGET_ATI"].default == g("TEXTURE0")
    assert t["GL_TEXTURE_ENV_COLOR"].default == (0.0, 0.0, 0.0, 0.0)
    assert t["GL_TEXTURE_ENV_COLOR"].count == 4
    assert t["GL_RGB_SCALE"].legal == t["GL_ALPHA_SCALE"].legal == {1.0, 2.0, 4.0}
    assert t["GL_ALPHA_SCALE"].value == 0x0D1C
    assert t["GL_SOURCE3_RGB_NV"].since == "NV_texture_env_combine4"
    rgb, alpha = t["GL_COMBINE_RGB"].legal, t["GL_COMBINE_ALPHA"].legal
    for n in ("DOT3_RGB", "DOT3_RGBA", "DOT3_RGB_EXT", "DOT3_RGBA_EXT", "BUMP_ENVMAP_ATI"):
        assert g(n) in rgb and g(n) not in alpha, n
    for n in ("REPLACE", "MODULATE", "ADD", "ADD_SIGNED", "INTERPOLATE", "SUBTRACT",
              "MODULATE_ADD_ATI", "MODULATE_SIGNED_ADD_ATI", "MODULATE_SUBTRACT_ATI"):
        assert g(n) in rgb and g(n) in alpha, n
    assert len(rgb) == 14 and len(alpha) == 9
    src = t["GL_SOURCE0_RGB"].legal
    assert all(g(f"TEXTURE{i}") in src for i in range(8)) and g("TEXTURE8") not in src
    assert g("ZERO") in src and g("ONE") in src
    assert t["GL_OPERAND0_ALPHA"].legal == {g("SRC_ALPHA"), g("ONE_MINUS_SRC_ALPHA")}
    mode = t["GL_TEXTURE_ENV_MODE"].legal
    assert g("COMBINE4_NV") in mode and g("REPLACE_EXT") in mode and g("DECAL") in mode
    assert g("BUMP_ENVMAP_ATI") not in mode  # not a TEXTURE_ENV_MODE (§4.6)
    assert gl.TEXENV_TARGETS[g("TEXTURE_FILTER_CONTROL")] == {g("TEXTURE_LOD_BIAS")}


def test_texparam_and_lighting_defaults():
    g = gl.gl
    tp = gl.TEXPARAM_PNAMES
    assert tp[g("TEXTURE_MIN_FILTER")].default == g("NEAREST_MIPMAP_LINEAR")
    assert tp[g("TEXTURE_MAG_FILTER")].default == g("LINEAR")
    assert tp[g("TEXTURE_WRAP_S")].default == g("REPEAT")
    assert tp[g("TEXTURE_MAX_LEVEL")].default == 1000
    assert tp[g("TEXTURE_BASE_LEVEL")].default == 0
    assert tp[g("TEXTURE_BORDER_COLOR")].default == (0.0, 0.0, 0.0, 0.0)
    for sd in tp.values():
        if sd.legal is not None:
            assert sd.default in sd.legal, sd.name
    assert g("LINEAR_MIPMAP_LINEAR") not in tp[g("TEXTURE_MAG_FILTER")].legal
    lp = gl.LIGHT_PNAMES
    assert lp[g("DIFFUSE")].default_for(0) == (1.0, 1.0, 1.0, 1.0)
    assert lp[g("DIFFUSE")].default_for(1) == (0.0, 0.0, 0.0, 1.0)
    assert lp[g("SPECULAR")].default_for(0) == (1.0, 1.0, 1.0, 1.0)
    assert lp[g("AMBIENT")].default_for(0) == (0.0, 0.0, 0.0, 1.0)
    assert lp[g("POSITION")].default_for(2) == (0.0, 0.0, 1.0, 0.0)
    assert lp[g("SPOT_DIRECTION")].default == (0.0, 0.0, -1.0)
    assert lp[g("SPOT_CUTOFF")].default == 180.0
    assert lp[g("CONSTANT_ATTENUATION")].default == 1.0
    assert lp[g("POSITION")].count == 4 and lp[g("SPOT_EXPONENT")].count == 1
    mp = gl.MATERIAL_PNAMES
    assert mp[g("AMBIENT")].default == (0.2, 0.2, 0.2, 1.0)
    assert mp[g("DIFFUSE")].default == (0.8, 0.8, 0.8, 1.0)
    assert mp[g("SHININESS")].default == 0.0
    lm = gl.LIGHT_MODEL_PNAMES
    assert lm[g("LIGHT_MODEL_AMBIENT")].default == (0.2, 0.2, 0.2, 1.0)
    assert lm[g("LIGHT_MODEL_COLOR_CONTROL")].default == g("SINGLE_COLOR")


def test_gl_value_sets():
    g = gl.gl
    for n in ("TEXTURE_2D", "BLEND", "DEPTH_TEST", "LIGHT7", "COLOR_SUM", "TEXTURE_GEN_Q",
              "RESCALE_NORMAL", "TEXTURE_CUBE_MAP"):
        assert g(n) in gl.ENABLE_CAPS, n
    assert g("COMBINE") not in gl.ENABLE_CAPS
    assert g("SECONDARY_COLOR_ARRAY") in gl.CLIENT_STATES
    assert len(gl.BLEND_FACTORS) == 15
    assert g("SRC_ALPHA_SATURATE") not in gl.BLEND_DST_FACTORS
    assert gl.COMPARE_FUNCS == frozenset(range(0x200, 0x208))
    assert sorted(gl.PRIMITIVES) == list(range(10)) and gl.PRIMITIVES[9] == "GL_POLYGON"
    fm = gl.INTERNAL_FORMATS
    assert [fm[i] for i in (1, 2, 3, 4)] == ["luminance", "luminance_alpha", "rgb", "rgba"]
    assert fm[g("INTENSITY8")] == "intensity" and fm[g("DU8DV8_ATI")] == "dudv"
    assert fm[g("RGB5_A1")] == "rgba" and fm[g("R3_G3_B2")] == "rgb"
    assert fm[g("LUMINANCE8_ALPHA8")] == "luminance_alpha" and fm[g("ALPHA4")] == "alpha"
    assert "".join(gl.PIXEL_FORMATS[g("BGRA")]) == "BGRA"
    assert gl.PIXEL_FORMATS[g("LUMINANCE_ALPHA")] == ("L", "A")
    assert gl.PIXEL_TYPES[g("UNSIGNED_BYTE")] == ("uint8", True)
    assert gl.PIXEL_TYPES[g("FLOAT")] == ("float32", False)
    assert gl.ERRORS[0x502] == "GL_INVALID_OPERATION"


def test_gl_functions():
    f = gl.FUNCTIONS
    required = [
        "glTexEnvf", "glTexEnvi", "glTexEnvfv", "glTexEnviv", "glGetTexEnvfv", "glGetTexEnviv",
        "glTexBumpParameterfvATI", "glTexBumpParameterivATI", "glGetTexBumpParameterfvATI",
        "glBegin", "glEnd", "glVertex2f", "glVertex3f", "glVertex4f", "glVertex3fv",
        "glVertex3d", "glNormal3f", "glNormal3fv", "glColor3f", "glColor4f", "glColor3ub",
        "glColor4ub", "glColor4ubv", "glColor3d", "glSecondaryColor3f",
        "glSecondaryColor3fEXT", "glTexCoord1f", "glTexCoord2f", "glTexCoord4fv",
        "glMultiTexCoord2f", "glMultiTexCoord2fARB", "glMultiTexCoord3fv",
        "glMultiTexCoord4fvARB", "glActiveTexture", "glActiveTextureARB",
        "glClientActiveTexture", "glClientActiveTextureARB", "glVertexPointer",
        "glNormalPointer", "glColorPointer", "glTexCoordPointer", "glSecondaryColorPointer",
        "glEnableClientState", "glDisableClientState", "glDrawArrays", "glDrawElements",
        "glArrayElement", "glGenTextures", "glBindTexture", "glDeleteTextures",
        "glTexParameteri", "glTexParameterf", "glTexParameteriv", "glTexParameterfv",
        "glTexImage2D", "glTexImage3D", "glTexImage3DEXT", "glTexSubImage2D", "glEnable",
        "glDisable", "glIsEnabled", "glBlendFunc", "glBlendColor", "glBlendColorEXT",
        "glAlphaFunc", "glDepthFunc", "glDepthMask", "glDepthRange", "glColorMask",
        "glCullFace", "glFrontFace", "glShadeModel", "glPolygonMode", "glLineWidth",
        "glPointSize", "glClearColor", "glClearDepth", "glClear", "glViewport", "glScissor",
        "glMatrixMode", "glLoadIdentity", "glLoadMatrixf", "glLoadMatrixd", "glMultMatrixf",
        "glMultMatrixd", "glLoadTransposeMatrixf", "glPushMatrix", "glPopMatrix", "glOrtho",
        "glFrustum", "glTranslatef", "glTranslated", "glRotatef", "glRotated", "glScalef",
        "glScaled", "gluPerspective", "gluLookAt", "gluOrtho2D", "glLightf", "glLighti",
        "glLightfv", "glLightiv", "glLightModelf", "glLightModeli", "glLightModelfv",
        "glLightModeliv", "glMaterialf", "glMateriali", "glMaterialfv", "glMaterialiv",
        "glColorMaterial", "glGenLists", "glNewList", "glEndList", "glCallList",
        "glDeleteLists", "glIsList", "glPixelStorei", "glGetError", "glFlush", "glFinish",
        "glHint", "glGetIntegerv", "glGetFloatv", "SwapBuffers", "glutSwapBuffers",
    ]
    missing = [n for n in required if n not in f]
    assert not missing, missing
    assert f["glActiveTextureARB"].alias_of == "glActiveTexture"
    assert f["glMultiTexCoord2fARB"].canonical == "glMultiTexCoord2f"
    assert f["glTexImage2D"].min_args == 9
    assert f["glTexImage3D"].min_args == 10
    assert f["glClear"].params[0].type == Flags(("GLbitfield",))
    assert f["glTexEnvfv"].params[2].type == Array(Float())
    assert f["SwapBuffers"].window_system and f["SwapBuffers"].max_args is None
    pm = f["glTexEnvi"].params[2].type
    assert isinstance(pm, Polymorphic) and pm.key == "pname"
    assert pm.cases[gl.gl("COMBINE_RGB")] == Enum(("GLenum",))
    assert pm.cases[gl.gl("RGB_SCALE")] == Float()
    assert isinstance(f["glGenTextures"].params[1].type, Ref)
    assert f["glGetError"].ret == Enum(("GLenum",))


def test_every_function_is_well_formed():
    tables = [gl.FUNCTIONS, d3d.METHODS, d3d.D3DX_FUNCTIONS]
    for table in tables:
        for name, fn in table.items():
            assert isinstance(fn, Function) and fn.name == name
            assert fn.api in ("gl", "d3d")
            for p in fn.params:
                assert isinstance(p, Param) and isinstance(p.type, Type), (name, p)
                if isinstance(p.type, (Enum, Flags)):
                    for fam in p.type.families:
                        assert enums.names_in(fam), (name, fam)
                if isinstance(p.type, Polymorphic):
                    assert p.type.key in [q.name for q in fn.params], name
                    assert all(isinstance(t, Type) for t in p.type.cases.values())
            if fn.alias_of is not None:
                target = table[fn.alias_of]
                assert target.alias_of is None, name
                assert len(target.params) == len(fn.params)


def test_no_name_has_two_values():
    seen = {}
    for n, c in CONSTANTS.items():
        assert c.name == n
        assert seen.setdefault(n, c.value) == c.value
    # the GL tables' names resolve to their own values
    for table in (gl.TEXENV_PNAMES, gl.TEXPARAM_PNAMES, gl.LIGHT_PNAMES, gl.MATERIAL_PNAMES,
                  gl.LIGHT_MODEL_PNAMES):
        for v, sd in table.items():
            assert value_of(sd.name) == v


def test_gl_values_match_khronos_registry():
    """Cross-check every GL_ constant against the Khronos registry as PyOpenGL packages it."""
    pytest.importorskip("OpenGL")
    import importlib
    import pkgutil

    import OpenGL.raw.GL as raw

    known: dict = {}
    for mod in pkgutil.walk_packages(raw.__path__, "OpenGL.raw.GL."):
        try:
            m = importlib.import_module(mod.name)
        except Exception:  # a module needing a context or a platform library
            continue
        for k, v in vars(m).items():
            if k.startswith("GL_") and isinstance(v, int):
                known.setdefault(k, set()).add(int(v))
    if len(known) < 1000:
        pytest.skip("registry constants not importable here")
    bad = [(n, hex(c.value)) for n, c in CONSTANTS.items()
           if c.api == "gl" and (n not in known or c.value not in known[n])]
    assert not bad, bad
