"""The studio's web application (Starlette): the page, its static files and the JSON API over one Session.

Routes (every one behind :class:`flyaq.studio.guard.Guard`):

- ``GET /``: the page; ``GET /static/NAME``: its scripts and stylesheets (the package's ``static/`` folder, and
  the vendored Leaflet that ``flyaq map`` inlines); ``GET /tiles/Z/X/Y.png``: a local tile folder if configured;
- ``GET /api/state``: file, dirty flag, undo/redo, every element (:func:`flyaq.studio.modeljson.mission_json`)
  and the validation problems located on their elements; ``GET /api/classes``: the form schemas;
  ``GET /api/files``: the missions in the folder; ``GET /api/config``: tiles;
- ``POST /api/edit`` ``{"ops": [...]}``, ``/api/undo``, ``/api/redo``, ``/api/open`` ``{"path"}``,
  ``/api/new`` ``{"path"}``, ``/api/save`` ``{"path"?, "confirm"?}``, ``/api/import``
  ``{"format": "geojson" | "kml", "text", "role", "taskClass"?, "height"?}``: each answers with the new state;
- ``POST /api/plan``: :func:`flyaq.studio.planview.run_plan`; ``GET /api/plan/timeline.png``; ``GET /api/flight``;
  ``GET /api/live``: server-sent events following a running ``flyaq simulate`` (:mod:`flyaq.studio.live`).

Errors are JSON ``{"error": "one line"}`` with status 400 (``problems`` too for validation), 409 when saving
needs a confirmation; an unexpected failure is a 500 with one line, never a traceback.
"""

from __future__ import annotations

import logging
from importlib import resources as importlib_resources
from pathlib import Path

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import JSONResponse, Response
from starlette.routing import Route

from ..errors import FlyaqError, ValidationFailed
from ..planfolder import plan_digest
from .guard import Guard
from .session import NeedsConfirmation, locate_problems

__all__ = ["create_app", "static_files"]

_TYPES = {".js": "text/javascript; charset=utf-8", ".css": "text/css; charset=utf-8",
          ".html": "text/html; charset=utf-8", ".png": "image/png", ".svg": "image/svg+xml"}
_log = logging.getLogger("flyaq.studio")


def static_files() -> dict:
    """name -> (bytes, media type) of every file the page may load."""
    from ..export.mapview import leaflet_assets

    base = importlib_resources.files("flyaq.studio").joinpath("static")
    files = {}
    for entry in base.iterdir():
        if entry.is_file() and Path(entry.name).suffix in _TYPES:
            files[entry.name] = (entry.read_bytes(), _TYPES[Path(entry.name).suffix])
    js, css = leaflet_assets()
    files["leaflet.js"] = (js.encode("utf-8"), _TYPES[".js"])
    files["leaflet.css"] = (css.encode("utf-8"), _TYPES[".css"])
    return files


def _error(exc, session=None):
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


def create_app(session, *, token: str, hosts, tiles=None):
    """The guarded ASGI application over ``session``. ``hosts``: the Host values accepted (``127.0.0.1:PORT``...);
    ``tiles``: None, ``("url", template, origin)`` or ``("folder", Path)``."""
    files = static_files()
    tile_folder = Path(tiles[1]).resolve() if tiles and tiles[0] == "folder" else None

    def guarded(handler):
        def endpoint(request: Request):
            try:
                return handler(request)
            except Exception as exc:
                return _error(exc, session)
        return endpoint

    def json_body(request: Request) -> dict:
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

    def page(request):
        data, kind = files["index.html"]
        return Response(data, media_type=kind)

    def static(request):
        name = request.path_params["name"]
        if name not in files:
            return Response("not found\n", status_code=404, media_type="text/plain")
        data, kind = files[name]
        return Response(data, media_type=kind)

    def tile(request):
        p = request.path_params
        if tile_folder is None:
            return Response("no tile folder\n", status_code=404, media_type="text/plain")
        path = tile_folder / str(p["z"]) / str(p["x"]) / f"{p['y']}.png"
        if not path.is_file() or tile_folder not in path.resolve().parents:
            return Response("no such tile\n", status_code=404, media_type="text/plain")
        return Response(path.read_bytes(), media_type="image/png")

    def config(request):
        url = tiles[1] if tiles and tiles[0] == "url" else ("/tiles/{z}/{x}/{y}.png" if tile_folder else None)
        return JSONResponse({"tiles": url, "folder": str(session.folder)})

    def state(request):
        return JSONResponse(session.state())

    def classes(request):
        from .modeljson import class_schemas

        return JSONResponse(class_schemas(session.ws))

    def file_list(request):
        from .folder import mission_files

        return JSONResponse({"files": mission_files(session.folder)})

    def edit(request):
        session.edit(json_body(request).get("ops"))
        return JSONResponse(session.state())

    def undo(request):
        session.undo()
        return JSONResponse(session.state())

    def redo(request):
        session.redo()
        return JSONResponse(session.state())

    def open_file(request):
        session.open(json_body(request).get("path"))
        return JSONResponse(session.state())

    def new_file(request):
        from .folder import inside

        name = json_body(request).get("path")
        if inside(session.folder, name, suffix=".xmi").exists():
            raise FlyaqError(f"{str(name)[:120]}: exists already (open it instead)")
        session.open(name, create=True)
        return JSONResponse(session.state())

    def save(request):
        body = json_body(request)
        session.save(body.get("path") or None, confirm=bool(body.get("confirm")))
        return JSONResponse(session.state())

    def import_areas(request):
        from .importzones import MAX_IMPORT_BYTES, areas_from_geojson, areas_from_kml, import_trees

        body = json_body(request)
        text = body.get("text")
        if not isinstance(text, str) or len(text) > MAX_IMPORT_BYTES:
            raise FlyaqError("no file text to import (or larger than 16 MiB)")
        fmt = body.get("format")
        if fmt == "geojson":
            areas = areas_from_geojson(text)
        elif fmt == "kml":
            areas = areas_from_kml(text.encode("utf-8"))
        else:
            raise FlyaqError("import GeoJSON or KML")
        height = body.get("height")
        trees = import_trees(areas, body.get("role"), task_class=body.get("taskClass"),
                             height=float(height) if isinstance(height, (int, float)) else None)
        if not trees:
            raise FlyaqError("the file holds no area to import")
        parents = {"noFlyZones": "/context", "obstacles": "/context", "tasks": "/graph"}
        with session.lock:
            missing = [p for p in ("context", "graph") if getattr(session.mission, p) is None]
            ops = [{"op": "create", "parent": "/", "feature": p, "element": {
                "class": "mml!Context" if p == "context" else "mml!TaskDependencyGraph"}} for p in missing]
            ops += [{"op": "create", "parent": parents[feat], "feature": feat, "element": tree}
                    for feat, tree in trees]
            session.edit(ops)
        return JSONResponse({**session.state(), "imported": len(trees)})

    def plan(request):
        from .planview import run_plan

        return JSONResponse(run_plan(session))

    def timeline(request):
        from .planview import timeline_png

        return Response(timeline_png(session), media_type="image/png")

    def flight(request):
        from .planview import flight_json

        return JSONResponse(flight_json(session))

    def live(request):
        from starlette.responses import StreamingResponse

        from .live import live_stream
        from .planview import plan_folder_of

        folder = plan_folder_of(session)
        if plan_digest(folder) is None:
            raise FlyaqError(f"{folder.name}: no plan yet (press Plan first)")
        return StreamingResponse(live_stream(folder, request.is_disconnected), media_type="text/event-stream",
                                 headers={"x-accel-buffering": "no"})

    routes = [Route("/", page), Route("/static/{name}", static),
              Route("/favicon.ico", lambda request: Response(status_code=204)),
              Route("/tiles/{z:int}/{x:int}/{y:int}.png", tile),
              Route("/api/config", guarded(config)), Route("/api/state", guarded(state)),
              Route("/api/classes", guarded(classes)), Route("/api/files", guarded(file_list)),
              Route("/api/plan/timeline.png", guarded(timeline)), Route("/api/flight", guarded(flight)),
              Route("/api/live", guarded(live))]
    for path, handler in (("/api/edit", edit), ("/api/undo", undo), ("/api/redo", redo), ("/api/open", open_file),
                          ("/api/new", new_file), ("/api/save", save), ("/api/import", import_areas),
                          ("/api/plan", plan)):
        routes.append(Route(path, guarded(handler), methods=["POST"]))
    tile_origin = tiles[2] if tiles and tiles[0] == "url" else None
    return Guard(Starlette(routes=routes), token=token, hosts=hosts, tile_origin=tile_origin)
