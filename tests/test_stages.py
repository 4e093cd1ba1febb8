"""Registered Divide / Appr / Cover stages declare their options and fix-ups; the planner runs what they declare
(flyaq.geometry.registry, flyaq.geometry.stages), and Appr and its deconfliction no longer import each other."""

import subprocess
import sys

import numpy as np
import pytest
from shapely import box
from shapely.geometry import LineString

from helpers import EXAMPLES

from flyaq.geometry import registry
from flyaq.geometry.stages import (DEFAULT_POST, CoverWork, follow_line_bends, pipeline, push_off_cuts,
                                   route_entry_inside)
from flyaq.geometry.types import PolygonZone
from flyaq.planning import plan_mission
from flyaq.transform import complete_graph


def _plan(ws, **algorithms):
    mission = ws.load_mission(EXAMPLES / "public_event" / "mission.xmi")
    complete_graph(ws, mission)
    return plan_mission(ws, mission, algorithms=algorithms)


def test_the_defaults_declare_their_options():
    assert registry.registration("divide").accepts == {"min_gap", "weights"}
    assert registry.registration("divide", "bottleneck-equal-area-cuts").accepts == {"min_gap"}
    assert registry.registration("cover", "boustrophedon").accepts == {"lane_angle", "photo_spacing"}
    assert registry.registration("appr").accepts == frozenset()
    assert [s.__name__ for s in pipeline("divide").post] == ["pull_back_line_joints", "private_entries"]


def test_an_unknown_option_is_refused_at_registration():
    with pytest.raises(ValueError, match="unknown option 'min_gap'; cover options: lane_angle"):
        registry.register("cover", "test-bad-option", accepts={"min_gap"})
    with pytest.raises(TypeError, match="must be callables"):
        registry.register("cover", "test-bad-step", post=("push_off_cuts",))


def test_a_stage_gets_only_the_options_it_declares(ws):
    default = registry.get("cover")
    seen = {"plain": [], "declared": []}

    def make(key):
        def cover(start, zone, d, **kw):
            seen[key].append(sorted(kw))
            return default(start, zone, d, **kw)
        return cover
    registry.register("cover", "test-plain")(make("plain"))  # declares nothing, as older registrations
    registry.register("cover", "test-declared", accepts={"lane_angle"})(make("declared"))
    _plan(ws, cover="test-plain")
    _plan(ws, cover="test-declared")
    assert all(kw == ["heading"] for kw in seen["plain"])
    assert ["heading", "lane_angle"] in seen["declared"]  # the parts of the divided square


def test_the_planner_runs_the_declared_post_steps_in_order(ws):
    got = []

    def record(work):
        got.append(work)
        return work
    registry.register("cover", "test-recorded", accepts={"lane_angle"},
                      post=(*DEFAULT_POST["cover"], record))(registry.get("cover"))
    plan = _plan(ws, cover="test-recorded")
    assert plan.fixups["cover"]["post"][-1] == "record" and len(got) == 3  # d1, d2 (square), d3 (road)
    legs = {id(leg.cover): leg for dp in plan.drones.values() for leg in dp.legs}
    for work in got:  # the last step saw the finished rows: what the plan holds
        leg = next(leg for leg in legs.values() if leg.cover.shape == work.points.shape
                   and np.array_equal(leg.cover, work.points))
        assert np.array_equal(leg.poi, work.poi if work.poi is not None else np.ones(len(leg.cover), bool))


def test_steps_are_pure_and_keep_the_marks_of_earlier_steps():
    ring = PolygonZone(box(0, 0, 100, 100).difference(box(40, 40, 60, 60)), 30.0)
    work = CoverWork(np.array([50.0, 0.0, 30.0]), ring, ring, None, 5.0, 90.0,
                     points=np.array([[50.0, 95.0, 30.0, 0.0]]))
    entered = route_entry_inside(work)
    assert work.poi is None and len(work.points) == 1  # the input is left as it was
    assert len(entered.points) >= 3 and not entered.poi[:-1].any() and entered.poi[-1]
    assert np.all(entered.points[:-1, 3] == 90.0)  # the task's fixed heading
    road = LineString([(0, 0, 30), (10, 0, 30), (10, 10, 30)])
    marked = CoverWork(np.zeros(3), road, road, None, 5.0, None, points=np.array([[5.0, 0, 30, 90], [10, 5, 30, 0]]),
                       poi=np.array([False, True]))
    assert follow_line_bends(marked).poi.tolist() == [False, False, True]
    # push_off_cuts leaves a waypoint that already keeps min_sep / 2 from the other part where it is
    part, other = PolygonZone(box(0, 0, 10, 10), 30.0), box(10, 0, 20, 10)
    calm = CoverWork(np.zeros(3), part, part, other, 5.0, None, points=np.array([[5.0, 5.0, 30.0, 0.0]]),
                     poi=np.array([True]))
    assert push_off_cuts(calm).points.tolist() == [[5.0, 5.0, 30.0, 0.0]]


def test_appr_and_deconflict_do_not_import_each_other():
    code = ("import sys; import flyaq.geometry.deconflict\n"
            "print('flyaq.geometry.appr' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "False", out.stderr
