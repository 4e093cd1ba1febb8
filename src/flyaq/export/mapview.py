"""``flyaq map``: the plan on an interactive Leaflet map that renders without network access.

Layers: task zones (green), no-fly zones (red), obstacles shaded by height, the homes, every drone's path in its
own colour (solid in its tasks, dashed entering and leaving) with direction arrows and its photo points, each drone
in its own toggle; tooltips name the drone, task, phase and QBL states. With ``telemetry.csv`` in the plan folder
the flown tracks are drawn beside the planned ones. Leaflet 1.9.4 (BSD-2-Clause, vendored in ``vendor/``, packed
into ``_leaflet.py``) is inlined, its images as data URIs, so no CDN is contacted; base tiles are off unless asked
for (``tiles='osm'`` or a URL template), and then only the tiles need the network.

The page is assembled here, not by a template engine: a mission arrives by mail, so no model string may ever be
template source, markup or code. The plan is one JSON data block (:func:`flyaq.escaping.script_json`), read by a
static script (``vendor/flyaq-map.js``) that puts every name into the page as text. A Content-Security-Policy lets
only the page's own two inline scripts run (by SHA-256), its own stylesheets apply, images come from ``data:``
URIs (and the tile host with ``--tiles``), and forbids every other request.

SVG paths carry the classes ``flyaq-path`` / ``flyaq-arrow`` / ``flyaq-flown`` and ``flyaq-drone-<slug>`` (the
drone's file slug, as its script is named), so a browser test (or a stylesheet) can find every drone's layer.

>>> write_map(load_plan_data(Workspace(), "public_event-plan"), "map.html")   # doctest: +SKIP
"""

from __future__ import annotations

import base64
import hashlib
import math
import re
from functools import lru_cache
from importlib import resources as importlib_resources
from pathlib import Path
from urllib.parse import urlsplit

from ..errors import FlyaqError
from ..escaping import html_attr, html_text, script_json
from ..resources import atomic_write_text
from .plan import path_runs, photo_points

__all__ = ["map_data", "map_html", "write_map", "drone_classes", "leaflet_assets", "page_script",
           "content_security_policy", "tile_spec", "TILES", "read_tracks"]

TILES = {
    "none": None,
    "osm": ("https://tile.openstreetmap.org/{z}/{x}/{y}.png", "\u00a9 OpenStreetMap contributors"),
}
_HOST = re.compile(r"(\{s\}\.)?[A-Za-z0-9-]+(\.[A-Za-z0-9-]+)*(:[0-9]{1,5})?\Z")
_PAGE_CSS = (
    "html,body,#map{width:100%;height:100%;margin:0;padding:0}"
    ".leaflet-container{background:#f4f4f0}"
    ".flyaq-tip{white-space:pre-wrap}"
    "#flyaq-legend{position:fixed;bottom:56px;left:10px;z-index:1000;background:#fff;padding:6px 9px;"
    "border:1px solid #999;border-radius:4px;font:12px sans-serif;line-height:17px;max-width:40%;"
    "overflow-wrap:anywhere}"
    "#flyaq-legend .flyaq-legend-title,#flyaq-legend .flyaq-legend-ground{display:block}"
    ".flyaq-mark{display:inline-block;vertical-align:middle;margin:0 6px 3px 0}"
    ".flyaq-mark-box{width:14px;height:10px}"
    ".flyaq-mark-dashed,.flyaq-mark-solid,.flyaq-mark-dotted{width:20px;height:0;border-top:3px solid #333}"
    ".flyaq-mark-dashed{border-top-style:dashed}.flyaq-mark-dotted{border-top:2px dotted #000}"
    ".flyaq-mark-dot{width:6px;height:6px;margin:0 9px 3px 3px;border:2px solid #333;border-radius:50%}"
)


def drone_classes(plan) -> dict:
    """drone name -> its CSS class ``flyaq-drone-<slug>`` (the slug of its files and script)."""
    from . import drone_slugs

    return {name: f"flyaq-drone-{slug}" for name, slug in drone_slugs(plan)[0].items()}


@lru_cache(maxsize=1)
def leaflet_assets() -> tuple[str, str]:
    """(JavaScript, CSS) of the vendored Leaflet (:mod:`flyaq.export._leaflet`), the CSS with its images inlined."""
    import zlib

    from . import _leaflet

    js = zlib.decompress(base64.b64decode(_leaflet.JS_ZB64))
    if hashlib.sha256(js).hexdigest() != _leaflet.JS_SHA256:
        raise FlyaqError("the vendored Leaflet is corrupt (checksum mismatch); reinstall flyaq")
    css = zlib.decompress(base64.b64decode(_leaflet.CSS_ZB64))
    return _lf(js.decode("utf-8")), _lf(css.decode("utf-8"))


def _lf(text: str) -> str:
    # an HTML parser turns CR LF and CR into LF before the browser hashes an inline script or stylesheet for the
    # Content-Security-Policy, so the page carries (and hashes) the text as the browser will see it
    return text.replace("\r\n", "\n").replace("\r", "\n")


@lru_cache(maxsize=1)
def page_script() -> str:
    """The static script that builds the map from the page's data block (``vendor/flyaq-map.js``)."""
    return _lf(importlib_resources.files("flyaq.export").joinpath("vendor/flyaq-map.js").read_text("utf-8"))


def read_tracks(folder):
    """drone -> [(t, lon, lat, alt)] from ``folder/telemetry.csv`` (None when absent)."""
    if folder is None or not (Path(folder) / "telemetry.csv").is_file():
        return None
    from ..check.telemetry import read_telemetry

    tracks = read_telemetry(Path(folder) / "telemetry.csv")
    return {d: [(float(t), *map(float, p)) for t, p in zip(tr.t, tr.lonlatalt)] for d, tr in tracks.items()}


def tile_spec(tiles: str):
    """(URL template, attribution, origin for the CSP) of ``tiles`` (none, osm or a URL template), or None."""
    if tiles == "none":
        return None
    if tiles in TILES:
        url, attribution = TILES[tiles]
    elif "{z}" in tiles and "{x}" in tiles and "{y}" in tiles:
        url, attribution = tiles, "base map"
    else:
        raise FlyaqError(f"unknown tiles '{tiles[:80]}' (none, osm, or a URL template with {{z}}/{{x}}/{{y}})")
    parts = urlsplit(url)
    if parts.scheme not in ("https", "http") or not _HOST.match(parts.netloc):
        raise FlyaqError(f"tiles '{url[:80]}': the URL template must be http(s)://host/... (a {{s}}. subdomain "
                         f"prefix allowed)")
    return url, attribution, f"{parts.scheme}://{parts.netloc.replace('{s}', '*')}"


def _ll(c):
    return [round(c[1], 8), round(c[0], 8)]


def _bounds(plan):
    pts = [c for z in [*plan.tasks, *plan.nofly, *plan.obstacles] for c in z.coords]
    pts += [d.home for d in plan.drones]
    for d in plan.drones:
        for s in d.segments:
            pts.append(s.to)
    if not pts:
        raise FlyaqError("the plan has nothing to draw")
    lons, lats = [p[0] for p in pts], [p[1] for p in pts]
    return (min(lats), min(lons)), (max(lats), max(lons))


def _arrows(coords, size_m, every_m):
    """Chevrons (lists of 3 [lat, lon]) along the path pointing the way it is flown, about every ``every_m``."""
    out, since = [], every_m * 0.5
    for a, b in zip(coords, coords[1:]):
        k = 111319.49 * math.cos(math.radians(a[1]))
        dx, dy = (b[0] - a[0]) * k, (b[1] - a[1]) * 111319.49
        length = math.hypot(dx, dy)
        if length < 1e-6:
            continue
        since += length
        if since < every_m and length < every_m:
            continue
        since = 0.0
        ux, uy = dx / length, dy / length
        mx, my = (a[0] + b[0]) / 2, (a[1] + b[1]) / 2
        wing = []
        for ang in (150.0, -150.0):
            r = math.radians(ang)
            wx = ux * math.cos(r) - uy * math.sin(r)
            wy = ux * math.sin(r) + uy * math.cos(r)
            wing.append([round(my + wy * size_m / 111319.49, 8), round(mx + wx * size_m / k, 8)])
        out.append([wing[0], [round(my, 8), round(mx, 8)], wing[1]])
    return out


def _shape(kind, where, tooltip=None, **options):
    s = {"type": kind, ("center" if kind == "circle" else "latlngs"): where, "options": options}
    if tooltip is not None:
        s["tooltip"] = tooltip
    return s


def _overlay(name, shapes):
    return {"name": name, "nameHtml": html_text(name), "shapes": shapes}


def _context_overlays(plan):
    zones = []
    for z in plan.tasks:
        tip = f"task {z.name} ({z.strategy}, {z.kind}) \u00b7 drones {', '.join(z.drones)}"
        opts = dict(color="#2ca02c", weight=2, fill=True, fillOpacity=0.12, className="flyaq-task")
        if z.kind in ("polygon", "volume"):
            zones.append(_shape("polygon", [_ll(c) for c in z.coords], tip, **opts))
        elif z.kind == "line":
            zones.append(_shape("polyline", [_ll(c) for c in z.coords], tip, color="#2ca02c", weight=8,
                                opacity=0.35, className="flyaq-task"))
        else:
            zones.append(_shape("circle", _ll(z.coords[0]), tip, radius=10, **opts))
    nofly = [_shape("polygon", [_ll(c) for c in z.coords], f"no-fly zone {z.name}", color="#d62728", weight=2,
                    fill=True, fillColor="#d62728", fillOpacity=0.35, className="flyaq-nofly") for z in plan.nofly]
    top = max((o.height or 0.0 for o in plan.obstacles), default=1.0) or 1.0
    obstacles = [_shape("polygon", [_ll(c) for c in z.coords], f"obstacle {z.name}: {z.height:g} m high",
                        color="#333", weight=1, fill=True, fillColor="#555",
                        fillOpacity=round(0.25 + 0.5 * (z.height or 0.0) / top, 4), className="flyaq-obstacle")
                 for z in plan.obstacles]
    return [_overlay("task zones", zones), _overlay("no-fly zones", nofly), _overlay("obstacles", obstacles)]


def _drone_overlays(d, cls, arrow_size, arrow_every, track):
    shapes = [_shape("circle", _ll(d.home), f"home of {d.name}", radius=7, color="#000", weight=2, fill=True,
                     fillColor=d.colour, fillOpacity=1.0, className=f"flyaq-home {cls}")]
    for run in path_runs(d):
        tip = (f"drone {d.name} \u00b7 {'task ' + run.task if run.task else 'mission'} \u00b7 {run.phase} \u00b7 "
               f"states {run.first_state}\u2192{run.last_state} \u00b7 {run.start:.0f}-{run.end:.0f} s")
        opts = dict(color=d.colour, weight=3 if run.phase == "task" else 2.5, opacity=0.9,
                    className=f"flyaq-path {cls}")
        if run.phase != "task":
            opts["dashArray"] = "6 5"
        shapes.append(_shape("polyline", [_ll(c) for c in run.coords], tip, **opts))
        shapes += [_shape("polyline", chevron, color=d.colour, weight=2.5, opacity=1.0,
                          className=f"flyaq-arrow {cls}") for chevron in _arrows(run.coords, arrow_size, arrow_every)]
    for ph in photo_points(d):
        shapes.append(_shape("circle", _ll(ph.position), f"{ph.action} \u00b7 drone {d.name} \u00b7 task {ph.task} "
                                                         f"\u00b7 state {ph.state} \u00b7 {ph.position[2]:.0f} m",
                             radius=2.5, color=d.colour, weight=1, fill=True, fillColor="#fff", fillOpacity=1.0,
                             className=f"flyaq-photo {cls}"))
    out = [_overlay(f"drone {d.name}", shapes)]
    if track is not None and len(track) >= 2:
        out.append(_overlay(f"drone {d.name} flown", [_shape(
            "polyline", [[round(p[2], 8), round(p[1], 8)] for p in track],
            f"drone {d.name} flown ({len(track)} samples)", color="#000", weight=2, opacity=0.8, dashArray="1 4",
            className=f"flyaq-flown {cls}")]))
    return out


def _legend(plan, flown):
    rows = [{"mark": "box", "colour": d.colour, "text": d.name} for d in plan.drones]
    rows += [{"mark": "box", "colour": "#2ca02c", "opacity": 0.5, "text": "task zone"},
             {"mark": "box", "colour": "#d62728", "opacity": 0.6, "text": "no-fly zone"},
             {"mark": "box", "colour": "#555555", "opacity": 0.6, "text": "obstacle (darker = taller)"},
             {"mark": "dashed", "text": "entering / leaving"},
             {"mark": "solid", "text": "task \u2192 direction arrows"},
             {"mark": "dot", "text": "photo point"}]
    if flown:
        rows.append({"mark": "dotted", "text": "flown (telemetry)"})
    from .altitudes import ground_note

    return {"title": plan.mission_name, "ground": ground_note(plan), "rows": rows}


def map_data(plan, *, tiles: str = "none", tracks=None) -> dict:
    """The plan's map as plain JSON data (layers, tooltips, legend) for ``vendor/flyaq-map.js``."""
    spec = tile_spec(tiles)
    (s, w), (n, e) = _bounds(plan)
    diag = math.hypot((e - w) * 111319.49 * math.cos(math.radians(s)), (n - s) * 111319.49)
    arrow_size, arrow_every = max(2.0, diag * 0.008), max(15.0, diag * 0.05)
    classes = drone_classes(plan)
    overlays = _context_overlays(plan)
    for d in plan.drones:
        overlays += _drone_overlays(d, classes[d.name], arrow_size, arrow_every, (tracks or {}).get(d.name))
    return {"bounds": [[s, w], [n, e]],
            "tiles": None if spec is None else {"url": spec[0], "attributionHtml": html_text(spec[1])},
            "overlays": overlays, "legend": _legend(plan, bool(tracks))}


def _sha256(text: str) -> str:
    return "'sha256-" + base64.b64encode(hashlib.sha256(text.encode("utf-8")).digest()).decode("ascii") + "'"


def content_security_policy(scripts, styles, tile_origin=None) -> str:
    """The page's policy: nothing by default; only the given inline scripts and stylesheets (by hash); images
    from data: URIs and the tile host."""
    images = "data:" + (f" {tile_origin}" if tile_origin else "")
    return ("default-src 'none'; script-src " + " ".join(map(_sha256, scripts)) + "; style-src "
            + " ".join(map(_sha256, styles)) + f"; img-src {images}; base-uri 'none'; form-action 'none'")


def map_html(plan, *, tiles: str = "none", tracks=None, digest: str | None = None) -> str:
    """The map page of ``plan`` (:class:`flyaq.export.plan.PlanData`); ``tracks`` as :func:`read_tracks`;
    ``digest``: the plan digest to record (``<meta name="flyaq-plan">``), None for none."""
    data = map_data(plan, tiles=tiles, tracks=tracks)
    leaflet_js, leaflet_css = leaflet_assets()
    script = page_script()
    for code in (leaflet_js, script):
        if re.search(r"</script|<!--", code, re.IGNORECASE):
            raise FlyaqError("an inline script of the map page contains '</script' or '<!--'; reinstall flyaq")
    spec = tile_spec(tiles)
    csp = content_security_policy([leaflet_js, script], [leaflet_css, _PAGE_CSS], spec and spec[2])
    # the policy is made of hashes, keywords and a validated host: written as it reads, with nothing to escape
    if not re.fullmatch(r"[A-Za-z0-9 ':;/+=.*-]+", csp):
        raise FlyaqError(f"the map page's Content-Security-Policy has unexpected characters: {csp[:120]}")
    stamp = f'<meta name="flyaq-plan" content="{html_attr(digest)}">\n' if digest else ""
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<meta http-equiv=\"Content-Security-Policy\" content=\"{csp}\">\n{stamp}"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
            f"<title>{html_text(plan.mission_name)} \u00b7 flyaq map</title>\n"
            f"<style>{leaflet_css}</style>\n<style>{_PAGE_CSS}</style>\n<script>{leaflet_js}</script>\n"
            "</head>\n<body>\n<div id=\"map\"></div>\n"
            f"<script type=\"application/json\" id=\"flyaq-data\">{script_json(data)}</script>\n"
            f"<script>{script}</script>\n</body>\n</html>\n")


def write_map(plan, path, *, tiles: str = "none", tracks=None) -> Path:
    """Write the map page atomically, recording the digest of the plan folder it is drawn from (if any)."""
    from . import plan_stamp

    path = Path(path)
    atomic_write_text(path, map_html(plan, tiles=tiles, tracks=tracks, digest=plan_stamp(plan)))
    return path
