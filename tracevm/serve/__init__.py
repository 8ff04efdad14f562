"""``tracevm serve``: a browser workbench for authoring stage setups (README "The
workbench"). :mod:`.app` is the HTTP API, :mod:`.workers` the worker processes each job runs
in, :mod:`.jobs` what a worker computes (through the tools' Python APIs), ``static/`` the
page (plain HTML, CSS and JavaScript; no build step, nothing fetched at run time)."""
