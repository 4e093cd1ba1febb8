"""What every studio route shares: the JSON body of a request and the one-line JSON answer to a failure.

Errors are JSON ``{"error": "one line"}`` with status 400 (``problems`` too for validation), 409 when saving needs a
confirmation; an unexpected failure is a 500 with one line, never a traceback.
"""

from __future__ import annotations

import logging

from starlette.requests import Request
from starlette.responses import JSONResponse

from ..errors import FlyaqError, ValidationFailed
from .session import NeedsConfirmation, locate_problems

__all__ = ["error_response", "guarded", "json_body"]

_log = logging.getLogger("flyaq.studio")


def error_response(exc, session=None):
    """The JSON answer to ``exc`` raised by a route over ``session``."""
    if isinstance(exc, NeedsConfirmation):
        return JSONResponse({"error": str(exc), "confirm": True}, status_code=409)
    if isinstance(exc, ValidationFailed):
        located = locate_problems(session.mission, exc.problems) if session is not None else []
        return JSONResponse({"error": exc.problems[0] if exc.problems else str(exc), "problems": located},
                            status_code=400)
    if isinstance(exc, FlyaqError):
        return JSONResponse({"error": str(exc).splitlines()[0] if str(exc) else type(exc).__name__},
                            status_code=400)
    _log.exception("studio request failed")
    return JSONResponse({"error": f"internal error: {type(exc).__name__}: {str(exc)[:200]}"}, status_code=500)


def guarded(handler, session):
    """``handler(request)`` as an endpoint whose every failure is answered by :func:`error_response`."""
    def endpoint(request: Request):
        try:
            return handler(request)
        except Exception as exc:
            return error_response(exc, session)
    return endpoint


def json_body(request: Request) -> dict:
    """The request's body as a JSON object (FlyaqError when it is not one). Handlers run in a worker thread: the
    body is read on the event loop."""
    import anyio.from_thread
    import json

    raw = anyio.from_thread.run(request.body)
    try:
        body = json.loads(raw or b"{}")
    except ValueError:
        raise FlyaqError("the request body is not JSON") from None
    if not isinstance(body, dict):
        raise FlyaqError("the request body must be a JSON object")
    return body
