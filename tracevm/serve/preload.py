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

# The first parse that needs the LALR parser builds its tables (~0.5-2 s): a trace with a
# declaration, a loop and a function does (plain call lines are read without it). The run
# touches the rest of the pipeline.
_WARM = """#define N 2
float v[] = { 1.0, 2.0 };
int twice(int x) { return 2 * x; }
for (int i = 0; i < N; i++) { v[i] = v[i] * twice(i); }
tvRenderTarget(4, 4);
"""
_tv.check(_tv.loads(_WARM, "<preload>"))
_tv.run(_tv.loads(_WARM, "<preload>"), size=(4, 4))
