"""Tasks that share no drone are planned on two cores (flyaq.planning.plan_wave over flyaq.background's
call_in_background): the same plan as the sequential visit, and the same first error."""

import os

import numpy as np
import pytest

from helpers import EXAMPLES

import flyaq.planning as P
import flyaq.planning.waves as W
from flyaq.background import call_in_background
from flyaq.errors import FlyaqError
from flyaq.geometry import registry
from flyaq.transform import complete_graph
from flyaq.workspace import Workspace

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")

SEARCH_THEN_SWEEP = EXAMPLES / "search_then_sweep" / "mission.xmi"  # a fork of two searches, then a joint sweep


FORKS = []  # the children the last parallel _plan started


def _plan(path, monkeypatch, parallel, algorithms=None):
    monkeypatch.setattr(W, "PARALLEL_MIN_POINTS", 0.0 if parallel else float("inf"))
    monkeypatch.setattr(W, "can_fork", lambda: parallel)  # pytest may run threads; the plan is what is compared
    FORKS.clear()

    def recording(fn):
        FORKS.append(fn)
        return call_in_background(fn)
    monkeypatch.setattr(W, "call_in_background", recording)
    ws = Workspace()
    mission = ws.load_mission(path)
    complete_graph(ws, mission)
    return P.plan_mission(ws, mission, algorithms=algorithms)


def _same(a, b):
    assert list(a.drones) == list(b.drones)
    for name in a.drones:
        da, db = a.drones[name], b.drones[name]
        assert len(da.legs) == len(db.legs)
        for la, lb in zip(da.legs, db.legs):
            assert la.task is lb.task or la.task.name == lb.task.name
            assert np.array_equal(la.approach, lb.approach) and np.array_equal(la.cover, lb.cover)
            assert np.array_equal(la.poi, lb.poi) and la.part == lb.part and la.grid == lb.grid
        assert np.array_equal(da.leave, db.leave)
    assert [(t.name, names) for t, names, _, _ in a.divisions] == [(t.name, names) for t, names, _, _ in b.divisions]
    for (_, _, sa, ra), (_, _, sb, rb) in zip(a.divisions, b.divisions):
        assert np.array_equal(sa, sb) and len(ra.parts) == len(rb.parts)


def test_waves_keep_each_drone_in_one_task():
    ws = Workspace()
    mission = ws.load_mission(SEARCH_THEN_SWEEP)
    complete_graph(ws, mission)
    tasks = [t for t in P.mission_graph(mission).order if t.eClass.name == "BasicTask"]
    waves = P.task_waves(tasks)
    assert [[t.name for t in w] for w in waves] == [["search west meadow", "search east meadow"], ["sweep valley"]] \
        or [len(w) for w in waves] == [2, 1]
    for wave in waves:
        names = [d.name for t in wave for d in t.drones]
        assert len(names) == len(set(names))


@pytest.mark.parametrize("example", ["search_then_sweep", "public_event", "volume_inspection"])
def test_two_processes_plan_what_one_plans(example, monkeypatch):
    path = EXAMPLES / example / "mission.xmi"
    sequential = _plan(path, monkeypatch, parallel=False)
    assert not FORKS
    _same(sequential, _plan(path, monkeypatch, parallel=True))
    # one child per wave of two tasks or more (the two searches of search_then_sweep share no drone)
    ws = Workspace()
    mission = ws.load_mission(path)
    complete_graph(ws, mission)
    waves = P.task_waves([t for t in P.mission_graph(mission).order if t.eClass.name != "InitialTask"
                          and t.eClass.name != "FinalTask"])
    assert len(FORKS) == sum(len(w) > 1 for w in waves) and (example != "search_then_sweep" or FORKS)


def _failing_cover(task_name, how):
    """The default Cover, except on ``task_name``'s zone (recognised by its altitude): ``how()``."""
    real = registry.get("cover")

    def cover(start, zone, d, *, heading=None, lane_angle=None):
        if abs(float(np.asarray(start)[2]) - 35.0) < 1e-6:  # the east meadow is flown at 35 m
            how()
        return real(start, zone, d, heading=heading, **({} if lane_angle is None else {"lane_angle": lane_angle}))
    return cover


@pytest.mark.parametrize("how", ["raises", "child dies"])
def test_a_task_failing_in_the_child_fails_as_in_one_process(how, monkeypatch):
    parent = os.getpid()

    def boom():
        if how == "child dies" and os.getpid() != parent:
            os._exit(7)  # the child dies without a word: the parent plans the task itself
        raise ValueError("no lanes fit")
    registry.register("cover", "test-east-fails")(_failing_cover("search east meadow", boom))
    errors = []
    for parallel in (False, True):
        with pytest.raises(FlyaqError) as info:
            _plan(SEARCH_THEN_SWEEP, monkeypatch, parallel, algorithms={"cover": "test-east-fails"})
        errors.append(str(info.value))
    assert len(FORKS) == 1
    assert errors[0] == errors[1]
    assert "search east meadow" in errors[0] and "Cover failed: no lanes fit" in errors[0]


def test_the_first_failing_task_in_wave_order_is_reported(monkeypatch):
    """Both tasks of the wave fail, one in each process: the error is the first task's, as sequentially."""
    real = registry.get("cover")

    def cover(start, zone, d, *, heading=None, lane_angle=None):
        raise ValueError(f"bad zone at {float(np.asarray(start)[2]):g} m")
    registry.register("cover", "test-all-fail")(cover)
    errors = []
    for parallel in (False, True):
        with pytest.raises(FlyaqError) as info:
            _plan(SEARCH_THEN_SWEEP, monkeypatch, parallel, algorithms={"cover": "test-all-fail"})
        errors.append(str(info.value))
    assert errors[0] == errors[1]
    assert real is registry.get("cover")


def test_call_in_background_returns_the_value():
    job = call_in_background(lambda: {"pid": os.getpid(), "xs": np.arange(5)})
    value = job.result(None)
    assert value["pid"] != os.getpid() and value["xs"].tolist() == [0, 1, 2, 3, 4]


@pytest.mark.parametrize("fn", [lambda: 1 / 0, lambda: (lambda: None), lambda: os._exit(3)],
                         ids=["raises", "unpicklable", "dies"])
def test_call_in_background_gives_the_default_when_the_child_gives_nothing(fn):
    assert call_in_background(fn).result("mine") == "mine"


def test_cancel_reaps_the_child():
    import time
    job = call_in_background(lambda: time.sleep(30))
    job.cancel()
    with pytest.raises(ChildProcessError):
        os.waitpid(job.pid, os.WNOHANG)
