"""The timeline's ground time: a drone landed in the middle of its mission (a sortie's battery swap, a wait on the
ground for a message before a later task, a take-off's wait for its swap) is drawn as ground, in its own colour
and legend entry, not as task time nor as a wait in the air; planned and flown bars alike."""

from __future__ import annotations

import csv

import pytest

from flyaq.export import plan_data
from flyaq.export.timeline import CATEGORY_COLOURS, flown_bars, planned_bars, write_timeline
from flyaq.summary import Segment
from flyaq.transform import build_models
from flyaq.workspace import Workspace
from helpers.missions import Builder, line_zone


def _planned(ws, b):
    return plan_data(ws, b.mission, build_models(ws, b.mission).qbl)


def _sorties(ws):
    """One drone over a 200 x 120 m field with a 260 s battery: five landings, each with a 20 s swap."""
    b = Builder(ws, "sorties")
    b.model.endurance, b.model.batterySwapTime = 260.0, 20.0
    b.task("field", b.rect(0, 0, 200, 120, 20.0), b.sweep(15.0), [b.drone("d1", 0.0, -20.0)], b.photo())
    return b


def _landed_wait(ws):
    """d2 flies "short", then waits for d1's slow "long" line before "after": landed (flyaq.planning.groundwaits)."""
    b = Builder(ws, "landed_wait")
    b.model.cruiseSpeed, b.model.batterySwapTime, b.model.endurance = 8.0, 4.0, 600.0
    slow, quick = b.drone("d1", -30.0, 0.0), b.drone("d2", 30.0, 0.0)
    lines = {"long": ([(-30.0, 25.0), (-110.0, 25.0), (-110.0, 40.0), (-30.0, 40.0)], slow),
             "short": ([(30.0, 10.0), (50.0, 10.0)], quick), "after": ([(30.0, -25.0), (50.0, -25.0)], quick)}
    tasks = {name: b.task(name, line_zone(b, *xy, alt=8.0), b.sweep(20.0), [who], b.photo())
             for name, (xy, who) in lines.items()}
    tasks["long"].speed = 3.0
    ends = [b.mk("mml", "InitialTask", name="start"), b.mk("mml", "FinalTask", name="end")]
    b.mission.graph.tasks.insert(0, ends[0])
    b.mission.graph.tasks.append(ends[1])
    for src, dst in (("start", "long"), ("start", "short"), ("long", "after"), ("short", "after"), ("after", "end")):
        b.seq(*[tasks[n] if n in tasks else ends[n == "end"] for n in (src, dst)])
    return b


def _between_flights(bars, drone):
    """The bars of ``drone`` after a landing and before the next take-off."""
    out, landed = [], False
    for bar in (x for x in bars if x.drone == drone):
        if bar.category == "take-off":
            landed = False
        elif landed:
            out.append(bar)
        landed = landed or bar.category == "landing"
    return out


def test_a_sorties_battery_swaps_are_ground_time():
    ws = Workspace()
    plan = _planned(ws, _sorties(ws))
    bars = planned_bars(plan)
    ground = _between_flights(bars, "d1")
    swaps = [s for s in plan.drone("d1").segments if s.op == "Hover" and not s.messages]
    assert len(swaps) == 5 and [b.category for b in ground] == ["ground"] * 5
    assert [(b.start, b.end) for b in ground] == [(s.start, s.end) for s in swaps]
    assert all(b.label == "battery swap" for b in ground)
    # the task's bars hold none of it: task time is the flights only
    task = sum(b.end - b.start for b in bars if b.category == "task")
    assert not any(b.category == "task" and g.start < b.end and b.start < g.end for b in bars for g in ground)
    assert task + sum(b.end - b.start for b in bars if b.category != "task") == pytest.approx(plan.makespan)


def test_a_wait_on_the_ground_before_a_later_task_is_ground_not_a_wait_in_the_air(tmp_path):
    ws = Workspace()
    plan = _planned(ws, _landed_wait(ws))
    bars = planned_bars(plan)
    ground = _between_flights(bars, "d2")
    assert [b.label for b in ground] == ["battery swap", "landed: wait done(long,d1)"]
    assert all(b.category == "ground" for b in ground) and ground[1].end - ground[1].start > 10.0
    assert all(b.category != "waiting" or b.end - b.start < 1.0 for b in bars if b.drone == "d2")  # in the air
    # flown bars from the state events classify the same states the same way
    segs = plan.drone("d2").segments
    with open(tmp_path / "events.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time", "drone", "kind", "detail", "latitude", "longitude", "altitude"])
        w.writerows([100.0 + s.start, "d2", "state", s.state, "", "", ""] for s in segs)
        w.writerow([100.0 + segs[-1].end, "d2", "state", "mission complete", "", "", ""])
    flown = _between_flights(flown_bars(plan, tmp_path), "d2")
    assert [(b.category, b.label) for b in flown] == [(b.category, b.label) for b in ground]
    assert [b.end - b.start for b in flown] == pytest.approx([b.end - b.start for b in ground], abs=1e-6)
    # the PNG is drawn from these bars, with a legend entry for ground
    assert "ground" in CATEGORY_COLOURS and CATEGORY_COLOURS["ground"] not in (
        CATEGORY_COLOURS[k] for k in CATEGORY_COLOURS if k != "ground")
    assert write_timeline(plan, tmp_path / "t.png").stat().st_size > 1000


def test_a_take_offs_wait_for_its_swap_is_ground_before_the_climb():
    def seg(op, start, end, wait=0.0):
        return Segment(f"s{int(start)}", "", op, "field", "task", start, end, 0.0, (0, 0, 0), (0, 0, 0), wait=wait)

    class _Drone:
        name, segments = "d1", [seg("TakeOff", 0, 5), seg("GoTo", 5, 50), seg("Land", 50, 60),
                                seg("TakeOff", 60, 77, wait=12.0), seg("GoTo", 77, 90)]

    class _Plan:
        drones = [_Drone()]

    bars = [(b.category, b.start, b.end) for b in planned_bars(_Plan())]
    assert bars == [("take-off", 0, 5), ("task", 5, 50), ("landing", 50, 60), ("ground", 60, 72),
                    ("take-off", 72, 77), ("task", 77, 90)]
