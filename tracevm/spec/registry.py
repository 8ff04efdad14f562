"""Every name a trace can use, gathered from the spec modules: constants, functions
(GL, D3DX helpers, host calls) and D3D device methods."""
from __future__ import annotations

from . import d3d, enums, gl, host

#: name -> Constant, every API constant and alias
CONSTANTS = enums.CONSTANTS
#: plain functions: GL entry points (with their ARB/EXT aliases), D3DX helpers, host calls
FUNCTIONS = {**gl.FUNCTIONS, **d3d.D3DX_FUNCTIONS, **host.HOST_FUNCTIONS}
#: D3D device methods (receiver->Method)
METHODS = d3d.METHODS
ALL_CALLABLE = set(FUNCTIONS) | set(METHODS)
