"""The shop-floor page: ``chatterlab serve`` — a local web app for lobes from a tap test or a model.

A small ASGI app (Starlette, served by uvicorn) with static pages drawn by Plotly.js, whose
script is served from the installed ``plotly`` package (no CDN, works offline).  It sits on the top
floor beside :mod:`chatterlab.cli` and calls only the public API: every number the page shows is
one the command line prints.  The optional extra ``chatterlab[web]`` installs the three libraries;
they are imported only when the app is created.  See ``docs/web.md``.
"""

from __future__ import annotations

__all__ = ["create_app", "serve", "DEFAULT_HOST", "DEFAULT_PORT"]

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8050


def create_app(store=None):
    """The Starlette application (see :mod:`chatterlab.web.app`).

    Parameters
    ----------
    store : chatterlab.web.sessions.SessionStore, optional
        The sessions and their temporary folders (default: a new store, removed at shutdown).
    """
    from chatterlab.web.app import create_app as _create

    return _create(store)


def serve(host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, *, open_browser: bool = False, announce=print) -> None:
    """Serve the page at ``http://host:port/`` until Ctrl-C; ``announce`` gets the address line.

    Parameters
    ----------
    host : str
        Interface to bind (default localhost only).
    port : int
        TCP port (0: a free one).
    open_browser : bool
        Open the page in the default browser once the server listens.
    announce : callable
        Receives the line naming the address (default ``print``).
    """
    import socket

    import uvicorn

    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))  # bound here, so a busy port fails before anything starts
    except OSError as exc:
        sock.close()
        from chatterlab.errors import ConfigError

        raise ConfigError(f"port: cannot listen on {host}:{port} ({exc.strerror or exc})") from None
    sock.listen(128)  # a browser that connects before uvicorn has started waits in the backlog
    bound = sock.getsockname()[1]
    shown = f"[{host}]" if ":" in host else host
    url = f"http://{shown}:{bound}/"
    config = uvicorn.Config(create_app(), log_level="warning", lifespan="on")
    server = uvicorn.Server(config)
    announce(f"chatterlab serve: the page is at {url} (Ctrl-C stops)")
    if open_browser:
        import threading
        import webbrowser

        threading.Timer(0.5, webbrowser.open, args=(url,)).start()
    try:
        server.run(sockets=[sock])
    except KeyboardInterrupt:  # uvicorn shuts down on Ctrl-C, then raises it again: the stop is clean
        pass
    announce("chatterlab serve: stopped")
