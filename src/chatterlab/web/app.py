"""The Starlette app of ``chatterlab serve``: static pages, a JSON API per session, exports.

Routes (all JSON unless said otherwise; an upload is the file itself as the request body, its
name in ``?name=``):

* ``GET /`` the page; ``/static/*`` its script and style; ``/assets/plotly.min.js`` Plotly.js
  from the installed ``plotly`` package (no CDN: the page works offline).
* ``POST /api/frf?name=F`` an FRF file → the FRF panel; ``POST /api/frf/channel?name=F&channel=yy``
  one channel of a milling tool tip given one file per channel (``/api/frf/channel/remove``
  forgets it); ``POST /api/frf/lobes`` the form → lobes (and the verdict on the operating point,
  when the form has one); ``POST /api/frf/fit`` → modal fit with its stabilisation diagram.
* ``POST /api/model?name=F.toml`` or ``POST /api/model/builtin`` → the model's parameters;
  ``POST /api/model/lobes`` (parameter values and the form) → lobes and Table V.
* ``POST /api/study?name=study.h5`` a sweep store → its sensitivity, tornado and probability data.
* ``POST /api/check`` an operating point → stable or not, and the margin.
* ``GET /api/export?what=…&format=json|csv|toml|file`` the current results as a download.

Bad input of any kind answers 400 with ``{"error": one line, "field": the field it names}`` —
the command line's message (:mod:`chatterlab.web.inputs`); anything else 500 with one line; the
server keeps serving.  Computations run one at a time in a worker thread (the numerics use every
core anyway), so a long one never blocks the event loop.
"""

from __future__ import annotations

import asyncio
import json
import re
import threading
import time
import warnings
from collections.abc import Callable
from pathlib import Path

from chatterlab.errors import ChatterlabError, ConfigError
from chatterlab.web import compute
from chatterlab.web.results import jsonable
from chatterlab.web.sessions import COOKIE, Session, SessionStore

__all__ = ["create_app", "MAX_UPLOAD_BYTES", "STATIC", "plotly_js"]

#: Largest upload (an FRF, model or study file), bytes.
MAX_UPLOAD_BYTES = 32 * 2**20
#: Largest JSON request, bytes.
MAX_JSON_BYTES = 2**20
STATIC = Path(__file__).resolve().parent / "static"
_FIELD = re.compile(r"^(--[a-z][a-z0-9-]*)(?:/--[a-z0-9-]+)*:")
_COMPUTE = threading.Lock()


def plotly_js() -> Path:
    """The ``plotly.min.js`` shipped inside the installed ``plotly`` package."""
    import plotly

    path = Path(plotly.__file__).resolve().parent / "package_data" / "plotly.min.js"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: missing from the plotly package; reinstall chatterlab[web]")
    return path


class _TooLarge(ConfigError):
    """A request body over its limit."""


async def _body(request, *, upload: bool) -> bytes:
    """The request body, refused past its limit (an upload's or a form's) without reading the rest."""
    declared = request.headers.get("content-length")
    limit, what = (MAX_UPLOAD_BYTES, "upload") if upload else (MAX_JSON_BYTES, "request")
    message = f"file: larger than the {limit / 2**20:g} MiB {what} limit"
    if declared is not None and declared.isdigit() and int(declared) > limit:
        raise _TooLarge(message)
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise _TooLarge(message)
        chunks.append(chunk)
    return b"".join(chunks)


def _field(message: str, session: Session) -> str:
    """The page's field a message is about: the flag or model parameter it starts with, ``file`` for a
    file, else ``""`` (the page's general message line)."""
    match = _FIELD.match(message)
    if match:
        return match.group(1)
    for name, flag in session.state.get("file_fields", {}).items():  # a tool tip's channel file: its field
        if message.startswith(f"{name}:"):
            return flag
    path = message.partition(":")[0]
    if path in session.state.get("model_paths", ()):  # a model parameter's slider
        return path
    files = [v for k, v in session.state.items() if k.endswith("_name") and isinstance(v, str)]
    if message.startswith("file:") or any(message.startswith(f"{name}:") for name in files):
        return "file"
    return ""


def create_app(store: SessionStore | None = None):
    """The Starlette application; ``store`` holds the sessions (default: a new one, removed at shutdown).

    Parameters
    ----------
    store : SessionStore, optional
        The sessions and their temporary folders.
    """
    from contextlib import asynccontextmanager

    from starlette.applications import Starlette
    from starlette.concurrency import run_in_threadpool
    from starlette.responses import FileResponse, JSONResponse, Response
    from starlette.routing import Mount, Route
    from starlette.staticfiles import StaticFiles

    sessions = store if store is not None else SessionStore()

    def respond(session: Session, payload, status: int = 200) -> Response:
        response = JSONResponse(payload, status_code=status)
        response.set_cookie(COOKIE, session.token, httponly=True, samesite="strict")
        return response

    async def run(request, work: Callable[[Session, bytes, dict], object], *, upload: bool = False) -> Response:
        session = sessions.get(request.cookies.get(COOKIE))
        try:
            body = await _body(request, upload=upload)
            if upload:
                arguments = dict(request.query_params)
            else:
                arguments = json.loads(body or b"{}")
                if not isinstance(arguments, dict):
                    raise ConfigError("request: expected a JSON object of fields")

            def locked():
                with _COMPUTE, warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    start = time.perf_counter()
                    result = work(session, body, arguments)
                    seconds = time.perf_counter() - start
                notes = [session.user_terms(str(w.message)) for w in caught]
                return result, notes, seconds

            result, notes, seconds = await run_in_threadpool(locked)
        except (ChatterlabError, ValueError, OSError) as exc:
            message = session.user_terms(compute.message(exc))
            status = 413 if isinstance(exc, _TooLarge) else 400
            return respond(session, {"error": message, "field": _field(message, session)}, status)
        except Exception as exc:  # a defect: one line to the page, the server goes on
            return respond(session, {"error": f"internal error: {type(exc).__name__}: {exc}", "field": ""}, 500)
        if isinstance(result, Response):
            result.set_cookie(COOKIE, session.token, httponly=True, samesite="strict")
            return result
        payload = dict(result) if isinstance(result, dict) else {"result": result}
        payload["notes"] = [*payload.get("notes", []), *notes]
        response = respond(session, jsonable(payload))
        response.headers["Server-Timing"] = f"compute;dur={1e3 * seconds:.1f}"  # the browser's share is the rest
        return response

    def endpoint(work, *, upload: bool = False):
        async def handle(request):
            return await run(request, work, upload=upload)

        return handle

    async def index(request):
        return FileResponse(STATIC / "index.html", media_type="text/html")

    async def plotly_asset(request):
        return FileResponse(plotly_js(), media_type="text/javascript")

    async def export(request):
        session = sessions.get(request.cookies.get(COOKIE))
        try:
            name, content, media = await run_in_threadpool(
                compute.export, session, request.query_params.get("what", ""), request.query_params.get("format", "")
            )
        except (ChatterlabError, ValueError, OSError) as exc:
            message = session.user_terms(compute.message(exc))
            return respond(session, {"error": message, "field": ""}, 400)
        headers = {"Content-Disposition": f'attachment; filename="{name}"'}
        return Response(content, media_type=media, headers=headers)

    @asynccontextmanager
    async def lifespan(app):
        try:
            yield
        finally:
            await asyncio.to_thread(sessions.close)

    routes = [
        Route("/", index),
        Route("/assets/plotly.min.js", plotly_asset),
        Route("/favicon.ico", lambda request: Response(status_code=204)),
        Mount("/static", StaticFiles(directory=STATIC), name="static"),
        Route("/api/frf", endpoint(compute.upload_frf, upload=True), methods=["POST"]),
        Route("/api/frf/channel", endpoint(compute.upload_frf_channel, upload=True), methods=["POST"]),
        Route("/api/frf/channel/remove", endpoint(compute.remove_frf_channel), methods=["POST"]),
        Route("/api/frf/lobes", endpoint(compute.frf_lobes), methods=["POST"]),
        Route("/api/frf/fit", endpoint(compute.frf_fit), methods=["POST"]),
        Route("/api/model", endpoint(compute.upload_model, upload=True), methods=["POST"]),
        Route("/api/model/builtin", endpoint(compute.builtin_model), methods=["POST"]),
        Route("/api/model/lobes", endpoint(compute.model_lobes), methods=["POST"]),
        Route("/api/study", endpoint(compute.upload_study, upload=True), methods=["POST"]),
        Route("/api/check", endpoint(compute.check), methods=["POST"]),
        Route("/api/export", export),
    ]
    app = Starlette(routes=routes, lifespan=lifespan)
    app.state.sessions = sessions
    return app
