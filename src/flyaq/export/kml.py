"""The plan as KML 2.2: a Folder for the context (no-fly zones, obstacles extruded to their heights), one for the
task zones, and one Folder per drone with its home, its 3D path by phase (``relativeToGround``: altitudes above
take-off, FLYAQ paper section 3.1) and its photo points. Coordinates are lon,lat,alt.

>>> text = kml_document(plan)                                # doctest: +SKIP
"""

from __future__ import annotations

from pathlib import Path

from lxml import etree

from ..resources import atomic_write
from . import plan_stamp, register_format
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


def _coords(points, alt=None):
    return " ".join(f"{p[0]:.8f},{p[1]:.8f},{(alt if alt is not None else p[2]):.3f}" for p in points)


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


def _polygon(pm, coords, alt_mode, alt=None, extrude=False):
    poly = _el(pm, "Polygon")
    if extrude:
        _el(poly, "extrude", 1)
    _el(poly, "altitudeMode", alt_mode)
    ring = _el(_el(poly, "outerBoundaryIs"), "LinearRing")
    closed = list(coords) + [coords[0]]
    _el(ring, "coordinates", _coords(closed, alt))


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
        if z.kind in ("polygon", "volume"):
            _polygon(pm, z.coords, "relativeToGround")
        elif z.kind == "line":
            ls = _el(pm, "LineString")
            _el(ls, "altitudeMode", "relativeToGround")
            _el(ls, "coordinates", _coords(z.coords))
        else:
            pt = _el(pm, "Point")
            _el(pt, "altitudeMode", "relativeToGround")
            _el(pt, "coordinates", _coords(z.coords))
    for d in plan.drones:
        f = _el(doc, "Folder")
        _el(f, "name", d.name)
        pm = _el(f, "Placemark")
        _el(pm, "name", f"home of {d.name}")
        _el(pm, "styleUrl", f"#drone-{d.index}")
        _data(pm, layer="home", drone=d.name)
        pt = _el(pm, "Point")
        _el(pt, "coordinates", _coords([d.home], 0.0))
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
            _el(ls, "altitudeMode", "relativeToGround")
            _el(ls, "coordinates", _coords(run.coords))
        for ph in photo_points(d):
            pm = _el(f, "Placemark")
            _el(pm, "name", f"{ph.action} {ph.state}")
            _el(pm, "styleUrl", f"#drone-{d.index}")
            _data(pm, layer="photo", drone=d.name, task=ph.task, state=ph.state, action=ph.action)
            pt = _el(pm, "Point")
            _el(pt, "altitudeMode", "relativeToGround")
            _el(pt, "coordinates", _coords([ph.position]))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


@register_format("kml", "one KML file with the context, tasks and every drone's path", per_drone=False,
                 suffix=".kml")
def write_kml(plan, path) -> Path:
    path = Path(path)
    atomic_write(path, kml_document(plan, plan_stamp(plan)))
    return path
