"""The studio's routes over the mission being edited, each answering with the session's new state:

``GET /api/state`` (file, dirty flag, undo/redo, every element and the located validation problems),
``GET /api/classes`` (the form schemas), ``GET /api/files`` (the missions in the folder); ``POST /api/edit``
``{"ops": [...]}``, ``/api/undo``, ``/api/redo``, ``/api/open`` ``{"path"}``, ``/api/new`` ``{"path"}``,
``/api/save`` ``{"path"?, "confirm"?}``, ``/api/import`` ``{"format": "geojson" | "kml", "text", "role",
"taskClass"?, "height"?}``.
"""

from __future__ import annotations

from functools import partial

from starlette.responses import JSONResponse
from starlette.routing import Route

from ..errors import FlyaqError
from .http import guarded, json_body

__all__ = ["mission_routes"]


def _state(session, request):
    return JSONResponse(session.state())


def _classes(session, request):
    from .modeljson import class_schemas

    return JSONResponse(class_schemas(session.ws))


def _files(session, request):
    from .folder import mission_files

    return JSONResponse({"files": mission_files(session.folder)})


def _edit(session, request):
    session.edit(json_body(request).get("ops"))
    return JSONResponse(session.state())


def _undo(session, request):
    session.undo()
    return JSONResponse(session.state())


def _redo(session, request):
    session.redo()
    return JSONResponse(session.state())


def _open(session, request):
    session.open(json_body(request).get("path"))
    return JSONResponse(session.state())


def _new(session, request):
    from .folder import inside

    name = json_body(request).get("path")
    if inside(session.folder, name, suffix=".xmi").exists():
        raise FlyaqError(f"{str(name)[:120]}: exists already (open it instead)")
    session.open(name, create=True)
    return JSONResponse(session.state())


def _save(session, request):
    body = json_body(request)
    session.save(body.get("path") or None, confirm=bool(body.get("confirm")))
    return JSONResponse(session.state())


def _import(session, request):
    """Areas of a GeoJSON or KML text added as no-fly zones, obstacles or tasks (of the toolbar's class) by
    flyaq.importing, as ``flyaq import --into`` adds them, in one step (one undo)."""
    from ..importing import ImportOptions, add_areas, read_area_data

    body = json_body(request)
    text = body.get("text")
    if not isinstance(text, str):
        raise FlyaqError("no file text to import")
    role = body.get("role")
    if role not in ("task", "nofly", "obstacle"):
        raise FlyaqError(f"import as task, nofly or obstacle, not {str(role)[:40]!r}")
    height = body.get("height")
    height = float(height) if isinstance(height, (int, float)) and not isinstance(height, bool) else None
    options = ImportOptions(role=role, height=height, task_class=body.get("taskClass") or "mml!BasicTask")
    areas = read_area_data(text.encode("utf-8"), body.get("format"), role).areas
    if not areas:
        raise FlyaqError("the file holds no area to import")
    counts = session.change(lambda ws, mission: add_areas(ws, mission, areas, options))
    return JSONResponse({**session.state(), "imported": sum(counts.values())})


_GET = (("/api/state", _state), ("/api/classes", _classes), ("/api/files", _files))
_POST = (("/api/edit", _edit), ("/api/undo", _undo), ("/api/redo", _redo), ("/api/open", _open),
         ("/api/new", _new), ("/api/save", _save), ("/api/import", _import))


def mission_routes(session) -> list:
    """The mission's routes over ``session``, every one answering a failure in one line."""
    return [Route(path, guarded(partial(handler, session), session)) for path, handler in _GET] + \
        [Route(path, guarded(partial(handler, session), session), methods=["POST"]) for path, handler in _POST]
