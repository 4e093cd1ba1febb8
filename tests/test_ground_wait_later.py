"""Waiting on the ground before a later task (issue 15, item 6): a drone that has finished a task and must then wait
for another drone's message goes home, lands, swaps its battery, waits landed and takes off when the schedule says
(at the latest when the message comes), when that costs less than hovering at the next task's entry by the flight
model; the plan's estimate, ``flyaq check``'s timeline and the simulated flight agree on it."""

from __future__ import annotations

import re
import threading
import time
from types import SimpleNamespace

import pytest
from helpers.cli import run_cli
from helpers.flights import read_csv
from helpers.missions import Builder, line_zone
from helpers.qbl import chain_ops

from flyaq.flight import DroneParams
from flyaq.planning.groundwaits import TRIP_MARGIN, worth_landing
from flyaq.summary import plan_times, summarize_qbl
from flyaq.transform import build_models


def later_mission(ws, swap=5.0):
    """d2 photographs a short line ("near") at once, then a second one ("later") that waits for d1's line
    ("first", flown slowly: d2 would hover at its entry for about 50 s); ``swap``: the battery swap's seconds."""
    b = Builder(ws, "ground_wait_later")
    b.model.cruiseSpeed, b.model.landingSpeed, b.model.batterySwapTime = 8.0, 1.5, swap
    b.model.endurance = 600.0  # a hover of the wait's 30 s is then 5 % of the battery
    d1, d2 = b.drone("d1", -20.0, 0.0), b.drone("d2", 20.0, 0.0)
    first = b.task("first", line_zone(b, (-20.0, 30.0), (-90.0, 30.0), (-90.0, 45.0), (-20.0, 45.0), alt=8.0),
                   b.sweep(45.0), [d1], b.photo())
    first.speed = 3.0
    near = b.task("near", line_zone(b, (20.0, 15.0), (40.0, 15.0), alt=8.0), b.sweep(20.0), [d2], b.photo())
    later = b.task("later", line_zone(b, (20.0, -20.0), (40.0, -20.0), alt=8.0), b.sweep(20.0), [d2], b.photo())
    start, end = b.mk("mml", "InitialTask", name="start"), b.mk("mml", "FinalTask", name="end")
    b.mission.graph.tasks.insert(0, start)
    b.mission.graph.tasks.append(end)
    for a, c in ((start, first), (start, near), (first, later), (near, later), (later, end)):
        b.seq(a, c)
    return b


def _ops(dbs):
    """d2's operations in flight order (its DBS is a chain)."""
    return chain_ops(dbs)


def test_the_drone_lands_for_a_long_wait_and_takes_off_on_the_schedule(ws):
    b = later_mission(ws)
    models = build_models(ws, b.mission)
    dbs = {d.drone.name: d for d in models.qbl.behaviours}
    ops = _ops(dbs["d2"])
    names = [op.eClass.name for op in ops]
    # after "near": home, land, the swap, a wait on the ground for d1's message, take off, "later"
    land = names.index("Land")
    assert names[land + 1:land + 4] == ["Hover", "Hover", "TakeOff"]
    swap, wait = ops[land + 1], ops[land + 2]
    assert swap.duration == pytest.approx(5.0) and not len(swap.messages)
    assert [m.name for m in wait.messages] == ["done(first,d1)"] and wait.eIsSet("takeOffAt")
    assert names.count("TakeOff") == 2 and names.count("Land") == 2
    # the schedule: take off one flight before the message, so the drone is at the entry as it comes
    times = plan_times(models.qbl, mission=b.mission)
    release = times.release["done(first,d1)"]
    segs = {r.drone: r for r in summarize_qbl(models.qbl, times=times)}["d2"].segments
    first_land = next(i for i, s in enumerate(segs) if s.op == "Land")
    k = next(i for i, s in enumerate(segs) if i > first_land and s.op == "Hover" and s.messages)
    entry = next(s for s in segs[k + 1:] if s.op == "Hover" and s.messages)
    assert wait.takeOffAt == pytest.approx(release - (entry.start - segs[k].end), abs=0.1)
    landed = segs[k - 1].start  # the swap starts when the landing ends
    assert wait.takeOffAt > landed + 5.0 + 20.0  # well after the swap: the drone is landed for the wait
    assert entry.wait < 0.2 and segs[k].wait > 20.0
    # two flights, each landing above the reserve, and the entry Hover times out only beyond its planned wait
    row = {r.drone: r for r in summarize_qbl(models.qbl, times=times)}["d2"]
    assert len(row.sorties) == 2 and all(s.battery > float(b.model.reserve) for s in row.sorties)
    hover = next(op for op in ops[land + 4:] if op.eClass.name == "Hover" and len(op.messages))
    assert hover.eIsSet("timeout") and hover.timeout > entry.wait + 10.0


def test_a_short_wait_is_spent_in_the_air(ws):
    """With a one-minute battery swap, going home and back takes longer than the wait: d2 hovers at the entry."""
    b = later_mission(ws, swap=60.0)
    models = build_models(ws, b.mission)
    names = [op.eClass.name for op in _ops({d.drone.name: d for d in models.qbl.behaviours}["d2"])]
    assert names.count("TakeOff") == 1 and names.count("Land") == 1
    row = {r.drone: r for r in summarize_qbl(models.qbl, mission=b.mission)}["d2"]
    entry = next(s for s in row.segments if s.op == "Hover" and s.messages)
    assert 30.0 < entry.wait < 60.0


def test_a_wait_the_battery_cannot_hover_through_is_spent_landed(ws, tmp_path):
    """d2 on a 100 s battery: hovering the wait at the entry (about 50 s) would land it below its reserve. The
    sorties count the wait: the flight ends before the task, d2 lands, swaps (60 s: too long to be worth landing
    by time alone) and stays landed until its message, and both flights land above the reserve (flyaq check)."""
    b = later_mission(ws, swap=60.0)
    small = b.mk("mml", "DroneModel", name="small", maxSideLength=0.5, cruiseSpeed=8.0, climbRate=2.5,
                 landingSpeed=1.5, endurance=100.0, batterySwapTime=60.0, capabilities=["TakePhoto"])
    b.mission.swarm.models.append(small)
    next(d for d in b.mission.swarm.drones if d.name == "d2").model = small
    models = build_models(ws, b.mission)
    ops = _ops({d.drone.name: d for d in models.qbl.behaviours}["d2"])
    names = [op.eClass.name for op in ops]
    land = names.index("Land")
    assert names[land + 1:land + 4] == ["Hover", "Hover", "TakeOff"]
    assert [m.name for m in ops[land + 2].messages] == ["done(first,d1)"]
    row = {r.drone: r for r in summarize_qbl(models.qbl, mission=b.mission)}["d2"]
    assert len(row.sorties) == 2 and all(s.battery > 0.2 for s in row.sorties)
    src = b.save(tmp_path / "mission.xmi")
    r = run_cli("transform", src, "-o", tmp_path / "plan")
    assert r.returncode == 0, r.stderr
    r = run_cli("check", tmp_path / "plan")
    assert r.returncode == 0, r.stdout + r.stderr
    assert len(_timeline_batteries(r.stdout, "d2")) == 2


def test_landing_is_worth_it_by_energy_and_by_time():
    p = DroneParams(endurance=1000.0, batterySwapTime=10.0)
    stay, home, back = (10.0, 0.010), (15.0, 0.016), (15.0, 0.016)
    trip = TRIP_MARGIN * (home[0] + back[0]) + p.batterySwapTime - stay[0]  # the wait the trip needs, s
    assert worth_landing(p, trip + 1.0, stay, home, back)
    assert not worth_landing(p, trip - 1.0, stay, home, back)  # back too late for the message
    # energy: a cheap hover (long endurance) is not worth a costly trip, however long the wait
    assert not worth_landing(DroneParams(endurance=1e6, batterySwapTime=10.0), 1e3, stay, home, back)


def _timeline_batteries(text, drone):
    line = next(x for x in text.splitlines() if x.startswith(f"timeline: drone {drone} "))
    return [float(x) for x in re.findall(r"(\d+) % >= reserve", line)]


def test_check_agrees_with_the_plan_and_reads_the_take_off_time_itself(ws, tmp_path):
    b = later_mission(ws)
    src = b.save(tmp_path / "mission.xmi")
    out = tmp_path / "plan"
    r = run_cli("transform", src, "-o", out)
    assert r.returncode == 0, r.stderr
    text = (out / "scripts" / "d2.py").read_text()
    assert "m.swap_battery(5.0)" in text and "m.ground_wait(['done(first,d1)'], " in text
    r = run_cli("check", out)
    assert r.returncode == 0, r.stdout + r.stderr
    checked = _timeline_batteries(r.stdout, "d2")
    models = build_models(ws, b.mission)
    row = {x.drone: x for x in summarize_qbl(models.qbl, mission=b.mission)}["d2"]
    assert checked == [round(100 * s.battery) for s in row.sorties]
    # hand-edited to take off at once after the swap: the checker's timeline has the drone hover at the entry
    # for the whole wait (the second flight lands with less), so it read the take-off time, not the planner's
    qbl = out / "mission.qbl.xmi"
    qbl.write_text(re.sub(r'takeOffAt="[0-9.]+"', 'takeOffAt="0.0"', qbl.read_text()))
    r = run_cli("check", out)
    edited = _timeline_batteries(r.stdout, "d2")
    assert edited[0] == checked[0] and edited[1] <= checked[1] - 3.0, (checked, edited)


def test_runtime_ground_wait_counts_from_the_drones_first_operation():
    """A ground wait after a landing ends at the plan's time from the start, not ``takeOffAt`` after the call."""
    import flyaq.generators.runtime.flyaq_runtime as rt

    clock = SimpleNamespace(t_vehicle=10.0)
    clock.now = lambda: clock.t_vehicle
    m = rt.Mission.__new__(rt.Mission)
    m.t, m.clock, m.lost, m.event_log, m.vehicle, m.lockstep = dict(rt.DEFAULT_TIMEOUTS), clock, {}, None, None, None
    m.mailbox = SimpleNamespace(cond=threading.Condition(), _find=lambda name, kinds: None)
    m.check = lambda: None
    assert m.mark_start() == 10.0  # the first TakeOff notes the start
    clock.t_vehicle = 50.0  # landed, swapped: the plan says take off at 45 s from the start
    done = threading.Event()
    threading.Thread(target=lambda: (m.ground_wait(["done(first,d1)"], 45.0), done.set()), daemon=True).start()
    time.sleep(0.2)
    assert not done.is_set()
    clock.t_vehicle = 55.5
    assert done.wait(2.0)


SAMPLE_S = 0.25  # vehicle seconds between the position samples a script in lock step decides on


def _events(out):
    """Per drone: the script's events in order (no vehicle reports: their battery figures are rounded samples;
    the photos counted: the camera's feedback comes when it comes), the vehicle times of its armings and
    landings, and when it entered each state."""
    seq, marks, states = {}, {}, {}
    for r in read_csv(out / "events.csv"):
        d, kind, detail = r["drone"], r["kind"], r["detail"] or ""
        if kind in ("state", "sent") and not detail.startswith(("vehicle", "script")):
            seq.setdefault(d, []).append((kind, detail))
        if kind == "photo":
            seq.setdefault(f"{d} photos", []).append(detail)
        if kind == "state":
            states.setdefault(d, {}).setdefault(detail.split(" (")[0], float(r["time"]))
        if detail == "vehicle armed" or detail.startswith("vehicle landed"):
            marks.setdefault(d, []).append((detail.split(" with")[0], float(r["time"])))
    return seq, marks, states


@pytest.mark.slow
def test_flown_the_drone_waits_landed_the_same_at_4x_and_40x(ws, tmp_path):
    from flyaq.simulate import simulate

    b = later_mission(ws)
    src = b.save(tmp_path / "mission.xmi")
    out = tmp_path / "plan"
    assert run_cli("transform", src, "-o", out).returncode == 0
    runs, starts = {}, {}
    for speedup in (40.0, 4.0):
        res = simulate(out, speedup=speedup, timeout=600.0)
        assert res.code == 0, res.problems
        runs[speedup] = _events(out)
        # the ground station's one mission start, at the simulator's held clock
        starts[speedup] = next(float(r["time"]) for r in read_csv(out / "events.csv") if r["drone"] == "ground"
                               and r["detail"] == "mission start to d1,d2")
        rows = read_csv(out / "telemetry.csv")
        d2 = [r for r in rows if r["drone"] == "d2"]
        marks = [t for _, t in runs[speedup][1]["d2"]]
        first_landing, second_takeoff = marks[1], marks[2]
        waiting = next(float(r["time"]) for r in read_csv(out / "events.csv") if r["drone"] == "d2"
                       and r["detail"].startswith("waiting on the ground"))
        # landed and disarmed from the landing until the second take-off, which comes after the schedule's time
        on_ground = [r for r in d2 if first_landing + 1.0 < float(r["time"]) < second_takeoff - 0.5]
        assert len(on_ground) > 10
        assert all(float(r["altitude"]) < 0.3 and r["armed"] == "0" for r in on_ground)
        start = next(float(r["time"]) for r in read_csv(out / "events.csv") if r["drone"] == "d2"
                     and r["kind"] == "state" and r["detail"] == "s0")
        take_off_at = float(re.search(r"m\.ground_wait\(\['done\(first,d1\)'\], ([0-9.]+)\)",
                                      (out / "scripts" / "d2.py").read_text()).group(1))
        assert second_takeoff >= start + take_off_at - 0.5 and waiting < second_takeoff
        reserve = 100.0 * float(b.model.reserve)
        for name in ("d1", "d2"):
            mine = [r for r in rows if r["drone"] == name]
            assert mine[-1]["armed"] == "0" and float(mine[-1]["altitude"]) < 0.5
            assert float(mine[-1]["battery"]) >= reserve, (name, mine[-1]["battery"])
        r = run_cli("check", out, "--telemetry")
        assert r.returncode == 0, r.stdout + r.stderr
    assert runs[40.0][0] == runs[4.0][0]  # the same events in the same order, drone by drone
    flights, times = {}, {}
    for speedup, (_, marks, states) in runs.items():
        assert [w for w, _ in marks["d2"]] == ["vehicle armed", "vehicle landed"] * 2
        start = starts[speedup]
        assert all(0.0 <= states[name]["s0"] - start < 0.5 for name in ("d1", "d2")), (speedup, states, start)
        # each flight, armed to landed, whole: d2's second one holds its Hover at the entry of "later" until d1's
        # message, which is as long at both speed-ups only because both scripts begin at the one mission start
        flights[speedup] = {name: [b - a for (_, a), (_, b) in zip(m[::2], m[1::2])] for name, m in marks.items()}
        # every take-off and landing from that start, the waits on the ground included (d2's second take-off
        # is the schedule's time from the start)
        times[speedup] = {name: [t - start for _, t in m] for name, m in marks.items()}
    whole = max(t[-1] for t in times[4.0].values())  # the mission: from the start to the last landing
    for name, slow in flights[4.0].items():
        fast = flights[40.0][name]
        # 2 % and two lock-step samples: a flight's ends are decided on 4 Hz samples, and d2's second one ends
        # on d1's message, which at 40x came 0.35-0.7 s later from the start than at 4x (d1's climb, measured)
        assert all(abs(a - c) <= 0.02 * c + 2 * SAMPLE_S for a, c in zip(fast, slow)), (name, fast, slow)
        assert all(abs(a - c) <= 0.02 * whole for a, c in zip(times[40.0][name], times[4.0][name])), \
            (name, times[40.0][name], times[4.0][name])
    assert abs(max(t[-1] for t in times[40.0].values()) - whole) <= 0.02 * whole
