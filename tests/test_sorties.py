"""Sorties (issue 15, item 4): work that does not fit a drone's battery is flown in several flights, cut at lane
boundaries, with a return home, a landing, a battery swap and a take-off between them; work that cannot fit even a
full battery is refused with one line naming the drone, the task and the shortfall.

The public event's drone model is given a short endurance: 200 s cannot fit its farthest lane (refused), 500 s
fits in sorties (planned, checked, flown). Its photo grid is a hover survey here (capture="hover"): taken in flight,
d1's photos fit one 500 s battery, and no endurance then cuts d1's flight while d3's farthest photo still fits."""

from __future__ import annotations

import re

import numpy as np
import pytest
from helpers.cli import run_cli
from helpers.flights import check_flight, read_csv
from helpers.missions import Builder

from flyaq.planning.sorties import lane_ends, path_energy
from flyaq.flight import DroneParams


def _public_event(repo, tmp_path, endurance):
    text = (repo / "examples" / "public_event" / "mission.xmi").read_text(encoding="utf-8")
    assert 'endurance="1500.0"' in text
    src = tmp_path / f"event{endurance:g}.xmi"
    text = text.replace('<tasks xsi:type="monitoring:PhotoGridTask"', '<tasks xsi:type="monitoring:PhotoGridTask" '
                        'capture="hover"')
    src.write_text(text.replace('endurance="1500.0"', f'endurance="{endurance:.1f}"'), encoding="utf-8")
    return src


@pytest.fixture(scope="module")
def sortie_plan(tmp_path_factory):
    """The public event with an endurance of 500 s, transformed (scripts included)."""
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    tmp = tmp_path_factory.mktemp("sorties")
    out = tmp / "plan"
    res = run_cli("transform", _public_event(repo, tmp, 500.0), "-o", out)
    assert res.returncode == 0, res.stderr
    return out


def test_lanes_end_at_turns_and_a_line_at_every_point():
    # a boustrophedon: two lanes of three points joined by a step across
    cover = np.array([[0, 0, 10], [10, 0, 10], [20, 0, 10], [20, 10, 10], [10, 10, 10], [0, 10, 10]], float)
    assert lane_ends(cover) == [3, 4, 6]
    assert lane_ends(cover, every=True) == [1, 2, 3, 4, 5, 6]


def test_path_energy_counts_take_off_flight_and_landing():
    p = DroneParams(endurance=100.0)
    up_and_down = path_energy(p, np.array([[0, 0, 0], [0, 0, 10]], float), land=True)
    there = path_energy(p, np.array([[0, 0, 0], [0, 0, 10], [100, 0, 10]], float), land=True)
    assert 0.0 < up_and_down < there < 1.0


def test_endurance_200_is_refused_naming_drone_task_and_shortfall(repo, tmp_path):
    out = tmp_path / "plan"
    res = run_cli("transform", _public_event(repo, tmp_path, 200.0), "-o", out)
    assert res.returncode == 2, res.stdout + res.stderr
    lines = [ln for ln in res.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in res.stderr
    assert re.match(r"error: drone 'd\d', task '\w+' .*short by \d+ s \(endurance 200 s\)$", lines[0]), lines[0]
    assert not out.exists()  # nothing half-written


def _ops(dbs):
    return [t.operation.eClass.name for t in dbs.transitions]


def test_endurance_500_is_planned_in_sorties_each_checked(sortie_plan):
    from flyaq.workspace import Workspace

    ws = Workspace()
    qbl = ws.models.load(sortie_plan / "mission.qbl.xmi")
    ops = {b.drone.name: b for b in qbl.behaviours}
    d1 = ops["d1"]
    names = _ops(d1)
    # d1's task is cut: Land, Hover(duration = the swap time), TakeOff in the middle of its mission
    assert names.count("TakeOff") == 2 and names.count("Land") == 2
    swaps = [t.operation for t in d1.transitions if t.operation.eClass.name == "Hover"
             and t.operation.eIsSet("duration")]
    assert [h.duration for h in swaps] == [120.0] and not list(swaps[0].messages)
    # the task's points are split across one Cover record per sortie, each point in exactly one of them
    cover = ws.models.load(sortie_plan / "cover.xmi")
    pieces = [m for m in cover.mappings if m.input.drone == "d1"]
    assert len(pieces) == 2 and pieces[0].output.sortieEnds and not pieces[1].output.sortieEnds
    pts = [(p.longitude, p.latitude, p.altitude) for m in pieces for p in m.output.points if p.pointOfInterest]
    assert len(pts) == len(set(pts)) == 73  # the photos (turnarounds outside the zone are waypoints only)
    # flyaq check: every flight lands above the reserve, the zones are covered
    res = run_cli("check", sortie_plan)
    assert res.returncode == 0, res.stdout + res.stderr
    assert re.search(r"timeline: drone d1 ends at \d+ s; battery at landing: (\d+) % >= reserve 20 %, "
                     r"(\d+) % >= reserve 20 %", res.stdout), res.stdout
    assert "coverage PGT 100.0 %, RT 100.0 %" in res.stdout


@pytest.mark.slow
def test_sorties_are_flown_with_every_landing_above_the_reserve(sortie_plan):
    from flyaq.simulate import simulate

    # 80x, in lock step on the vehicle clock: 21 s instead of 52 s at 40x on the same loaded machine
    res = simulate(sortie_plan, speedup=80.0, timeout=1200.0)
    assert res.code == 0, res.problems
    events = read_csv(sortie_plan / "events.csv")
    landings = [(e["drone"], float(re.search(r"landed with ([\d.]+) %", e["detail"]).group(1)))
                for e in events if "landed with" in e["detail"]]
    assert [d for d, _ in landings].count("d1") == 2, landings  # d1 flew two sorties
    assert all(pct >= 20.0 for _, pct in landings), landings
    assert any(e["kind"] == "sent" and "BATTERY_RESET" in e["detail"] for e in events if e["drone"] == "d1")
    code, text = check_flight(sortie_plan)
    assert code == 0, text
    assert "photos 135/135" in text  # every planned photo taken
    shots = [e for e in events if e["kind"] == "photo"]
    assert len(shots) == 135  # once each: no point photographed twice (the resumed lane starts after the last)


def test_the_simulated_pack_is_reset_on_the_ground_only():
    # MAV_CMD_BATTERY_RESET, as the scripts send it after a swap: honoured disarmed, refused armed (in flight)
    from pymavlink.dialects.v20 import ardupilotmega as mav

    from flyaq.sitl.clock import SimClock
    from flyaq.sitl.vehicle import Vehicle

    v = Vehicle(1, (47.0, 8.0, 400.0), SimClock(speedup=1.0, step=0.05))
    v.consumed_mah = 0.7 * v.capacity()
    v.battery_failsafe = "low"
    v.armed = True
    assert v.run_command(None, mav.MAV_CMD_BATTERY_RESET, [1, 100, 0, 0, 0, 0, 0], None) == mav.MAV_RESULT_DENIED
    assert v.remaining_fraction() == pytest.approx(0.3)
    v.armed = False
    assert v.run_command(None, mav.MAV_CMD_BATTERY_RESET, [1, 100, 0, 0, 0, 0, 0], None) == mav.MAV_RESULT_ACCEPTED
    assert v.remaining_fraction() == 1.0 and v.battery_failsafe is None


def test_a_sortie_ends_between_two_tasks_and_inside_one(ws, tmp_path):
    # one drone, two 150 x 20 m fields in sequence, an endurance of 260 s: the second field does not fit after the
    # first (the sortie ends between them: the next approach starts at home), nor in one flight (cut at a lane)
    from flyaq.transform import transform

    b = Builder(ws, "two_fields")
    d1 = b.drone("d1", 0.0, 0.0)
    first = b.task("first", b.rect(0.0, 20.0, 150.0, 40.0, 20.0), b.sweep(10.0), [d1], b.photo())
    second = b.task("second", b.rect(0.0, 60.0, 150.0, 80.0, 20.0), b.sweep(10.0), [d1], b.photo())
    start, end = b.mk("mml", "InitialTask", name="start"), b.mk("mml", "FinalTask", name="end")
    b.mission.graph.tasks.insert(0, start)
    b.mission.graph.tasks.append(end)
    b.seq(start, first)
    b.seq(first, second)
    b.seq(second, end)
    b.model.endurance = 260.0
    # photos in flight would fit the second field in one flight, or not even one 150 m lane in a 200 s battery:
    # the three sorties this test is about are those of a hover survey
    hover = first.eClass.findEStructuralFeature("capture").eType.getEEnumLiteral("hover")
    first.capture = second.capture = hover
    src, out = tmp_path / "m.xmi", tmp_path / "plan"
    ws.models.save(b.mission, src)
    transform(ws, src, out)
    cover = ws.models.load(out / "cover.xmi")
    pieces = [(m.input.task, len(m.output.points), bool(m.output.sortieEnds)) for m in cover.mappings]
    assert [(t, e) for t, _, e in pieces] == [("first", True), ("second", True), ("second", False)]
    assert pieces[1][1] + pieces[2][1] == 30  # the second field's 30 points, each in one sortie
    res = run_cli("check", out)
    assert res.returncode == 0, res.stdout + res.stderr
    assert re.search(r"battery at landing: \d+ % >= reserve 20 %, \d+ % >= reserve 20 %, \d+ % >= reserve 20 %$",
                     res.stdout, re.M), res.stdout
