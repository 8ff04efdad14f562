"""Imported once by the worker fork server (:mod:`.workers`): everything a job needs is
loaded, and the parser built, before any worker is forked, so each job starts warm."""
import numpy  # noqa: F401
import PIL.Image  # noqa: F401
import trimesh  # noqa: F401

import tracevm.api as _tv
from tracevm.backends import numpy_backend  # noqa: F401
from tracevm.pipeline import render  # noqa: F401
from tracevm.tools import compare, explain, golden, imagecmp, probe, statedump  # noqa: F401
from tracevm.serve import jobs  # noqa: F401

# the first parse builds the LALR tables; a tiny run touches the rest of the pipeline
_tv.run(_tv.loads("tvRenderTarget(4, 4);\n", "<preload>"), size=(4, 4))
