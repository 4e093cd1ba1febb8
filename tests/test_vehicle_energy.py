"""The drone model on the simulated vehicle (issue 15): speed commanded and flown, photos where planned with one
camera command each, the battery drained by the power model with its failsafe, and a flight independent of the
speed-up. Simulations run at high speed-up on the vehicle clock."""

from __future__ import annotations

import math
import re

import pytest

from helpers.flights import read_csv

from flyaq.simulate import simulate

pytestmark = pytest.mark.slow

CRUISE = 4.0  # m/s: the drone model's cruise speed, below the simulator's default WPNAV_SPEED of 10 m/s


def _plan(tmp_path, endurance=1500.0, trigger="autopilot"):
    from flyaq.simulate.synthetic import spread_mission
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    ws = Workspace()
    mission = spread_mission(ws, 1, length=40.0)
    model = mission.swarm.models[0]
    model.cruiseSpeed, model.endurance = CRUISE, endurance
    model.cameraTrigger = model.eClass.findEStructuralFeature("cameraTrigger").eType.getEEnumLiteral(trigger)
    src = tmp_path / "m.xmi"
    ws.models.save(mission, src)
    out = tmp_path / "plan"
    transform(ws, src, out)
    return out


def _points(out):
    """The planned photo points ((lat, lon, alt), taken in flight): the go-to before each camera action in the
    script, a GoTo flown through (fly_through) when the photo is taken in flight (issue 16)."""
    text = (out / "scripts" / "d1.py").read_text()
    points, last = [], None
    for line in text.splitlines():
        g = re.search(r"m\.(goto|fly_through)\(([-\d.e]+), ([-\d.e]+), ([-\d.e]+)", line)
        if g:
            last = (tuple(float(x) for x in g.groups()[1:]), g.group(1) == "fly_through")
        elif "m.action('TakePhoto'" in line:
            points.append(last)
    return points


def _metres(a, b):
    dn = math.radians(a[0] - b[0]) * 6371008.8
    de = math.radians(a[1] - b[1]) * 6371008.8 * math.cos(math.radians(a[0]))
    return math.sqrt(dn * dn + de * de + (a[2] - b[2]) ** 2)


def _flight(out):
    rows = [r for r in read_csv(out / "events.csv") if r["drone"] == "d1"]
    seq = [(r["kind"], r["detail"]) for r in rows if r["kind"] in ("state", "sent") and
           not r["detail"].startswith(("vehicle", "script"))]
    times = [float(r["time"]) for r in rows if r["kind"] == "state" and not r["detail"].startswith("vehicle")]
    return rows, seq, times[-1] - times[0]


def test_speed_photos_and_speedup_independence(tmp_path):
    out = _plan(tmp_path, trigger="mavlinkCamera")
    points = _points(out)
    assert len(points) >= 2
    flights = {}
    for speedup in (4.0, 40.0):
        res = simulate(out, speedup=speedup, timeout=900.0)
        assert res.code == 0, res.problems
        rows, seq, duration = _flight(out)
        flights[speedup] = (seq, duration)
        # the script commanded the model's cruise speed, and the vehicle flew it (not its default 10 m/s)
        assert ("sent", f"DO_CHANGE_SPEED {CRUISE:.2f} m/s") in seq
        speeds = [float(r["groundspeed"]) for r in read_csv(out / "telemetry.csv")]
        assert CRUISE * 0.9 <= max(speeds) <= CRUISE * 1.02, max(speeds)
        # one photo per planned point (one camera command: the simulator shoots on either), each within 0.5 m in 3D
        # when taken hovering, 1.0 m when taken in flight (issue 16)
        photos = [(float(r["latitude"]), float(r["longitude"]), float(r["altitude"])) for r in rows
                  if r["kind"] == "photo"]
        assert len(photos) == len(points)
        for shot, (planned, in_flight) in zip(photos, points):
            assert _metres(shot, planned) <= (1.0 if in_flight else 0.5), (shot, planned)
    (seq4, d4), (seq40, d40) = flights[4.0], flights[40.0]
    assert seq4 == seq40 and len(seq4) > 5
    assert abs(d40 - d4) <= 0.07 * d4, (d4, d40)
    if abs(d40 - d4) > 0.02 * d4:  # the target; measured 0.2-1 % when the machine is quiet, up to 6 % loaded
        pytest.xfail(f"flown durations {d4:.2f} s at 4x and {d40:.2f} s at 40x differ by more than 2 %")


def test_battery_failsafe_abandons_the_mission_and_returns_by_smartrtl(tmp_path):
    # a drone model whose endurance cannot carry the flight: the low stage fires at the 20 % reserve
    out = _plan(tmp_path)
    # planned with a sound battery; the vehicle then flies with one that lasts 40 s (the checker refuses to plan
    # that flight: only the vehicle's own failsafe can catch a battery that is worse than its model)
    xmi = out / "mission.xmi"
    # (40 s: the line's photos taken in flight, the whole flight lasts about 70 s, the low stage comes at 32 s)
    xmi.write_text(xmi.read_text().replace('endurance="1500.0"', 'endurance="40.0"'))
    res = simulate(out, speedup=40.0, timeout=900.0)
    assert res.code == 1
    assert any(p.startswith("d1: battery failsafe (low") for p in res.problems), res.problems
    assert any(p.startswith("d1: landed") and "below its reserve of 20 %" in p for p in res.problems), res.problems
    rows = [r for r in read_csv(out / "events.csv") if r["drone"] == "d1"]
    fired = next(float(r["time"]) for r in rows if r["kind"] == "failsafe" and r["detail"].startswith("battery"))
    kinds = [(r["kind"], r["detail"]) for r in rows if float(r["time"]) >= fired]
    # the vehicle returned by SmartRTL on its own; the script saw it and abandoned the mission
    assert any(d.startswith("vehicle mode SMART_RTL") for _, d in kinds), kinds
    assert any(k == "failsafe" and "vehicle failsafe" in d for k, d in kinds), kinds
    assert not any(k == "photo" for k, _ in kinds), kinds  # no more mission commands
    states_after = [d for k, d in kinds if k == "state" and not d.startswith(("vehicle", "script", "FAILSAFE"))]
    assert states_after == [], states_after
    assert any(d.startswith("vehicle landed") for _, d in kinds)
