"""Safety of the plans of the large synthetic missions (benchmarks/synthetic.py), case by case.

Each case is the geometry found in a plan that ``flyaq check`` rejected, reduced to what reproduces it."""

from __future__ import annotations

import numpy as np
import shapely
from shapely import wkt

from flyaq.geometry.cover import cover
from flyaq.geometry.types import PolygonZone
from flyaq.planning import _keep_off_cuts, _trim_slivers

MIN_SEP, GRID = 5.0, 10.0

# m25's task grid0, parts of drones d3 and d4 (local metres, shifted): Divide's oblique cut passes 0.7 to 3.5 m
# from the mast (enlarged by the clearance: the hole of d3's part)
_P3 = ("POLYGON ((259.0390 200.0, 34.8053 200.0317, -18.9547 -0.4899, 259.0107 -0.5292, 259.0390 200.0),"
       " (22.4736 52.2143, 1.4735 52.2173, 1.4765 73.2173, 22.4765 73.2143, 22.4736 52.2143))")
_P4 = "POLYGON ((-240.9893 -0.4585, -18.9547 -0.4899, 34.8053 200.0317, -240.9610 200.0707, -240.9893 -0.4585))"


def _segments(points):
    xy = np.asarray(points)[:, :2]
    return shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))


def _closest(a, b):
    sa, sb = _segments(a), _segments(b)
    i, j = shapely.STRtree(sb).query(sa, predicate="dwithin", distance=2 * MIN_SEP)
    return float(shapely.distance(sa[i], sb[j]).min()) if len(i) else np.inf


def _covers(fixed):
    p3, p4 = PolygonZone(wkt.loads(_P3), 30.0), PolygonZone(wkt.loads(_P4), 30.0)
    out = []
    for part, other, start in ((p3, p4, (259.0, -0.5, 30.0)), (p4, p3, (-240.9, -0.4, 30.0))):
        flown = _trim_slivers(part, other.area, MIN_SEP) if fixed else part
        pts = cover(np.array(start), flown, GRID)
        out.append(_keep_off_cuts(pts, flown, other.area, MIN_SEP) if fixed else pts)
    return out


def test_lanes_either_side_of_a_cut_near_a_hole_keep_min_separation():
    raw3, raw4 = _covers(False)
    assert _closest(raw3, raw4) < MIN_SEP  # the case: d3 flew through the wedge between the cut and the mast
    c3, c4 = _covers(True)
    assert _closest(c3, c4) >= MIN_SEP
    # nothing moved out of its part, and the wedge is no more than a few m2
    p3 = wkt.loads(_P3)
    assert p3.buffer(1e-6).covers(shapely.linestrings(c3[:, :2]))
    assert p3.area - _trim_slivers(PolygonZone(p3, 30.0), wkt.loads(_P4), MIN_SEP).area.area < 10.0


def test_step_from_the_entry_point_to_the_first_waypoint_goes_round_a_hole():
    # m100's d49 (and m25's d3 once the lanes were aligned) flew straight from Appr's end across the mast
    from flyaq.planning import _entry_route

    area = shapely.box(0, 0, 100, 100).difference(shapely.box(40, 40, 60, 60))
    first = np.array([[50.0, 95.0, 30.0, 0.0]])
    lead = _entry_route(np.array([50.0, 0.0, 30.0]), first, PolygonZone(area, 30.0))
    assert len(lead) >= 2
    path = np.vstack([[50.0, 0.0], lead[:, :2], first[:, :2]])
    assert area.buffer(1e-6).covers(shapely.linestrings(path))
    assert np.all(lead[:, 2] == 30.0)
    # a step already inside the part is left as it is
    assert len(_entry_route(np.array([5.0, 0.0, 30.0]), np.array([[5.0, 95.0, 30.0, 0.0]]),
                            PolygonZone(area, 30.0))) == 0


def test_parts_of_a_divided_task_are_swept_in_one_lane_direction():
    # m100's grid16: Divide cuts two of its five parts obliquely; they were swept along their cut (+-15 deg), the
    # others along the task; the d x d photo squares of grids turned against one another left 1.2 % uncovered
    from flyaq.check.coverage import _cells, lane_angle
    from flyaq.geometry.divide import divide
    from flyaq.geometry.minwidth import min_width

    zone = shapely.Polygon([(250, 250), (250, -250), (-250, -250), (-250, 250)],
                           [[(-102, -13), (-102, -34), (-81, -34), (-81, -13)]])
    starts = np.array([[-310.0, -250.0 + 12 * j, 0.0] for j in range(5)])
    res = divide(PolygonZone(zone, 30.0), starts, [], clearance=2.5)
    ang = float(min_width(res.free_area)[1])

    def covered(**kw):
        xy = np.vstack([cover(s, p, GRID, **kw)[:, :2] for s, p in zip(starts, res.parts)])
        cells = _cells(xy, GRID, lane_angle(xy, GRID))
        return shapely.intersection(cells, zone).area / zone.area

    assert covered() < 0.995  # the case
    assert covered(lane_angle=ang) >= 0.995
