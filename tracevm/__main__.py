"""``python -m tracevm`` is the same as ``tracevm``."""
import sys

from .cli import main

sys.exit(main())
