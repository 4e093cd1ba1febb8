"""The studio's web application (Starlette): the page, its static files and the JSON API over one Session.

Routes (every one behind :class:`flyaq.studio.guard.Guard`), grouped by what they serve:

- :mod:`.assets`: ``GET /``: the page; ``GET /static/NAME``: its scripts and stylesheets (the package's
  ``static/`` folder, and the vendored Leaflet that ``flyaq map`` inlines); ``GET /tiles/Z/X/Y.png``: a local
  tile folder if configured; ``GET /api/config``: tiles;
- :mod:`.mission_routes`: ``GET /api/state``: file, dirty flag, undo/redo, every element
  (:func:`flyaq.studio.modeljson.mission_json`) and the validation problems located on their elements;
  ``GET /api/classes``: the form schemas; ``GET /api/files``: the missions in the folder;
  ``POST /api/edit`` ``{"ops": [...]}``, ``/api/undo``, ``/api/redo``, ``/api/open`` ``{"path"}``,
  ``/api/new`` ``{"path"}``, ``/api/save`` ``{"path"?, "confirm"?}``, ``/api/import``
  ``{"format": "geojson" | "kml", "text", "role", "taskClass"?, "height"?}``: each answers with the new state;
- :mod:`.plan_routes`: ``POST /api/plan``: :func:`flyaq.studio.planview.run_plan`; ``GET /api/plan/timeline.png``;
  ``GET /api/flight``; ``GET /api/live``: server-sent events following a running ``flyaq simulate``
  (:mod:`flyaq.studio.live`).

Errors (:mod:`.http`) are JSON ``{"error": "one line"}`` with status 400 (``problems`` too for validation), 409
when saving needs a confirmation; an unexpected failure is a 500 with one line, never a traceback.
"""

from __future__ import annotations

from starlette.applications import Starlette

from .assets import asset_routes, static_files
from .guard import Guard
from .mission_routes import mission_routes
from .plan_routes import plan_routes

__all__ = ["create_app", "static_files"]


def create_app(session, *, token: str, hosts, tiles=None):
    """The guarded ASGI application over ``session``. ``hosts``: the Host values accepted (``127.0.0.1:PORT``...);
    ``tiles``: None, ``("url", template, origin)`` or ``("folder", Path)``."""
    routes = asset_routes(session, tiles) + mission_routes(session) + plan_routes(session)
    tile_origin = tiles[2] if tiles and tiles[0] == "url" else None
    return Guard(Starlette(routes=routes), token=token, hosts=hosts, tile_origin=tile_origin)
