"""The declarative API spec: constants, D3D and GL entry points and state tables.

Everything tracevm knows about an API name, value, parameter type, legal value set or
default lives in this package (see :mod:`.types` for the type algebra)."""
from .types import (  # noqa: F401
    Any_, Array, Bool, Color, Constant, Enum, Flags, Float, FloatBits, Function, Handle, Int,
    Param, Polymorphic, Ref, StateDef, Str, Type,
)
from .enums import (  # noqa: F401
    CONSTANTS, aliases_of, constant, families, family_of, flag_names, name_of, names_in,
    value_of,
)
from . import d3d, gl  # noqa: F401,E402
from .d3d import (  # noqa: F401,E402
    D3DX_FUNCTIONS, METHODS, RECORDS, RENDER_STATES, RS_BY_NAME, TEXTURE_STAGE_STATES,
    TSS_BY_NAME,
)
from .gl import (  # noqa: F401,E402
    FUNCTIONS as GL_FUNCTIONS, TEXENV_BY_NAME, TEXENV_PNAMES, TEXPARAM_PNAMES,
)
