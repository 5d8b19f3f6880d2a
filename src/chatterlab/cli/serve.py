"""``chatterlab serve``: the shop-floor page in the browser (docs/web.md)."""

from __future__ import annotations

from chatterlab.cli._common import integer_option
from chatterlab.errors import ConfigError

#: API names in messages → the flags that set them (docs/conventions.md, "Errors").
FLAGS = {"host": "--host", "port": "--port"}


def register(subparsers) -> None:
    from chatterlab.web import DEFAULT_HOST, DEFAULT_PORT

    p = subparsers.add_parser(
        "serve",
        help="the shop-floor page: FRF or model → lobes in the browser",
        description="Serve a local web page (Ctrl-C stops): drop a measured FRF or pick a model, read the lobes, "
        "the stable pockets and an operating point's margin, export the results.",
    )
    p.add_argument(
        "--host", default=DEFAULT_HOST, help=f"interface to listen on (default {DEFAULT_HOST}: this machine only)"
    )
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"TCP port (default {DEFAULT_PORT}; 0: a free one)")
    p.add_argument("--open", action="store_true", help="open the page in the default browser")
    p.set_defaults(run=run)


def run(args) -> int:
    integer_option(args.port, "--port", minimum=0)
    if args.port > 65535:
        raise ConfigError(f"--port: expected an integer <= 65535, got {args.port}")
    try:
        import starlette  # noqa: F401  (the extra's libraries, checked before the port is bound)
        import uvicorn  # noqa: F401

        from chatterlab.web import serve
    except ImportError as exc:
        raise ConfigError(
            f"serve: needs the web extra ({exc.name} is missing): pip install 'chatterlab[web]'"
        ) from None
    serve(args.host, args.port, open_browser=args.open, announce=lambda line: print(line, flush=True))
    return 0
