"""apitrace captures: a reader of apitrace's binary ``.trace`` format (``container`` for the
compressed file, ``reader`` for the event stream) and an importer that turns a capture of
an OpenGL program into a tracevm trace (``importer``)."""
