"""The OpenGL 1.x device, one module per state group.

``device`` holds the state, the dispatch and the DrawCall assembly; the handlers are mixins:
``fragment`` (rasterization and per-fragment state), ``transform`` (matrices and lighting),
``arrays`` (vertex specification, arrays, display lists), ``textures`` (texture objects),
``texenv`` (texture environments), ``fog`` (glFog and the fog coordinate), ``texgen``
(glTexGen); ``common`` holds the shared tables.
"""
from .common import GLError, N  # noqa: F401
from .device import GLDevice  # noqa: F401
