"""``tracevm serve [PATH] [--port N]``: the browser workbench over a folder of traces
(:mod:`tracevm.serve`). Needs the ``serve`` extra (Starlette and uvicorn); without it the
command says how to install it and exits 1."""
from __future__ import annotations

import argparse
import os
import sys


def add_serve_arguments(parser: argparse.ArgumentParser) -> None:
    from ..cli import add_limit_arguments

    parser.add_argument("path", nargs="?", default=".", metavar="PATH",
                        help="the folder whose traces the page lists, edits and saves (default .); "
                             "a .trace file serves its folder and opens that file")
    parser.add_argument("--port", type=int, default=8000, metavar="N",
                        help="TCP port (default 8000; 0 picks a free one)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to bind (default 127.0.0.1: this machine only)")
    parser.add_argument("--timeout", type=float, default=20.0, metavar="S",
                        help="wall-clock seconds a render may take before its worker is killed (default 20)")
    parser.add_argument("--memory", type=int, default=3072, metavar="MB",
                        help="address-space limit of a numpy worker in MiB (default 3072; 0: none)")
    parser.add_argument("--workers", type=int, default=2, metavar="N",
                        help="worker processes running at once (default 2)")
    parser.add_argument("--max-request", type=int, default=2 * 1024 * 1024, metavar="BYTES",
                        help="largest request body, e.g. a pasted trace (default 2 MiB)")
    add_limit_arguments(parser)
    # a page re-renders on every edit: tighter defaults than the command line's
    parser.set_defaults(max_statements=2_000_000, max_target_size=2048, max_texture_size=4096)


def cmd_serve(args: argparse.Namespace) -> int:
    try:
        import starlette  # noqa: F401
        import uvicorn
    except ImportError as e:
        print(f"tracevm serve: error: {e.name} is not installed; install the extra with "
              f"`python3 -m pip install \"tracevm[serve]\"`", file=sys.stderr)
        return 1
    import socket

    from ..cli import limits_from
    from ..serve.app import ServeOptions, create_app
    from ..serve.workers import WorkerLimits

    root, first = args.path, ""
    if os.path.isfile(args.path) and args.path.endswith(".trace"):
        # a trace file: serve its folder and open that file first
        root, first = os.path.dirname(os.path.abspath(args.path)), os.path.basename(args.path)
    elif not os.path.isdir(args.path):
        print(f"tracevm serve: error: {args.path}: no such folder", file=sys.stderr)
        return 1
    if not 0 <= args.port <= 65535 or args.workers < 1 or args.timeout <= 0:
        print("tracevm serve: error: --port must be 0..65535, --workers >= 1, --timeout > 0",
              file=sys.stderr)
        return 2
    hosts = ("127.0.0.1", "localhost", "::1")
    if args.host not in hosts:
        hosts = hosts + (args.host,) if args.host not in ("0.0.0.0", "::") else ("*",)
    opts = ServeOptions(root=root, limits=limits_from(args),
                        worker=WorkerLimits(seconds=args.timeout, memory=args.memory * 1024 ** 2),
                        slots=args.workers, max_body=args.max_request, hosts=hosts)
    family = socket.AF_INET6 if ":" in args.host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((args.host, args.port))
    except OSError as e:
        print(f"tracevm serve: error: cannot listen on {args.host}:{args.port}: {e.strerror}",
              file=sys.stderr)
        return 1
    sock.listen(128)   # connections wait in the backlog while the workers warm up
    port = sock.getsockname()[1]
    shown = f"[{args.host}]" if family == socket.AF_INET6 else args.host
    from urllib.parse import quote

    print(f"tracevm serve: {os.path.realpath(root)} at http://{shown}:{port}/"
          f"{'#' + quote(first) if first else ''} (Ctrl-C stops)", flush=True)
    config = uvicorn.Config(create_app(opts), log_level="warning", lifespan="on",
                            limit_concurrency=64, timeout_keep_alive=5)
    server = uvicorn.Server(config)
    try:
        server.run(sockets=[sock])
    except KeyboardInterrupt:
        pass
    return 0
