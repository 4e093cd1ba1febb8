"""The studio's routes over the plan and its flights: ``POST /api/plan`` (:func:`flyaq.studio.planview.run_plan`:
transform, check, the plan as JSON), ``GET /api/plan/timeline.png``, ``GET /api/flight`` (a recorded flight) and
``GET /api/live`` (server-sent events following a running ``flyaq simulate``, :mod:`flyaq.studio.live`).
"""

from __future__ import annotations

from functools import partial

from starlette.responses import JSONResponse, Response
from starlette.routing import Route

from ..errors import FlyaqError
from ..planfolder import plan_digest
from .http import guarded

__all__ = ["plan_routes"]


def _plan(session, request):
    from .planview import run_plan

    return JSONResponse(run_plan(session))


def _timeline(session, request):
    from .planview import timeline_png

    return Response(timeline_png(session), media_type="image/png")


def _flight(session, request):
    from .planview import flight_json

    return JSONResponse(flight_json(session))


def _live(session, request):
    from starlette.responses import StreamingResponse

    from .live import live_stream
    from .planview import plan_folder_of

    folder = plan_folder_of(session)
    if plan_digest(folder) is None:
        raise FlyaqError(f"{folder.name}: no plan yet (press Plan first)")
    return StreamingResponse(live_stream(folder, request.is_disconnected), media_type="text/event-stream",
                             headers={"x-accel-buffering": "no"})


def plan_routes(session) -> list:
    """The plan's routes over ``session``, every one answering a failure in one line."""
    return [Route("/api/plan/timeline.png", guarded(partial(_timeline, session), session)),
            Route("/api/flight", guarded(partial(_flight, session), session)),
            Route("/api/live", guarded(partial(_live, session), session)),
            Route("/api/plan", guarded(partial(_plan, session), session), methods=["POST"])]
