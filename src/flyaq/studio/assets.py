"""The studio's page and what it loads: ``GET /`` (the page), ``GET /static/NAME`` (its scripts and stylesheets:
the package's ``static/`` folder and the vendored Leaflet that ``flyaq map`` inlines), ``GET /tiles/Z/X/Y.png``
(a local tile folder, if configured) and ``GET /api/config`` (where the tiles come from).
"""

from __future__ import annotations

from importlib import resources as importlib_resources
from pathlib import Path

from starlette.responses import JSONResponse, Response
from starlette.routing import Route

from .http import guarded

__all__ = ["static_files", "asset_routes"]

_TYPES = {".js": "text/javascript; charset=utf-8", ".css": "text/css; charset=utf-8",
          ".html": "text/html; charset=utf-8", ".png": "image/png", ".svg": "image/svg+xml"}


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


def _tile(tile_folder, request):
    p = request.path_params
    if tile_folder is None:
        return Response("no tile folder\n", status_code=404, media_type="text/plain")
    path = tile_folder / str(p["z"]) / str(p["x"]) / f"{p['y']}.png"
    if not path.is_file() or tile_folder not in path.resolve().parents:  # no way out of the folder
        return Response("no such tile\n", status_code=404, media_type="text/plain")
    return Response(path.read_bytes(), media_type="image/png")


def asset_routes(session, tiles=None) -> list:
    """The page's routes. ``tiles``: None, ``("url", template, origin)`` or ``("folder", Path)``."""
    files = static_files()
    tile_folder = Path(tiles[1]).resolve() if tiles and tiles[0] == "folder" else None

    def page(request):
        data, kind = files["index.html"]
        return Response(data, media_type=kind)

    def static(request):
        name = request.path_params["name"]
        if name not in files:
            return Response("not found\n", status_code=404, media_type="text/plain")
        data, kind = files[name]
        return Response(data, media_type=kind)

    def config(request):
        url = tiles[1] if tiles and tiles[0] == "url" else ("/tiles/{z}/{x}/{y}.png" if tile_folder else None)
        return JSONResponse({"tiles": url, "folder": str(session.folder)})

    return [Route("/", page), Route("/static/{name}", static),
            Route("/favicon.ico", lambda request: Response(status_code=204)),
            Route("/tiles/{z:int}/{x:int}/{y:int}.png", lambda request: _tile(tile_folder, request)),
            Route("/api/config", guarded(config, session))]
