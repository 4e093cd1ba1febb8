"""The plan's estimate computed once per transform (flyaq.summary.PlanTimes): the schedule stage's final timelines,
which the plan table reuses, are those of a fresh walk of the final QBL; the message-wait fixed point that
recomputes only the drones whose messages moved gives the same timelines, to the bit, as full passes."""

from __future__ import annotations

import math

from helpers.missions import sequenced_mission

from flyaq.flight import DroneParams, Route, Step, drone_timeline, schedule
from flyaq.summary import summarize_qbl
from flyaq.transform import build_models


def _rows(rows):
    return [(r.drone, r.time, r.waiting, r.distance, r.movements, r.actions, r.sorties,
             [(s.state, s.start, s.end, s.wait, s.blocked, s.battery) for s in r.segments]) for r in rows]


def test_the_schedules_timelines_are_the_final_plans(ws):
    b = sequenced_mission(ws)
    models = build_models(ws, b.mission)
    d2 = next(d for d in models.qbl.behaviours if d.drone.name == "d2")
    took_off = [t.operation.takeOffAt for t in d2.transitions if t.operation.eClass.name == "Hover"
                and t.operation.eIsSet("takeOffAt")]
    assert took_off and took_off[0] > 0.0  # the schedule moved d2's take-off: its estimate changed
    kept = summarize_qbl(models.qbl, times=models.times)
    fresh = summarize_qbl(models.qbl, mission=b.mission)
    assert _rows(kept) == _rows(fresh)


def _full_passes(routes):
    """The fixed point as every drone recomputed on every pass (the reference)."""
    release = {}
    for _ in range(len(routes) + 3):
        lines, sent_all = {}, {}
        for k, r in routes.items():
            lines[k], sent = drone_timeline(r, release)
            for m, when in sent.items():
                sent_all[m] = min(when, sent_all.get(m, math.inf))
        if sent_all == release:
            return lines, release
        release = sent_all
    raise AssertionError("no fixed point")


def test_the_incremental_fixed_point_equals_full_passes():
    p = DroneParams(endurance=2000.0)

    def flight(i):
        return [Step("TakeOff", climb=10.0 + i), Step("Hover"),
                Step("GoTo", horizontal=50.0 + 7.3 * i, bearing=10.0 * i, altitude=10.0 + i, speed=4.0),
                Step("Notify"), Step("Land", altitude=10.0 + i)]

    # a chain d0 -> d1 -> ... -> d5 of done messages, given in reverse order (many passes), and free drones
    routes = {}
    for i in reversed(range(6)):
        waits = {1: ((f"m{i - 1}", True),)} if i else {}
        routes[f"d{i}"] = Route(p, flight(i), waits, {3: f"m{i}"})
    for i in range(6, 10):
        routes[f"d{i}"] = Route(p, flight(i), {}, {3: f"free{i}"})
    lines, release = schedule(routes)
    want_lines, want_release = _full_passes(routes)
    assert release == want_release and list(lines) == list(routes)
    assert lines == want_lines
    assert lines["d5"].spans[1].wait > 0.0  # the chain is really waited for
