"""``flyaq map``: the plan on an interactive Leaflet map (folium) that renders without network access.

Layers: task zones (green), no-fly zones (red), obstacles shaded by height, the homes, every drone's path in its
own colour (solid in its tasks, dashed entering and leaving) with direction arrows and its photo points, each drone
in its own toggle; tooltips name the drone, task, phase and QBL states. With ``telemetry.csv`` in the plan folder
the flown tracks are drawn beside the planned ones. Leaflet 1.9.4 (BSD-2-Clause, vendored in ``vendor/``, packed into
``_leaflet.py``) is inlined, its images as data URIs, so no CDN is contacted; base tiles are off unless asked for (``tiles='osm'`` or
a URL template), and then only the tiles need the network.

SVG paths carry the classes ``flyaq-path`` / ``flyaq-arrow`` / ``flyaq-flown`` and ``flyaq-drone-<name>``, so a
browser test (or a stylesheet) can find every drone's layer.

>>> m = build_map(load_plan_data(Workspace(), "public_event-plan")); m.save("map.html")   # doctest: +SKIP
"""

from __future__ import annotations

import base64
import html
import math
import re
from functools import lru_cache
from pathlib import Path

from ..errors import FlyaqError
from ..resources import atomic_write_text
from .plan import path_runs, photo_points

__all__ = ["build_map", "map_html", "write_map", "css_class", "leaflet_assets", "TILES", "read_tracks"]

TILES = {
    "none": None,
    "osm": ("https://tile.openstreetmap.org/{z}/{x}/{y}.png", "&copy; OpenStreetMap contributors"),
}


def css_class(name: str) -> str:
    """A CSS-class-safe form of a drone name."""
    return re.sub(r"[^A-Za-z0-9_-]", "_", name)


@lru_cache(maxsize=1)
def leaflet_assets() -> tuple[str, str]:
    """(JavaScript, CSS) of the vendored Leaflet (:mod:`flyaq.export._leaflet`), the CSS with its images inlined."""
    import hashlib
    import zlib

    from . import _leaflet

    js = zlib.decompress(base64.b64decode(_leaflet.JS_ZB64))
    if hashlib.sha256(js).hexdigest() != _leaflet.JS_SHA256:
        raise FlyaqError("the vendored Leaflet is corrupt (checksum mismatch); reinstall flyaq")
    css = zlib.decompress(base64.b64decode(_leaflet.CSS_ZB64))
    return js.decode("utf-8"), css.decode("utf-8")


def read_tracks(folder):
    """drone -> [(t, lon, lat, alt)] from ``folder/telemetry.csv`` (None when absent)."""
    if folder is None or not (Path(folder) / "telemetry.csv").is_file():
        return None
    from ..check.telemetry import read_telemetry

    tracks = read_telemetry(Path(folder) / "telemetry.csv")
    return {d: [(float(t), *map(float, p)) for t, p in zip(tr.t, tr.lonlatalt)] for d, tr in tracks.items()}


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
            wing.append([my + wy * size_m / 111319.49, mx + wx * size_m / k])
        out.append([wing[0], [my, mx], wing[1]])
    return out


def _legend(plan, flown):
    rows = [f'<div><span style="background:{d.colour}"></span>{html.escape(d.name)}</div>' for d in plan.drones]
    rows += ['<div><span style="background:#2ca02c;opacity:.5"></span>task zone</div>',
             '<div><span style="background:#d62728;opacity:.6"></span>no-fly zone</div>',
             '<div><span style="background:#555;opacity:.6"></span>obstacle (darker = taller)</div>',
             '<div><i style="border-top:3px dashed #333"></i>entering / leaving</div>',
             '<div><i style="border-top:3px solid #333"></i>task &#x2192; direction arrows</div>',
             '<div><b style="border:2px solid #333;border-radius:50%"></b>photo point</div>']
    if flown:
        rows.append('<div><i style="border-top:2px dotted #000"></i>flown (telemetry)</div>')
    return (
        '<div id="flyaq-legend" style="position:fixed;bottom:56px;left:10px;z-index:1000;background:#fff;'
        'padding:6px 9px;border:1px solid #999;border-radius:4px;font:12px sans-serif;line-height:17px">'
        f'<b>{html.escape(plan.mission_name)}</b>'
        '<style>#flyaq-legend span{display:inline-block;width:14px;height:10px;margin-right:6px}'
        '#flyaq-legend i{display:inline-block;width:20px;height:0;margin:0 6px 3px 0}'
        '#flyaq-legend b{display:inline-block}#flyaq-legend div b{width:6px;height:6px;margin:0 9px 0 3px}</style>'
        + "".join(rows) + "</div>")


def build_map(plan, *, tiles: str = "none", tracks=None):
    """A folium Map of ``plan`` (:class:`flyaq.export.plan.PlanData`); ``tracks`` as :func:`read_tracks`."""
    import folium
    from branca.element import Element

    if tiles not in TILES and "{z}" not in tiles:
        raise FlyaqError(f"unknown tiles '{tiles}' (none, osm, or a URL template with {{z}}/{{x}}/{{y}})")
    (s, w), (n, e) = _bounds(plan)
    m = folium.Map(location=[(s + n) / 2, (w + e) / 2], tiles=None, zoom_start=16, control_scale=True,
                   prefer_canvas=False)
    # no CDN: Leaflet inline, none of folium's other defaults (jQuery, Bootstrap, awesome-markers) is needed
    m.default_js, m.default_css = [], []
    js, css = leaflet_assets()
    root = m.get_root()
    root.header.add_child(Element(f"<style>{css}</style>"), name="flyaq_leaflet_css")
    root.header.add_child(Element(f"<script>{js}</script>"), name="flyaq_leaflet_js")
    root.header.add_child(Element("<style>.leaflet-container{background:#f4f4f0}</style>"), name="flyaq_bg")
    spec = TILES.get(tiles, (tiles, "base map")) if tiles != "none" else None
    if spec is not None:
        folium.TileLayer(tiles=spec[0], attr=spec[1], name="base map", max_zoom=20).add_to(m)

    diag = math.hypot((e - w) * 111319.49 * math.cos(math.radians(s)), (n - s) * 111319.49)
    arrow_size, arrow_every = max(2.0, diag * 0.008), max(15.0, diag * 0.05)

    zones = folium.FeatureGroup(name="task zones").add_to(m)
    for z in plan.tasks:
        tip = f"task {z.name} ({z.strategy}, {z.kind}) &middot; drones {', '.join(z.drones)}"
        opts = dict(color="#2ca02c", weight=2, fill=True, fill_opacity=0.12, tooltip=tip, class_name="flyaq-task")
        if z.kind in ("polygon", "volume"):
            folium.Polygon([_ll(c) for c in z.coords], **opts).add_to(zones)
        elif z.kind == "line":
            folium.PolyLine([_ll(c) for c in z.coords], color="#2ca02c", weight=8, opacity=0.35, tooltip=tip,
                            class_name="flyaq-task").add_to(zones)
        else:
            folium.CircleMarker(_ll(z.coords[0]), radius=10, **opts).add_to(zones)
    nofly = folium.FeatureGroup(name="no-fly zones").add_to(m)
    for z in plan.nofly:
        folium.Polygon([_ll(c) for c in z.coords], color="#d62728", weight=2, fill=True, fill_color="#d62728",
                       fill_opacity=0.35, tooltip=f"no-fly zone {z.name}", class_name="flyaq-nofly").add_to(nofly)
    obstacles = folium.FeatureGroup(name="obstacles").add_to(m)
    top = max((o.height or 0.0 for o in plan.obstacles), default=1.0) or 1.0
    for z in plan.obstacles:
        folium.Polygon([_ll(c) for c in z.coords], color="#333", weight=1, fill=True, fill_color="#555",
                       fill_opacity=0.25 + 0.5 * (z.height or 0.0) / top,
                       tooltip=f"obstacle {z.name}: {z.height:g} m high", class_name="flyaq-obstacle").add_to(obstacles)

    for d in plan.drones:
        cls = css_class(d.name)
        fg = folium.FeatureGroup(name=f"drone {d.name}").add_to(m)
        folium.CircleMarker(_ll(d.home), radius=7, color="#000", weight=2, fill=True, fill_color=d.colour,
                            fill_opacity=1.0, tooltip=f"home of {d.name}",
                            class_name=f"flyaq-home flyaq-drone-{cls}").add_to(fg)
        for run in path_runs(d):
            tip = (f"drone {d.name} &middot; {'task ' + run.task if run.task else 'mission'} &middot; {run.phase}"
                   f" &middot; states {run.first_state}&rarr;{run.last_state} &middot; {run.start:.0f}-{run.end:.0f} s")
            folium.PolyLine([_ll(c) for c in run.coords], color=d.colour, weight=3 if run.phase == "task" else 2.5,
                            opacity=0.9, dash_array=None if run.phase == "task" else "6 5", tooltip=tip,
                            class_name=f"flyaq-path flyaq-drone-{cls}").add_to(fg)
            for chevron in _arrows(run.coords, arrow_size, arrow_every):
                folium.PolyLine(chevron, color=d.colour, weight=2.5, opacity=1.0,
                                class_name=f"flyaq-arrow flyaq-drone-{cls}").add_to(fg)
        for ph in photo_points(d):
            folium.CircleMarker(_ll(ph.position), radius=2.5, color=d.colour, weight=1, fill=True,
                                fill_color="#fff", fill_opacity=1.0,
                                tooltip=f"{ph.action} &middot; drone {d.name} &middot; task {ph.task} &middot; "
                                        f"state {ph.state} &middot; {ph.position[2]:.0f} m",
                                class_name=f"flyaq-photo flyaq-drone-{cls}").add_to(fg)
        if tracks and d.name in tracks and len(tracks[d.name]) >= 2:
            flown = folium.FeatureGroup(name=f"drone {d.name} flown").add_to(m)
            folium.PolyLine([[p[2], p[1]] for p in tracks[d.name]], color="#000", weight=2, opacity=0.8,
                            dash_array="1 4", tooltip=f"drone {d.name} flown ({len(tracks[d.name])} samples)",
                            class_name=f"flyaq-flown flyaq-drone-{cls}").add_to(flown)
    root.html.add_child(Element(_legend(plan, bool(tracks))), name="flyaq_legend")
    folium.LayerControl(collapsed=False).add_to(m)
    m.fit_bounds([[s, w], [n, e]], padding=(20, 20))
    return m


def map_html(plan, *, tiles: str = "none", tracks=None) -> str:
    return build_map(plan, tiles=tiles, tracks=tracks).get_root().render()


def write_map(plan, path, *, tiles: str = "none", tracks=None) -> Path:
    path = Path(path)
    atomic_write_text(path, map_html(plan, tiles=tiles, tracks=tracks))
    return path
