"""The plan as KML 2.2: a Folder for the context (no-fly zones, obstacles extruded to their heights), one for the
task zones, and one Folder per drone with its home, its 3D path by phase (FLYAQ paper section 3.1) and its photo
points. Coordinates are lon,lat,alt.

altitudeMode says what the altitudes mean (:mod:`flyaq.export.altitudes`): over flat ground (no elevation model)
the plan's altitudes above take-off are its altitudes above the ground, ``relativeToGround``; over an elevation
model the paths, photos and homes are ``absolute`` (AMSL: above take-off plus the home's ground), a task zone is
``relativeToGround`` only when it is measured from the ground (``ground`` tasks) and ``absolute`` otherwise, and
obstacles are extruded ``relativeToGround`` (their heights are above their ground). A flight path is never
``clampToGround``.

>>> text = kml_document(plan)                                # doctest: +SKIP
"""

from __future__ import annotations

from pathlib import Path

from lxml import etree

from ..resources import atomic_write
from . import plan_stamp, register_format
from .altitudes import home_amsl, mode_of, path_offset, task_reference
from .plan import path_runs, photo_points

__all__ = ["kml_document", "write_kml", "KML_NS"]

KML_NS = "http://www.opengis.net/kml/2.2"


def _el(parent, tag, text=None, **attrib):
    e = etree.SubElement(parent, f"{{{KML_NS}}}{tag}", **attrib)
    if text is not None:
        e.text = str(text)
    return e


def _kml_colour(hex_rgb, alpha="ff"):
    h = hex_rgb.lstrip("#")
    return f"{alpha}{h[4:6]}{h[2:4]}{h[0:2]}".lower()  # aabbggrr


def _coords(points, alt=None, up=0.0):
    return " ".join(f"{p[0]:.8f},{p[1]:.8f},{(alt if alt is not None else p[2]) + up:.3f}" for p in points)


def _zone_altitude(plan, z) -> tuple:
    """``(altitudeMode, metres to add)`` of a task zone's altitudes: see the module docstring (a take-off-relative
    zone over a model is placed above its first drone's home ground)."""
    drones = [d for d in plan.drones if d.name in z.drones]
    ground = home_amsl(plan, drones[0]) if drones else None
    if ground is None:
        return "relativeToGround", 0.0
    ref = task_reference(plan, z.name)
    return mode_of(ref), (ground if ref == "takeoff" else 0.0)


def _style(doc, sid, line, fill=None, width=2, icon_scale=None):
    s = _el(doc, "Style", id=sid)
    ls = _el(s, "LineStyle")
    _el(ls, "color", line)
    _el(ls, "width", width)
    ps = _el(s, "PolyStyle")
    _el(ps, "color", fill or line)
    if fill is None:
        _el(ps, "fill", 0)
    if icon_scale is not None:
        ic = _el(s, "IconStyle")
        _el(ic, "color", line)
        _el(ic, "scale", icon_scale)


def _polygon(pm, coords, alt_mode, alt=None, extrude=False, up=0.0):
    poly = _el(pm, "Polygon")
    if extrude:
        _el(poly, "extrude", 1)
    _el(poly, "altitudeMode", alt_mode)
    ring = _el(_el(poly, "outerBoundaryIs"), "LinearRing")
    closed = list(coords) + [coords[0]]
    _el(ring, "coordinates", _coords(closed, alt, up))


def _data(pm, **values):
    ext = _el(pm, "ExtendedData")
    for k, v in values.items():
        if v is None or v == "":
            continue
        d = _el(ext, "Data", name=k)
        _el(d, "value", v)


def kml_document(plan, digest: str | None = None) -> bytes:
    """The KML document; ``digest``: the plan digest to record in the Document's ExtendedData (``flyaqPlan``).
    Names are only ever element text set through lxml, which escapes them for XML."""
    root = etree.Element(f"{{{KML_NS}}}kml", nsmap={None: KML_NS})
    doc = _el(root, "Document")
    _el(doc, "name", plan.mission_name)
    if digest is not None:
        _data(doc, flyaqPlan=digest)
    _style(doc, "nofly", "ff0000ff", "550000ff", 2)
    _style(doc, "obstacle", "ff404040", "99606060", 2)
    _style(doc, "task", "ff00a000", "3300c000", 2)
    for d in plan.drones:
        _style(doc, f"drone-{d.index}", _kml_colour(d.colour), None, 3, icon_scale=0.6)
    ctx = _el(doc, "Folder")
    _el(ctx, "name", "Context")
    for z in plan.nofly:
        pm = _el(ctx, "Placemark")
        _el(pm, "name", z.name)
        _el(pm, "description", "no-fly zone (any altitude)")
        _el(pm, "styleUrl", "#nofly")
        _data(pm, layer="nofly")
        _polygon(pm, z.coords, "clampToGround", 0.0)
    for z in plan.obstacles:
        pm = _el(ctx, "Placemark")
        _el(pm, "name", z.name)
        _el(pm, "description", f"obstacle, {z.height:g} m high")
        _el(pm, "styleUrl", "#obstacle")
        _data(pm, layer="obstacle", height=z.height)
        _polygon(pm, z.coords, "relativeToGround", z.base + z.height, extrude=True)
    tasks = _el(doc, "Folder")
    _el(tasks, "name", "Tasks")
    for z in plan.tasks:
        pm = _el(tasks, "Placemark")
        _el(pm, "name", z.name)
        _el(pm, "description", f"{z.strategy} task ({z.kind}), drones {', '.join(z.drones)}")
        _el(pm, "styleUrl", "#task")
        _data(pm, layer="task", task=z.name, strategy=z.strategy, action=z.action)
        mode, up = _zone_altitude(plan, z)
        if z.kind in ("polygon", "volume"):
            _polygon(pm, z.coords, mode, up=up)
        elif z.kind == "line":
            ls = _el(pm, "LineString")
            _el(ls, "altitudeMode", mode)
            _el(ls, "coordinates", _coords(z.coords, up=up))
        else:
            pt = _el(pm, "Point")
            _el(pt, "altitudeMode", mode)
            _el(pt, "coordinates", _coords(z.coords, up=up))
    for d in plan.drones:
        f = _el(doc, "Folder")
        _el(f, "name", d.name)
        pm = _el(f, "Placemark")
        _el(pm, "name", f"home of {d.name}")
        _el(pm, "styleUrl", f"#drone-{d.index}")
        _data(pm, layer="home", drone=d.name)
        up, mode, _ = path_offset(plan, d)
        pt = _el(pm, "Point")
        if up:  # on the model's ground; over flat ground the home is on the ground (KML's default clampToGround)
            _el(pt, "altitudeMode", "absolute")
        _el(pt, "coordinates", _coords([d.home], 0.0, up))
        for run in path_runs(d):
            pm = _el(f, "Placemark")
            _el(pm, "name", f"{d.name} {run.phase}{' ' + run.task if run.task else ''}")
            _el(pm, "description", f"states {run.first_state} to {run.last_state}, "
                                   f"{run.start:.0f}-{run.end:.0f} s")
            _el(pm, "styleUrl", f"#drone-{d.index}")
            _data(pm, layer="path", drone=d.name, task=run.task, phase=run.phase, fromState=run.first_state,
                  toState=run.last_state)
            ls = _el(pm, "LineString")
            _el(ls, "tessellate", 1)
            _el(ls, "altitudeMode", mode)
            _el(ls, "coordinates", _coords(run.coords, up=up))
        for ph in photo_points(d):
            pm = _el(f, "Placemark")
            _el(pm, "name", f"{ph.action} {ph.state}")
            _el(pm, "styleUrl", f"#drone-{d.index}")
            _data(pm, layer="photo", drone=d.name, task=ph.task, state=ph.state, action=ph.action)
            pt = _el(pm, "Point")
            _el(pt, "altitudeMode", mode)
            _el(pt, "coordinates", _coords([ph.position], up=up))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


@register_format("kml", "one KML file with the context, tasks and every drone's path", per_drone=False,
                 suffix=".kml")
def write_kml(plan, path) -> Path:
    path = Path(path)
    atomic_write(path, kml_document(plan, plan_stamp(plan)))
    return path
