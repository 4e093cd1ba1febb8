"""The planner refuses a plan whose cover paths of different drones may be flown at the same time closer than the
minimum separation (flyaq.planning.check_cover_separation): deconfliction moves transits only."""

import numpy as np
import pytest

from helpers import EXAMPLES

from flyaq.errors import FlyaqError
from flyaq.geometry import registry
from flyaq.geometry.divide import DivideResult
from flyaq.planning import DronePlan, MissionGraph, TaskLeg, check_cover_separation
from flyaq.transform import transform
from flyaq.workspace import Workspace


class _Task:
    def __init__(self, name):
        self.name = name


def _graph(tasks, edges):
    succ = {id(t): [b for a, b in edges if a is t] for t in tasks}
    prec = {id(t): [a for a, b in edges if b is t] for t in tasks}
    return MissionGraph(list(tasks), prec, succ)


def _drone(name, *legs):
    dp = DronePlan(None, np.zeros(3), 1.0)
    for task, y in legs:
        lane = np.array([[0.0, y, 30.0, 90.0], [100.0, y, 30.0, 90.0]])
        dp.legs.append(TaskLeg(task, np.zeros((1, 3)), lane))
    return dp


def test_parallel_cover_paths_too_close_are_refused_naming_drones_and_tasks():
    a, b = _Task("north field"), _Task("south field")
    drones = {"d1": _drone("d1", (a, 0.0)), "d2": _drone("d2", (b, 3.0))}  # 3 m apart, at the same time
    with pytest.raises(FlyaqError) as info:
        check_cover_separation(drones, _graph([a, b], []), 5.0)
    msg = str(info.value)
    assert "tasks 'north field' and 'south field'" in msg and "'d1' and 'd2'" in msg
    # 5 m is what planning keeps between them: the minimum separation plus both drones' tracking tolerances
    assert "3.00 m" in msg and "less than the 5 m kept between drones" in msg


def test_tasks_one_after_the_other_may_share_their_airspace():
    a, b, c = _Task("first"), _Task("second"), _Task("third")
    drones = {"d1": _drone("d1", (a, 0.0)), "d2": _drone("d2", (c, 0.0))}  # the same lane, a -> b -> c
    check_cover_separation(drones, _graph([a, b, c], [(a, b), (b, c)]), 5.0)


def test_one_drone_may_fly_over_its_own_lanes_and_far_paths_pass():
    a, b = _Task("a"), _Task("b")
    check_cover_separation({"d1": _drone("d1", (a, 0.0), (b, 0.0))}, _graph([a, b], []), 5.0)
    check_cover_separation({"d1": _drone("d1", (a, 0.0)), "d2": _drone("d2", (b, 5.0))}, _graph([a, b], []), 5.0)


@registry.register("divide", "test-no-split")
def _no_split(zone, starts, obstacles, *, clearance):
    """Every drone gets the whole zone: two drones of a task sweep the same lanes at the same time."""
    one = registry.get("divide")(zone, np.asarray(starts)[:1], obstacles, clearance=clearance)
    n = len(starts)
    return DivideResult(one.parts * n, one.open_edges * n, one.free_area, list(range(n)))


def test_transform_refuses_a_divide_that_gives_two_drones_the_same_area(tmp_path, monkeypatch):
    # deconfliction would refuse the two approaches to one entry point first; without it, the cover check does
    import flyaq.planning.planner as P
    monkeypatch.setattr(P, "deconflict", lambda transits, fixed, min_sep, planner, owner=None: dict(transits))
    out = tmp_path / "plan"
    with pytest.raises(FlyaqError) as info:
        transform(Workspace(), EXAMPLES / "public_event" / "mission.xmi", out, algorithms={"divide": "test-no-split"},
                  scripts=False)
    assert "the cover paths of drones 'd1' and 'd2' come 0.00 m close" in str(info.value)
    assert not out.exists()  # nothing written
